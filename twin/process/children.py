"""Child processes that end with their parent: a process group and a watchdog.

:class:`ChildGroup` starts a command in a process group (and session) of its
own (in this session), so that stopping it reaches every process it started (the ``rerun``
launcher starts the viewer as its own child), plus a watchdog: a small Python
process in the same group that reads a pipe only the parent can write to.
When the parent ends in any way, SIGKILL included, the pipe closes, and the
watchdog ends the group (SIGTERM, then SIGKILL after :data:`GRACE` seconds).
When the parent ends normally (or on SIGINT/SIGTERM handled as an interrupt,
:mod:`twin.process.interrupts`), :meth:`ChildGroup.stop` does the same at once.

:func:`port_in_use` and :func:`wait_for_ports` let a caller refuse a busy
port before it starts a server, and claim to serve only once it does.
"""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import time
from typing import Sequence

GRACE = 3.0  # s between SIGTERM and SIGKILL to the group
_WATCHDOG = (
    "import os, signal, sys, time\n"
    "signal.signal(signal.SIGTERM, signal.SIG_IGN)\n"
    "signal.signal(signal.SIGINT, signal.SIG_IGN)\n"
    "sys.stdin.buffer.read()\n"  # returns at EOF: the parent has ended or let go
    "group = int(sys.argv[1])\n"
    "for sig, pause in ((signal.SIGTERM, float(sys.argv[2])), (signal.SIGKILL, 0.0)):\n"
    "    try:\n"
    "        os.killpg(group, sig)\n"
    "    except OSError:\n"
    "        break\n"
    "    time.sleep(pause)\n"
)


class ChildGroup:
    """``command`` in a process group of its own, ended with its parent (module docstring).

    Use as a context manager; the group is stopped when the block ends.
    """

    def __init__(self, command: Sequence[str], **popen):
        # a group of its own in this session (a watchdog may join it; the terminal's Ctrl-C,
        # sent to the foreground group, reaches only us, and we stop the group)
        self.process = subprocess.Popen(list(command), process_group=0, **popen)
        self.group = self.process.pid
        try:
            self._watchdog = subprocess.Popen(
                [sys.executable, "-c", _WATCHDOG, str(self.group), str(GRACE)],
                stdin=subprocess.PIPE, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                process_group=self.group)
        except BaseException:
            self._kill_group(signal.SIGKILL)
            self.process.wait()
            raise

    def __enter__(self) -> "ChildGroup":
        return self

    def __exit__(self, *exc) -> None:
        self.stop()

    def _kill_group(self, sig: int) -> None:
        with contextlib.suppress(OSError):
            os.killpg(self.group, sig)

    def stop(self) -> int:
        """End the whole group (SIGTERM, then SIGKILL after :data:`GRACE` s); the command's exit code."""
        if self.process.poll() is None:
            self._kill_group(signal.SIGTERM)
            try:
                self.process.wait(timeout=GRACE)
            except subprocess.TimeoutExpired:
                pass
        self._kill_group(signal.SIGKILL)  # whatever the command left in its group, the watchdog too
        code = self.process.wait()
        with contextlib.suppress(OSError):
            self._watchdog.stdin.close()
        with contextlib.suppress(subprocess.TimeoutExpired):
            self._watchdog.wait(timeout=GRACE)
        return code


def port_in_use(port: int, host: str = "127.0.0.1") -> bool:
    """Whether a TCP server already listens on ``host:port`` (a bind there fails)."""
    with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
        s.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)  # a closing socket is no server
        try:
            s.bind((host, port))
        except OSError:
            return True
    return False


def wait_for_ports(ports: Sequence[int], *, process: subprocess.Popen, timeout: float,
                   host: str = "127.0.0.1") -> bool:
    """Wait until every port accepts connections; ``False`` if ``process`` ends or time runs out."""
    deadline = time.monotonic() + timeout
    waiting = list(ports)
    while waiting:
        if process.poll() is not None or time.monotonic() > deadline:
            return False
        with socket.socket(socket.AF_INET, socket.SOCK_STREAM) as s:
            s.settimeout(0.2)
            if s.connect_ex((host, waiting[0])) == 0:
                waiting.pop(0)
                continue
        time.sleep(0.05)
    return True
