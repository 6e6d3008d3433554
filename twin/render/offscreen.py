"""MuJoCo's offscreen rendering of the twin: the GL context, the scene's cameras, the pose.

Replay (the inverse of :class:`twin.plant.physics.TwinPhysics`'s readings, as in
:func:`twin.review.joint_angles`), :class:`TwinPoser`:

- ``drive = theta_d``, ``load = theta_l``;
- ``idler = theta_d / g_di`` (the drive belt's stretch, at most about 1e-3 rad
  at the idler, is not drawn: the trajectory has no idler column);
- ``slack = -g_il * backlash_angle``, so the load belt's stretch is
  ``theta_d/g_dl - theta_l - backlash_angle`` (``D_alpha`` of eq. 11);
- a merged idler (some effects off: no idler hinge) is turned by
  :meth:`~twin.plant.physics.TwinPhysics.pose_visuals`; a dead-zone or engaged
  backlash has no slack hinge, so the backlash is not drawn.

Rendering speed: on a CPU (Mesa's llvmpipe) drawing is the cost, and the
shadow pass is much of it: MuJoCo's default shadow map (``quality/shadowsize``)
is 4096x4096, drawn every frame. The renderer's private copy of the model
uses a 1024x1024 map (:data:`SHADOW_SIZE`; no visible difference at video
sizes, about twice as fast) and leaves the floor's reflection out unless
``reflections=True`` (a second pass of the scene for a faint mirror image).
Anti-aliasing (the model's ``offsamples``) stays.

OpenGL: the backend is ``MUJOCO_GL`` when set, else the first of EGL and
OSMesa that renders (:func:`twin.render.gl_backend.ensure_backend`), and the
renderer creates that backend's GL context itself (:class:`_Offscreen`), so
the choice holds however ``mujoco`` was imported.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from twin.render.gl_backend import GLBackend, context_error, create_context

if TYPE_CHECKING:  # pragma: no cover
    from twin.plant.builder import TwinModel

SHADOW_SIZE = 1024  # px, shadow map of the renderer's model copy (MuJoCo's default 4096)


def camera_names(model) -> tuple[str, ...]:
    """Names of the model's cameras, in id order (``scene.xml``: ``overview``, ``top``)."""
    import mujoco

    return tuple(mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_CAMERA, i) or f"camera{i}"
                 for i in range(model.ncam))


class OffscreenContext:
    """MuJoCo's offscreen rendering in a GL context of the chosen backend.

    The public calls ``mujoco.Renderer`` makes (``MjvScene``, ``MjrContext`` on
    the offscreen buffer, ``mjv_updateScene``, ``mjr_render``,
    ``mjr_readPixels``), with the context made by
    :func:`twin.render.gl_backend.create_context`: ``mujoco.Renderer`` takes its
    context class from ``MUJOCO_GL`` as it was when ``mujoco`` was first
    imported, which is GLFW (no display, no context) when it was unset.
    """

    def __init__(self, model, *, width: int, height: int, backend: GLBackend, camera_id: int,
                 reflections: bool):
        import mujoco

        self._mujoco = mujoco
        self._context = create_context(backend, width, height)
        try:
            self._mjr = mujoco.MjrContext(model, mujoco.mjtFontScale.mjFONTSCALE_100)
            mujoco.mjr_setBuffer(mujoco.mjtFramebuffer.mjFB_OFFSCREEN, self._mjr)
        except Exception as err:  # the context exists but MuJoCo cannot draw in it
            self._context.free()
            raise context_error(backend, err) from None
        self.gl_renderer = backend.gl_renderer or _gl_renderer_name()
        self._scene = mujoco.MjvScene(model, maxgeom=max(1000, 4 * model.ngeom))
        self._scene.flags[mujoco.mjtRndFlag.mjRND_REFLECTION] = reflections
        self._option = mujoco.MjvOption()
        self._camera = mujoco.MjvCamera()
        self._camera.type = mujoco.mjtCamera.mjCAMERA_FIXED
        self._camera.fixedcamid = camera_id
        self._rect = mujoco.MjrRect(0, 0, width, height)
        self._rgb = np.empty((height, width, 3), dtype=np.uint8)

    def render(self, model, data, out: np.ndarray) -> np.ndarray:
        """Draw ``data``'s pose into ``out`` (``(height, width, 3)`` uint8, top row first)."""
        mujoco = self._mujoco
        if self._context is None:
            raise RuntimeError("render after close")
        self._context.make_current()
        mujoco.mjv_updateScene(model, data, self._option, None, self._camera,
                               mujoco.mjtCatBit.mjCAT_ALL, self._scene)
        mujoco.mjr_render(self._rect, self._scene, self._mjr)
        mujoco.mjr_readPixels(self._rgb, None, self._rect, self._mjr)
        out[...] = self._rgb[::-1]  # OpenGL's first row is the bottom one
        return out

    def close(self) -> None:
        if self._context is not None:
            self._context.make_current()
            self._mjr.free()
            self._context.free()
            self._context = None


class TwinPoser:
    """Poses a twin's mechanism from recorded angles (no GL): the replay of the module docstring.

    Works on :class:`~twin.plant.physics.TwinPhysics` of ``twin`` (sharing its model).
    """

    def __init__(self, twin: "TwinModel"):
        import mujoco

        from twin.plant.physics import TwinPhysics

        self._mujoco = mujoco
        self.physics = TwinPhysics.from_twin(twin)
        tr = twin.plant.transmission
        self._g_di, self._g_il = tr.g_di, tr.g_il

    def pose(self, *, theta_d: float, theta_l: float, backlash_angle: float = 0.0) -> None:
        """Set the hinges from ``theta_d``, ``theta_l``, ``backlash_angle``; run ``mj_forward``."""
        physics, ids = self.physics, self.physics.ids
        qpos = physics.mj_data.qpos
        qpos[ids.qpos_drive] = theta_d
        qpos[ids.qpos_load] = theta_l
        if ids.qpos_idler >= 0:
            qpos[ids.qpos_idler] = theta_d / self._g_di
        if ids.qpos_slack >= 0:
            qpos[ids.qpos_slack] = -self._g_il * backlash_angle
        physics.pose_visuals()
        self._mujoco.mj_forward(physics.mj_model, physics.mj_data)


def _gl_renderer_name() -> str:
    """``GL_RENDERER`` of the current context (the renderer's, just made current), or ``""``."""
    try:
        from OpenGL import GL

        name = GL.glGetString(GL.GL_RENDERER)
        return name.decode() if name else ""
    except Exception:  # no PyOpenGL, or a platform it cannot query: the name is only informative
        return ""
