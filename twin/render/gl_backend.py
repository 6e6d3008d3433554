"""Which OpenGL backend renders the twin headlessly: ``MUJOCO_GL`` when set, else EGL, then OSMesa.

Backends (the names MuJoCo's and dm_control's ``MUJOCO_GL`` both accept):
``egl`` (a headless context on a GPU, or on the CPU through Mesa's llvmpipe),
``osmesa`` (Mesa's software rasterizer), ``glfw`` (a window system: needs a
display).

How the choice is made (:func:`ensure_backend`):

1. ``MUJOCO_GL`` set: that backend, as it is.
2. Unset: EGL is probed, then OSMesa, each in a short child process that
   imports ``mujoco`` with ``MUJOCO_GL`` set to it and renders one 16x16
   frame (a backend that fails can crash or poison the process that tries it,
   so the parent only tries it at arm's length). The first that renders is used.
3. None renders: :class:`~twin.errors.ParameterError` naming ``MUJOCO_GL``,
   what each backend said and what to install; the CLI exits with code 2.

The renderer (:mod:`twin.render`) then creates the GL context of the chosen
backend itself (:func:`create_context`, the class ``GLContext`` of
``mujoco.egl``, ``mujoco.osmesa`` or ``mujoco.glfw``), so the choice holds even
when ``mujoco`` was imported earlier with ``MUJOCO_GL`` unset (its own
``mujoco.Renderer`` would then use GLFW, which fails without a display).

``import mujoco`` and ``import dm_control.mujoco`` read ``MUJOCO_GL`` too, and
fail with a traceback on a value they do not know or on a backend whose
library is missing. :func:`check_environment` finds both cheaply (no GL, no
child process) so that ``belt-twin`` can refuse them before any command
module imports ``mujoco``.

This module imports neither ``mujoco`` nor a GL library at import time.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import os
import platform
import subprocess
import sys
from dataclasses import dataclass
from typing import Callable, Mapping

from twin.errors import ParameterError

ENV_VAR = "MUJOCO_GL"
#: Backends tried, in order, when ``MUJOCO_GL`` is unset.
PROBE_ORDER = ("egl", "osmesa")
#: Values that mean "the platform's default window-system backend" (GLFW) to MuJoCo.
#: An empty ``MUJOCO_GL`` is not one of them here: it counts as unset (:func:`drop_empty_setting`).
DEFAULT_WORDS = ("on", "enable", "enabled", "true", "1")
#: Values that switch rendering off in MuJoCo and dm_control.
OFF_WORDS = ("off", "disable", "disabled", "false", "0")
#: What to install for each backend (Debian/Ubuntu package names).
INSTALL_HINTS = {
    "egl": "for EGL `apt-get install libegl1 libgl1-mesa-dri` (Debian/Ubuntu; CPU rendering "
           "through Mesa's llvmpipe) or the GPU vendor's EGL driver",
    "osmesa": "for OSMesa `apt-get install libosmesa6` (Debian/Ubuntu; Mesa software rendering)",
    "glfw": "for GLFW a display (DISPLAY or WAYLAND_DISPLAY) and `pip install glfw`; headless, "
            "use MUJOCO_GL=egl",
}
# Shared libraries PyOpenGL loads for each headless backend, most specific first.
_LIBRARIES = {
    "egl": ("EGL", ("libEGL.so.1", "libEGL.so")),
    "osmesa": ("OSMesa", ("libOSMesa.so.8", "libOSMesa.so.6", "libOSMesa.so")),
}
_PROBE_TIMEOUT = 60.0  # s; a probe normally takes about 1 s
# The probe: import mujoco with MUJOCO_GL from the environment, render one frame, print
# the GL renderer's name (e.g. "llvmpipe (LLVM 15.0.6, 256 bits)" or a GPU's).
_PROBE = """\
import mujoco
model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><geom size='1'/></worldbody></mujoco>")
with mujoco.Renderer(model, 16, 16) as renderer:
    renderer.update_scene(mujoco.MjData(model))
    renderer.render()
    try:
        from OpenGL import GL
        name = GL.glGetString(GL.GL_RENDERER)
        print(name.decode() if name else "")
    except Exception:
        print("")
