"""``belt-twin render RUN_DIR``: a twin run of a run folder as an H.264 MP4, rendered headlessly.

Replays ``trajectories/<controller>__twin__<case>.csv`` in MuJoCo's offscreen
renderer (the twin built from the folder's ``scenario.toml`` at that case) and
writes ``video/<controller>__twin__<case>.mp4`` in the run folder, where
``belt-twin review`` shows it beside the plots. The OpenGL backend is
``MUJOCO_GL`` when set, else EGL, then OSMesa (:mod:`twin.render.gl_backend`); with
none working the command says what to install and exits with code 2. The
video is written to a temporary file and renamed when complete.
"""

from __future__ import annotations

import sys
from pathlib import Path

from twin.errors import ParameterError

DEFAULT_CONTROLLER = "hinf"  # when the folder holds several twin runs (the case: the paper's)


def register(sub) -> None:
    from twin.render import DEFAULT_FPS, DEFAULT_SIZE

    p = sub.add_parser("render", help="render a twin run of a run folder to an MP4 video (headless)",
                       description=__doc__)
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (scenario.toml, trajectories/)")
    p.add_argument("--controller", default=None,
                   help="controller of the run (default: the folder's only twin run, else "
                        f"{DEFAULT_CONTROLLER})")
    p.add_argument("--case", default=None,
                   help="inertia case of the run (default: the folder's only twin run, else the paper's "
                        "case, vertex1)")
    p.add_argument("--camera", default=None, metavar="NAME",
                   help="scene camera (default: the first, overview; also: top)")
    p.add_argument("--size", default=f"{DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]}", metavar="WxH",
                   help=f"frame size in pixels, even numbers (default {DEFAULT_SIZE[0]}x{DEFAULT_SIZE[1]})")
    p.add_argument("--fps", default=DEFAULT_FPS, type=_number, metavar="F",
                   help=f"frames per second of simulated time (default {DEFAULT_FPS:g})")
    p.add_argument("--out", default=None, metavar="FILE.mp4",
                   help="video to write (default RUN_DIR/video/<controller>__twin__<case>.mp4)")
    p.add_argument("--no-overlay", action="store_true",
                   help="no time, load angle, reference and torque drawn on the frames")
    p.add_argument("--reflections", action="store_true",
                   help="draw the floor's reflection (slower on a CPU)")
    p.add_argument("--force", action="store_true",
                   help="replace an existing file at the video's path that belt-twin did not render "
                        "(refused without it; a video belt-twin rendered is replaced either way)")
    p.add_argument("--quiet", action="store_true", help="no progress line")
    p.set_defaults(func=run)


def _number(text: str):
    """``--fps`` as a float; a word is kept as it is so that the error names it."""
    try:
        return float(text)
    except ValueError:
        return text


