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
SERVE_TIMEOUT = 30.0  # s the web viewer may take to listen on its ports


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
    from twin.runs.folder import VIDEO_DIR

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
    p.add_argument("--verbose", action="store_true",
                   help="with --check: also list what the recording holds (entities, views, counts)")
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
    from twin.runs.folder import SESSION_FILE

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
        if args.verbose:
            print(summary.format())
        return check_against_folder(summary, run_dir)
    plan = plan_viewer(recording, environ=os.environ, platform=sys.platform,
                       viewer=find_viewer(), web=args.web, web_port=args.web_port,
                       grpc_port=args.grpc_port)
    if plan.mode is ViewerMode.NATIVE:
        subprocess.Popen(plan.command, start_new_session=True)  # a desktop window: outlives us
        print(f"opened {recording} in the Rerun viewer")
        return 0
    return serve(plan, recording, ports=(args.web_port, args.grpc_port),
                 env=viewer_environment(os.environ, terminal=sys.stderr.isatty()))


def find_viewer() -> str | None:
    """The ``rerun`` executable installed beside this interpreter, else the one on PATH."""
    beside = Path(sys.executable).parent / "rerun"
    if beside.is_file() and os.access(beside, os.X_OK):
        return str(beside)
    return shutil.which("rerun")


def serve(plan: ViewerPlan, recording: Path, *, ports: tuple[int, int], env: Mapping[str, str]) -> int:
    """Run the web viewer until interrupted; it ends with this process (:class:`twin.process.children.ChildGroup`).

    A busy port is refused before anything starts; "serving" is printed only
    once both ports accept connections.
    """
    from twin.process.children import ChildGroup, port_in_use, wait_for_ports

    for name, port in zip(("--web-port", "--grpc-port"), ports):
        if port_in_use(port):
            raise ParameterError(name, port, "a free port on 127.0.0.1 (another program listens on it; "
                                             "an earlier review still running?)")
    # the viewer's own chatter (welcome text, INFO logs) is not ours to print; its failure is one line
    with ChildGroup(plan.command, env=dict(env), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL) as child:
        try:
            if not wait_for_ports(ports, process=child.process, timeout=SERVE_TIMEOUT):
                code = child.process.poll()
                raise ParameterError("rerun", plan.command[0],
                                     f"a viewer that serves on ports {ports[0]} and {ports[1]} ("
                                     + (f"it ended with exit code {code}" if code is not None
                                        else f"nothing listened after {SERVE_TIMEOUT:g} s") + ")")
            web, grpc = ports
            print(f"serving {recording} to a web browser on this machine: open {plan.address}\n"
                  f"(from another machine: ssh -L {web}:127.0.0.1:{web} "
                  f"-L {grpc}:127.0.0.1:{grpc} HOST, then the same address); "
                  "waiting until Ctrl-C", flush=True)
            return child.process.wait()
        except KeyboardInterrupt:
            child.stop()
            return 0


def check_against_folder(summary, run_dir: Path) -> int:
    """Print one line saying whether the recording holds the folder's numbers; 1 if not, else 0.

    Every logged series is compared value by value with its CSV column and
    ``metrics.json`` with the metrics of the trajectories
    (:func:`twin.review.check.check_session`, which states the tolerances).
    """
    from twin.review.check import check_session

    result = check_session(run_dir)
    print(result.summary_line())
    return 0 if result.ok else 1
