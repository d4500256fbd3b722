//! The closed loop's core across the binding: `hoprs.Replanner` keeps one `ReplanCore` and calls `step` once
//! per tick, so that a tick builds no `Problem` or `Result` in Python.

use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use crate::closed_loop::replanner::{Replanner, Settings, Status, Tick, REPLAN_POLISH};
use crate::planning::solvers::polish::PolishSettings;

use crate::planning::problem::objective::Planner;
use crate::planning::run::options::{search_dimension, RunOptions};

use super::convert::{extract_problem, extract_swarm};
use super::errors::guard;

/// The replanner of one flight (see `hoprs.Replanner`, which checks every setting first).
#[pyclass(module = "hoprs._hoprs")]
pub struct ReplanCore {
    inner: Replanner,
}

#[pymethods]
impl ReplanCore {
    #[new]
    // pyo3 hands extracted arguments over by value; the keywords are independent settings, not a state.
    #[allow(
        clippy::needless_pass_by_value,
        clippy::too_many_arguments,
        clippy::fn_params_excessive_bools
    )]
    #[pyo3(signature = (
        problem, params, *, hold, tolerance, from_reference, rk4_steps, servo_lag, fit_lag, budget, iterations,
        swarm
    ))]
    fn new(
        problem: &Bound<'_, PyAny>,
        params: PyReadonlyArray1<'_, f64>,
        hold: f64,
        tolerance: f64,
        from_reference: bool,
        rk4_steps: usize,
        servo_lag: f64,
        fit_lag: bool,
        budget: Option<f64>,
        iterations: usize,
        swarm: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        guard(|| {
            let problem = extract_problem(problem)?;
            problem.validate()?;
            let search = match swarm {
                Some(swarm) => {
                    let dimension =
                        search_dimension(&Planner::new(problem.clone())?, &RunOptions::default());
                    let swarm = extract_swarm(swarm, dimension)?;
                    swarm.validate(dimension)?;
                    Some(swarm)
                }
                None => None,
            };
            let settings = Settings {
                hold,
                tolerance,
                from_reference,
                rk4_steps,
                servo_lag,
                fit_lag,
                budget,
                polish: PolishSettings {
                    max_iterations: iterations,
                    ..REPLAN_POLISH
                },
                search,
            };
            let params = params.as_slice()?.to_vec();
            Ok(Self {
                inner: Replanner::new(problem, params, settings)?,
            })
        })
    }

    /// `(psi, l, u1, u2)` of the plan in force at flight time `t`.
    fn reference(&self, t: f64) -> (f64, f64, f64, f64) {
        let [psi, l, u1, u2] = self.inner.reference(t);
        (psi, l, u1, u2)
    }

    /// The servos' position command `(psi, l)` at flight time `t`.
    fn command(&self, t: f64) -> (f64, f64) {
        let [psi, l] = self.inner.command(t);
        (psi, l)
    }

    /// The lags (s) the commands lead the hip's and the leg's servos by.
    fn servo_lags(&self) -> (f64, f64) {
        let [hip, leg] = self.inner.servo_lags();
        (hip, leg)
    }

    /// One tick; returns `(kind, why, momentum, energy_left, replan_time, iterations)` with `kind` one of
    /// `"replanned"`, `"held"`, `"kept"`, `"refused"`. The GIL is released while the core plans.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        py: Python<'_>,
        t: f64,
        psi: f64,
        l: f64,
        theta: f64,
        psi_rate: f64,
        l_rate: f64,
        theta_rate: f64,
    ) -> PyResult<(&'static str, String, f64, f64, f64, usize)> {
        let inner = &mut self.inner;
        guard(|| {
            let tick =
                py.detach(|| inner.step(t, [psi, l, theta, psi_rate, l_rate, theta_rate]))?;
            Ok(ticked(tick))
        })
    }

    /// The servos' command leads `(tau_1, tau_2)` (s) plan `index` (negative from the last) held its
    /// commands within the joints' ranges by, `None` where none: its `Robot.limits.command_lead`.
    fn command_lead(&self, index: isize) -> PyResult<Option<(f64, f64)>> {
        nth_plan(self.inner.segments(), index).map(|s| s.problem.robot.limits.command_lead)
    }

    /// How many plans have been put in force, the first included.
    fn __len__(&self) -> usize {
        self.inner.segments().len()
    }

    /// Plan `index` in force (negative from the last): `(start time, params, start, start_controls,
    /// momentum, duration)`, enough to rebuild its `hoprs.Result`.
    #[allow(clippy::type_complexity)]
    fn segment<'py>(
        &self,
        py: Python<'py>,
        index: isize,
    ) -> PyResult<(
        f64,
        Bound<'py, PyArray1<f64>>,
        (f64, f64, f64),
        (f64, f64),
        f64,
        f64,
    )> {
        let s = nth_plan(self.inner.segments(), index)?;
        let p = &s.problem;
        Ok((
            s.motion.start,
            s.params.clone().into_pyarray(py),
            (p.start.x, p.start.y, p.start.z),
            (p.start_controls.x, p.start_controls.y),
            p.robot.momentum,
            p.duration,
        ))
    }
}

/// What Python's `Tick` is built from: `(kind, why, momentum, energy_left, replan_time, iterations)`, `kind`
/// one of `"replanned"`, `"held"`, `"kept"`, `"refused"`.
pub(super) fn ticked(tick: Tick) -> (&'static str, String, f64, f64, f64, usize) {
    let (kind, why) = match tick.status {
        Status::Replanned => ("replanned", String::new()),
        Status::Held => ("held", String::new()),
        Status::Kept(why) => ("kept", why),
        Status::Refused(why) => ("refused", why),
    };
    (
        kind,
        why,
        tick.momentum,
        tick.energy_left,
        tick.replan_time,
        tick.iterations,
    )
}

/// Plan `index` of `segments` (negative from the last), or `IndexError`.
pub(crate) fn nth_plan<T>(segments: &[T], index: isize) -> PyResult<&T> {
    let n = segments.len().cast_signed();
    let at = if index < 0 { n + index } else { index };
    usize::try_from(at)
        .ok()
        .and_then(|i| segments.get(i))
        .ok_or_else(|| {
            pyo3::exceptions::PyIndexError::new_err(format!(
                "segment index {index} out of range for {n} plans"
            ))
        })
}
