"""The twin's mechanism for the 3D view: geometry from the compiled MJCF, hinge angles, quaternions."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from twin.errors import ParameterError
from twin.review.inputs import _part
from twin.runs.trajectory import Trajectory


@dataclass(frozen=True)
class Shape:
    """One geom of the MJCF in its body's frame (m): a cylinder, box, capsule or sphere."""

    name: str
    kind: str  # "cylinder", "box", "capsule", "sphere"
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # x, y, z, w
    size: tuple[float, float, float]  # MuJoCo geom_size: radius, half-length / box half-sizes
    rgba: tuple[int, int, int, int]


@dataclass(frozen=True)
class Link:
    """One body of the MJCF: its pose in its parent, its hinge and its shapes."""

    name: str
    parent: str | None  # parent body, None for a child of the world
    pos: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # x, y, z, w
    joint: str | None  # the body's hinge, None if welded
    joint_pos: tuple[float, float, float]
    joint_axis: tuple[float, float, float]
    shapes: tuple[Shape, ...]


@dataclass(frozen=True)
class Mechanism:
    """The twin's geometry for the 3D view, read from the compiled MJCF."""

    fixed: tuple[Shape, ...]  # geoms of the world body (frame, shafts, the drawn belt path)
    links: tuple[Link, ...]  # parents before children
    extent: float  # m, the model's spatial extent (spacing of mechanisms side by side)
    top: float  # m, highest point of the drawing at rest (label height)


_PLURAL = {"cylinder": "cylinders", "box": "boxes", "capsule": "capsules", "sphere": "spheres"}
_SHAPE_KINDS = {"mjGEOM_CYLINDER": "cylinder", "mjGEOM_BOX": "box", "mjGEOM_CAPSULE": "capsule",
                "mjGEOM_SPHERE": "sphere"}


def _xyzw(wxyz) -> tuple[float, float, float, float]:
    return float(wxyz[1]), float(wxyz[2]), float(wxyz[3]), float(wxyz[0])


def mechanism_from_model(model) -> Mechanism:
    """The mechanism of a compiled ``mujoco.MjModel``: every cylinder, box, capsule and sphere
    geom (planes, meshes and height fields are left out) with its body, pose and colour.

    A geom's colour is its ``rgba`` when set, else its material's (MuJoCo's rule).
    """
    import mujoco

    kinds = {int(getattr(mujoco.mjtGeom, k)): v for k, v in _SHAPE_KINDS.items()}
    default_rgba = np.array([0.5, 0.5, 0.5, 1.0])

    def name_of(obj, i: int, fallback: str) -> str:
        return mujoco.mj_id2name(model, obj, i) or f"{fallback}{i}"

    shapes: dict[int, list[Shape]] = {}
    for g in range(model.ngeom):
        kind = kinds.get(int(model.geom_type[g]))
        if kind is None:
            continue
        rgba = model.geom_rgba[g]
        if np.allclose(rgba, default_rgba) and model.geom_matid[g] >= 0:
            rgba = model.mat_rgba[model.geom_matid[g]]
        shapes.setdefault(int(model.geom_bodyid[g]), []).append(Shape(
            _part(name_of(mujoco.mjtObj.mjOBJ_GEOM, g, "geom")), kind,
            tuple(float(v) for v in model.geom_pos[g]), _xyzw(model.geom_quat[g]),
            tuple(float(v) for v in model.geom_size[g]),
            tuple(int(round(255 * float(np.clip(c, 0, 1)))) for c in rgba)))
    links = []
    for b in range(1, model.nbody):
        parent = int(model.body_parentid[b])
        joint = None
        jpos, jaxis = (0.0, 0.0, 0.0), (0.0, 0.0, 1.0)
        if model.body_jntnum[b] >= 1 and model.jnt_type[model.body_jntadr[b]] == mujoco.mjtJoint.mjJNT_HINGE:
            j = int(model.body_jntadr[b])
            joint = name_of(mujoco.mjtObj.mjOBJ_JOINT, j, "joint")
            jpos = tuple(float(v) for v in model.jnt_pos[j])
            jaxis = tuple(float(v) for v in model.jnt_axis[j] / np.linalg.norm(model.jnt_axis[j]))
        links.append(Link(_part(name_of(mujoco.mjtObj.mjOBJ_BODY, b, "body")),
                          None if parent == 0 else _part(name_of(mujoco.mjtObj.mjOBJ_BODY, parent, "body")),
                          tuple(float(v) for v in model.body_pos[b]), _xyzw(model.body_quat[b]),
                          joint, jpos, jaxis, tuple(shapes.get(b, ()))))
    data = mujoco.MjData(model)
    mujoco.mj_kinematics(model, data)
    drawn = [g for g in range(model.ngeom) if int(model.geom_type[g]) in kinds]
    top = float(max((data.geom_xpos[g][2] + model.geom_rbound[g] for g in drawn), default=0.0))
    return Mechanism(tuple(shapes.get(0, ())), tuple(links), float(model.stat.extent), top)


def load_mechanism() -> Mechanism | None:
    """The mechanism of the packaged ``scene.xml``; ``None`` when the MJCF is not there."""
    from twin.plant.assets import asset_path

    try:
        path = asset_path("scene.xml")
    except ParameterError:
        return None
    if not path.is_file():
        return None
    import mujoco

    try:
        model = mujoco.MjModel.from_xml_path(str(path))
    except ValueError as err:
        raise ParameterError("scene.xml", str(path), f"an MJCF that compiles ({err})") from None
    return mechanism_from_model(model)


def joint_angles(trajectory: Trajectory, *, g_di: float, g_il: float) -> dict[str, np.ndarray]:
    """Angle of each hinge of the twin's MJCF over a trajectory (rad), by joint name.

    ``drive`` is ``theta_d``, ``load`` is ``theta_l``. The run-folder
    trajectory has no idler column, so ``idler`` is ``theta_d / g_di`` (the
    drive belt's stretch is not drawn). ``slack``, the 36-tooth pulley on the
    idler hub, is ``-g_il * backlash_angle``: with the load belt's stretch
    ``(idler + slack) / g_il - theta_l`` this makes the stretch
    ``theta_d / g_dl - theta_l - backlash_angle``, i.e. ``D_alpha(delta)`` of
    eq. 11 when the backlash angle is the position in the backlash (the inverse of
    :meth:`twin.plant.physics.TwinPhysics.backlash_angle`, ``-slack / g_il``).
    """
    from twin.plant.builder import DRIVE_JOINT, IDLER_JOINT, LOAD_JOINT, SLACK_JOINT

    return {DRIVE_JOINT: trajectory.theta_d, IDLER_JOINT: trajectory.theta_d / g_di,
            SLACK_JOINT: -g_il * trajectory.backlash_angle, LOAD_JOINT: trajectory.theta_l}


def _axis_quaternions(axis, angles: np.ndarray) -> np.ndarray:
    """``(n, 4)`` quaternions ``xyzw`` of rotations by ``angles`` about unit ``axis``."""
    half = 0.5 * np.asarray(angles, dtype=float)
    s = np.sin(half)
    return np.column_stack([axis[0] * s, axis[1] * s, axis[2] * s, np.cos(half)])


def _rotate(q: np.ndarray, v) -> np.ndarray:
    """Vectors ``v`` rotated by quaternions ``q`` (``xyzw``, rows)."""
    u, w = q[..., :3], q[..., 3:]
    v = np.broadcast_to(np.asarray(v, dtype=float), u.shape)
    t = 2.0 * np.cross(u, v)
    return v + w * t + np.cross(u, t)
