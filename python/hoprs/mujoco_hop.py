"""A hopper that hops in MuJoCo: stance by Raibert's laws (:mod:`hoprs.stance`), and every flight planned by
hoprs from the measured takeoff to the touchdown pose the next stance asks for, replanned every tick.

The loop, per simulation step (``mj_step1``, the forces, ``mj_step2``):

- **Stance** (the foot on the floor): the leg's spring (the model's joint stiffness about its ``springref``)
  is compressed by the landing; from the bottom on, a motor along the leg adds the thrust
  :func:`hoprs.stance.thrust` until the spring is back at its rest length, sized from the bottom's compression
  for the takeoff speed asked for and corrected from hop to hop by the energy the last takeoff missed. The hip
  servos the body's angle (:func:`hoprs.stance.hip_torque`), damping the whole robot's angular momentum
  rather than the body's rate, so that the flight starts with little of it.
- **Takeoff** (the foot leaves): the flight's time from the centre of mass's measured height and vertical
  speed to the height at which the touchdown pose puts the foot on the floor (``T = 2 v / g``,
  :func:`hoprs.flight_time`, where the two heights agree); the touchdown pose: the leg angle ``phi_f`` for
  Raibert's foot placement (:func:`hoprs.stance.foot_placement`, from the measured forward speed and the last
  stance's duration), the leg at ``leg_length`` (the spring's rest length: no force jumps at touchdown) and
  the body at ``body_angle``, so ``psi_f = phi_f - theta_f``; the momentum from the measured rates by the
  planner's model, as :class:`hoprs.Replanner` estimates it. :func:`hoprs.optimize` plans the flight from
  the measured ``psi, l, theta``, with the measured joint rates as ``Problem.start_controls``, and
  a :class:`hoprs.Replanner` replans it every ``1 / rate`` s of flight from the measured state
  (``replan=False`` flies the first plan).
- **Flight**: the hip and the leg follow :meth:`hoprs.Replanner.reference` by computed torque: the two joint
  torques that give the reference's acceleration plus a critically damped PD on the error, solved through
  MuJoCo's mass matrix of the free-flying robot (``mj_solveM``), so the body moves only as the physics says.
  Past the plan's end, with the foot not yet down, the servo holds the touchdown pose.
- **Real servos** (``servo_lag``): the hip's and the leg's servos follow their position command through a
  first-order lag ``tau p' = c - p`` (as in :func:`hoprs.mujoco.fly`: the joints follow the lag's output by
  computed torque), and the replanner, told the lag as ``believed_lag``, leads them:
  :meth:`hoprs.Replanner.command` ``r + tau r'`` of the planned motion, each joint's lag fitted from the ticks.

Why the leg's range ends at the spring's rest length (``examples/hopper.xml``): the planner knows nothing of
the floor, and a plan that lengthens the leg beyond its touchdown length to turn the body puts the foot on the
floor before its time (measured: a 0.27 s flight at 0.5 m/s landed after 0.22 s with the leg 10 cm long).
With the stop there, every plan keeps the foot at or above its touchdown height relative to the hip.

Torques are applied as ``qfrc_applied`` on the hip's and the leg's degrees of freedom (ideal motors, no
saturation); contacts are the model's. The robot must have a planar root (slide x, slide z, hinge y), a hip
hinge and a springy leg slide (:mod:`hoprs.mjcf`), and only spheres of the leg's body may touch the floor.
"""

from __future__ import annotations

import copy
import dataclasses
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from . import _hoprs
from .config import Problem, Robot, two_joint_from_mjcf
from .hop import checked_nonnegative, checked_positive
from .mjcf import Joints, joints, load_model, mujoco_module
from .planning import optimize
from .replan import Replanner
from .stance import foot_placement, hip_torque, leg_angle, thrust

__all__ = ["Hop", "Hops", "hop"]

Array = npt.NDArray[np.float64]

