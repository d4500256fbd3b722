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
from ._mujoco_root import _disturbances, _flight_steps, _frozen, _pitches, _servo_options, _set_pitch, _spin
from .hop import checked_positive as _positive
from .mjcf import load_model, mujoco_module
from .tree import MAX_SAMPLES, TreeMotion

__all__ = ["TreeFlight", "TreeReplay", "fly_tree", "replay_tree"]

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


@dataclass(frozen=True)
class TreeFlight:
    """A tree's flight flown in MuJoCo by a :class:`hoprs.TreeReplanner` (the closed loop), beside its first
    plan flown open loop under the same disturbances: at every simulation step ``t``, MuJoCo's ``q`` (``(n, k +
    1)``: the joints, then ``theta``) and the servos' ``reference`` ``(n, 2k)`` (``r`` then ``u`` of the plan in
    force, before the servo lag), and the open loop's ``open_loop_q``. ``landing_error`` and ``open_loop_error``
    are ``q(T) - q_f`` ``(k + 1,)``, ``tracking_error`` the closed loop's worst ``|r_j - r_j,ref|`` per joint,
    ``breach`` each joint's largest excursion beyond its range in the closed loop (0 where held), ``log`` the
    replanner's ticks, ``wall_time`` the seconds of both flights."""

    joints: tuple[str, ...]
    t: Array
    q: Array
    reference: Array
    open_loop_q: Array
    target: Array
    landing_error: Array
    open_loop_error: Array
    tracking_error: Array
    breach: Array
    log: tuple[Any, ...]
    timestep: float
    wall_time: float

    @property
    def theta_error(self) -> float:
        """The closed loop's ``theta(T) - theta_f`` [rad]."""
        return float(self.landing_error[-1])

    @property
    def open_loop_theta_error(self) -> float:
        """The open loop's ``theta(T) - theta_f`` [rad]."""
        return float(self.open_loop_error[-1])

    def describe(self) -> str:
        """Three lines: the landing errors of the open and the closed loop, and the replans."""
        replans = sum(1 for tick in self.log if tick.status == "replanned")

        def line(name: str, e: Array) -> str:
            joints = ", ".join(f"{j} {v:+.2e}" for j, v in zip(self.joints, e[:-1], strict=True))
            return f"{name:11} landing error {joints}; theta {e[-1]:+.3e} rad ({math.degrees(e[-1]):+.4f} deg)"

        return "\n".join(
            [
                line("open loop", self.open_loop_error),
                line("closed loop", self.landing_error),
                f"{replans} replans of {len(self.log)} ticks; servos tracked within {self.tracking_error.max():.2e}",
            ]
        )


def _tree_measure(model: Any, data: Any, root: _TreeRoot, at: list[int], dofs: list[int], rest: Array) -> Array:
    """``(r, theta, u, theta')`` from MuJoCo's state (``theta`` near its last value is the caller's to unwrap)."""
    qpos = np.asarray(data.qpos, dtype=np.float64)
    theta = float(_pitches(root, qpos[None, :], rest)[0])
    if root.root == "planar":
        theta_rate = root.pitch_sign * float(data.qvel[root.root_dof[2]])
    else:
        first = root.root_dof[0] + 3
        frame = np.asarray(data.xmat[root.root_body], dtype=np.float64).reshape(3, 3)
        theta_rate = float((frame @ np.asarray(data.qvel[first : first + 3], dtype=np.float64))[1])
    return np.array([*(qpos[at] - rest[at]), theta, *data.qvel[dofs], theta_rate], dtype=np.float64)


@dataclass(frozen=True)
class _Servos:
    """How a flight's servos are driven: the reference ``(r, u)`` and command functions, the tick, the
    simulation's step and its count, the ticks' spacing in steps, the correction's bandwidth, the true lag."""

    reference: Any
    command: Any
    tick: Any
    step: float
    steps: int
    every: int
    omega: float
    lag: float


