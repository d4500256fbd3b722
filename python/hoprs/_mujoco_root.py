"""A robot's root in MuJoCo, shared by the two-joint robot (:mod:`hoprs.mujoco`) and a planar tree
(:mod:`hoprs.mujoco_tree`): the body's pitch read and set, the robot spun about its centre of mass, the model's
options for following a plan, and a closed-loop flight's step grid and disturbances."""

from __future__ import annotations

import math
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from .hop import checked_nonnegative as _nonnegative
from .hop import checked_positive as _positive

Array = npt.NDArray[np.float64]


class _Root(Protocol):
    """What the helpers below read of a robot's root: :class:`hoprs.mjcf.Joints` has it, and so does the root of
    a planar tree (:mod:`hoprs.mujoco_tree`)."""

    @property
    def root(self) -> str: ...
    @property
    def root_body(self) -> int: ...
    @property
    def root_qpos(self) -> tuple[int, ...]: ...
    @property
    def root_dof(self) -> tuple[int, ...]: ...
    @property
    def pitch_sign(self) -> float: ...


def _frozen(a: Any) -> Array:
    out = np.array(a, dtype=np.float64)
    out.setflags(write=False)
    return out


def _pitches(found: _Root, qpos: Array, rest: Array) -> Array:
    """The body's angle about +y relative to its orientation at ``qpos0``, for every row of ``qpos``."""
    if found.root == "planar":
        at = found.root_qpos[2]
        angles: Array = found.pitch_sign * (qpos[:, at] - rest[at])
        return angles
    at = found.root_qpos[0] + 3
    w0, v0 = rest[at], -rest[at + 1 : at + 4]
    w1, v1 = qpos[:, at], qpos[:, at + 1 : at + 4]
    # The relative turn q * conj(q0); its angle about y from the rotation matrix's (x, z) entries.
    w = w1 * w0 - v1 @ v0
    v = w1[:, None] * v0 + w0 * v1 + np.cross(v1, v0)
    x, y, z = v[:, 0], v[:, 1], v[:, 2]
    r02 = 2 * (x * z + w * y)
    r00 = 1 - 2 * (y * y + z * z)
    out: Array = np.arctan2(r02, r00)
    return out


def _set_pitch(mujoco: Any, model: Any, found: _Root, qpos: Array, theta: float) -> None:
    if found.root == "planar":
        qpos[found.root_qpos[2]] = model.qpos0[found.root_qpos[2]] + found.pitch_sign * theta
        return
    start = found.root_qpos[0] + 3
    turn = np.array([math.cos(theta / 2), 0.0, math.sin(theta / 2), 0.0])
    out = np.zeros(4)
    mujoco.mju_mulQuat(out, turn, np.asarray(model.qpos0[start : start + 4], dtype=np.float64))
    qpos[start : start + 4] = out


def _spin(mujoco: Any, model: Any, data: Any, found: _Root, momentum: float) -> None:
    """Sets the root's velocity so that the robot, at rest in its joints, has zero linear momentum and the
    angular momentum ``momentum`` about +y through its centre of mass."""
    root = found.root_body
    data.qvel[:] = 0.0
    if momentum == 0.0:
        return
    mujoco.mj_forward(model, data)
    if found.root == "free":
        frame = data.xmat[root].reshape(3, 3)
        data.qvel[found.root_dof[0] + 3 : found.root_dof[0] + 6] = frame.T @ np.array([0.0, 1.0, 0.0])
    else:
        data.qvel[found.root_dof[2]] = found.pitch_sign
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    drift = np.array(data.subtree_linvel[root], dtype=np.float64)
    if found.root == "free":
        data.qvel[found.root_dof[0] : found.root_dof[0] + 3] -= drift
    else:
        axes = np.array([data.xaxis[j] for j in _root_slides(model, found)])[:, [0, 2]]
        data.qvel[list(found.root_dof[:2])] -= np.linalg.solve(axes.T, drift[[0, 2]])
    mujoco.mj_forward(model, data)
    mujoco.mj_subtreeVel(model, data)
    data.qvel[:] *= momentum / float(data.subtree_angmom[root][1])


def _root_slides(model: Any, found: _Root) -> list[int]:
    return [j for j in range(model.njnt) if int(model.jnt_dofadr[j]) in found.root_dof[:2]]


def _servo_options(mujoco: Any, model: Any, step: float) -> None:
    """``model``'s options for following a plan: the step, MuJoCo's RK4, constraints and the model's own
    actuators off, and passive forces (the servos' springs and dampers) on."""
    model.opt.timestep = step
    model.opt.integrator = int(mujoco.mjtIntegrator.mjINT_RK4)
    flags = mujoco.mjtDisableBit
    model.opt.disableflags |= int(flags.mjDSBL_CONSTRAINT) | int(flags.mjDSBL_ACTUATION)
    # The servos are passive forces: MuJoCo 3.2 switches them off as one flag, later versions as two.
    for passive in ("mjDSBL_PASSIVE", "mjDSBL_SPRING", "mjDSBL_DAMPER"):
        if hasattr(flags, passive):
            model.opt.disableflags &= ~int(getattr(flags, passive))


def _disturbances(replanner: Any, body_rate: Any, servo_lag: Any, noise: Any, seed: Any) -> tuple[float, float]:
    """The true servo lag and the noise's standard deviation of a flight of ``replanner`` (fresh: it has not
    stepped), each disturbance checked, naming it."""
    if replanner.log:
        raise ValueError("replanner must be fresh: it has stepped already (make a new one per flight)")
    if isinstance(body_rate, bool) or not isinstance(body_rate, (int, float)) or not math.isfinite(body_rate):
        raise ValueError(f"body_rate must be a finite float, got {body_rate!r}")
    lag = _nonnegative("servo_lag", servo_lag)
    sigma = _nonnegative("noise", noise)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ValueError(f"seed must be an int >= 0, got {seed!r}")
    return lag, sigma


def _flight_steps(duration: float, rate: float, timestep: float | None, own: float) -> tuple[float, int, int]:
    """MuJoCo's step for a flight of ``duration`` s replanned ``rate`` times a second: ``timestep`` (default the
    model's ``own``) made to divide the tick, then the flight; with the steps per tick and the flight's steps."""
    step = _positive("timestep", timestep if timestep is not None else own)
    tick_time = 1.0 / rate
    every = max(1, round(tick_time / step))
    step = tick_time / every
    steps = max(1, round(duration / step))
    return duration / steps, every, steps
