"""Reading a robot from MJCF: the fields of :class:`hoprs.Robot` as MuJoCo compiles the model (SPEC, "The robot
as built").

The robot moves in MuJoCo's x-z plane and turns about +y; ``(z, x)`` are the plane's first and second
coordinates, so a positive angle turns +z towards +x. It has three links: the base (the root body, free or
planar: slide x, slide z, hinge y), the thigh (below the hip, a hinge about y) and the foot (below the leg, a
slide in the x-z plane). A body without joints belongs to the link of the nearest moving body above it, so its
mass counts there (the centre of mass and the inertia about y combined by the parallel-axis theorem).

Every quantity is read at ``qpos0`` (after ``mj_forward``), which is ``psi = 0``, ``l = 0``, ``theta = 0``, and
written in the base's frame as ``(along, across)``: "along" is the leg's slide axis (where the foot goes as
``l`` grows), "across" that direction turned by +90 deg about +y. Masses, inertias and centres of mass are the
compiled ones (``body_mass``, ``body_inertia`` with ``ximat``, ``xipos``), so inertias MuJoCo infers from geoms
count too. A model that could leave the plane, or that has more than these joints, is refused with a
``ValueError`` saying what was found.

MuJoCo is imported only when a model is read; this module does not import :mod:`hoprs.config` (which calls it),
so it returns a plain dict.
"""

from __future__ import annotations

import importlib
import os
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

__all__ = ["Joints", "joints", "load_model", "mujoco_module", "robot_fields"]

Array = npt.NDArray[np.float64]

#: Lengths below this [m], and axis components below this, count as zero: a model within it is planar.
PLANAR = 1e-9

# Joint types (mjtJoint), fixed by MuJoCo's C API.
_FREE, _BALL, _SLIDE, _HINGE = 0, 1, 2, 3
_KINDS = {_FREE: "free", _BALL: "ball", _SLIDE: "slide", _HINGE: "hinge"}
_Y = np.array([0.0, 1.0, 0.0])


def mujoco_module() -> Any:
    """The ``mujoco`` package, or an ``ImportError`` saying how to install it."""
    try:
        return importlib.import_module("mujoco")
    except ImportError as e:
        raise ImportError("reading MJCF models and replaying plans needs MuJoCo: pip install 'hoprs[mujoco]'") from e


def load_model(source: Any) -> Any:
    """``source`` as a compiled ``mujoco.MjModel``: a model as it is, a path to an MJCF file, or MJCF text (a
    string that starts with ``<``)."""
    mujoco = mujoco_module()
    if isinstance(source, mujoco.MjModel):
        return source
    if isinstance(source, os.PathLike) or (isinstance(source, str) and not source.lstrip().startswith("<")):
        path = os.fspath(source)
        if not os.path.isfile(path):
            raise FileNotFoundError(2, "no such MJCF file", path)
        return mujoco.MjModel.from_xml_path(path)
    if isinstance(source, str):
        return mujoco.MjModel.from_xml_string(source)
    raise TypeError(f"model must be a path, MJCF text or a mujoco.MjModel, got {type(source).__name__}")


@dataclass(frozen=True)
class Joints:
    """Where the robot's coordinates live in a model: ``psi = hip_sign (qpos[hip_qpos] - hip_zero)``,
    ``l = qpos[leg_qpos] - leg_zero``, and ``theta`` from the root (``root`` is ``"free"`` or ``"planar"``;
    ``root_qpos`` and ``root_dof`` its addresses: the free joint's first, or the planar slides' and hinge's
    in that order, with ``pitch_sign`` the hinge's sense)."""

    root: str
    root_body: int
    root_qpos: tuple[int, ...]
    root_dof: tuple[int, ...]
    pitch_sign: float
    hip: int
    hip_qpos: int
    hip_dof: int
    hip_sign: float
    hip_zero: float
    leg: int
    leg_qpos: int
    leg_dof: int
    leg_zero: float


def _name(mujoco: Any, model: Any, joint: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint)
    kind = _KINDS.get(int(model.jnt_type[joint]), "?")
    return f"{kind} {name!r}" if name else f"{kind} #{joint}"


