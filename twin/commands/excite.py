"""``belt-twin excite``: an open-loop identification excitation to play on the machine.

Writes a folder (atomically): ``excitation.csv`` (``t, tau`` at the control
period), ``figures/excitation.png``, ``PLAYING.md`` (how to play it and what
to record), ``prior_prediction.csv`` (what the prior twin's encoders would
record: a log ``belt-twin calibrate`` accepts) and ``scenario.toml`` (the
resolved scenario, with the excitation settings used). The profile's settings
are the scenario's ``[excitation]`` table; ``--duration``, ``--amplitude``,
``--ramp-amplitude`` and ``--band`` override it.
"""

from __future__ import annotations

from twin.commands import add_scenario_argument, scenario_from_args

PROFILE_FILE, PLAYING_FILE, PREDICTION_FILE, FIGURE_FILE = (
    "excitation.csv", "PLAYING.md", "prior_prediction.csv", "excitation.png")


def register(sub) -> None:
    p = sub.add_parser("excite", help="an identification excitation to play on the machine", description=__doc__)
    add_scenario_argument(p)
    p.add_argument("--out", metavar="DIR", required=True, help="folder to write")
    p.add_argument("--duration", metavar="S", type=float, default=None, help="length of the profile (s)")
    p.add_argument("--amplitude", metavar="NM", type=float, default=None, help="steps and chirp amplitude (N m)")
    p.add_argument("--ramp-amplitude", metavar="NM", type=float, default=None, help="peak of the slow ramps (N m)")
    p.add_argument("--band", metavar=("LOW", "HIGH"), type=float, nargs=2, default=None,
                   help="chirp band (rad/s); it must contain the belt mode at every corner of the box")
    p.set_defaults(func=run)


def with_excitation_overrides(scenario, args):
    """``scenario`` with the command line's excitation settings written in."""
    import dataclasses

    from twin.errors import ParameterError
    from twin.scenario.excitation_settings import ExcitationSettings

    changes = {k: v for k, v in (("duration", args.duration), ("amplitude", args.amplitude),
                                 ("ramp_amplitude", args.ramp_amplitude), ("band", args.band)) if v is not None}
    if not changes:
        return scenario
    try:
        settings = ExcitationSettings(**{**dataclasses.asdict(scenario.excitation), **changes})
        check_excitation_length(settings, scenario)
    except ParameterError as err:
        raise ParameterError("--" + err.name.split(".", 1)[-1].replace("_", "-").split("[")[0],
                             err.value, err.expected) from None
    return dataclasses.replace(scenario, excitation=settings)


def check_excitation_length(settings, scenario) -> None:
    """The profile is a run of the twin (the prior prediction): bounded like every run, before it is made.

    Raises
    ------
    ParameterError
        ``excitation.duration``: more than :data:`~twin.scenario.scenario.MAX_RUN_STEPS` physics steps.
    """
    from twin.scenario.scenario import check_run_length

    check_run_length("excitation.duration", settings.duration, scenario.physics_timestep)


def run(args) -> int:
    from twin.calibration.playback import playing_text, profile_png, prior_travel
    from twin.calibration.excitation import check_band_covers, excitation_profile
    from twin.reduced.model import belt_mode
    from twin.runs.folder import atomic_run_folder
    from twin.presentation.summary import print_summary

    scenario = with_excitation_overrides(scenario_from_args(args), args)
    settings = scenario.excitation
    check_excitation_length(settings, scenario)  # a [excitation] duration of the scenario file
    check_band_covers(settings, {c.name: belt_mode(scenario.plant, c.J_d_star, c.J_l)[0]
                                 for c in scenario.box.vertices()})
    with atomic_run_folder(args.out) as run:  # a folder that cannot be written is refused before the work
        profile = excitation_profile(settings, sample_time=scenario.control_period,
                                     torque_limit=scenario.plant.torque_limit)
        travel = prior_travel(scenario, profile)
        run.write_scenario(scenario)
        run.write_bytes(PROFILE_FILE, profile.to_csv_bytes())
        run.write_bytes(PREDICTION_FILE, travel.prediction_csv)
        run.write_figure(FIGURE_FILE, profile_png(profile, travel))
        run.write_text(PLAYING_FILE, playing_text(scenario, profile, travel))
        final = run.final
    print_summary(excitation_summary(scenario, profile, travel, final))
    return 0


def excitation_summary(scenario, profile, travel, folder):
    """The terminal summary (:mod:`twin.presentation.summary`): the travel and torque checks, the segments, the files."""
    from twin.presentation.summary import FileEntry, MetricTable, Summary, VerdictLine, cell

    s, limit = scenario.excitation, scenario.plant.torque_limit
    peak = float(max(abs(profile.tau)))
    verdicts = (
        VerdictLine(holds=peak <= limit, subject="torque", text=f"peak {cell(peak)} N m <= limit {cell(limit)} N m"),
        VerdictLine(holds=travel.load <= s.max_travel, subject="travel",
                    text=f"prior twin |theta_l| <= {cell(travel.load)} rad (worst case {travel.case}), "
                         f"|theta_d| <= {cell(travel.drive)} rad; stated limit {cell(s.max_travel)} rad"),
        VerdictLine(holds=True, subject="band",
                    text=f"chirp {cell(s.band[0])}-{cell(s.band[1])} rad/s holds the belt mode at every corner"))
    rows = tuple((seg.name, f"{seg.start:.3f}", f"{seg.end:.3f}") for seg in profile.segments)
    files = (FileEntry(PROFILE_FILE, "t, tau at the control period: play it open-loop"),
             FileEntry(PLAYING_FILE, "how to play it and which columns to record"),
             FileEntry(PREDICTION_FILE, "what the prior twin's encoders would record (a dry-run log)"),
             FileEntry("figures", "the profile and the prior twin's response"),
             FileEntry("scenario.toml", "the scenario with the excitation settings used"))
    return Summary(command="excite", headline=f"{s.duration:g} s profile at {1e3 * scenario.control_period:g} ms",
                   folder=folder, verdicts=verdicts,
                   table=MetricTable(title="Segments", header=("segment", "from (s)", "to (s)"), rows=rows),
                   files=files,
                   next_steps=(f"belt-twin calibrate {folder}/{PREDICTION_FILE} --out runs/calibrated "
                               f"--scenario {folder}/scenario.toml",))
