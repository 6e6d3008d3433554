"""Designs and closed loops as python-control ``StateSpace`` objects.

- :func:`law_statespace`: a runtime law between saturations, ``x_{k+1} = A x_k + B y_k``,
  ``u_k = C x_k + D y_k`` at its sample time, from its linear realization
  (:func:`controllers.runtime.linear_realization`: probed from the code that runs),
  inputs the measured angles and the reference (and the exact velocities where it
  reads them), output ``torque``;
- :func:`closed_loop_statespace`: that law on a plant (a
  :class:`~controllers.loop_certificate.LoopPlant`, held by a zero-order hold, no
  computation delay), reference in, load angle and torque out: the homogeneous part
  is the loop matrix the loop certificate checks.
"""

from __future__ import annotations

import control
import numpy as np

from controllers.linear_law import OUTPUT_NAME
from controllers.loop_certificate import LoopPlant, discretize, loop_matrix, measured_output
from controllers.runtime import LinearRealization, RuntimeController, linear_realization

REFERENCE = "reference"


def realization_statespace(law: LinearRealization, sample_time: float) -> control.StateSpace:
    """``law`` as a discrete-time ``StateSpace`` (its memory and inputs named)."""
    return control.ss(law.A, law.B, law.C, law.D, sample_time, inputs=list(law.inputs), outputs=[OUTPUT_NAME],
                      states=list(law.memory))


def law_statespace(controller: RuntimeController) -> control.StateSpace:
    """The runtime law of ``controller`` between saturations (module docstring)."""
    return realization_statespace(linear_realization(controller), controller.sample_time)


def closed_loop_statespace(plant: LoopPlant, law: LinearRealization, sample_time: float) -> control.StateSpace:
    """The sampled loop of ``law`` on ``plant``: ``reference`` in, ``theta_l`` and ``torque`` out."""
    Phi, Gam = discretize(plant, sample_time)
    n, nm = Phi.shape[0], law.A.shape[0]
    M = loop_matrix((Phi, Gam), law, sample_time=sample_time, delay=0)
    r = law.inputs.index(REFERENCE)
    N = np.vstack([Gam * law.D[0, r], law.B[:, [r]]])
    Cy = measured_output(law, n)
    C = np.zeros((2, n + nm))
    C[0, 1] = 1.0  # theta_l, the plant's second state
    C[1, :n], C[1, n:] = (law.D @ Cy)[0], law.C[0]
    D = np.array([[0.0], [law.D[0, r]]])
    return control.ss(M, N, C, D, sample_time, inputs=[REFERENCE], outputs=["theta_l", OUTPUT_NAME])
