"""Plans executed in MuJoCo: stiff servos make the hip and the leg follow the planned ``psi(t)``, ``l(t)``,
and the body turns as the physics of the whole robot says (SPEC, "The robot as built"). :func:`replay` executes
one plan; :func:`fly` executes the plans of a :class:`hoprs.Replanner` that sees MuJoCo's state every tick.

Each servo is a spring-damper on its joint whose rest position moves along the plan: the joint feels
``kp (psi_ref - psi) + kv (u1_ref - dpsi/dt) + J du1_ref/dt`` (velocity and acceleration fed forward through the
rest position ``qpos_spring``). Springs and dampers are MuJoCo's own passive forces, so the feedback acts inside
every ``mj_step`` in C; the rest position is set once per step, to the plan at the step's midpoint (from
:func:`hoprs.simulate` at twice the step rate). Gains: ``kp = omega^2 J``, ``kv = 2 omega J`` (critically
damped), ``J`` the joint's own inertia at the start and ``omega = bandwidth``, by default ``0.1 / timestep``.

The replay works on a copy of the model: MuJoCo's RK4 integrator; the constraints (contacts, joint limits) and
the model's own actuators switched off (the robot is in flight, the plan holds its limits itself, the servos
drive the joints); the hip's and the leg's own springs and dampers replaced by the servos; the time step made
to divide the flight into whole steps. Gravity stays as the model has it: it does not change the rotation about
the centre of mass.

Measured on ``examples/paper_20kg.xml`` with the plan made for it (the reduced mass): with the file's step,
2e-4 s, the landing error is below 5e-7 in every component (below 1.1e-7 at 1e-4 s) and the servos track within
2.5e-6 (6.2e-7 at 1e-4 s). The errors shrink with the step at a fixed ``bandwidth * timestep``; a stiffer
servo at the same step does worse (``theta`` misses by 3e-5 at ``0.3 / timestep``).
"""

from __future__ import annotations

import copy
import math
import time
from dataclasses import dataclass
from typing import Any, overload

import numpy as np
import numpy.typing as npt

from ._mujoco_root import _disturbances, _flight_steps, _frozen, _pitches, _servo_options, _set_pitch, _spin
from .hop import checked_positive as _positive
from .mjcf import Joints, joints, load_model, mujoco_module
from .mujoco_tree import TreeFlight, TreeReplay, fly_tree, replay_tree
from .planning import simulate
from .replan import Replanner
from .results import Trajectory
from .tree import TreeMotion
from .tree_planning import TreeResult
from .tree_replan import TreeReplanner

__all__ = ["Flight", "Replay", "fly", "replay"]

Array = npt.NDArray[np.float64]


@dataclass(frozen=True)
class Replay:
    """A plan as MuJoCo executed it: at the times ``t`` (every simulation step), MuJoCo's ``q`` (``(n, 3)``:
    ``psi``, ``l``, ``theta``) and the ``planned`` ``q``; ``landing_error`` is ``q(T) - q_f`` (3,) in MuJoCo,
    ``tracking_error`` the servos' worst ``|psi - psi_ref|`` [rad] and ``|l - l_ref|`` [m] over the flight,
    ``timestep`` the step used [s] and ``wall_time`` the seconds the replay took, from reading the model to
    the last step."""

    t: Array
    q: Array
    planned: Array
    target: Array
    landing_error: Array
    tracking_error: Array
    timestep: float
    wall_time: float

    @property
    def theta_error(self) -> float:
        """MuJoCo's ``theta(T) - theta_f`` [rad]: how far the body lands from the planned attitude."""
        return float(self.landing_error[2])

    def describe(self) -> str:
        """One line: the landing error per component and the servos' worst tracking error."""
        e = self.landing_error
        return (
            f"landing error psi {e[0]:+.3e} rad, l {e[1]:+.3e} m, theta {e[2]:+.3e} rad "
            f"({math.degrees(e[2]):+.4f} deg); tracking within {self.tracking_error[0]:.2e} rad, "
            f"{self.tracking_error[1]:.2e} m"
        )