def run(args) -> int:
    from twin.render.gl_backend import ensure_backend
    from twin.render import check_fps, check_out_path, parse_size, video_relpath
    from twin.render.settings import check_replaceable
    from twin.scenario.tomlio import check_writable_folder
    from twin.runs.folder import SCENARIO_FILE, TRAJECTORY_DIR, VIDEO_DIR

    # Every check that needs no GL first: bad input fails fast and writes nothing.
    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise ParameterError("RUN_DIR", str(run_dir), "an existing run folder")
    if not (run_dir / SCENARIO_FILE).is_file():
        raise ParameterError("RUN_DIR", str(run_dir), f"a run folder with {SCENARIO_FILE}")
    size = parse_size(args.size)
    fps = check_fps(args.fps, name="--fps")
    from twin.scenario import load_scenario

    scenario = load_scenario(run_dir / SCENARIO_FILE)
    key = choose_run(_twin_runs(run_dir / TRAJECTORY_DIR), controller=args.controller, case=args.case,
                     paper_case=scenario.box.paper_case().name)
    trajectory_file = run_dir / key.trajectory_path
    if not trajectory_file.is_file():
        raise ParameterError("--controller/--case", f"{key.controller}/{key.case}",
                             "a twin run of the folder: " + _available(run_dir / TRAJECTORY_DIR))
    video_dir = run_dir / VIDEO_DIR
    made_dir = False
    if args.out is None:
        out = run_dir / video_relpath(controller=key.controller, case=key.case)
        check_writable_folder(video_dir if video_dir.is_dir() else run_dir, name="RUN_DIR", value=run_dir)
    else:
        out = check_out_path(args.out, name="--out")
        check_writable_folder(out.parent, name="--out", value=args.out)
    check_replaceable(out, force=args.force, name="--out" if args.out is not None else "RUN_DIR")

    backend = ensure_backend()  # MUJOCO_GL, else EGL then OSMesa; none: what to install
    from twin.render import StderrProgress, VideoRenderer
    from twin.runs.trajectory import read_trajectory

    trajectory = read_trajectory(trajectory_file)
    progress = None
    if not args.quiet and sys.stderr.isatty():
        progress = StderrProgress(f"render {out.name}")
    try:
        renderer = VideoRenderer.for_scenario(scenario, key.case, camera=args.camera, size=size,
                                              reflections=args.reflections, backend=backend)
    except ParameterError as err:
        if err.name == "camera":
            raise ParameterError("--camera", err.value, err.expected) from None
        raise
    with renderer:
        if args.out is None and not video_dir.is_dir():
            video_dir.mkdir()
            made_dir = True
        try:
            info = renderer.render(trajectory, out, fps=fps, overlay=not args.no_overlay,
                                   title=f"{key.controller} / twin / {key.case}", progress=progress)
        except BaseException:
            if made_dir:
                try:
                    video_dir.rmdir()
                except OSError:
                    pass
            raise
    print(f"wrote {info.path}: {info.frames} frames, {info.width}x{info.height}, "
          f"{info.fps:g} fps, {info.seconds:.3f} s, camera {info.camera} "
          f"(MUJOCO_GL={backend.name}{', ' + renderer.gl_renderer if renderer.gl_renderer else ''})")
    if args.out is None:
        print(f"belt-twin review {run_dir} shows it beside the plots (the recording is rebuilt with it)")
    else:
        print(f"belt-twin review shows videos of {run_dir / VIDEO_DIR} only: to see this one there, "
              "render without --out")
    return 0


def choose_run(runs, *, controller: str | None, case: str | None, paper_case: str):
    """The twin run to render: the only one matching the given ``--controller``/``--case``, else the default.

    With both given, that run. Otherwise the runs that match what was given: the
    only one if there is one, else the default controller ``hinf`` at the paper's
    case for what was not given.
    """
    matching = [k for k in runs if (controller is None or k.controller == controller)
                and (case is None or k.case == case)]
    if len(matching) == 1:
        return matching[0]
    return _run_key(DEFAULT_CONTROLLER if controller is None else controller,
                    paper_case if case is None else case)


def _twin_runs(folder: Path) -> list:
    """The twin runs whose trajectories ``folder`` holds."""
    from twin.runs.folder import RunKey

    runs = []
    for f in sorted(folder.glob("*.csv")) if folder.is_dir() else []:
        try:
            key = RunKey.from_stem(f.stem)
        except ParameterError:
            continue
        if key.plant_kind == "twin":
            runs.append(key)
    return runs


def _run_key(controller: str, case: str):
    from twin.runs.folder import RunKey

    try:
        return RunKey(controller, "twin", case)
    except ParameterError as err:
        raise ParameterError(f"--{err.name}", err.value, err.expected) from None


def _available(folder: Path) -> str:
    """The twin runs in ``folder`` as ``controller/case`` words, or why there are none."""
    from twin.runs.folder import RunKey

    runs, others = [], []
    for f in sorted(folder.glob("*.csv")) if folder.is_dir() else []:
        try:
            key = RunKey.from_stem(f.stem)
        except ParameterError:
            continue
        (runs if key.plant_kind == "twin" else others).append(f"{key.controller}/{key.case}")
    if runs:
        return "one of " + ", ".join(runs) + " (--controller NAME --case CASE)"
    if others:
        return "none here: only reduced-model runs (" + ", ".join(others) + "); a video needs a twin run"
    return f"none here: {folder} holds no trajectories"
