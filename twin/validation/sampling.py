"""Monte Carlo samples: perturbed plants, each a function of ``(seed, index)`` only.

A sample takes :data:`DIMENSIONS` uniforms on ``[0, 1)``, in this order:

1. ``J_d*``, ``J_l``: uniform over the inertia box (eq. 29-30);
2. the backlash half-width ``alpha``: times ``1 + b u``, ``u ~ U(-1, 1)``,
   ``b = backlash_pct / 100``;
3. the LuGre levels of the drive (``F_c`` and ``F_s`` by one factor, so that
   ``F_s >= F_c`` holds), then of the load: ``1 + f u`` each;
4. the belt stiffnesses ``K_L``, then ``K_drive_belt``: ``1 + k u`` each.

Where the uniforms come from (``[validation.monte_carlo] sampling``):

``random`` (the default)
    Sample ``i`` of a sweep with seed ``s`` draws from
    ``numpy.random.SeedSequence(s, spawn_key=(i,))``, which is exactly
    ``SeedSequence(s).spawn(n)[i]`` for any ``n > i``.
``sobol``
    Sample ``i`` is point ``i`` of one scrambled Sobol' sequence in
    :data:`DIMENSIONS` dimensions (``scipy.stats.qmc.Sobol(scramble=True,
    seed=s)``). The points are a sequence: the first ``n`` are the same
    whatever ``n``, so a sample count that is not a power of two is simply the
    first ``n`` points (each is still uniform on the cube: the estimates stay
    unbiased); the sequence's balance, and with it most of its variance
    reduction, is exact at powers of two (``2**m`` samples), the counts to
    prefer. The intervals of :mod:`twin.validation.statistics` assume
    independent samples: with Sobol' points they are computed as if the points
    were (for a mean, scrambled Sobol' points have a variance no larger than
    independent ones up to a constant; an interval, not a guarantee).

Either way a sample's parameters depend on ``(seed, i)`` (and the setting)
only, never on how many samples there are, which worker draws it or in which
order; and every design sees the same samples (the common random numbers of
:func:`twin.validation.montecarlo.chunk_sims`): the designs' mismatches differ
by the designs, not by the draws.

The bristle stiffness and damping, the Stribeck velocity and the viscous
coefficients keep their nominal values. A sample listed in
``MonteCarloSettings.fault_samples`` additionally has its ``K_L`` multiplied
by ``fault_K_L_scale`` (the injected fault, :mod:`twin.scenario.validation_settings`).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass, replace

import numpy as np
from scipy.stats import qmc

from twin.scenario import Scenario
from twin.scenario.parameters import InertiaCase, PlantParams
from twin.scenario.validation_settings import MonteCarloSettings, Sampling

#: The drawn parameters of a sample, in the order of :meth:`Sample.parameters`.
SAMPLE_PARAMETERS = ("J_d_star", "J_l", "backlash", "coulomb_drive", "static_drive",
                     "coulomb_load", "static_load", "K_L", "K_drive_belt")
#: Uniforms per sample: J_d*, J_l, backlash, drive friction, load friction, K_L, K_drive_belt.
DIMENSIONS = 7


@dataclass(frozen=True, eq=False)
class Sample:
    """One perturbed plant: its index, inertia case, parameters and whether the fault is injected."""

    index: int
    case: InertiaCase
    plant: PlantParams
    fault: bool

    @property
    def name(self) -> str:
        """``sample<index>``, the case name of its runs."""
        return self.case.name

    def parameters(self) -> dict[str, float]:
        """The drawn values by :data:`SAMPLE_PARAMETERS` name (SI units)."""
        p = self.plant
        return {"J_d_star": self.case.J_d_star, "J_l": self.case.J_l, "backlash": p.backlash,
                "coulomb_drive": p.lugre_drive.coulomb, "static_drive": p.lugre_drive.static,
                "coulomb_load": p.lugre_load.coulomb, "static_load": p.lugre_load.static,
                "K_L": p.K_L, "K_drive_belt": p.K_drive_belt}


def sample_stream(seed: int, index: int) -> np.random.Generator:
    """The random generator of sample ``index`` (``SeedSequence(seed).spawn(n)[index]``)."""
    return np.random.default_rng(np.random.SeedSequence(seed, spawn_key=(index,)))


@functools.lru_cache(maxsize=8)
def _sobol_block(seed: int, m: int) -> np.ndarray:
    """The first ``2**m`` points of the scrambled Sobol' sequence of ``seed`` (read-only)."""
    points = qmc.Sobol(d=DIMENSIONS, scramble=True, seed=seed).random_base2(m)
    points.setflags(write=False)
    return points


def sobol_point(seed: int, index: int) -> np.ndarray:
    """Point ``index`` of the scrambled Sobol' sequence of ``seed`` (:data:`DIMENSIONS` uniforms)."""
    m = max(0, int(index).bit_length())  # 2**m > index
    return _sobol_block(seed, m)[index]


def _uniforms(mc: MonteCarloSettings, index: int):
    """A function ``uniform(low, high)`` returning sample ``index``'s next drawn value, in the module's order."""
    if mc.sampling is Sampling.RANDOM:
        rng = sample_stream(mc.seed, index)
        return lambda low, high: float(rng.uniform(low, high))
    point = iter(sobol_point(mc.seed, index))
    return lambda low, high: low + (high - low) * float(next(point))


def draw_sample(scenario: Scenario, index: int, settings: MonteCarloSettings | None = None) -> Sample:
    """Sample ``index`` of ``scenario``'s sweep (module docstring for what is drawn)."""
    mc = scenario.validation.monte_carlo if settings is None else settings
    uniform = _uniforms(mc, index)
    box, p = scenario.box, scenario.plant
    J_d = uniform(*box.J_d_star)
    J_l = uniform(*box.J_l)

    def factor(pct: float) -> float:
        return 1.0 + pct / 100.0 * uniform(-1.0, 1.0)

    backlash = p.backlash * factor(mc.backlash_pct)
    lugre = []
    for f in (p.lugre_drive, p.lugre_load):
        s = factor(mc.friction_pct)
        lugre.append(replace(f, coulomb=f.coulomb * s, static=f.static * s))
    K_L = p.K_L * factor(mc.stiffness_pct)
    K_drive = p.K_drive_belt * factor(mc.stiffness_pct)
    fault = index in mc.fault_samples
    if fault:
        K_L *= mc.fault_K_L_scale
    plant = replace(p, backlash=backlash, lugre_drive=lugre[0], lugre_load=lugre[1], K_L=K_L,
                    K_drive_belt=K_drive)
    return Sample(index=index, case=InertiaCase(f"sample{index}", J_d, J_l), plant=plant, fault=fault)