#: A flight shorter than this [s] is the foot chattering on the floor as it leaves, not a flight.
_DEBOUNCE = 0.01
#: The run ends as fallen when the body turns beyond this [rad] or a stance lasts longer than this [s].
_FALLEN_ANGLE = 1.0
_LONGEST_STANCE = 1.0
#: The most the foot placement asks the forward speed to change in one stance [m/s]: Raibert's hopper speeds up
#: over a few hops; asked at once, a stance from rest to 1 m/s leaves the leg swinging back so fast that no
#: flight within the hip's range can bring the body back upright.
_SPEED_STEP = 0.3
#: The stance's body servo [rad/s] (:func:`hoprs.stance.hip_torque`).
_BODY_BANDWIDTH = 20.0
#: The drop the run starts with: the foot this high above the floor [m], the joints at rest.
_DROP = 0.05
#: The thrust starts at the bottom of a compression of at least this [m]: a shallower one is a bounce.
_STROKE = 0.01


@dataclass(frozen=True)
class Hop:
    """One hop's flight: ``number`` (1 for the first takeoff), the ``takeoff`` time [s, simulation], the
    ``flight_time`` [s] MuJoCo flew from takeoff to touchdown and the ``planned_time`` the plan took for it,
    the centre of mass's ``speed`` at takeoff ``(forward, vertical)`` [m/s], the ``target`` touchdown pose
    ``(psi, l, theta)`` the next stance asked for and the ``touchdown`` pose MuJoCo landed in, the ``replans``
    put in force of the ``ticks`` the replanner saw, and the ``stance_time`` [s] of the stance before the
    takeoff."""

    number: int
    takeoff: float
    flight_time: float
    planned_time: float
    speed: tuple[float, float]
    target: tuple[float, float, float]
    touchdown: tuple[float, float, float]
    replans: int
    ticks: int
    stance_time: float

    @property
    def body_angle_error(self) -> float:
        """``theta`` at touchdown minus its target [rad]."""
        return self.touchdown[2] - self.target[2]

    @property
    def leg_angle_error(self) -> float:
        """The leg's angle in the world, ``theta + psi``, at touchdown minus its target [rad]: the foot
        placement's error is about the leg's length times it."""
        return (self.touchdown[0] + self.touchdown[2]) - (self.target[0] + self.target[2])

    @property
    def leg_length_error(self) -> float:
        """``l`` at touchdown minus its target [m]."""
        return self.touchdown[1] - self.target[1]

    def row(self) -> str:
        """The hop as a row of :meth:`Hops.table`."""
        return (
            f"| {self.number} | {self.flight_time:.3f} | {self.planned_time:.3f} | {self.speed[0]:+.3f} | "
            f"{math.degrees(self.target[0] + self.target[2]):+.2f} | "
            f"{math.degrees(self.body_angle_error):+.3f} | {math.degrees(self.leg_angle_error):+.3f} | "
            f"{self.leg_length_error * 1e3:+.2f} | {self.replans} |"
        )


