//! Reading `hoprs.Robot`, `hoprs.Problem` and `hoprs.Swarm` objects into core settings. A wrong type raises
//! `TypeError` naming the field; ranges are checked by the core's `validate`.

use nalgebra::{Vector2, Vector3};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;

use crate::controls::BasisKind;
use crate::dynamics::limits::Limits;
use crate::dynamics::model::Robot;
use crate::dynamics::multibody::Links;
use crate::dynamics::ode::Accuracy;
use crate::optim::pso::SwarmConfig;
use crate::planning::problem::definition::Problem;

/// The default fixed RK4 steps when neither `rk4_steps` nor `rk4_tolerance` is given (at least one per knot
/// interval).
pub const DEFAULT_RK4_STEPS: usize = 200;

fn field<'py, T: FromPyObjectOwned<'py>>(
    object: &Bound<'py, PyAny>,
    owner: &str,
    name: &str,
    kind: &str,
) -> PyResult<T> {
    let value = object
        .getattr(name)
        .map_err(|_| PyTypeError::new_err(format!("{owner} has no field {name}")))?;
    value.extract::<T>().map_err(|_| {
        let got = value
            .get_type()
            .name()
            .map_or_else(|_| "?".to_owned(), |n| n.to_string());
        PyTypeError::new_err(format!("{owner}.{name} must be {kind}, got {got}"))
    })
}

fn vector3(object: &Bound<'_, PyAny>, owner: &str, name: &str) -> PyResult<Vector3<f64>> {
    let v: Vec<f64> = field(object, owner, name, "a sequence of 3 floats")?;
    if v.len() != 3 {
        return Err(PyValueError::new_err(format!(
            "{owner}.{name} must have length 3, got {}",
            v.len()
        )));
    }
    Ok(Vector3::new(v[0], v[1], v[2]))
}

fn pair(object: &Bound<'_, PyAny>, owner: &str, name: &str) -> PyResult<(f64, f64)> {
    field(object, owner, name, "a pair of floats")
}

/// A `hoprs.Robot` as a core [`Robot`] (unvalidated).
pub fn extract_robot(r: &Bound<'_, PyAny>) -> PyResult<Robot> {
    Ok(Robot {
        body_inertia: field(r, "Robot", "body_inertia", "a float")?,
        leg_mass: field(r, "Robot", "leg_mass", "a float")?,
        upper_leg: field(r, "Robot", "upper_leg", "a float")?,
        momentum: field(r, "Robot", "momentum", "a float")?,
        limits: extract_limits(
            &r.getattr("limits")
                .map_err(|_| PyTypeError::new_err("Robot.limits must be a hoprs.Limits"))?,
        )?,
        links: extract_links(r)?,
    })
}

/// The mass distribution of a `hoprs.Robot` as core [`Links`] (unvalidated); `body_mass=None` is the
/// infinitely heavy body.
fn extract_links(r: &Bound<'_, PyAny>) -> PyResult<Links> {
    let body_mass: Option<f64> = field(r, "Robot", "body_mass", "a float or None")?;
    let point = |name: &str| -> PyResult<[f64; 2]> { Ok(pair(r, "Robot", name)?.into()) };
    Ok(Links {
        body_mass: body_mass.unwrap_or(f64::INFINITY),
        hip: point("hip")?,
        thigh_mass: field(r, "Robot", "thigh_mass", "a float")?,
        thigh_inertia: field(r, "Robot", "thigh_inertia", "a float")?,
        thigh_com: point("thigh_com")?,
        foot_inertia: field(r, "Robot", "foot_inertia", "a float")?,
    })
}

/// A `hoprs.Limits` as core [`Limits`] (unvalidated).
fn extract_limits(l: &Bound<'_, PyAny>) -> PyResult<Limits> {
    let range = |name: &str| -> PyResult<Option<(f64, f64)>> {
        field(l, "Robot.limits", name, "a pair of floats or None")
    };
    Ok(Limits {
        leg: range("leg")?,
        hip: range("hip")?,
        speed: range("speed")?,
        acceleration: range("acceleration")?,
        command_lead: range("command_lead")?,
    })
}

/// A `hoprs.Problem` (with its `hoprs.Robot`) as a core [`Problem`] (unvalidated).
pub fn extract_problem(problem: &Bound<'_, PyAny>) -> PyResult<Problem> {
    let r = problem
        .getattr("robot")
        .map_err(|_| PyTypeError::new_err("problem must be a hoprs.Problem"))?;
    let robot = extract_robot(&r)?;
    let intervals: usize = field(problem, "Problem", "intervals", "a positive int")?;
    let steps: Option<usize> = field(problem, "Problem", "rk4_steps", "a positive int or None")?;
    let tolerance: Option<f64> = field(problem, "Problem", "rk4_tolerance", "a float or None")?;
    let kind: String = field(problem, "Problem", "basis", "a str")?;
    let basis = match kind.as_str() {
        "spline" => BasisKind::Spline,
        "fourier" => BasisKind::Fourier {
            harmonics: field(problem, "Problem", "harmonics", "a positive int")?,
        },
        other => {
            return Err(PyValueError::new_err(format!(
                "Problem.basis must be \"spline\" or \"fourier\", got {other:?}"
            )))
        }
    };
    let accuracy = match (steps, tolerance) {
        (Some(_), Some(_)) => {
            return Err(PyValueError::new_err(
                "Problem.rk4_steps and Problem.rk4_tolerance: give one or neither, not both",
            ))
        }
        (_, Some(tol)) => Accuracy::Tolerance(tol),
        (steps, None) => Accuracy::Steps(steps.unwrap_or(DEFAULT_RK4_STEPS.max(intervals))),
    };
    Ok(Problem {
        robot,
        duration: field(problem, "Problem", "duration", "a float")?,
        intervals,
        start: vector3(problem, "Problem", "start")?,
        start_controls: {
            let (u1, u2) = pair(problem, "Problem", "start_controls")?;
            Vector2::new(u1, u2)
        },
        target: vector3(problem, "Problem", "target")?,
        penalty: field(problem, "Problem", "penalty", "a float")?,
        accuracy,
        basis,
    })
}

/// A `hoprs.Swarm` as a core [`SwarmConfig`] for `dimension` free values (the same box in every dimension).
pub fn extract_swarm(swarm: &Bound<'_, PyAny>, dimension: usize) -> PyResult<SwarmConfig> {
    let (inertia_start, inertia_end) = pair(swarm, "Swarm", "inertia")?;
    let (lower, upper) = pair(swarm, "Swarm", "bounds")?;
    let max_velocity: f64 = field(swarm, "Swarm", "max_velocity", "a float")?;
    if !(lower.is_finite() && upper.is_finite() && lower < upper) {
        return Err(PyValueError::new_err(format!(
            "Swarm.bounds must be (low, high), finite with low < high, got ({lower}, {upper})"
        )));
    }
    if !(max_velocity.is_finite() && max_velocity > 0.0) {
        return Err(PyValueError::new_err(format!(
            "Swarm.max_velocity must be finite and > 0, got {max_velocity}"
        )));
    }
    Ok(SwarmConfig {
        particles: field(swarm, "Swarm", "particles", "a positive int")?,
        iterations: field(swarm, "Swarm", "iterations", "a positive int")?,
        c1: field(swarm, "Swarm", "c1", "a float")?,
        c2: field(swarm, "Swarm", "c2", "a float")?,
        inertia_start,
        inertia_end,
        lower: vec![lower; dimension],
        upper: vec![upper; dimension],
        max_velocity: vec![max_velocity; dimension],
    })
}