"""


@dataclass(frozen=True)
class GLBackend:
    """The backend the renderer uses.

    ``name`` is ``egl``, ``osmesa`` or ``glfw``; ``chosen_by`` says why:
    ``"MUJOCO_GL"`` (set by the user) or ``"probe"`` (the first of
    :data:`PROBE_ORDER` that rendered); ``gl_renderer`` is the GL renderer's
    name when the probe reported it (``""`` otherwise).
    """

    name: str
    chosen_by: str
    gl_renderer: str = ""


@dataclass(frozen=True)
class ProbeResult:
    """Whether a backend rendered one frame in a child process, and what it said."""

    name: str
    ok: bool
    detail: str  # the GL renderer when ok, else the reason it failed


def render_backends(system: str | None = None) -> tuple[str, ...]:
    """Backends both MuJoCo and dm_control accept on ``system`` (``platform.system()``)."""
    system = platform.system() if system is None else system
    return ("egl", "osmesa", "glfw") if system == "Linux" else ("glfw",)


def install_hint(names) -> str:
    """What to install for each backend of ``names``, in one sentence."""
    return "; ".join(INSTALL_HINTS.get(n, n) for n in names)


def library_missing(name: str) -> str | None:
    """``"libX not found"`` when the shared library backend ``name`` needs cannot be loaded."""
    if name not in _LIBRARIES:
        return None
    short, sonames = _LIBRARIES[name]
    for soname in sonames:  # dlopen honours LD_LIBRARY_PATH, as PyOpenGL's loader does
        try:
            ctypes.CDLL(soname)
            return None
        except OSError:
            continue
    if ctypes.util.find_library(short) is not None:
        return None
    return f"lib{short} not found"


def drop_empty_setting(environ) -> None:
    """Remove an empty ``MUJOCO_GL`` from ``environ``: empty means unset (EGL, then OSMesa), as a
    user who cleared the variable with ``MUJOCO_GL=`` expects (MuJoCo itself would pick GLFW)."""
    if environ.get(ENV_VAR) == "":
        del environ[ENV_VAR]


def check_environment(environ: Mapping[str, str] | None = None) -> None:
    """Refuse a ``MUJOCO_GL`` that would make ``import mujoco`` fail (cheap: no GL, no child).

    Raises
    ------
    ParameterError
        ``MUJOCO_GL`` is not a value MuJoCo and dm_control both accept, or it
        names a headless backend whose library is not installed.
    """
    environ = os.environ if environ is None else environ
    raw = environ.get(ENV_VAR) or None  # empty: unset
    if raw is None:
        return
    names = render_backends()
    if raw not in names + DEFAULT_WORDS + OFF_WORDS:
        raise ParameterError(ENV_VAR, raw,
                             f"one of {', '.join(names)}, or unset (then EGL, then OSMesa, is tried); "
                             f"headless rendering needs {install_hint(PROBE_ORDER)}")
    missing = library_missing(raw)
    if missing is not None:
        raise ParameterError(ENV_VAR, raw, f"a backend whose library is installed ({missing}): "
                                           f"install {install_hint([raw])}, or unset MUJOCO_GL")


def probe_backend(name: str, *, environ: Mapping[str, str] | None = None,
                  timeout: float = _PROBE_TIMEOUT) -> ProbeResult:
    """Try backend ``name``: render one frame in a child Python with ``MUJOCO_GL=name``.

    A missing shared library (``libEGL``, ``libOSMesa``) is reported without
    starting the child. The child inherits ``environ`` (``os.environ`` by
    default) with ``MUJOCO_GL`` set to ``name``.
    """
    missing = library_missing(name)
    if missing is not None:
        return ProbeResult(name, False, missing)
    env = dict(os.environ if environ is None else environ)
    env[ENV_VAR] = name
    try:
        done = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True,
                              text=True, timeout=timeout, stdin=subprocess.DEVNULL)
    except subprocess.TimeoutExpired:
        return ProbeResult(name, False, f"no frame within {timeout:g} s")
    except OSError as err:
        return ProbeResult(name, False, f"could not start {sys.executable} ({err})")
    if done.returncode != 0:
        lines = [ln.strip() for ln in done.stderr.splitlines() if ln.strip()]
        return ProbeResult(name, False, lines[-1] if lines else f"exit code {done.returncode}")
    return ProbeResult(name, True, done.stdout.strip())


def ensure_backend(*, environ: Mapping[str, str] | None = None,
                   probe: Callable[[str], ProbeResult] | None = None) -> GLBackend:
    """The backend to render with (module docstring). Nothing is written to ``environ``.

    Parameters
    ----------
    environ
        The environment read (``os.environ`` by default).
    probe
        ``probe(name) -> ProbeResult``; :func:`probe_backend` with ``environ`` by default.

    Returns
    -------
    GLBackend

    Raises
    ------
    ParameterError
        ``MUJOCO_GL`` names no backend that renders (or switches rendering
        off), or it is unset and neither EGL nor OSMesa renders: the message
        says what each backend said and what to install.
    """
    environ = os.environ if environ is None else environ
    check_environment(environ)
    raw = environ.get(ENV_VAR) or None  # empty: unset
    if raw is not None:
        if raw in OFF_WORDS:
            raise ParameterError(ENV_VAR, raw, "a rendering backend (this value switches MuJoCo's "
                                               "rendering off): egl, osmesa or glfw, or unset it")
        return GLBackend("glfw" if raw in DEFAULT_WORDS else raw, ENV_VAR)
    if probe is None:
        def probe(name: str) -> ProbeResult:
            return probe_backend(name, environ=environ)
    tried = []
    for name in PROBE_ORDER:
        result = probe(name)
        if result.ok:
            return GLBackend(name, "probe", result.detail)
        tried.append(f"{name}: {result.detail}")
    raise ParameterError(ENV_VAR, "unset",
                         "a working headless OpenGL backend, but none rendered (" + "; ".join(tried)
                         + "). Install one: " + install_hint(PROBE_ORDER)
                         + "; or set MUJOCO_GL to a backend that works here")


def context_class(name: str):
    """MuJoCo's ``GLContext`` class of backend ``name`` (imports ``mujoco.<backend>``)."""
    if name == "egl":
        from mujoco.egl import GLContext
    elif name == "osmesa":
        from mujoco.osmesa import GLContext
    elif name == "glfw":
        from mujoco.glfw import GLContext
    else:
        raise ParameterError(ENV_VAR, name, "one of " + ", ".join(render_backends()))
    return GLContext


def create_context(backend: GLBackend, width: int, height: int):
    """A current GL context of ``backend`` for frames up to ``width x height``.

    Raises
    ------
    ParameterError
        The backend cannot create a context (:func:`context_error`).
    """
    try:
        context = context_class(backend.name)(width, height)
        context.make_current()
    except ParameterError:
        raise
    except Exception as err:  # whatever the GL stack raises without a usable driver
        raise context_error(backend, err) from None
    return context


def context_error(backend: GLBackend, err: BaseException) -> ParameterError:
    """The error for a backend that was chosen but could not create a GL context."""
    name = backend.name
    text = f"{type(err).__name__}: {err}".strip()
    reason = text.splitlines()[0] if text else type(err).__name__
    others = [n for n in PROBE_ORDER if n != name] if name in PROBE_ORDER else []
    expected = (f"a backend that can create an OpenGL context ({reason}); install "
                f"{install_hint([name])}")
    if others:
        expected += f", or try MUJOCO_GL={others[0]}"
    return ParameterError(ENV_VAR, name, expected)
