"""A replan within its tick: the polish, the continuation and the search stop at the tick's deadline, a replan
that finds nothing keeps the plan in force and says why (never a refusal proved inside a tick), a tick over
its budget says so whatever it found, and ``Tick.iterations`` counts every SQP iteration of the tick."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np

import hoprs
from hoprs.mujoco import fly

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def mistaken(path: Path, duration: float) -> hoprs.Problem:
    truth = hoprs.Robot.from_mjcf(path)
    assert truth.body_mass is not None
    model = dataclasses.replace(truth, body_mass=1.1 * truth.body_mass, thigh_mass=1.1 * truth.thigh_mass)
    return hoprs.Problem(duration=duration, target=(-0.4, 0.15, 0.1), robot=model)


def test_a_tick_whose_deadline_has_passed_carries_its_polish_to_the_next() -> None:
    plan = hoprs.optimize(hoprs.Problem())
    rp = hoprs.Replanner(hoprs.Problem(), plan=plan, budget=1e-9)
    psi, leg, u1, u2 = rp.reference(1.0)
    tick = rp.step(1.0, psi=psi, l=leg, theta=0.05, psi_rate=u1, l_rate=u2, theta_rate=0.0)
    assert tick.status.startswith("kept: the replan reached its deadline after 0 SQP iterations (carried")
    assert "over the budget of 0.000 ms" in tick.status
    assert tick.iterations == 0 and rp.plan_start == 0.0


def test_a_flight_whose_target_is_out_of_reach_keeps_its_plan_tick_by_tick() -> None:
    # heavy_thigh.xml's 0.6 s hop with an untold takeoff rate of 0.5 rad/s: theta_f is out of reach within the
    # hip's range and the leg's stroke from the first tick on (hoprs.optimize refuses the first tick's
    # problem), so every replan stalls. Each tick stops at its deadline and keeps the plan in force.
    path = EXAMPLES / "heavy_thigh.xml"
    problem = mistaken(path, 0.6)
    rp = hoprs.Replanner(problem, rate=500.0, plan=hoprs.optimize(problem), servo_lag=0.008)
    flight = fly(path, rp, body_rate=0.5, servo_lag=0.01, noise=1e-4, seed=0)
    assert rp.budget == 1.0 / 500.0
    ran = [t for t in flight.log if t.replan_time > 0]
    assert ran and all(t.status.startswith("kept: ") for t in ran)
    assert not any("refused" in t.status or "out of reach" in t.status for t in flight.log)
    # Late exactly where the tick overran its budget, whatever it found.
    for t in ran:
        assert ("over the budget" in t.status) == (t.replan_time > rp.budget), t
    # The stalled ticks count the continuation's iterations beside the warm polish's.
    assert all(t.iterations > 0 for t in ran if "continuation" in t.status)
    # No plan was put in force: the closed loop flew the open loop's plan, and lands as it does.
    assert rp.plan_start == 0.0
    assert math.degrees(abs(flight.theta_error - flight.open_loop_theta_error)) < 0.05
    assert np.abs(flight.landing_error[:2]).max() < 2e-3
