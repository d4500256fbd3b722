"""What a hopper's stance does, as Raibert's hopper does it (M. H. Raibert, "Legged Robots That Balance", 1986),
in arithmetic only: the foot placement that the next touchdown asks for, the thrust that gives the hop its
height, and the hip torque that servos the body's angle while the foot is on the ground.

Angles are the planner's (SPEC, "The robot as built"): about +y, a positive angle turns +z towards +x, so a leg
that points down (-z at ``psi = 0``) and is turned by the leg angle ``phi = theta + psi`` has its foot at
``-sin(phi)`` times its length along x: a foot placed forward (+x) needs a negative leg angle.
"""

from __future__ import annotations

import math

__all__ = ["foot_placement", "hip_torque", "leg_angle", "thrust"]


def foot_placement(speed: float, stance_time: float, desired_speed: float, gain: float) -> float:
    """Raibert's foot placement: how far forward of the hip [m] the foot touches down, ``x_f = v T_s / 2 +
    k (v - v_d)``, for the forward speed ``speed`` [m/s] (the centre of mass's, constant in flight), the last
    stance's duration ``stance_time`` [s], the ``desired_speed`` and the ``gain`` ``k`` [s]. The first term is
    the neutral point, where the stance leaves the speed as it is (the stance sweeps the leg symmetrically);
    the second displaces the foot forward to slow down, backward to speed up."""
    return speed * stance_time / 2.0 + gain * (speed - desired_speed)


def leg_angle(placement: float, length: float) -> float:
    """The leg angle ``phi`` in the world (``theta + psi``) [rad] that puts the foot ``placement`` [m] forward
    of the hip with the hip-to-foot distance ``length`` [m]: ``phi = -asin(x_f / length)`` (a placement beyond
    the leg's reach is clipped to +-60 deg, where a hop falls anyway)."""
    ratio = max(-math.sin(math.pi / 3), min(math.sin(math.pi / 3), placement / length))
    return -math.asin(ratio)


def thrust(
    *,
    mass: float,
    gravity: float,
    stiffness: float,
    stroke: float,
    cos_leg: float,
    takeoff_speed: float,
) -> float:
    """The leg's thrust [N] (a constant force along the leg from the bottom of the stance to the spring's rest
    length) that sends the sprung ``mass`` [kg] off at ``takeoff_speed`` [m/s] along the leg: with the spring
    (``stiffness`` [N/m]) compressed by ``stroke`` [m] at the bottom, the extension's energy balance
    ``k s^2 / 2 + F s = M v^2 / 2 + M g s cos(phi)``. Losses (the foot's mass picked up at takeoff, damping)
    are left to the caller's correction from hop to hop. Never negative: a leg pushes."""
    if stroke <= 0.0:
        return 0.0
    needed = 0.5 * mass * takeoff_speed**2 + mass * gravity * stroke * cos_leg - 0.5 * stiffness * stroke**2
    return max(0.0, needed / stroke)


def hip_torque(
    *, theta: float, target: float, momentum: float, inertia: float, body_inertia: float, bandwidth: float
) -> float:
    """The hip's torque [N m] in stance (on ``psi``; the body feels its opposite): a PD servo of the body's
    angle ``theta`` to ``target`` [rad], critically damped at ``bandwidth`` [rad/s] for a body of
    ``body_inertia`` [kg m^2], whose damping acts on the whole robot's angular momentum about its centre of
    mass (``momentum`` [kg m^2/s] over its inertia ``inertia``, the rate the body would turn at with the
    joints still) rather than on the body's own rate, as Raibert's does. With the foot on the floor the hip
    torque turns the momentum as it turns the body, so the takeoff leaves with the body near its angle and
    little momentum: the leg's backward swing at takeoff, which a rate servo leaves in the momentum, is
    countered by a turn of the body the other way, and the flight's plan does not have to fight it."""
    return body_inertia * (bandwidth**2 * (theta - target) + 2.0 * bandwidth * momentum / inertia)