@dataclass(frozen=True)
class Hops:
    """A run of hops in MuJoCo: the ``hops`` flown (a :class:`Hop` each, in order), ``fell`` (why the run
    ended before its last hop, ``None`` where it did not), the ``desired_speed`` [m/s] and the
    ``takeoff_speed`` asked for, the servos' true ``servo_lag`` and the ``believed_lag`` the replanner led them
    by [s]; the trace at every ``sample`` s: the times ``t``, the body's position ``x``
    and height ``z`` [m] in the world, ``theta`` and the leg angle ``phi`` [rad], the leg's ``l`` [m] and
    ``contact`` (the foot on the floor); ``timestep`` the simulation's step [s] and ``wall_time`` the seconds
    of the run."""

    hops: tuple[Hop, ...]
    fell: str | None
    desired_speed: float
    takeoff_speed: float
    servo_lag: float
    believed_lag: float
    t: Array
    x: Array
    z: Array
    theta: Array
    phi: Array
    l: Array  # noqa: E741 (the paper's name of the leg's extension)
    contact: npt.NDArray[np.bool_]
    timestep: float
    wall_time: float

    @property
    def worst(self) -> tuple[float, float, float]:
        """The largest ``|error|`` over the hops of the body's angle [rad], the leg's angle [rad] and the
        leg's length [m] at touchdown."""
        if not self.hops:
            return (math.nan, math.nan, math.nan)
        return (
            max(abs(h.body_angle_error) for h in self.hops),
            max(abs(h.leg_angle_error) for h in self.hops),
            max(abs(h.leg_length_error) for h in self.hops),
        )

    def table(self) -> str:
        """The touchdown errors as a Markdown table, a row per hop: the flight's time as flown and as planned,
        the forward speed, the leg angle asked for, the errors of the body's and the leg's angles [deg] and of
        the leg's length [mm], and the replans put in force."""
        head = (
            "| hop | flight [s] | planned [s] | speed [m/s] | leg angle [deg] | theta error [deg] | "
            "leg angle error [deg] | l error [mm] | replans |\n| " + " | ".join(["---"] * 9) + " |"
        )
        return "\n".join([head, *(h.row() for h in self.hops)])

    def describe(self) -> str:
        """Two lines: how many hops, at what speed, how it ended; the worst touchdown errors."""
        body, leg, length = self.worst
        ending = "without falling" if self.fell is None else f"then fell: {self.fell}"
        speeds = [h.speed[0] for h in self.hops]
        mean = float(np.mean(speeds)) if speeds else math.nan
        return (
            f"{len(self.hops)} hops at {mean:+.3f} m/s (asked {self.desired_speed:+.3f}), {ending}\n"
            f"worst touchdown error: theta {math.degrees(body):.3f} deg, leg angle {math.degrees(leg):.3f} deg, "
            f"l {length * 1e3:.2f} mm"
        )


def _frozen(values: list[float] | list[bool], dtype: Any = np.float64) -> Any:
    out = np.array(values, dtype=dtype)
    out.setflags(write=False)
    return out


@dataclass(frozen=True)
class _Parts:
    """Where the hopper lives in the model: its joints, the root's slides and hinge, the foot's geoms."""

    found: Joints
    feet: tuple[int, ...]
    leg_body: int
    rest: float
    stiffness: float


def _parts(mujoco: Any, model: Any, found: Joints) -> _Parts:
    if found.root != "planar":
        raise ValueError("model: hop needs a planar root (slide x, slide z, hinge y), found a free joint")
    slides = [int(model.dof_jntid[dof]) for dof in found.root_dof[:2]]
    if not (model.jnt_axis[slides[0]] @ (1, 0, 0) > 1 - 1e-9 and model.jnt_axis[slides[1]] @ (0, 0, 1) > 1 - 1e-9):
        raise ValueError("model: hop needs the planar root's slides along +x, then +z")
    stiffness = float(model.jnt_stiffness[found.leg])
    if stiffness <= 0.0:
        raise ValueError("model: the leg's slide has no stiffness; hop needs a springy leg (stiffness, springref)")
    leg_body = int(model.jnt_bodyid[found.leg])
    feet = tuple(
        g
        for g in range(model.ngeom)
        if int(model.geom_bodyid[g]) == leg_body and (model.geom_contype[g] or model.geom_conaffinity[g])
    )
    if not feet or any(int(model.geom_type[g]) != int(mujoco.mjtGeom.mjGEOM_SPHERE) for g in feet):
        raise ValueError("model: hop needs the leg's colliding geoms to be spheres (the foot)")
    rest = float(model.qpos_spring[found.leg_qpos]) - found.leg_zero
    return _Parts(found=found, feet=feet, leg_body=leg_body, rest=rest, stiffness=stiffness)


def _state(data: Any, found: Joints) -> Array:
    """``psi, l, theta`` and their rates."""
    qpos, qvel = data.qpos, data.qvel
    pitch = found.root_qpos[2]
    return np.array(
        [
            found.hip_sign * (qpos[found.hip_qpos] - found.hip_zero),
            qpos[found.leg_qpos] - found.leg_zero,
            found.pitch_sign * qpos[pitch],
            found.hip_sign * qvel[found.hip_dof],
            qvel[found.leg_dof],
            found.pitch_sign * qvel[found.root_dof[2]],
        ]
    )


