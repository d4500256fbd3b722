"""Reading any planar tree from MJCF (SPEC, "Any planar tree"): the root (free or planar) is the base, and every
other joint, in the file's order, is a hinge about y or a slide in the x-z plane carrying the bodies below it.

As in :mod:`hoprs.mjcf`, ``(z, x)`` are the plane's coordinates, so a positive angle turns +z towards +x (a
rotation about +y), and the tree is read at ``qpos0``: that is its reference configuration, where every joint
is at ``r_j = 0``; a joint's position is ``r_j = qpos_j - qpos0_j`` in MuJoCo's own sense. A body with several
joints moves by them in the file's order (the later ones carry it through massless links). A body without
joints belongs to the link of the nearest moving body above it. A model that could leave the plane is refused
with a ``ValueError`` saying what was found.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .mjcf import (
    _HINGE,
    _SLIDE,
    _Y,
    PLANAR,
    _axis,
    _hinge_about_y,
    _link,
    _name,
    _tipping,
    load_model,
    rooted,
)

__all__ = ["tree_fields"]


def _plane(vector: Any) -> tuple[float, float]:
    return (float(vector[2]), float(vector[0]))


def _parent(model: Any, joint: int, root_body: int) -> int | None:
    """The joint that carries ``joint``: the one before it in its body, or the last joint of the nearest
    moving body above; ``None`` where that is the root."""
    body = int(model.jnt_bodyid[joint])
    if joint > int(model.body_jntadr[body]):
        return joint - 1
    body = int(model.body_parentid[body])
    while body not in (0, root_body) and int(model.body_jntnum[body]) == 0:
        body = int(model.body_parentid[body])
    if body in (0, root_body):
        return None
    return int(model.body_jntadr[body]) + int(model.body_jntnum[body]) - 1


def _joint(
    mujoco: Any, model: Any, data: Any, joint: int
) -> tuple[str, str, tuple[float, float], float, tuple[float, float] | None]:
    """A joint below the root: its name, kind, anchor (a hinge) or unit direction (a slide) in ``(z, x)``,
    sense about +y (a hinge) and range in ``r = qpos - qpos0``; one that could leave the plane is refused."""
    kind = int(model.jnt_type[joint])
    if kind not in (_HINGE, _SLIDE):
        raise ValueError(
            f"{_name(mujoco, model, joint)} below the root: a planar tree has hinges about y and slides in x-z only"
        )
    name = mujoco.mj_id2name(model, mujoco.mjtObj.mjOBJ_JOINT, joint) or f"joint{joint}"
    zero = float(model.qpos0[model.jnt_qposadr[joint]])
    low, high = (float(v) - zero for v in model.jnt_range[joint])
    span = (low, high) if model.jnt_limited[joint] else None
    if kind == _HINGE:
        return name, "hinge", _plane(data.xanchor[joint]), _hinge_about_y(mujoco, model, data, joint, name), span
    axis = data.xaxis[joint]
    if abs(float(axis @ _Y)) > PLANAR:
        raise ValueError(f"{name}: {_name(mujoco, model, joint)} has axis {_axis(data, joint)}, out of the x-z plane")
    z, x = _plane(axis)
    norm = float(np.hypot(z, x))
    return name, "slide", (z / norm, x / norm), 1.0, span


def tree_fields(source: Any) -> dict[str, Any]:
    """The fields of :class:`hoprs.PlanarTree` for the MJCF robot ``source`` (a path, MJCF text or a
    ``mujoco.MjModel``): the joints' names, parents, kinds, axes and signs, the links' masses, inertias about y
    and centres of mass (the base first, then the link each joint carries, in ``(z, x)`` at ``qpos0``), and each
    joint's range in ``r`` (``None`` where it is not limited), with the addresses of the joints in ``qpos``
    and ``qvel``."""
    model = load_model(source)
    mujoco, data, (root, root_body, root_joints) = rooted(model)
    joints = [j for j in range(model.njnt) if j not in root_joints]
    if not joints:
        raise ValueError("the model has no joint below its root: a planar tree needs at least one hinge or slide")
    index = {j: n for n, j in enumerate(joints)}
    read = [_joint(mujoco, model, data, j) for j in joints]
    parents = [None if (p := _parent(model, j, root_body)) is None else index[p] for j in joints]
    # The link a joint carries: its body (and the bodies welded below it) where it is the body's last joint,
    # a massless link between two joints of one body otherwise.
    bodies: list[int | None] = []
    for j in joints:
        body = int(model.jnt_bodyid[j])
        last = int(model.body_jntadr[body]) + int(model.body_jntnum[body]) - 1
        bodies.append(body if j == last else None)
    links = [_link(model, data, root_body)] + [None if b is None else _link(model, data, b) for b in bodies]
    if root == "free":
        massive = [(b, link) for b, link in zip([root_body, *bodies], links, strict=True) if b is not None and link]
        for b, link in massive:
            _tipping(mujoco, model, b, link)
        heights = [float(link.com[1]) for _, link in massive if link.mass > 0]
        if max(heights) - min(heights) > PLANAR:
            raise ValueError(
                "the links' centres of mass are not in one plane y = const (y = "
                + ", ".join(f"{v:.6g}" for v in heights)
                + " m): moving a joint would tip the robot out of the x-z plane"
            )
    pitch_sign = 1.0 if root == "free" else float(np.sign(data.xaxis[root_joints[2]][1]))
    return {
        "joints": tuple(name for name, *_ in read),
        "parents": tuple(parents),
        "kinds": tuple(kind for _, kind, *_ in read),
        "axes": tuple(axis for _, _, axis, *_ in read),
        "signs": tuple(sign for *_, sign, _ in read),
        "masses": tuple(0.0 if link is None else link.mass for link in links),
        "inertias": tuple(0.0 if link is None else float(link.inertia[1, 1]) for link in links),
        "centres": tuple((0.0, 0.0) if link is None else _plane(link.com) for link in links),
        "ranges": tuple(span for *_, span in read),
        "ids": tuple(joints),
        "qpos": tuple(int(model.jnt_qposadr[j]) for j in joints),
        "qvel": tuple(int(model.jnt_dofadr[j]) for j in joints),
        "root": root,
        "root_body": root_body,
        "root_qpos": tuple(int(model.jnt_qposadr[j]) for j in root_joints),
        "root_dof": tuple(int(model.jnt_dofadr[j]) for j in root_joints),
        "pitch_sign": pitch_sign,
    }