def _own_inertia(mujoco: Any, model: Any, data: Any, dof: int) -> float:
    """The joint's own inertia, ``M[dof, dof]`` of the mass matrix (MuJoCo 3 and 4 differ in ``mj_fullM``)."""
    unit = np.zeros(model.nv)
    unit[dof] = 1.0
    column = np.zeros(model.nv)
    mujoco.mj_mulM(model, data, column, unit)
    return float(column[dof])


def _own_copy(model: Any, hip: str | None, leg: str | None) -> tuple[Any, Any, Joints]:
    """The mujoco module, a copy of ``model`` (a path, XML text or an ``MjModel``) that a run may change, and
    its hip and leg joints."""
    mujoco = mujoco_module()
    own = copy.copy(load_model(model))
    return mujoco, own, joints(own, hip=hip, leg=leg)


@overload
def replay(
    result: TreeResult | TreeMotion,
    model: Any,
    *,
    hip: None = None,
    leg: None = None,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> TreeReplay: ...


@overload
def replay(
    result: Trajectory,
    model: Any,
    *,
    hip: str | None = None,
    leg: str | None = None,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> Replay: ...


def replay(
    result: Trajectory | TreeResult | TreeMotion,
    model: Any,
    *,
    hip: str | None = None,
    leg: str | None = None,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> Replay | TreeReplay:
    """Executes the plan ``result`` (a :class:`hoprs.Result` or :class:`hoprs.Trajectory`) on the MJCF robot
    ``model`` (a path, MJCF text or a ``mujoco.MjModel``; ``hip`` and ``leg`` name its joints as in
    :meth:`hoprs.Robot.from_mjcf`) and returns what MuJoCo did.

    The robot starts at the plan's start state, joints at rest, with the plan's momentum about its centre of
    mass; the servos follow the plan to ``T``. ``timestep`` is MuJoCo's step [s] (default: the model's, made to
    divide ``T``), ``bandwidth`` the servos' natural frequency [rad/s] (default ``0.1 / timestep``).

    A planar tree's plan (a :class:`hoprs.TreeResult` or :class:`hoprs.TreeMotion`) is replayed by
    :func:`hoprs.mujoco_tree.replay_tree` (its joints found by name; ``hip`` and ``leg`` not given)."""
    if isinstance(result, TreeResult | TreeMotion):
        if hip is not None or leg is not None:
            raise TypeError("hip and leg name the two-joint robot's joints; a tree's are found by name")
        motion = result.motion if isinstance(result, TreeResult) else result
        return replay_tree(motion, model, timestep=timestep, bandwidth=bandwidth)
    if not isinstance(result, Trajectory):
        raise TypeError(f"result must be a hoprs.Result or hoprs.Trajectory, got {type(result).__name__}")
    began = time.perf_counter()
    mujoco, model, found = _own_copy(model, hip, leg)
    problem = result.problem
    duration = problem.duration
    step = _positive("timestep", timestep if timestep is not None else float(model.opt.timestep))
    steps = max(1, round(duration / step))
    step = duration / steps
    omega = _positive("bandwidth", bandwidth if bandwidth is not None else 0.1 / step)
    _servo_options(mujoco, model, step)

    data = mujoco.MjData(model)
    start = problem.start
    data.qpos[:] = model.qpos0
    data.qpos[found.hip_qpos] = found.hip_zero + found.hip_sign * start[0]
    data.qpos[found.leg_qpos] = found.leg_zero + start[1]
    _set_pitch(mujoco, model, found, data.qpos, start[2])
    _spin(mujoco, model, data, found, problem.two_joint_robot.momentum)
    mujoco.mj_forward(model, data)
    servos = ((found.hip, found.hip_dof), (found.leg, found.leg_dof))
    own = np.array([_own_inertia(mujoco, model, data, dof) for _, dof in servos])
    kp, kv = omega**2 * own, 2.0 * omega * own
    for (joint, dof), p, v in zip(servos, kp, kv, strict=True):
        model.jnt_stiffness[joint] = p
        model.dof_damping[dof] = v

    # The plan at the steps' ends (to compare) and midpoints (the references); the acceleration by central
    # differences over the half steps.
    fine = simulate(problem, result.params, samples=2 * steps + 1)
    accel = np.gradient(fine.u, fine.t, axis=0)
    signs = np.array([found.hip_sign, 1.0])
    zeros = np.array([found.hip_zero, found.leg_zero])
    ahead = (kv / kp) * fine.u + accel / omega**2
    rest = (zeros + signs * (fine.q[:, :2] + ahead))[1::2].tolist()
    qpos0 = np.array(model.qpos0, dtype=np.float64)
    positions = np.empty((steps + 1, model.nq))
    positions[0] = data.qpos
    qpos_spring, qpos, hip_at, leg_at = model.qpos_spring, data.qpos, found.hip_qpos, found.leg_qpos
    for k in range(steps):
        qpos_spring[hip_at], qpos_spring[leg_at] = rest[k]
        mujoco.mj_step(model, data)
        positions[k + 1] = qpos

    q = np.empty((steps + 1, 3))
    q[:, 0] = found.hip_sign * (positions[:, found.hip_qpos] - found.hip_zero)
    q[:, 1] = positions[:, found.leg_qpos] - found.leg_zero
    q[:, 2] = np.unwrap(_pitches(found, positions, qpos0))
    q[:, 2] += 2 * math.pi * round((start[2] - q[0, 2]) / (2 * math.pi))
    planned = fine.q[::2]
    target = np.asarray(problem.target, dtype=np.float64)
    return Replay(
        t=_frozen(fine.t[::2]),
        q=_frozen(q),
        planned=_frozen(planned),
        target=_frozen(target),
        landing_error=_frozen(q[-1] - target),
        tracking_error=_frozen(np.abs(q[:, :2] - planned[:, :2]).max(axis=0)),
        timestep=step,
        wall_time=time.perf_counter() - began,
    )


@dataclass(frozen=True)
class Flight:
    """A flight flown in MuJoCo by a :class:`hoprs.Replanner` (the closed loop), beside the first plan flown
    open loop under the same disturbances: at every simulation step ``t``, MuJoCo's ``q`` (``(n, 3)``) and the
    servos' ``reference`` ``(n, 4)`` (``psi, l, u1, u2`` of the plan in force, before the servo lag), and the
    same for ``open_loop_q``; ``planned`` is the first plan's ``q``. ``landing_error`` and
    ``open_loop_error`` are ``q(T) - q_f`` (3,), ``tracking_error`` the servos' worst ``|psi - psi_ref|``,
    ``|l - l_ref|`` of the closed loop, ``log`` the replanner's ticks, ``wall_time`` the seconds of both
    flights."""

    t: Array
    q: Array
    reference: Array
    open_loop_q: Array
    planned: Array
    target: Array
    landing_error: Array
    open_loop_error: Array
    tracking_error: Array
    log: tuple[Any, ...]
    timestep: float
    wall_time: float

    @property
    def theta_error(self) -> float:
        """The closed loop's ``theta(T) - theta_f`` [rad]."""
        return float(self.landing_error[2])

    @property
    def open_loop_theta_error(self) -> float:
        """The open loop's ``theta(T) - theta_f`` [rad]."""
        return float(self.open_loop_error[2])

    def describe(self) -> str:
        """Three lines: the landing error of the open and the closed loop, and the replans."""
        replans = sum(1 for tick in self.log if tick.status == "replanned")
        times = [tick.replan_time for tick in self.log if tick.status == "replanned"]
        median = float(np.median(times)) * 1e3 if times else math.nan

        def line(name: str, e: Array) -> str:
            return (
                f"{name:11} landing error psi {e[0]:+.3e} rad, l {e[1]:+.3e} m, "
                f"theta {e[2]:+.3e} rad ({math.degrees(e[2]):+.4f} deg)"
            )

        return "\n".join(
            [
                line("open loop", self.open_loop_error),
                line("closed loop", self.landing_error),
                f"{replans} replans of {len(self.log)} ticks, median {median:.3f} ms; servos tracked within "
                f"{self.tracking_error[0]:.2e} rad, {self.tracking_error[1]:.2e} m",
            ]
        )


def _measure(mujoco: Any, model: Any, data: Any, found: Joints, rest: Array, start_theta: float) -> Array:
    """``psi, l, theta`` and their rates from MuJoCo's state."""
    qpos = np.asarray(data.qpos, dtype=np.float64)
    theta = float(_pitches(found, qpos[None, :], rest)[0])
    theta += 2 * math.pi * round((start_theta - theta) / (2 * math.pi))
    if found.root == "planar":
        theta_rate = found.pitch_sign * float(data.qvel[found.root_dof[2]])
    else:
        at = found.root_dof[0] + 3
        frame = np.asarray(data.xmat[found.root_body], dtype=np.float64).reshape(3, 3)
        theta_rate = float((frame @ np.asarray(data.qvel[at : at + 3], dtype=np.float64))[1])
    return np.array(
        [
            found.hip_sign * (qpos[found.hip_qpos] - found.hip_zero),
            qpos[found.leg_qpos] - found.leg_zero,
            theta,
            found.hip_sign * float(data.qvel[found.hip_dof]),
            float(data.qvel[found.leg_dof]),
            theta_rate,
        ]
    )


def _flown(
    mujoco: Any,
    base: Any,
    found: Joints,
    problem: Any,
    reference: Any,
    command: Any,
    tick: Any,
    *,
    step: float,
    steps: int,
    every: int,
    omega: float,
    lag: float,
    body_rate: float,
) -> tuple[Array, Array]:
    """One flight: MuJoCo's ``q`` at every step and the servos' references; ``reference(t)`` gives
    ``(psi, l, u1, u2)``, ``command(t)`` the servos' position command ``(psi, l)`` (``None``: the reference's,
    with its rate and acceleration fed forward), ``tick(t, measured)`` is called every ``every`` steps before
    the flight's end."""
    model = copy.copy(base)
    data = mujoco.MjData(model)
    start = problem.start
    data.qpos[:] = model.qpos0
    data.qpos[found.hip_qpos] = found.hip_zero + found.hip_sign * start[0]
    data.qpos[found.leg_qpos] = found.leg_zero + start[1]
    _set_pitch(mujoco, model, found, data.qpos, start[2])
    _spin(mujoco, model, data, found, 1.0)
    mujoco.mj_forward(model, data)
    rest = np.array(model.qpos0, dtype=np.float64)
    unit_rate = _measure(mujoco, model, data, found, rest, start[2])[5]
    # The plan's momentum and the takeoff's body rate the plan was not told of, both at rest in the joints.
    data.qvel[:] *= problem.robot.momentum + body_rate / unit_rate
    mujoco.mj_forward(model, data)
    servos = ((found.hip, found.hip_dof), (found.leg, found.leg_dof))
    own = np.array([_own_inertia(mujoco, model, data, dof) for _, dof in servos])
    kp, kv = omega**2 * own, 2.0 * omega * own
    for (joint, dof), p, v in zip(servos, kp, kv, strict=True):
        model.jnt_stiffness[joint] = p
        model.dof_damping[dof] = v
    signs = np.array([found.hip_sign, 1.0])
    zeros = np.array([found.hip_zero, found.leg_zero])
    lagged = np.array(start[:2], dtype=np.float64)
    keep = math.exp(-step / lag) if lag > 0 else 0.0
    positions = np.empty((steps + 1, model.nq))
    refs = np.empty((steps + 1, 4))
    positions[0] = data.qpos
    refs[0] = reference(0.0)
    for k in range(steps):
        t = k * step
        if k % every == 0 and k > 0:
            tick(t, _measure(mujoco, model, data, found, rest, start[2]))
        mid = t + 0.5 * step
        psi, leg, u1, u2 = reference(mid)
        if lag > 0:
            # A first-order lag of the servos' command, exact over the step for a command held on it.
            target = np.array([psi, leg] if command is None else command(mid))
            lagged = target + keep * (lagged - target)
            position, rate = lagged, (target - lagged) / lag
            # The lag's own acceleration, (c' - p') / tau, fed forward: the joint then follows the lag's output
            # within the stiff servo's error, where a fast command would leave it a / omega^2 behind.
            if command is None:
                slope = np.array([u1, u2])
            else:
                later, earlier = command(min(t + step, problem.duration)), command(max(t, 0.0))
                slope = (np.array(later) - np.array(earlier)) / step
            accel = (slope - rate) / lag
        elif command is not None:
            # Servos without a lag follow a command that leads the plan: the joints run ahead of it.
            position = np.array(command(mid))
            rate = (np.array(command(min(t + step, problem.duration))) - np.array(command(max(t, 0.0)))) / step
            accel = np.zeros(2)
        else:
            before, after = reference(max(t, 0.0)), reference(min(t + step, problem.duration))
            position = np.array([psi, leg])
            rate = np.array([u1, u2])
            accel = (np.array(after[2:]) - np.array(before[2:])) / step
        ahead = (kv / kp) * rate + accel / omega**2
        model.qpos_spring[found.hip_qpos], model.qpos_spring[found.leg_qpos] = zeros + signs * (position + ahead)
        mujoco.mj_step(model, data)
        positions[k + 1] = data.qpos
        refs[k + 1] = (psi, leg, u1, u2)
    refs[-1] = reference(problem.duration)
    q = np.empty((steps + 1, 3))
    q[:, 0] = found.hip_sign * (positions[:, found.hip_qpos] - found.hip_zero)
    q[:, 1] = positions[:, found.leg_qpos] - found.leg_zero
    q[:, 2] = np.unwrap(_pitches(found, positions, rest))
    q[:, 2] += 2 * math.pi * round((start[2] - q[0, 2]) / (2 * math.pi))
    return q, refs


@overload
def fly(
    model: Any,
    replanner: TreeReplanner,
    *,
    body_rate: float = 0.0,
    servo_lag: float = 0.0,
    noise: float = 0.0,
    seed: int = 0,
    hip: None = None,
    leg: None = None,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> TreeFlight: ...


@overload
def fly(
    model: Any,
    replanner: Replanner,
    *,
    body_rate: float = 0.0,
    servo_lag: float = 0.0,
    noise: float = 0.0,
    seed: int = 0,
    hip: str | None = None,
    leg: str | None = None,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> Flight: ...


def fly(
    model: Any,
    replanner: Any,
    *,
    body_rate: float = 0.0,
    servo_lag: float = 0.0,
    noise: float = 0.0,
    seed: int = 0,
    hip: str | None = None,
    leg: str | None = None,
    timestep: float | None = None,
    bandwidth: float | None = None,
) -> Flight | TreeFlight:
    """Flies ``replanner``'s problem on the MJCF robot ``model`` (a path, MJCF text or a ``mujoco.MjModel``)
    with the replanner in the loop, and its first plan open loop beside it.

    The robot starts as :func:`replay` starts it, plus a body rate ``body_rate`` [rad/s] at takeoff that the
    plans were not told of. Every ``1 / replanner.rate`` s the replanner sees MuJoCo's ``psi, l, theta`` and
    their rates, each with Gaussian noise of standard deviation ``noise`` (rad, m, rad/s, m/s) drawn from
    ``numpy.random.default_rng(seed)``; between ticks the servos follow :meth:`hoprs.Replanner.command`
    through a first-order lag of time constant ``servo_lag`` [s], the servos' true lag, which the replanner
    believes to be its own ``servo_lag`` (0: none, the reference's velocity and acceleration fed forward as in
    :func:`replay`). The open loop sends the first plan's command led by the same believed lag. ``timestep``
    and ``bandwidth`` are :func:`replay`'s; the step is made to divide the tick as well. The replanner is
    stepped in place: its :attr:`~hoprs.Replanner.log` is the flight's.

    A :class:`hoprs.TreeReplanner` (which :class:`hoprs.Replanner` makes of a tree's problem) flies its tree by
    :func:`hoprs.mujoco_tree.fly_tree` (``hip`` and ``leg`` not given)."""
    if isinstance(replanner, TreeReplanner):
        if hip is not None or leg is not None:
            raise TypeError("hip and leg name the two-joint robot's joints; a tree's are found by name")
        return fly_tree(
            model,
            replanner,
            body_rate=body_rate,
            servo_lag=servo_lag,
            noise=noise,
            seed=seed,
            timestep=timestep,
            bandwidth=bandwidth,
        )
    if not isinstance(replanner, Replanner):
        raise TypeError(f"replanner must be a hoprs.Replanner, got {type(replanner).__name__}")
    lag, sigma = _disturbances(replanner, body_rate, servo_lag, noise, seed)
    began = time.perf_counter()
    mujoco, base, found = _own_copy(model, hip, leg)
    problem = replanner.problem
    duration = problem.duration
    step, every, steps = _flight_steps(duration, replanner.rate, timestep, float(base.opt.timestep))
    omega = _positive("bandwidth", bandwidth if bandwidth is not None else 0.1 / step)
    _servo_options(mujoco, base, step)

    rng = np.random.default_rng(seed)

    def tick(t: float, measured: Array) -> None:
        seen = measured + rng.normal(0.0, sigma, size=6) if sigma > 0 else measured
        if t < duration:
            replanner.step(
                t,
                psi=seen[0],
                l=seen[1],
                theta=seen[2],
                psi_rate=seen[3],
                l_rate=seen[4],
                theta_rate=seen[5],
            )

    opening = replanner.open_loop()
    lead = replanner.servo_lag

    def open_reference(t: float) -> tuple[float, float, float, float]:
        return opening.reference(min(max(t, 0.0), duration))

    def open_command(t: float) -> tuple[float, float]:
        return opening.command(min(max(t, 0.0), duration))

    def no_tick(t: float, measured: Array) -> None:
        return None

    flights = [
        _flown(
            mujoco,
            base,
            found,
            problem,
            reference,
            command if lead > 0 else None,
            on_tick,
            step=step,
            steps=steps,
            every=every,
            omega=omega,
            lag=lag,
            body_rate=body_rate,
        )
        for reference, command, on_tick in (
            (open_reference, open_command, no_tick),
            (replanner.reference, replanner.command, tick),
        )
    ]
    (open_q, _), (q, refs) = flights
    target = np.asarray(problem.target, dtype=np.float64)
    t = np.linspace(0.0, duration, steps + 1)
    planned = simulate(problem, replanner.first_plan.params, samples=steps + 1).q
    return Flight(
        t=_frozen(t),
        q=_frozen(q),
        reference=_frozen(refs),
        open_loop_q=_frozen(open_q),
        planned=_frozen(planned),
        target=_frozen(target),
        landing_error=_frozen(q[-1] - target),
        open_loop_error=_frozen(open_q[-1] - target),
        tracking_error=_frozen(np.abs(q[:, :2] - refs[:, :2]).max(axis=0)),
        log=replanner.log,
        timestep=step,
        wall_time=time.perf_counter() - began,
    )
