"""A planar tree's motion executed in MuJoCo: a torque on every joint makes it follow the motion's ``r_j(t)``,
and the body turns as the physics of the whole tree says. The torques are computed ones: each step MuJoCo's
mass matrix and bias forces give the joint torques under which the joints accelerate as planned (at the step's
midpoint) while the base moves freely, plus a proportional-derivative correction of ``bandwidth``; on a copy
of the model with :mod:`hoprs.mujoco`'s options (MuJoCo's RK4, constraints and the model's own actuators off,
the time step dividing the flight). Joint torques are internal: the tree's angular momentum is MuJoCo's to
keep. (Spring-damper servos stiff enough to track to ``1e-5`` are stiff for RK4 at any step, their bandwidth
scaling with ``1 / timestep``, and MuJoCo's momentum then drifts by ``1e-5``.)
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import mjcf_tree
from .hop import checked_positive as _positive
from .mjcf import load_model, mujoco_module
from .mujoco import _frozen, _pitches, _servo_options, _set_pitch, _spin
from .tree import MAX_SAMPLES, TreeMotion

__all__ = ["TreeReplay", "replay_tree"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class _TreeRoot:
    root: str
    root_body: int
    root_qpos: tuple[int, ...]
    root_dof: tuple[int, ...]
    pitch_sign: float


@dataclass(frozen=True)
class TreeReplay:
    """A tree's motion as MuJoCo executed it: at the times ``t`` (every simulation step), MuJoCo's ``q``
    (``(n, k + 1)``: the joints, then ``theta``) and the ``planned`` one; ``landing_error`` is MuJoCo's ``q(T)``
    less the motion's ``final_state``, ``tracking_error`` the servos' worst ``|r_j - r_j,ref|`` per joint,
    ``timestep`` the step [s] and ``wall_time`` the seconds the replay took."""

    joints: tuple[str, ...]
    t: Array
    q: Array
    planned: Array
    landing_error: Array
    tracking_error: Array
    timestep: float
    wall_time: float

    @property
    def theta_error(self) -> float:
        """MuJoCo's ``theta(T)`` less the motion's [rad]."""
        return float(self.landing_error[-1])


def replay_tree(
    motion: TreeMotion, model: Any, *, timestep: float | None = None, bandwidth: float | None = None
) -> TreeReplay:
    """Executes ``motion`` (from :meth:`hoprs.PlanarTree.simulate`) on the MJCF robot ``model`` (a path, MJCF
    text or a ``mujoco.MjModel`` whose tree has the motion's joints, by name and in order: its masses may
    differ from the motion's tree, as a robot's differ from its model) and returns what MuJoCo did. The robot
    starts at the motion's start, joints at rest, with its momentum about the centre of mass; ``timestep`` is
    MuJoCo's step (default: the model's, made to divide ``T``), ``bandwidth`` the natural frequency [rad/s] of
    the correction on top of the computed torques (default ``0.05 / timestep``, well within RK4's stability).
    A replay whose accelerations still blow up raises ``RuntimeError``."""
    if not isinstance(motion, TreeMotion):
        raise TypeError(f"motion must be a hoprs.TreeMotion, got {type(motion).__name__}")
    began = time.perf_counter()
    mujoco = mujoco_module()
    model = copy.copy(load_model(model))
    fields = mjcf_tree.tree_fields(model)
    if fields["joints"] != motion.tree.joints:
        raise ValueError(f"the model's joints {fields['joints']} are not the motion's {motion.tree.joints}")
    root = _TreeRoot(*(fields[name] for name in ("root", "root_body", "root_qpos", "root_dof", "pitch_sign")))
    k = len(motion.tree.joints)
    step = _positive("timestep", timestep if timestep is not None else float(model.opt.timestep))
    steps = max(1, round(motion.duration / step))
    step = motion.duration / steps
    omega = _positive("bandwidth", bandwidth if bandwidth is not None else 0.05 / step)
    _servo_options(mujoco, model, step)

    at, dofs = list(fields["qpos"]), list(fields["qvel"])
    qpos0 = np.array(model.qpos0, dtype=np.float64)
    data = mujoco.MjData(model)
    data.qpos[:] = qpos0
    data.qpos[at] = qpos0[at] + motion.q[0, :k]
    _set_pitch(mujoco, model, root, data.qpos, float(motion.q[0, k]))
    _spin(mujoco, model, data, root, motion.momentum)
    mujoco.mj_forward(model, data)
    if 2 * steps + 1 > MAX_SAMPLES:
        raise ValueError(
            f"timestep must divide the flight of {motion.duration:g} s into at most {(MAX_SAMPLES - 1) // 2} "
            f"steps, got {steps}"
        )
    fine = motion.tree.simulate(
        motion.params,
        motion.duration,
        start=motion.q[0],
        momentum=motion.momentum,
        steps=max(motion.steps, 2 * steps),
        samples=2 * steps + 1,
        start_controls=motion.start_controls,
    )
    accel = np.gradient(fine.u, fine.t, axis=0)
    positions = np.empty((steps + 1, model.nq))
    positions[0] = data.qpos
    free = [dof for dof in range(model.nv) if dof not in dofs]
    gains = (omega**2, 2.0 * omega)
    for n in range(steps):
        reference = (qpos0[at] + fine.q[2 * n, :k], fine.u[2 * n], accel[2 * n + 1])
        data.qfrc_applied[dofs] = _computed_torque(mujoco, model, data, (dofs, free), at, reference, gains)
        mujoco.mj_step(model, data)
        positions[n + 1] = data.qpos
    if not np.isfinite(positions).all() or data.warning[mujoco.mjtWarning.mjWARN_BADQACC].number > 0:
        raise RuntimeError(
            "the replay diverged: MuJoCo's accelerations became huge or not finite (a smaller timestep or "
            "bandwidth keeps it stable)"
        )
    q = np.empty((steps + 1, k + 1))
    q[:, :k] = positions[:, at] - qpos0[at]
    q[:, k] = np.unwrap(_pitches(root, positions, qpos0))
    q[:, k] += 2 * math.pi * round((motion.q[0, k] - q[0, k]) / (2 * math.pi))
    planned = fine.q[::2]
    return TreeReplay(
        joints=motion.tree.joints,
        t=_frozen(fine.t[::2]),
        q=_frozen(q),
        planned=_frozen(planned),
        landing_error=_frozen(q[-1] - motion.final_state),
        tracking_error=_frozen(np.abs(q[:, :k] - planned[:, :k]).max(axis=0)),
        timestep=step,
        wall_time=time.perf_counter() - began,
    )


def _computed_torque(
    mujoco: Any,
    model: Any,
    data: Any,
    split: tuple[list[int], list[int]],
    at: list[int],
    reference: tuple[Array, Array, Array],
    gains: tuple[float, float],
) -> Array:
    """The joint torques under which the joints (dofs ``split[0]``, positions ``at``) accelerate as
    ``reference``'s acceleration plus the correction towards its position and rate, the base (``split[1]``)
    free: with ``M qdd + c = (tau, 0)``, ``qdd_base = -M_bb^-1 (c_b + M_bj qdd_j)`` and
    ``tau = M_jb qdd_base + M_jj qdd_j + c_j``, ``c`` the bias less the passive forces."""
    joints, base = split
    position, rate, acceleration = reference
    data.qfrc_applied[:] = 0.0
    mujoco.mj_forward(model, data)
    mass = np.empty((model.nv, model.nv))
    unit, column = np.zeros(model.nv), np.zeros(model.nv)
    for i in range(model.nv):
        unit[i] = 1.0
        mujoco.mj_mulM(model, data, column, unit)
        mass[:, i] = column
        unit[i] = 0.0
    bias = data.qfrc_bias - data.qfrc_passive
    kp, kv = gains
    wanted = acceleration + kv * (rate - data.qvel[joints]) + kp * (position - data.qpos[at])
    free = -np.linalg.solve(mass[np.ix_(base, base)], bias[base] + mass[np.ix_(base, joints)] @ wanted)
    return np.asarray(mass[np.ix_(joints, base)] @ free + mass[np.ix_(joints, joints)] @ wanted + bias[joints])