def _touching(model: Any, data: Any, parts: _Parts) -> bool:
    for i in range(data.ncon):
        contact = data.contact[i]
        if contact.geom1 in parts.feet or contact.geom2 in parts.feet:
            return True
    return False


def _lowest(model: Any, data: Any, parts: _Parts) -> float:
    """The height of the foot's lowest point [m]."""
    return min(float(data.geom_xpos[g][2] - model.geom_size[g][0]) for g in parts.feet)


def _height_at(mujoco: Any, model: Any, parts: _Parts, pose: tuple[float, float, float]) -> float:
    """How far the centre of mass is above the foot's lowest point [m] with the robot in ``pose``."""
    found = parts.found
    data = mujoco.MjData(model)
    data.qpos[:] = model.qpos0
    data.qpos[found.hip_qpos] = found.hip_zero + found.hip_sign * pose[0]
    data.qpos[found.leg_qpos] = found.leg_zero + pose[1]
    data.qpos[found.root_qpos[2]] = found.pitch_sign * pose[2]
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    return float(data.subtree_com[found.root_body][2]) - _lowest(model, data, parts)


class _Servo:
    """Computed torque for the two joints of a free-flying robot: the torques that give the joints the
    acceleration asked for, through the mass matrix factored by ``mj_step1``."""

    def __init__(self, mujoco: Any, model: Any, found: Joints, bandwidth: float) -> None:
        self.mujoco, self.model, self.found = mujoco, model, found
        self.dofs = [found.hip_dof, found.leg_dof]
        self.signs = np.array([found.hip_sign, 1.0])
        self.kp, self.kv = bandwidth**2, 2.0 * bandwidth
        self.rows = np.zeros((3, model.nv))
        self.rows[1, found.hip_dof] = 1.0
        self.rows[2, found.leg_dof] = 1.0
        self.solved = np.zeros((3, model.nv))

    def torques(self, data: Any, state: Array, reference: Array, acceleration: Array) -> Array:
        """The hip's and the leg's generalised forces that track ``reference`` = ``(psi, l, u1, u2)``."""
        wanted = acceleration + self.kv * (reference[2:] - state[3:5]) + self.kp * (reference[:2] - state[:2])
        self.rows[0] = data.qfrc_passive - data.qfrc_bias
        self.mujoco.mj_solveM(self.model, data, self.solved, self.rows)
        free = self.solved[0, self.dofs]
        gain = self.solved[1:, self.dofs]
        return np.asarray(np.linalg.solve(gain, self.signs * wanted - free), dtype=np.float64)


def _inward(
    rates: Array, start: tuple[float, float, float], hip: tuple[float, float], leg: tuple[float, float]
) -> tuple[float, float]:
    """The joints' rates as a plan may start from them: a joint on a limit cannot move on out of it."""
    out = []
    for rate, value, (low, high) in zip(rates, start[:2], (hip, leg), strict=False):
        if (value <= low and rate < 0.0) or (value >= high and rate > 0.0):
            rate = 0.0
        out.append(float(rate))
    return (out[0], out[1])


