"""The OpenGL backend choice (twin.render.gl_backend): MUJOCO_GL when set, else EGL, then OSMesa."""

from __future__ import annotations

import os

import pytest

from twin.errors import ParameterError
from twin.render.gl_backend import (GLBackend, ProbeResult, check_environment, context_error, ensure_backend,
                                    probe_backend)


class Probes:
    """A stand-in probe: which backends render, and the order they were asked in."""

    def __init__(self, **works):
        self.works, self.asked = works, []

    def __call__(self, name: str) -> ProbeResult:
        self.asked.append(name)
        ok = self.works.get(name, False)
        return ProbeResult(name, ok, "renderer X" if ok else f"{name} broke")


def test_unset_tries_egl_first_and_stops_there():
    probes = Probes(egl=True, osmesa=True)
    environ = {}
    assert ensure_backend(environ=environ, probe=probes) == GLBackend("egl", "probe", "renderer X")
    assert probes.asked == ["egl"] and environ == {}  # nothing written into the environment


def test_unset_falls_back_to_osmesa():
    probes = Probes(egl=False, osmesa=True)
    assert ensure_backend(environ={}, probe=probes).name == "osmesa"
    assert probes.asked == ["egl", "osmesa"]


def test_none_working_says_what_each_said_and_what_to_install():
    with pytest.raises(ParameterError) as err:
        ensure_backend(environ={}, probe=Probes())
    e = err.value
    assert e.name == "MUJOCO_GL" and e.value == "unset"
    text = str(e)
    assert "egl: egl broke; osmesa: osmesa broke" in text
    assert "apt-get install libegl1 libgl1-mesa-dri" in text and "apt-get install libosmesa6" in text


@pytest.mark.parametrize("value, name", [("egl", "egl"), ("glfw", "glfw"), ("1", "glfw")])
def test_a_set_backend_is_used_without_probing(value, name):
    probes = Probes()
    backend = ensure_backend(environ={"MUJOCO_GL": value}, probe=probes)
    assert backend == GLBackend(name, "MUJOCO_GL") and probes.asked == []


@pytest.mark.parametrize("value", ["bogus", "EGL", "glx", "cgl", " egl"])
def test_values_mujoco_or_dm_control_refuse_are_refused_before_import(value):
    with pytest.raises(ParameterError, match="expected one of egl, osmesa, glfw, or unset"):
        check_environment({"MUJOCO_GL": value})


def test_rendering_switched_off_is_refused_for_a_video():
    check_environment({"MUJOCO_GL": "off"})  # fine for commands that do not render
    with pytest.raises(ParameterError, match="switches MuJoCo's rendering off"):
        ensure_backend(environ={"MUJOCO_GL": "off"}, probe=Probes(egl=True))


def test_the_context_error_names_the_backend_and_the_package():
    e = context_error(GLBackend("egl", "MUJOCO_GL"), RuntimeError("eglInitialize failed\nmore"))
    assert e.name == "MUJOCO_GL" and e.value == "egl"
    assert "RuntimeError: eglInitialize failed" in e.expected and "more" not in e.expected
    assert "libegl1 libgl1-mesa-dri" in e.expected and "or try MUJOCO_GL=osmesa" in e.expected


def test_the_real_probe_renders_with_egl_here(tmp_home):
    """This machine renders with EGL (the rendering tests need it): the probe finds it."""
    environ = {k: v for k, v in os.environ.items() if k != "MUJOCO_GL"}
    result = probe_backend("egl", environ=environ)
    assert result.ok, result.detail
    assert result.detail  # the GL renderer's name, e.g. llvmpipe or a GPU
    assert not probe_backend("glfw", environ={k: v for k, v in environ.items()
                                              if k not in ("DISPLAY", "WAYLAND_DISPLAY")}).ok