def _find(mujoco: Any, model: Any, name: str | None, kind: int, role: str, pool: list[int]) -> int:
    if name is not None:
        if not isinstance(name, str):
            raise TypeError(f"{role} must be a joint name (str), got {type(name).__name__}")
        joint = int(mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name))
        if joint < 0:
            raise ValueError(f"{role}: the model has no joint named {name!r}")
        if int(model.jnt_type[joint]) != kind:
            raise ValueError(f"{role}: joint {name!r} is a {_KINDS[int(model.jnt_type[joint])]}, not a {_KINDS[kind]}")
        if joint not in pool:
            raise ValueError(f"{role}: joint {name!r} is part of the root, not below it")
        return joint
    found = [j for j in pool if int(model.jnt_type[j]) == kind]
    if len(found) != 1:
        listed = ", ".join(_name(mujoco, model, j) for j in found) or "none"
        raise ValueError(
            f"{role}: expected one {_KINDS[kind]} joint below the root, found {listed}; name it with {role}="
        )
    return found[0]


def _root(mujoco: Any, model: Any, data: Any) -> tuple[str, int, list[int]]:
    """The root body, its kind and joints; every other moving body must be below it."""
    moving = [b for b in range(1, model.nbody) if model.body_jntnum[b] > 0]
    if not moving:
        raise ValueError("the model has no joints: expected a free or planar root, a hip hinge and a leg slide")
    body = moving[0]
    for b in moving[1:]:
        above = int(b)
        while above not in (0, body):
            above = int(model.body_parentid[above])
        if above != body:
            raise ValueError(
                f"body {_body(mujoco, model, b)} moves but is not below the root {_body(mujoco, model, body)}"
            )
    start, count = int(model.body_jntadr[body]), int(model.body_jntnum[body])
    own = list(range(start, start + count))
    types = [int(model.jnt_type[j]) for j in own]
    if types == [_FREE]:
        return "free", body, own
    slides = [j for j in own if int(model.jnt_type[j]) == _SLIDE]
    hinges = [j for j in own if int(model.jnt_type[j]) == _HINGE]
    if len(own) == 3 and len(slides) == 2 and len(hinges) == 1:
        for j in slides:
            if abs(float(data.xaxis[j] @ _Y)) > PLANAR:
                raise ValueError(f"root: {_name(mujoco, model, j)} has axis {_axis(data, j)}, out of the x-z plane")
        a, b = data.xaxis[slides[0]], data.xaxis[slides[1]]
        if np.linalg.norm(np.cross(a, b)) < 1e-6:
            raise ValueError("root: the two slides are parallel; a planar root slides along two directions of x-z")
        _hinge_about_y(mujoco, model, data, hinges[0], "root")
        return "planar", body, [*slides, *hinges]
    found = ", ".join(_name(mujoco, model, j) for j in own)
    raise ValueError(
        f"root {_body(mujoco, model, body)}: expected a free joint or a planar root (slide x, slide z, hinge y), "
        f"found {found}"
    )


def _body(mujoco: Any, model: Any, body: int) -> str:
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_BODY, body)
    return repr(name) if name else f"#{body}"


def _axis(data: Any, joint: int) -> str:
    return "(" + ", ".join(f"{v:.6g}" for v in data.xaxis[joint]) + ")"


def _hinge_about_y(mujoco: Any, model: Any, data: Any, joint: int, role: str) -> float:
    axis = data.xaxis[joint]
    if abs(axis[0]) > PLANAR or abs(axis[2]) > PLANAR:
        raise ValueError(
            f"{role}: {_name(mujoco, model, joint)} has axis {_axis(data, joint)}, not along y (the plane's "
            "normal): the robot would leave the x-z plane"
        )
    return float(np.sign(axis[1]))


def rooted(model: Any) -> tuple[Any, Any, tuple[str, int, list[int]]]:
    """The mujoco module, ``model``'s data at ``qpos0`` and its root (kind, body, joints); a model with
    equality constraints is refused (the robot's joints must move freely)."""
    mujoco = mujoco_module()
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    if model.neq > 0:
        raise ValueError(
            f"the model has {model.neq} equality constraint(s); the robot's joints must move freely of each other"
        )
    return mujoco, data, _root(mujoco, model, data)