def _checked_real(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise TypeError(f"{name} must be a float, got {type(value).__name__}")
    if not math.isfinite(value):
        raise ValueError(f"{name} must be finite, got {value}")
    return float(value)


@dataclass(frozen=True)
class _Asked:
    """What a run asks for: the forward speed, the takeoff's vertical speed, Raibert's gain, the touchdown's
    body angle and leg length, the replanner's rate and whether it replans, the flight servo's bandwidth, the
    servos' true first-order lag and the lag the replanner believes."""

    speed: float
    vertical: float
    gain: float
    theta: float
    length: float
    rate: float
    replan: bool
    bandwidth: float
    lag: float
    believed: float


class _Run:
    """The state of a run between steps: the phase, the stance's thrust and the flight's plan."""

    def __init__(self, mujoco: Any, model: Any, parts: _Parts, robot: Robot, asked: _Asked) -> None:
        self.mujoco, self.model, self.parts, self.robot, self.asked = mujoco, model, parts, robot, asked
        self.found = parts.found
        self.gravity = -float(model.opt.gravity[2])
        self.sprung = float(sum(model.body_mass)) - float(model.body_mass[parts.leg_body])
        self.reach = robot.upper_leg + asked.length
        self.hip_range = robot.limits.hip or (-math.inf, math.inf)
        self.leg_range = robot.limits.leg or (-math.inf, math.inf)
        self.servo = _Servo(mujoco, model, self.found, asked.bandwidth)
        self.phase, self.since = "drop", 0.0
        self.floor = 0.0
        self.stance_time = 0.0
        self.correction, self.push, self.stroke, self.extending = 0.0, 0.0, 0.0, False
        self.replanner: Replanner | None = None
        self.takeoff, self.duration, self.next_tick = 0.0, 0.0, 0.0
        self.speed: tuple[float, float] = (0.0, 0.0)
        self.target: tuple[float, float, float] = (0.0, asked.length, asked.theta)
        # The servos' lag's output: where the lagging hip and leg are led to (from each takeoff's joints).
        self.lagged = np.zeros(2)
        self.keep = math.exp(-float(model.opt.timestep) / asked.lag) if asked.lag > 0 else 0.0

    def clamped(self, psi: float, leg: float) -> tuple[float, float]:
        """``psi``, ``l`` moved onto the joints' ranges (a joint limit is soft: it gives by a little)."""
        return (
            min(max(psi, self.hip_range[0]), self.hip_range[1]),
            min(max(leg, self.leg_range[0]), self.leg_range[1]),
        )

    def momentum(self, s: Array) -> float:
        """The angular momentum about the centre of mass [kg m^2/s] from the measured ``psi, l`` and rates, by
        the planner's model (``L = J theta' + a psi' + b l'``, as :class:`hoprs.Replanner` estimates it)."""
        j, a, b = _hoprs.momentum_coefficients(self.robot, *self.clamped(float(s[0]), float(s[1])))
        return float(j * s[5] + a * s[3] + b * s[4])

    def touchdown(self, data: Any, now: float, s: Array, number: int) -> Hop | None:
        """The foot has landed: the hop flown (``None`` after the drop), and the stance begins."""
        done = None
        if self.phase == "drop":
            self.floor = _lowest(self.model, data, self.parts)
        else:
            assert self.replanner is not None
            log = self.replanner.log
            done = Hop(
                number=number,
                takeoff=self.takeoff,
                flight_time=now - self.takeoff,
                planned_time=self.duration,
                speed=self.speed,
                target=self.target,
                touchdown=(float(s[0]), float(s[1]), float(s[2])),
                replans=sum(1 for tick in log if tick.replanned),
                ticks=len(log),
                stance_time=self.stance_time,
            )
        self.phase, self.since, self.extending, self.push = "stance", now, False, 0.0
        return done

    def lift(self, data: Any, now: float, s: Array) -> str | None:
        """The foot has left: the flight's time, the touchdown pose and the first plan; why there is no flight
        where there is none."""
        mujoco, found, asked = self.mujoco, self.found, self.asked
        self.stance_time = now - self.since
        mujoco.mj_subtreeVel(self.model, data)
        velocity = np.array(data.subtree_linvel[found.root_body], dtype=np.float64)
        height = float(data.subtree_com[found.root_body][2])
        if self.push > 0.0:
            # Half the energy the takeoff missed, spread over the stroke: the losses change little from hop to hop.
            self.correction += 0.25 * self.sprung * (asked.vertical**2 - velocity[2] ** 2) / self.stroke
        forward = float(velocity[0])
        wanted = forward + min(max(asked.speed - forward, -_SPEED_STEP), _SPEED_STEP)
        phi_f = leg_angle(foot_placement(forward, self.stance_time, wanted, asked.gain), self.reach)
        psi_f, _ = self.clamped(phi_f - asked.theta, asked.length)
        target = (psi_f, asked.length, asked.theta)
        fall = height - self.floor - _height_at(mujoco, self.model, self.parts, target)
        reach = velocity[2] ** 2 + 2.0 * self.gravity * fall
        if velocity[2] <= 0.0 or reach <= 0.0:
            return f"the takeoff at t = {now:.3f} s has no flight (vertical speed {velocity[2]:+.3f} m/s)"
        duration = (velocity[2] + math.sqrt(reach)) / self.gravity
        momentum = self.momentum(s)
        psi, leg = self.clamped(float(s[0]), float(s[1]))
        start = (psi, leg, float(s[2]))
        problem = Problem(
            robot=dataclasses.replace(self.robot, momentum=momentum),
            duration=duration,
            start=start,
            target=target,
            start_controls=_inward(s[3:5], start, self.hip_range, self.leg_range),
        )
        self.replanner = Replanner(problem, asked.rate, plan=optimize(problem), budget=None, servo_lag=asked.believed)
        self.lagged = np.array(start[:2], dtype=np.float64)
        self.takeoff, self.duration, self.next_tick = now, duration, 1.0 / asked.rate
        self.speed = (forward, float(velocity[2]))
        self.target = target
        self.phase, self.since = "flight", now
        return None

    def forces(self, data: Any, now: float, s: Array, step: float) -> Array:
        """The hip's and the leg's generalised forces for this step."""
        if self.phase == "drop":
            hold = np.array([0.0, self.asked.length, 0.0, 0.0])
            return self.servo.torques(data, s, hold, np.zeros(2))
        if self.phase == "flight":
            return self.flight_forces(data, now, s, step)
        return self.stance_forces(data, s)

    def flight_forces(self, data: Any, now: float, s: Array, step: float) -> Array:
        replanner = self.replanner
        assert replanner is not None
        t = now - self.takeoff
        end = replanner.end
        if self.asked.replan and self.next_tick <= t < end:
            replanner.step(t, psi=s[0], l=s[1], theta=s[2], psi_rate=s[3], l_rate=s[4], theta_rate=s[5])
            self.next_tick += 1.0 / self.asked.rate
        if self.asked.lag > 0 or self.asked.believed > 0:
            return self.servo.torques(data, s, *self.commanded(t, step))
        if t >= end:  # the plan is over and the foot not yet down: hold the touchdown pose
            reference = np.array([*replanner.reference(end)[:2], 0.0, 0.0])
            return self.servo.torques(data, s, reference, np.zeros(2))
        reference = np.array(replanner.reference(t))
        before, after = max(t - 0.5 * step, 0.0), min(t + 0.5 * step, end)
        accel = (np.array(replanner.reference(after)[2:]) - np.array(replanner.reference(before)[2:])) / (
            after - before
        )
        return self.servo.torques(data, s, reference, accel)

    def commanded(self, t: float, step: float) -> tuple[Array, Array]:
        """What the joints follow at flight time ``t`` behind real servos: the first-order lag's output of
        :meth:`hoprs.Replanner.command` over this step, exact for a command held on it, with its rate
        ``(c - p) / tau`` and acceleration ``(c' - p') / tau`` (past the plan's end, the command holds the
        touchdown pose); without a true lag, the command itself and its slope."""
        replanner = self.replanner
        assert replanner is not None
        end = replanner.end

        def command(at: float) -> Array:
            return np.array(replanner.command(min(max(at, 0.0), end)), dtype=np.float64)

        target = command(t + 0.5 * step)
        slope = (command(t + step) - command(t)) / step
        if self.asked.lag == 0:
            return np.array([*target, *slope]), np.zeros(2)
        self.lagged = target + self.keep * (self.lagged - target)
        rate = (target - self.lagged) / self.asked.lag
        return np.array([*self.lagged, *rate]), (slope - rate) / self.asked.lag

    def stance_forces(self, data: Any, s: Array) -> Array:
        found, parts = self.found, self.parts
        stroke = parts.rest - s[1]
        if not self.extending and s[4] > 0.0 and stroke > _STROKE:
            self.extending, self.stroke = True, stroke
            self.push = thrust(
                mass=self.sprung,
                gravity=self.gravity,
                stiffness=parts.stiffness,
                stroke=stroke,
                cos_leg=math.cos(s[0] + s[2]),
                takeoff_speed=self.asked.vertical,
            )
            self.push = max(0.0, self.push + self.correction)
        leg_force = self.push if self.extending and s[1] < parts.rest else 0.0
        torque = hip_torque(
            theta=float(s[2]),
            target=self.asked.theta,
            momentum=self.momentum(s),
            inertia=_hoprs.momentum_coefficients(self.robot, *self.clamped(float(s[0]), float(s[1])))[0],
            body_inertia=self.robot.body_inertia,
            bandwidth=_BODY_BANDWIDTH,
        )
        return np.array([found.hip_sign * torque, leg_force])


def hop(
    model: Any,
    *,
    hops: int = 20,
    speed: float = 0.0,
    push: float = 0.0,
    takeoff_speed: float = 1.6,
    rate: float = 200.0,
    replan: bool = True,
    gain: float = 0.1,
    body_angle: float = 0.0,
    leg_length: float | None = None,
    bandwidth: float = 200.0,
    mass_error: float = 0.0,
    servo_lag: float = 0.0,
    believed_lag: float | None = None,
    hip: str | None = None,
    leg: str | None = None,
    sample: float = 0.005,
) -> Hops:
    """Hops the MJCF hopper ``model`` (a path, MJCF text or a ``mujoco.MjModel``; ``hip`` and ``leg`` name its
    joints as in :meth:`hoprs.Robot.from_mjcf`) ``hops`` times, from a 5 cm drop onto its foot with the
    forward speed ``push`` [m/s].

    ``speed`` is the forward speed [m/s] the stance's foot placement asks for (``gain`` its ``k`` [s]; at most
    0.3 m/s more or less than the last flight's per hop), ``takeoff_speed`` the vertical speed [m/s] the thrust
    aims at, ``body_angle`` [rad] the body's angle the hip servos in stance and each flight plans for at
    touchdown, ``leg_length`` [m] the touchdown's ``l`` (default: the spring's rest length). ``rate`` is the
    replanner's ticks per second of flight (``replan=False``: each flight's first plan is flown as it is),
    ``bandwidth`` the flight servo's [rad/s], ``sample`` the trace's interval [s]. ``mass_error`` makes the
    planner's model (:meth:`hoprs.Robot.from_mjcf` of ``model``) that much heavier in the body and the thigh
    (``0.1``: 10%), for the replanner to correct. ``servo_lag`` [s] is the true first-order lag of the hip's and
    the leg's servos in flight (0: ideal motors), ``believed_lag`` the lag the replanner is told and leads
    them by (:meth:`hoprs.Replanner.command`; default ``servo_lag``), then fits. The run stops early, saying
    why in ``Hops.fell``, when the body turns beyond 1 rad, a stance lasts a second or a takeoff has no
    flight; a flight that no plan can reach raises :class:`hoprs.InfeasibleError`. A bad value raises
    ``ValueError`` (``TypeError`` for a wrong type) naming it."""
    began = time.perf_counter()
    if isinstance(hops, bool) or not isinstance(hops, int):
        raise TypeError(f"hops must be an int, got {type(hops).__name__}")
    if not 1 <= hops <= 10_000:
        raise ValueError(f"hops must be in [1, 10000], got {hops}")
    if not isinstance(replan, bool):
        raise TypeError(f"replan must be a bool, got {type(replan).__name__}")
    every = checked_positive("sample", sample)
    initial = _checked_real("push", push)
    mujoco = mujoco_module()
    own = copy.copy(load_model(model))
    found = joints(own, hip=hip, leg=leg)
    parts = _parts(mujoco, own, found)
    truth = two_joint_from_mjcf(own, hip=hip, leg=leg)
    error = _checked_real("mass_error", mass_error)
    if not -0.5 <= error <= 0.5:
        raise ValueError(f"mass_error must be in [-0.5, 0.5], got {error}")
    assert truth.body_mass is not None
    robot = dataclasses.replace(
        truth, body_mass=(1 + error) * truth.body_mass, thigh_mass=(1 + error) * truth.thigh_mass
    )
    length = parts.rest if leg_length is None else _checked_real("leg_length", leg_length)
    low, high = robot.limits.leg or (-math.inf, math.inf)
    if not low <= length <= high:
        raise ValueError(f"leg_length must be within the leg's range [{low}, {high}] m, got {length}")
    lag = checked_nonnegative("servo_lag", servo_lag)
    believed = lag if believed_lag is None else checked_nonnegative("believed_lag", believed_lag)
    asked = _Asked(
        speed=_checked_real("speed", speed),
        vertical=checked_positive("takeoff_speed", takeoff_speed),
        gain=_checked_real("gain", gain),
        theta=_checked_real("body_angle", body_angle),
        length=length,
        rate=checked_positive("rate", rate),
        replan=replan,
        bandwidth=checked_positive("bandwidth", bandwidth),
        lag=lag,
        believed=believed,
    )
    if own.opt.gravity[2] >= 0.0:
        raise ValueError(f"model: gravity must pull down (-z) to hop, got {tuple(own.opt.gravity)}")

    data = mujoco.MjData(own)
    data.qpos[:] = own.qpos0
    data.qpos[found.leg_qpos] = found.leg_zero + length
    data.qpos[found.root_qpos[2]] = found.pitch_sign * asked.theta
    mujoco.mj_kinematics(own, data)
    data.qpos[found.root_qpos[1]] += _DROP - _lowest(own, data, parts)
    data.qvel[found.root_dof[0]] = initial
    mujoco.mj_forward(own, data)
    run = _Run(mujoco, own, parts, robot, asked)
    flown: list[Hop] = []
    trace: dict[str, list[Any]] = {name: [] for name in ("t", "x", "z", "theta", "phi", "l", "contact")}
    fell: str | None = None
    step = float(own.opt.timestep)
    next_sample = 0.0
    while True:
        mujoco.mj_step1(own, data)
        now = float(data.time)
        s = _state(data, found)
        touching = _touching(own, data, parts)
        if abs(s[2]) > _FALLEN_ANGLE:
            fell = f"the body turned to {math.degrees(s[2]):+.1f} deg at t = {now:.3f} s"
            break
        if run.phase in ("drop", "flight") and touching and now - run.since > _DEBOUNCE:
            done = run.touchdown(data, now, s, len(flown) + 1)
            if done is not None:
                flown.append(done)
                if len(flown) == hops:
                    break
        elif run.phase == "stance" and not touching and run.extending:
            fell = run.lift(data, now, s)
            if fell is not None:
                break
        elif run.phase == "stance" and now - run.since > _LONGEST_STANCE:
            fell = f"the stance from t = {run.since:.3f} s did not take off"
            break
        forces = run.forces(data, now, s, step)
        data.qfrc_applied[found.hip_dof] = forces[0]
        data.qfrc_applied[found.leg_dof] = forces[1]
        if now >= next_sample:
            next_sample += every
            for name, value in zip(
                trace,
                (now, data.xpos[found.root_body][0], data.xpos[found.root_body][2], s[2], s[0] + s[2], s[1]),
                strict=False,
            ):
                trace[name].append(float(value))
            trace["contact"].append(touching)
        mujoco.mj_step2(own, data)

    return Hops(
        hops=tuple(flown),
        fell=fell,
        desired_speed=asked.speed,
        takeoff_speed=asked.vertical,
        servo_lag=asked.lag,
        believed_lag=asked.believed,
        t=_frozen(trace["t"]),
        x=_frozen(trace["x"]),
        z=_frozen(trace["z"]),
        theta=_frozen(trace["theta"]),
        phi=_frozen(trace["phi"]),
        l=_frozen(trace["l"]),
        contact=_frozen(trace["contact"], dtype=np.bool_),
        timestep=step,
        wall_time=time.perf_counter() - began,
    )
