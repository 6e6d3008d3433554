"""The sampled loop that runs, broken at the plant input: ``L(z) = -C(z) P(z)`` (python-control).

``P`` is the plant held at the control period (torque to the law's measured
inputs), ``C`` the runtime law's linear realization (those inputs to the
torque); the sign makes it python-control's negative-feedback convention,
``S = 1 / (1 + L)``. :func:`plant_input_loop` builds it as a
:class:`control.StateSpace`; :func:`loop_matrices` forms the same matrices to
the bit without one (the margins' screen reads them at every point of the
box); :func:`loop_response` evaluates either on the unit circle as
python-control does. :mod:`controllers.margins` computes the margins on it.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from controllers.loop_certificate import measured_output
from controllers.runtime import LinearRealization

if TYPE_CHECKING:
    import control


def python_control():
    """python-control, imported when margins are computed (it loads scipy.signal and matplotlib: ~1 s)."""
    import control

    return control


def _read_inputs(law: LinearRealization, n: int) -> tuple[np.ndarray, list[int]]:
    """``(C_y, used)``: the rows of :func:`~controllers.loop_certificate.measured_output` that read the plant's
    ``n`` states and their indices among the law's inputs (the reference input is 0)."""
    Cy = measured_output(law, n)
    used = [i for i in range(len(law.inputs)) if Cy[i].any()]
    return Cy[used], used


def plant_input_loop(plant: tuple[np.ndarray, np.ndarray], law: LinearRealization,
                     sample_time: float) -> control.StateSpace:
    """``L(z) = -C(z) P(z)``: the sampled loop broken at the plant input (torque to torque)."""
    Phi, Gam = plant
    Cy, used = _read_inputs(law, Phi.shape[0])
    P = python_control().ss(Phi, Gam, Cy, np.zeros((len(used), 1)), sample_time)
    C = python_control().ss(law.A, law.B[:, used], law.C, law.D[:, used], sample_time)
    return -(C * P)


@dataclass(frozen=True, eq=False)
class LoopMatrices:
    """``L``'s ``(A, B, C, D)`` and period as python-control's series connection and negation form them: what the
    screen reads, without building a :class:`control.StateSpace` at every point of the box."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    dt: float


def loop_matrices(plant: tuple[np.ndarray, np.ndarray], law: LinearRealization, sample_time: float) -> LoopMatrices:
    """The matrices of :func:`plant_input_loop`, to the bit: ``StateSpace.__mul__``'s block concatenation of
    ``C * P`` (``[[P.A, 0], [C.B P.C, C.A]]``, ``[P.B; C.B P.D]``, ``[C.D P.C, C.C]``, ``C.D P.D``), negated."""
    Phi, Gam = plant
    Cy, used = _read_inputs(law, Phi.shape[0])
    f = lambda M: np.array(M, dtype=float, ndmin=2)  # noqa: E731  (python-control's _ssmatrix)
    PA, PB, PC, PD = f(Phi), f(Gam), f(Cy), np.zeros((len(used), 1))
    KA, KB, KC, KD = f(law.A), f(np.asarray(law.B)[:, used]), f(law.C), f(np.asarray(law.D)[:, used])
    A = np.concatenate((np.concatenate((PA, np.zeros((PA.shape[0], KA.shape[1]))), axis=1),
                        np.concatenate((KB @ PC, KA), axis=1)), axis=0)
    B = np.concatenate((PB, KB @ PD), axis=0)
    C = np.concatenate((KD @ PC, KC), axis=1)
    return LoopMatrices(A=A, B=B, C=-C, D=-(KD @ PD), dt=float(sample_time))


def loop_response(L: control.StateSpace | LoopMatrices, w: np.ndarray) -> np.ndarray:
    """``L(e^{j w T})`` at the sorted frequencies ``w`` (rad/s), python-control's evaluation to the bit.

    ``L.frequency_response`` (without slycot) solves ``(zI - A) X = B`` and forms
    ``C X + D`` one frequency at a time in Python; here the same LAPACK solve
    and product run on all frequencies stacked, the loop's cost without its
    per-frequency overhead (the screen evaluates every point of the box).
    """
    z = np.exp(1j * np.asarray(w, dtype=float) * L.dt)
    A, B = np.asarray(L.A), np.asarray(L.B)
    X = np.linalg.solve(z[:, None, None] * np.eye(A.shape[0]) - A, np.broadcast_to(B, (len(z), *B.shape)))
    return (np.asarray(L.C) @ X + np.asarray(L.D))[:, 0, 0]