def _tree_flown(
    mujoco: Any, model: Any, fields: dict[str, Any], problem: Any, servos: _Servos, body_rate: float
) -> tuple[Array, Array]:
    """One flight: MuJoCo's ``q`` at every step and the servos' references ``(r, u)``; the joints follow the
    servos' first-order lag of the command (of the reference's ``r`` without a lag) by computed torques."""
    root = _TreeRoot(*(fields[name] for name in ("root", "root_body", "root_qpos", "root_dof", "pitch_sign")))
    at, dofs = list(fields["qpos"]), list(fields["qvel"])
    k = len(at)
    start, _, _ = problem.values
    rest = np.array(model.qpos0, dtype=np.float64)
    data = mujoco.MjData(model)
    data.qpos[:] = rest
    data.qpos[at] = rest[at] + np.array(start[:k])
    _set_pitch(mujoco, model, root, data.qpos, float(start[k]))
    _spin(mujoco, model, data, root, 1.0)
    unit_rate = _tree_measure(model, data, root, at, dofs, rest)[-1]
    # The plan's momentum and the takeoff's body rate the plan was not told of, the joints at rest.
    data.qvel[:] *= problem.momentum + body_rate / unit_rate
    mujoco.mj_forward(model, data)
    free = [dof for dof in range(model.nv) if dof not in dofs]
    gains = (servos.omega**2, 2.0 * servos.omega)
    step, lag, duration = servos.step, servos.lag, problem.duration
    keep = math.exp(-step / lag) if lag > 0 else 0.0
    lagged = np.array(start[:k], dtype=np.float64)
    positions = np.empty((servos.steps + 1, model.nq))
    refs = np.empty((servos.steps + 1, 2 * k))
    positions[0] = data.qpos
    refs[0] = np.concatenate(servos.reference(0.0))
    for n in range(servos.steps):
        t = n * step
        if n % servos.every == 0 and n > 0:
            servos.tick(t, _tree_measure(model, data, root, at, dofs, rest))
        mid = t + 0.5 * step
        r, u = servos.reference(mid)
        before, after = max(t, 0.0), min(t + step, duration)
        if lag > 0:
            # A first-order lag of the command, exact over the step for a command held on it; its rate and
            # acceleration, (c - p) / tau and (c' - p') / tau, fed forward.
            target = np.asarray(servos.command(mid))
            lagged = target + keep * (lagged - target)
            position, rate = lagged, (target - lagged) / lag
            slope = (np.asarray(servos.command(after)) - np.asarray(servos.command(before))) / step
            accel = (slope - rate) / lag
        else:
            position, rate = np.asarray(r), np.asarray(u)
            accel = (servos.reference(after)[1] - servos.reference(before)[1]) / step
        reference = (rest[at] + position, rate, accel)
        data.qfrc_applied[dofs] = _computed_torque(mujoco, model, data, (dofs, free), at, reference, gains)
        mujoco.mj_step(model, data)
        positions[n + 1] = data.qpos
        refs[n + 1] = np.concatenate((r, u))
    if not np.isfinite(positions).all():
        raise RuntimeError("the flight diverged: MuJoCo's state became not finite (a smaller timestep keeps it stable)")
    refs[-1] = np.concatenate(servos.reference(duration))
    q = np.empty((servos.steps + 1, k + 1))
    q[:, :k] = positions[:, at] - rest[at]
    q[:, k] = np.unwrap(_pitches(root, positions, rest))
    q[:, k] += 2 * math.pi * round((start[k] - q[0, k]) / (2 * math.pi))
    return q, refs


