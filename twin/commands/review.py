"""``belt-twin review RUN_DIR``: open a run's Rerun recording, serve it, or check it.

With a display and the ``rerun`` viewer, the recording opens in the native
viewer. Without a display (a server, CI, SSH), the viewer is served to a
browser on 127.0.0.1 and the address is printed; the command then waits
until interrupted. ``--check`` reads the recording back and prints what it
holds, with no viewer at all. ``session.rrd`` is written from the run
folder first when it is missing, older than a video in the folder's ``video/``
(rendered after the run), or with ``--rebuild``.
"""

from __future__ import annotations

import enum
import os
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

from twin.errors import ParameterError

DEFAULT_WEB_PORT = 9090
DEFAULT_GRPC_PORT = 9876


class ViewerMode(enum.StrEnum):
    """How ``review`` shows a recording."""

    NATIVE = "native"  # the desktop viewer, on a display
    WEB = "web"  # the web viewer served on 127.0.0.1


@dataclass(frozen=True)
class ViewerPlan:
    """The decision of :func:`plan_viewer`: the mode, the command to run, the address to print."""

    mode: ViewerMode
    command: tuple[str, ...]
    address: str | None  # the browser address (web mode)


def has_display(environ: Mapping[str, str], platform: str) -> bool:
    """Whether a desktop session can show a window: always on macOS/Windows, else X11/Wayland."""
    if platform == "darwin" or platform.startswith("win"):
        return True
    return bool(environ.get("DISPLAY") or environ.get("WAYLAND_DISPLAY"))


def plan_viewer(recording: Path, *, environ: Mapping[str, str], platform: str,
                viewer: str | None, web: bool = False, web_port: int = DEFAULT_WEB_PORT,
                grpc_port: int = DEFAULT_GRPC_PORT) -> ViewerPlan:
    """Native viewer when there is a display and a ``rerun`` executable, else the web viewer.

    Parameters
    ----------
    recording
        The ``.rrd`` to show.
    environ, platform
        The environment and ``sys.platform`` the decision is made for.
    viewer
        Path of the ``rerun`` executable, ``None`` if there is none.
    web
        Serve to a browser even where a native viewer could open.
    web_port, grpc_port
        Ports of the web viewer and of the gRPC server that feeds it, on 127.0.0.1.
    """
    if viewer is None:
        raise ParameterError("rerun", "not found on PATH", "the rerun viewer (pip install rerun-sdk)")
    for name, port in (("--web-port", web_port), ("--grpc-port", grpc_port)):
        if isinstance(port, bool) or not isinstance(port, int) or not 0 < port < 65536:
            raise ParameterError(name, port, "a port number in 1..65535")
    if not web and has_display(environ, platform):
        return ViewerPlan(ViewerMode.NATIVE, (viewer, str(recording)), None)
    command = (viewer, "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
               "--web-viewer-port", str(web_port), str(recording))
    address = (f"http://127.0.0.1:{web_port}/?url=rerun%2Bhttp%3A%2F%2F127.0.0.1%3A"
               f"{grpc_port}%2Fproxy")
    return ViewerPlan(ViewerMode.WEB, command, address)


def viewer_environment(environ: Mapping[str, str], *, terminal: bool) -> dict[str, str]:
    """The viewer's environment: without colour escapes when its output goes to a file or a pipe."""
    env = dict(environ)
    if not terminal:
        env.update(NO_COLOR="1", RUST_LOG_STYLE="never")
    return env


def stale_videos(run_dir: Path, recording: Path) -> list[Path]:
    """Videos of the run folder written after its recording (``belt-twin render`` after the run)."""
    from twin.runfolder import VIDEO_DIR

    if not recording.is_file():
        return []
    made = recording.stat().st_mtime
    return sorted(v for v in (run_dir / VIDEO_DIR).glob("*.mp4") if v.stat().st_mtime > made)


def register(sub) -> None:
    p = sub.add_parser("review", help="open, serve or check a run's Rerun recording",
                       description=__doc__)
    p.add_argument("run_dir", metavar="RUN_DIR", help="a run folder (with or without session.rrd)")
    p.add_argument("--check", action="store_true",
                   help="read the recording back and print what it holds; no viewer")
    p.add_argument("--rebuild", action="store_true",
                   help="write session.rrd from the run folder even if it exists")
    p.add_argument("--web", action="store_true", help="serve to a browser even with a display")
    p.add_argument("--web-port", type=int, default=DEFAULT_WEB_PORT,
                   help=f"web viewer port on 127.0.0.1 (default {DEFAULT_WEB_PORT})")
    p.add_argument("--grpc-port", type=int, default=DEFAULT_GRPC_PORT,
                   help=f"gRPC port feeding the web viewer (default {DEFAULT_GRPC_PORT})")
    p.set_defaults(func=run)


def run(args) -> int:
    from twin.review import inspect_session, write_session
    from twin.runfolder import SESSION_FILE

    run_dir = Path(args.run_dir)
    if not run_dir.is_dir():
        raise ParameterError("RUN_DIR", str(run_dir), "an existing run folder")
    recording = run_dir / SESSION_FILE
    newer = stale_videos(run_dir, recording)
    if args.rebuild or not recording.is_file() or newer:
        write_session(run_dir)
        why = f" (with {len(newer)} video(s) rendered after it)" if newer and not args.rebuild else ""
        print(f"wrote {recording}{why}")
    summary = inspect_session(recording)
    if args.check:
        print(summary.format())
        return check_against_folder(summary, run_dir)
    plan = plan_viewer(recording, environ=os.environ, platform=sys.platform,
                       viewer=shutil.which("rerun"), web=args.web, web_port=args.web_port,
                       grpc_port=args.grpc_port)
    if plan.mode is ViewerMode.NATIVE:
        subprocess.Popen(plan.command, start_new_session=True)
        print(f"opened {recording} in the Rerun viewer")
        return 0
    process = subprocess.Popen(plan.command, env=viewer_environment(os.environ, terminal=sys.stderr.isatty()))
    print(f"serving {recording} to a web browser on this machine: open {plan.address}\n"
          f"(from another machine: ssh -L {args.web_port}:127.0.0.1:{args.web_port} "
          f"-L {args.grpc_port}:127.0.0.1:{args.grpc_port} HOST, then the same address); "
          "waiting until Ctrl-C", flush=True)
    try:
        return process.wait()
    except KeyboardInterrupt:
        process.terminate()
        process.wait()
        return 0


def check_against_folder(summary, run_dir: Path) -> int:
    """Print how the recording and the run folder agree; 1 if they do not, else 0.

    Every trajectory column must be in the recording with as many samples as
    the CSV has rows, and the folder must pass :func:`twin.runfolder.check_run_folder`
    for the files it holds (only ``scenario.toml`` and one trajectory are required).
    """
    from twin.review import SIGNALS, read_inputs, run_entity
    from twin.runfolder import SCENARIO_FILE, check_run_folder

    folder = read_inputs(run_dir)
    problems = list(check_run_folder(run_dir, required_files=(SCENARIO_FILE,),
                                     min_figures=0).problems)
    for key, traj in folder.trajectories.items():
        for s in SIGNALS:
            entity = run_entity(key, s.column)
            try:
                n = summary.entity(entity).samples
            except KeyError:
                n = 0
            if n != len(traj):
                problems.append(f"{entity}: {n} samples in the recording, {len(traj)} in "
                                f"{key.trajectory_path}")
    if problems:
        print("problems:\n  " + "\n  ".join(problems))
        return 1
    print(f"ok: {len(folder.trajectories) * len(SIGNALS)} series match their trajectories")
    return 0