def joints(model: Any, *, hip: str | None = None, leg: str | None = None) -> Joints:
    """The robot's joints in ``model`` (found by name, or as the only hinge and slide below the root), with
    every joint checked to keep the robot in the x-z plane."""
    mujoco, data, (root, root_body, root_joints) = rooted(model)
    pool = [j for j in range(model.njnt) if j not in root_joints]
    if len(pool) > 2:
        raise ValueError(
            "the robot has one hip hinge and one leg slide below its root; found "
            + ", ".join(_name(mujoco, model, j) for j in pool)
            + " (hoprs.PlanarTree.from_mjcf reads any planar tree, and hoprs.optimize plans it as a "
            "hoprs.TreeProblem)"
        )
    hip_joint = _find(mujoco, model, hip, _HINGE, "hip", pool)
    leg_joint = _find(mujoco, model, leg, _SLIDE, "leg", pool)
    hip_body, leg_body = int(model.jnt_bodyid[hip_joint]), int(model.jnt_bodyid[leg_joint])
    if hip_body == root_body:
        raise ValueError(f"hip: {_name(mujoco, model, hip_joint)} is in the root body; it must be below it")
    if hip_body == leg_body or not _below(model, leg_body, hip_body):
        raise ValueError(f"leg: {_name(mujoco, model, leg_joint)} must be in a body below the hip's body")
    hip_sign = _hinge_about_y(mujoco, model, data, hip_joint, "hip")
    if abs(float(data.xaxis[leg_joint] @ _Y)) > PLANAR:
        raise ValueError(
            f"leg: {_name(mujoco, model, leg_joint)} has axis {_axis(data, leg_joint)}, out of the x-z plane"
        )
    pitch_sign = 1.0
    if root == "planar":
        pitch_sign = float(np.sign(data.xaxis[root_joints[2]][1]))
    return Joints(
        root=root,
        root_body=root_body,
        root_qpos=tuple(int(model.jnt_qposadr[j]) for j in root_joints),
        root_dof=tuple(int(model.jnt_dofadr[j]) for j in root_joints),
        pitch_sign=pitch_sign,
        hip=hip_joint,
        hip_qpos=int(model.jnt_qposadr[hip_joint]),
        hip_dof=int(model.jnt_dofadr[hip_joint]),
        hip_sign=hip_sign,
        hip_zero=float(model.qpos0[model.jnt_qposadr[hip_joint]]),
        leg=leg_joint,
        leg_qpos=int(model.jnt_qposadr[leg_joint]),
        leg_dof=int(model.jnt_dofadr[leg_joint]),
        leg_zero=float(model.qpos0[model.jnt_qposadr[leg_joint]]),
    )


def is_hip_and_leg(model: Any) -> bool:
    """Whether the joints below ``model``'s root (a ``mujoco.MjModel``) are one hinge and one slide in a body
    below the hinge's: the body plan :class:`hoprs.Robot` describes (any other is a
    :class:`hoprs.PlanarTree`). A model without a free or planar root raises ``ValueError`` saying why."""
    _, _, (_, _, root_joints) = rooted(model)
    pool = [j for j in range(model.njnt) if j not in root_joints]
    kinds = sorted(int(model.jnt_type[j]) for j in pool)
    if kinds != sorted([_HINGE, _SLIDE]):
        return False
    hinge, slide = sorted(pool, key=lambda j: int(model.jnt_type[j]) != _HINGE)
    hip_body, leg_body = int(model.jnt_bodyid[hinge]), int(model.jnt_bodyid[slide])
    return hip_body != leg_body and _below(model, leg_body, hip_body)


def _below(model: Any, body: int, ancestor: int) -> bool:
    while body > 0:
        body = int(model.body_parentid[body])
        if body == ancestor:
            return True
    return False


@dataclass(frozen=True)
class _Link:
    mass: float
    com: Array  # world, at qpos0
    inertia: Array  # (3, 3) world axes, about com


