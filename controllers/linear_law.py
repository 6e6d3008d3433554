"""A user's own linear controller: a discrete-time state-space law on the measured angles and the reference.

Size: the law (its matrices, checked), its runtime controller, and its conversions to and
from python-control's ``StateSpace`` and a ``controllers.json`` entry.

The law, sampled at the control period ``T`` (``u_k`` held over one sample,
like every design's)::

    x_{k+1} = A x_k + B y_k,        u_k = C x_k + D y_k,

``y`` the inputs it names, in its order, among ``theta_d``, ``theta_l`` (the
encoder angles, rad) and ``reference`` (rad); ``u`` the motor torque, N m (one
output, ``torque``). The state starts at zero. With a torque limit the torque is
clipped to it; the law has no anti-windup of its own (its state runs on while
clipped): a law that needs one is a design of the registry
(:mod:`controllers.registry`).

The law between saturations is its own linear realization
(:meth:`StateSpaceLaw.realization`, the form the loop certificate takes,
:mod:`controllers.loop_certificate`), so the certificate checks exactly the
matrices that run.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from controllers.errors import SpecError
from controllers.runtime import LinearRealization

INPUT_NAMES = ("theta_d", "theta_l", "reference")  # what a law may read, in the realization's order
OUTPUT_NAME = "torque"
LAW = "state_space"  # the controllers.json entry's "law"
SAMPLE_RTOL = 1e-12  # a system's dt this close to the control period is that period


def _matrix(name: str, value, rows: int | None, cols: int | None, what: str) -> np.ndarray:
    try:
        M = np.array(value, dtype=float, ndmin=2)
    except (TypeError, ValueError):
        raise SpecError(name, type(value).__name__, f"a matrix of numbers ({what})") from None
    if M.ndim != 2 or (rows is not None and M.shape[0] != rows) or (cols is not None and M.shape[1] != cols):
        raise SpecError(name, list(M.shape), f"shape ({'n' if rows is None else rows}, "
                                              f"{'n' if cols is None else cols}): {what}")
    if not np.isfinite(M).all():
        raise SpecError(name, "a non-finite entry", "finite numbers")
    M.setflags(write=False)
    return M


@dataclass(frozen=True, eq=False)
class StateSpaceLaw:
    """``x_{k+1} = A x_k + B y_k``, ``u_k = C x_k + D y_k`` at ``sample_time`` (module docstring)."""

    A: np.ndarray
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    inputs: tuple[str, ...]
    sample_time: float

    def __post_init__(self):
        inputs = tuple(self.inputs)
        if (not inputs or len(set(inputs)) != len(inputs) or not all(isinstance(i, str) for i in inputs)
                or not set(inputs) <= set(INPUT_NAMES)):
            raise SpecError("inputs", list(inputs), "distinct names among " + ", ".join(INPUT_NAMES))
        m = len(inputs)
        A = _matrix("A", self.A, None, None, "the controller's state update")
        n = A.shape[0]
        if A.shape[1] != n or n == 0:
            raise SpecError("A", list(A.shape), "a square matrix (n, n), n >= 1 controller states")
        object.__setattr__(self, "A", A)
        object.__setattr__(self, "B", _matrix("B", self.B, n, m, f"one column per input {list(inputs)}"))
        object.__setattr__(self, "C", _matrix("C", self.C, 1, n, f"one row (the torque), {n} columns"))
        object.__setattr__(self, "D", _matrix("D", self.D, 1, m, f"one row (the torque), one column per input"))
        object.__setattr__(self, "inputs", inputs)
        T = self.sample_time
        if isinstance(T, bool) or not isinstance(T, (int, float)) or not math.isfinite(T) or T <= 0:
            raise SpecError("sample_time", T, "a period > 0 s")
        object.__setattr__(self, "sample_time", float(T))

    @property
    def n_states(self) -> int:
        return self.A.shape[0]

    def realization(self) -> LinearRealization:
        """The law as the loop certificate takes it: inputs in :data:`INPUT_NAMES` order (absent: zero)."""
        B, D = np.zeros((self.n_states, len(INPUT_NAMES))), np.zeros((1, len(INPUT_NAMES)))
        for j, name in enumerate(self.inputs):
            B[:, INPUT_NAMES.index(name)], D[0, INPUT_NAMES.index(name)] = self.B[:, j], self.D[0, j]
        return LinearRealization(np.array(self.A), B, np.array(self.C), D,
                                 tuple(f"x{i + 1}" for i in range(self.n_states)), INPUT_NAMES)

    def to_dict(self) -> dict:
        """The ``controllers.json`` fields of the law (floats written exactly by ``json``)."""
        return {"law": LAW, "A": self.A.tolist(), "B": self.B.tolist(), "C": self.C.tolist(),
                "D": self.D.tolist(), "inputs": list(self.inputs), "outputs": [OUTPUT_NAME],
                "sample_time": self.sample_time}

    @classmethod
    def from_dict(cls, entry: dict) -> "StateSpaceLaw":
        """The law of a ``controllers.json`` entry (:meth:`to_dict`)."""
        outputs = entry.get("outputs", [OUTPUT_NAME])
        if list(outputs) != [OUTPUT_NAME]:
            raise SpecError("outputs", outputs, f"[{OUTPUT_NAME!r}]: one output, the motor torque")
        missing = [k for k in ("A", "B", "C", "D", "inputs", "sample_time") if k not in entry]
        if missing:
            raise SpecError(missing[0], None, "the law's A, B, C, D, inputs and sample_time")
        return cls(A=entry["A"], B=entry["B"], C=entry["C"], D=entry["D"], inputs=tuple(entry["inputs"]),
                   sample_time=entry["sample_time"])

    def to_statespace(self):
        """The law as a discrete-time python-control ``StateSpace`` (``dt`` the sample time)."""
        import control

        return control.ss(self.A, self.B, self.C, self.D, self.sample_time, inputs=list(self.inputs),
                          outputs=[OUTPUT_NAME])


def law_from_statespace(system, *, sample_time: float, inputs: Sequence[str] | None = None) -> StateSpaceLaw:
    """A :class:`StateSpaceLaw` from a python-control ``StateSpace`` or a tuple ``(A, B, C, D)``.

    A ``StateSpace`` names its inputs (``inputs=[...]`` when it was made) and must
    be discrete-time at ``sample_time`` (``control.c2d(sys, T)`` makes one from a
    continuous-time law); a tuple takes ``inputs`` and ``sample_time`` as given.

    Raises
    ------
    SpecError
        A system that is not one, a sample time that is not the control period,
        an output that is not the torque, inputs or matrices of the wrong names or sizes.
    """
    if isinstance(system, tuple):
        if len(system) != 4:
            raise SpecError("system", f"a tuple of {len(system)}", "(A, B, C, D)")
        if inputs is None:
            raise SpecError("inputs", None, "the names of the inputs, among " + ", ".join(INPUT_NAMES))
        A, B, C, D = system
        return StateSpaceLaw(A=A, B=B, C=C, D=D, inputs=tuple(inputs), sample_time=sample_time)
    if not all(hasattr(system, k) for k in ("A", "B", "C", "D", "dt")):
        raise SpecError("system", type(system).__name__, "a python-control StateSpace or a tuple (A, B, C, D)")
    dt = system.dt
    if (dt is None or dt is True or isinstance(dt, bool) or not dt
            or not math.isclose(float(dt), sample_time, rel_tol=SAMPLE_RTOL, abs_tol=0.0)):
        raise SpecError("dt", dt, f"a discrete-time system at the control period {sample_time:g} s "
                                  f"(control.c2d(sys, {sample_time:g}) makes one)")
    outputs = list(getattr(system, "output_labels", [OUTPUT_NAME]))
    if len(outputs) != 1:
        raise SpecError("outputs", outputs, f"one output, the motor torque ({OUTPUT_NAME!r})")
    names = tuple(inputs if inputs is not None else getattr(system, "input_labels", ()))
    return StateSpaceLaw(A=system.A, B=system.B, C=system.C, D=system.D, inputs=names, sample_time=sample_time)


class StateSpaceController:
    """The runtime controller of a :class:`StateSpaceLaw`: one :meth:`step` per sample (module docstring)."""

    def __init__(self, law: StateSpaceLaw, *, torque_limit: float | None = None):
        if torque_limit is not None and not (isinstance(torque_limit, (int, float)) and torque_limit > 0):
            raise SpecError("torque_limit", torque_limit, "a torque > 0 N m, or None for no limit")
        self.law = law
        self.sample_time = law.sample_time
        self.torque_limit = None if torque_limit is None else float(torque_limit)
        self._pick = [INPUT_NAMES.index(n) for n in law.inputs]
        self.reset()

    def reset(self) -> None:
        """The state back to zero."""
        self._x = np.zeros(self.law.n_states)
        self._saturated = False

    @property
    def saturated(self) -> bool:
        """Whether the last torque was clipped to the limit."""
        return self._saturated

    def step(self, theta_d: float, theta_l: float, reference: float,
             omega_d: float | None = None, omega_l: float | None = None) -> float:
        """One sample: the measured angles and the reference in, the torque (N m) out (velocities unused)."""
        y = np.array((theta_d, theta_l, reference), dtype=float)[self._pick]
        law = self.law
        u = float((law.C @ self._x)[0] + (law.D @ y)[0])
        self._x = law.A @ self._x + law.B @ y
        limit = self.torque_limit
        self._saturated = limit is not None and abs(u) > limit
        if self._saturated:
            u = math.copysign(limit, u)
        return u
