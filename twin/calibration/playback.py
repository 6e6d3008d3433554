"""The excitation played on the prior twin: the travel it needs, the log it predicts, how to play it.

``belt-twin excite`` states the travel the profile needs on the prior twin
(open loop, at every case of the inertia box, the largest ``|theta_l|`` and
``|theta_d|``) and refuses a profile whose load travel passes
``excitation.max_travel``. The prediction at the paper's case (``vertex1``),
read by the scenario's encoders, is written as a log in the format
``belt-twin calibrate`` reads: calibrating the prior to it gives the prior back.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twin.calibration.excitation import Excitation
from twin.calibration.log import LOG_COLUMNS
from twin.engine.rollout import initial_state, rollout_angles
from twin.errors import ParameterError
from twin.plant.builder import build_scenario_twin
from twin.plant.encoders import quantize
from twin.scenario import Scenario


def prior_travel(scenario: Scenario, profile: Excitation) -> "PriorPlayback":
    """Play ``profile`` on ``scenario``'s twin at every case of its box.

    Raises
    ------
    ParameterError
        ``excitation.max_travel`` when the load would turn further than it allows.
    """
    q = scenario.plant.encoder_resolution
    worst, paper, paper_case = None, None, scenario.box.paper_case().name
    for case in scenario.box.cases():
        model = build_scenario_twin(scenario, case.name, scene=False).model
        start = initial_state(model, transmission=scenario.plant.transmission, theta_d=0.0, theta_l=0.0)
        angles = rollout_angles([model], initial_states=start, tau=profile.tau,
                                substeps=scenario.control_substeps)[0]
        peak = np.abs(angles).max(axis=0)
        if worst is None or peak[1] > worst[1][1]:
            worst = (case.name, peak)
        if case.name == paper_case:
            paper = angles
    case, (drive, load) = worst
    limit = scenario.excitation.max_travel
    if load > limit:
        raise ParameterError("excitation.max_travel", limit,
                             f">= {load:.4g} rad, the load travel this profile needs on the prior twin "
                             f"(case {case}); lower the amplitudes or raise the limit")
    read = quantize(paper, q)
    return PriorPlayback(load=float(load), drive=float(drive), case=case, t=profile.t, tau=profile.tau,
                         theta_d=read[:, 0], theta_l=read[:, 1])


@dataclass(frozen=True, eq=False)
class PriorPlayback:
    """Largest angles the prior twin reaches under the profile, and the prediction at the paper's case."""

    load: float  # rad, max |theta_l| over every case of the box
    drive: float  # rad, max |theta_d| over every case
    case: str  # where the load travels furthest
    t: np.ndarray
    tau: np.ndarray
    theta_d: np.ndarray  # the paper's case, encoder readings
    theta_l: np.ndarray

    @property
    def prediction_csv(self) -> bytes:
        """The paper's-case prediction as a log (``t, tau, theta_d, theta_l``, ``repr`` precision)."""
        lines = [",".join(LOG_COLUMNS)]
        rows = zip(self.t.tolist(), self.tau.tolist(), self.theta_d.tolist(), self.theta_l.tolist())
        lines.extend(",".join(map(repr, row)) for row in rows)
        return ("\n".join(lines) + "\n").encode()


def profile_png(profile: Excitation, travel: PriorPlayback) -> bytes:
    """The torque profile with its named segments, and the prior twin's angles at the paper's case."""
    from twin.presentation.png import plt, png_bytes

    fig, axes = plt.subplots(2, 1, figsize=(9, 5.5), sharex=True)
    axes[0].plot(profile.t, profile.tau, color="k", linewidth=0.8)
    colours = ("#dddddd", "#cfe2f3", "#d9ead3", "#fce5cd")
    for ax in axes:
        for s, c in zip(profile.segments, colours):
            ax.axvspan(s.start, s.end, color=c, alpha=0.6, linewidth=0)
    for s in profile.segments:
        axes[0].text(0.5 * (s.start + s.end), axes[0].get_ylim()[1] * 0.9, s.name, ha="center", fontsize=8)
    axes[0].set_ylabel("tau (N m)")
    axes[0].set_title("Identification excitation (open loop) and the prior twin's response, the paper's case")
    axes[1].plot(travel.t, travel.theta_d, color="#1f77b4", linewidth=1.0, label="theta_d (drive)")
    axes[1].plot(travel.t, travel.theta_l, color="#d62728", linewidth=1.0, label="theta_l (load)")
    axes[1].set_ylabel("angle (rad)")
    axes[1].legend(fontsize=8, loc="best")
    axes[1].set_xlabel("t (s)")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    return png_bytes(fig)


def playing_text(scenario: Scenario, profile: Excitation, travel: PriorPlayback) -> str:
    """``PLAYING.md``: how to play the profile on the machine and what to record."""
    sample_time = scenario.control_period
    s = scenario.excitation
    rows = "\n".join(f"| {seg.name} | {seg.start:.3f} | {seg.end:.3f} |" for seg in profile.segments)
    return f"""# Playing the identification excitation

`excitation.csv` holds the motor torque `tau` (N m, at the drive disc) for every control
period of {1e3 * sample_time:g} ms: row `k` is the torque to hold from `t = k T` to `t = (k + 1) T`.
{profile.t.size} rows, {s.duration:g} s, peak {float(np.max(np.abs(profile.tau))):.3g} N m
(torque limit {scenario.plant.torque_limit:g} N m).

| segment | from (s) | to (s) |
|---|---|---|
{rows}

1. Open the loop: no controller, the torque command straight to the amplifier (ECP: the
   "open loop" user-defined trajectory, torque units; check the amplifier's N m per unit).
2. Start at rest, both discs free to turn: on the prior twin the load turns up to
   {travel.load:.3g} rad and the drive up to {travel.drive:.3g} rad (case {travel.case}; the stated
   limit is `excitation.max_travel` = {s.max_travel:g} rad). Zero both encoders at rest.
3. Play the rows at the control period and record, at every period, before the new torque is
   applied: `t` (s), `tau` (the torque applied, N m, after any amplifier limit), `theta_d` and
   `theta_l` (the encoder angles in rad: counts x 2 pi / {scenario.plant.encoder_counts}).
4. Write them as a CSV with the header `t,tau,theta_d,theta_l` (SI units, one row per period)
   and calibrate: `belt-twin calibrate log.csv --out runs/calibrated --scenario scenario.toml`.

`prior_prediction.csv` is what the prior twin's encoders would record (the paper's case): the
same format, for a dry run of the loop.
"""