def _link(model: Any, data: Any, body: int) -> _Link:
    """The body and every body welded to it (no joints, down to the next moving body), as one rigid link."""
    members = [body]
    for b in range(body + 1, model.nbody):
        above = b
        while above > 0 and model.body_jntnum[above] == 0:
            above = int(model.body_parentid[above])
        if above == body and b != body:
            members.append(b)
    masses = np.array([float(model.body_mass[b]) for b in members])
    coms = np.array([data.xipos[b] for b in members])
    mass = float(masses.sum())
    com = (masses[:, None] * coms).sum(axis=0) / mass
    inertia = np.zeros((3, 3))
    for m, c, b in zip(masses, coms, members, strict=True):
        frame = data.ximat[b].reshape(3, 3)
        r = c - com
        inertia += frame @ np.diag(model.body_inertia[b]) @ frame.T + m * (r @ r * np.eye(3) - np.outer(r, r))
    return _Link(mass, com, inertia)


def _tipping(mujoco: Any, model: Any, body: int, link: _Link) -> None:
    """Refuses a link whose inertia couples the rotation about y to x or z: turning about y would tip it."""
    products = (link.inertia[0, 1], link.inertia[1, 2])
    if max(abs(p) for p in products) > PLANAR * max(1.0, float(np.trace(link.inertia))):
        raise ValueError(
            f"body {_body(mujoco, model, body)}: its products of inertia I_xy = {products[0]:.6g}, "
            f"I_yz = {products[1]:.6g} kg m^2 (world axes, at qpos0) are not zero: turning about y would tip it "
            "out of the x-z plane"
        )


def _range(model: Any, joint: int, zero: float, sign: float) -> tuple[float, float] | None:
    if not model.jnt_limited[joint]:
        return None
    low, high = sorted(sign * (float(v) - zero) for v in model.jnt_range[joint])
    return (low, high)


def robot_fields(source: Any, *, hip: str | None = None, leg: str | None = None) -> dict[str, Any]:
    """The fields of :class:`hoprs.Robot` for the MJCF robot ``source`` (a path, MJCF text or a
    ``mujoco.MjModel``), and the joints' ranges: ``hip_range`` [rad] and ``leg_range`` [m] (``(low, high)`` in
    ``psi`` and ``l``, ``None`` where the joint is not limited).

    ``hip`` and ``leg`` name the joints; by default they are the only hinge and the only slide below the root.
    Raises ``ValueError`` for a model that is not such a planar robot, saying what was found."""
    mujoco = mujoco_module()
    model = load_model(source)
    found = joints(model, hip=hip, leg=leg)
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    hip_body, leg_body = int(model.jnt_bodyid[found.hip]), int(model.jnt_bodyid[found.leg])
    links = [_link(model, data, b) for b in (found.root_body, hip_body, leg_body)]
    if found.root == "free":
        for b, link in zip((found.root_body, hip_body, leg_body), links, strict=True):
            _tipping(mujoco, model, b, link)
        heights = [float(link.com[1]) for link in links]
        if max(heights) - min(heights) > PLANAR:
            raise ValueError(
                "the links' centres of mass are not in one plane y = const (y = "
                + ", ".join(f"{v:.6g}" for v in heights)
                + " m for base, thigh, foot): moving the leg would tip the robot out of the x-z plane"
            )
    slide = data.xaxis[found.leg]
    along = np.array([slide[2], slide[0]]) / float(np.hypot(slide[2], slide[0]))
    across = np.array([-along[1], along[0]])

    def plane(vector: Array) -> tuple[float, float]:
        zx = np.array([vector[2], vector[0]])
        return (float(zx @ along), float(zx @ across))

    anchor = np.array(data.xanchor[found.hip], dtype=np.float64)
    base, thigh, foot = links
    upper_leg, off_axis = plane(foot.com - anchor)
    if abs(off_axis) > PLANAR:
        raise ValueError(
            f"leg: the foot's centre of mass is {off_axis:.6g} m off the slide's axis through the hip; it must be "
            "on the leg axis (at (d + l, 0) in the thigh's frame)"
        )
    return {
        "body_mass": base.mass,
        "body_inertia": float(base.inertia[1, 1]),
        "hip": plane(anchor - base.com),
        "thigh_mass": thigh.mass,
        "thigh_inertia": float(thigh.inertia[1, 1]),
        "thigh_com": plane(thigh.com - anchor),
        "leg_mass": foot.mass,
        "foot_inertia": float(foot.inertia[1, 1]),
        "upper_leg": upper_leg,
        "hip_range": _range(model, found.hip, found.hip_zero, found.hip_sign),
        "leg_range": _range(model, found.leg, found.leg_zero, 1.0),
    }
