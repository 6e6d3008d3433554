"""The descent of the refinement: a proximal bundle-type method on the max of the active points' objectives.

:func:`descend` is the inner loop of :func:`controllers.refinement.refine` (its
module docstring says what the steps are and why); :func:`direction` is the
step of the linearized model, solved by scipy's SLSQP.
"""

from __future__ import annotations

import warnings

import numpy as np
from scipy.optimize import minimize

MAX_ITERATIONS = 40  # descent steps per round
# halvings of the proximal weight before a descent stops (6 stopped the sampled hinf_backlash at
# W_e 20.2 at 4.48 against its neighbours' 3.97: the weight had grown over the accepted steps)
BACKTRACKS = 12


def direction(f0, G, c, H, mu):
    """``min_d max_i (f0_i + G_i d) + |d|^2 / (2 mu)`` subject to ``c + H d >= 0``: the step of the model."""
    m = G.shape[1]
    x0 = np.zeros(m + 1)
    cons = [{"type": "ineq", "fun": lambda x: x[-1] - f0 - G @ x[:-1], "jac": lambda x: np.hstack(
        [-G, np.ones((len(f0), 1))])}]
    if len(c):
        cons.append({"type": "ineq", "fun": lambda x: c + H @ x[:-1],
                     "jac": lambda x: np.hstack([H, np.zeros((len(c), 1))])})
    x0[-1] = float(np.max(f0))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        r = minimize(lambda x: x[-1] + x[:-1] @ x[:-1] / (2 * mu), x0,
                     jac=lambda x: np.r_[x[:-1] / mu, 1.0], constraints=cons, method="SLSQP",
                     options={"maxiter": 100, "ftol": 1e-12})
    return r.x[:-1], float(r.x[-1])


def descend(K, active, *, f, value, free, margins, margin_jac):
    """A proximal bundle-type descent on ``max_{i in active} f_i`` from ``K``, every iterate in the region.

    Each step minimizes the linearized max (the active points' values and
    gradients) plus ``|d|^2 / (2 mu)``, the region's eigenvalue margins
    linearized as constraints; it is taken if the true max falls by a tenth
    of the predicted fall and the region holds at every active point (else
    ``mu`` is halved). A trial step needs only the values (``value``), and
    only until one exceeds the bound; the pieces (``f``) only where a step is
    taken. Returns the last accepted gain and the steps taken.
    """
    mu = 1e-2 * max(1.0, float(np.abs(K[0, free]).max()))
    steps = 0
    for _ in range(MAX_ITERATIONS):
        vals = [p for i in active for p in f(i, K)[1]]
        F = max(f(i, K)[0] for i in active)
        f0 = np.array([v for v, _ in vals]) / F - 1.0
        G = np.array([g[0, free] for _, g in vals]) / F
        cs, Hs = [], []
        for i in active:
            c = margins(K, i)
            near = c < 0.2 * np.abs(c).max() + 1e-12
            cs.append(c[near])
            Hs.append(margin_jac(K, i)[near])
        c, H = np.concatenate(cs), np.vstack(Hs)
        d, model = direction(f0, G, c, H, mu)
        if not model < -1e-7:
            break
        # the worst points at K first: a trial step that fails is refused at its first point above the bound
        # (the eigenvalue margins, cheaper than the norms, before them): the same steps, fewer norms
        order = sorted(active, key=lambda i: -f(i, K)[0])
        for _ in range(BACKTRACKS):
            Kn = K.copy()
            Kn[0, free] += d
            bound = F * (1.0 + 0.1 * model)
            if all(margins(Kn, i).min() >= 0 for i in active) and all(value(i, Kn) <= bound for i in order):
                K, steps = Kn, steps + 1
                mu *= 2.0
                break
            mu *= 0.5
            d, model = direction(f0, G, c, H, mu)
        else:
            break
    return K, steps