def fly_tree(
    model: Any,
    replanner: Any,
    *,
    body_rate: float = 0.0,
    servo_lag: float = 0.0,
    noise: float = 0.0,
    seed: int = 0,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> TreeFlight:
    """Flies ``replanner``'s problem (a :class:`hoprs.TreeReplanner`) on the MJCF robot ``model`` (a path, MJCF
    text or a ``mujoco.MjModel`` with the problem's joints; its masses may differ from the planner's tree) with
    the replanner in the loop, and its first plan open loop beside it, under the disturbances of
    :func:`hoprs.mujoco.fly`: a body rate ``body_rate`` [rad/s] at takeoff that the plans were not told of,
    Gaussian noise of standard deviation ``noise`` on every measured value (joints, ``theta`` and their rates)
    from ``numpy.random.default_rng(seed)`` every ``1 / replanner.rate`` s, and servos whose joints follow
    :meth:`hoprs.TreeReplanner.command` through a first-order lag of ``servo_lag`` [s] (the true lag; the
    replanner leads its own ``servo_lag``). The joints follow the lag's output by computed torques, as in
    :func:`replay_tree` (``timestep``, ``bandwidth``; the step is made to divide the tick as well). The
    replanner is stepped in place: its :attr:`~hoprs.TreeReplanner.log` is the flight's."""
    from .tree_replan import TreeReplanner

    if not isinstance(replanner, TreeReplanner):
        raise TypeError(f"replanner must be a hoprs.TreeReplanner, got {type(replanner).__name__}")
    lag, sigma = _disturbances(replanner, body_rate, servo_lag, noise, seed)
    began = time.perf_counter()
    mujoco = mujoco_module()
    base = copy.copy(load_model(model))
    fields = mjcf_tree.tree_fields(base)
    problem = replanner.problem
    if fields["joints"] != problem.tree.joints:
        raise ValueError(f"the model's joints {fields['joints']} are not the problem's {problem.tree.joints}")
    duration, k = problem.duration, len(problem.tree.joints)
    step, every, steps = _flight_steps(duration, replanner.rate, timestep, float(base.opt.timestep))
    omega = _positive("bandwidth", bandwidth if bandwidth is not None else 0.05 / step)
    _servo_options(mujoco, base, step)
    rng = np.random.default_rng(seed)

    def tick(t: float, measured: Array) -> None:
        seen = measured + rng.normal(0.0, sigma, size=measured.size) if sigma > 0 else measured
        if t < duration:
            replanner.step(t, joints=seen[:k], theta=seen[k], joint_rates=seen[k + 1 : 2 * k + 1], theta_rate=seen[-1])

    opening = replanner.open_loop()
    lead = replanner.servo_lag > 0

    def clamp(t: float) -> float:
        return min(max(t, 0.0), duration)

    flights = [
        _tree_flown(
            mujoco,
            copy.copy(base),
            fields,
            problem,
            _Servos(
                reference=lambda t, rp=rp: rp.reference(clamp(t)),
                command=(lambda t, rp=rp: rp.command(clamp(t)))
                if lead
                else (lambda t, rp=rp: rp.reference(clamp(t))[0]),
                tick=on_tick,
                step=step,
                steps=steps,
                every=every,
                omega=omega,
                lag=lag,
            ),
            body_rate,
        )
        for rp, on_tick in ((opening, lambda t, m: None), (replanner, tick))
    ]
    (open_q, _), (q, refs) = flights
    _, target, ranges = problem.values
    goal = np.asarray(target, dtype=np.float64)
    breach = np.array(
        [
            0.0 if span is None else max(0.0, q[:, j].max() - span[1], span[0] - q[:, j].min())
            for j, span in enumerate(ranges)
        ]
    )
    return TreeFlight(
        joints=problem.tree.joints,
        t=_frozen(np.linspace(0.0, duration, steps + 1)),
        q=_frozen(q),
        reference=_frozen(refs),
        open_loop_q=_frozen(open_q),
        target=_frozen(goal),
        landing_error=_frozen(q[-1] - goal),
        open_loop_error=_frozen(open_q[-1] - goal),
        tracking_error=_frozen(np.abs(q[:, :k] - refs[:, :k]).max(axis=0)),
        breach=_frozen(breach),
        log=replanner.log,
        timestep=step,
        wall_time=time.perf_counter() - began,
    )
