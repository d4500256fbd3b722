//! The Python binding `hoprs._hoprs`: extract and copy the settings, release the GIL, run the core, convert
//! the result to numpy arrays. Nothing here computes; see `python/hoprs/` for the public face.

mod batch;
mod convert;
mod errors;
mod replan;
mod tree;
mod tree_replan;
mod watch;

use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::dynamics::simd;
use crate::planning::problem::objective::Planner;
use crate::planning::problem::trajectory::Trajectory;
use crate::planning::run::optimize::{optimize_timed, warm_start};
use crate::planning::run::options::{self, search_dimension, RunOptions};
use crate::planning::run::plan::{Phases, Plan};
use crate::planning::solvers::polish::PolishSettings;
use crate::planning::solvers::search::Method;
use convert::{extract_problem, extract_swarm};
use errors::guard;
use watch::Watch;

/// Validates a `hoprs.Robot`; raises `ValueError` naming the field.
#[pyfunction]
fn check_robot(robot: &Bound<'_, PyAny>) -> PyResult<()> {
    guard(|| {
        let r = convert::extract_robot(robot)?;
        r.validate()?;
        Ok(r.limits.validate()?)
    })
}

/// `(J, a, b)` of the robot's angular momentum `L = J theta' + a u1 + b u2` at `(psi, l)`.
#[pyfunction]
fn momentum_coefficients(robot: &Bound<'_, PyAny>, psi: f64, l: f64) -> PyResult<(f64, f64, f64)> {
    guard(|| {
        let r = convert::extract_robot(robot)?;
        r.validate()?;
        Ok(r.rate_model().coefficients(psi, l))
    })
}

/// Validates a `hoprs.Problem` (with its robot); raises `ValueError` naming the field.
#[pyfunction]
fn check_problem(problem: &Bound<'_, PyAny>) -> PyResult<()> {
    guard(|| Ok(extract_problem(problem)?.validate()?))
}

/// Validates a `hoprs.Swarm` for a decision vector of length `dimension`.
#[pyfunction]
fn check_swarm(swarm: &Bound<'_, PyAny>, dimension: usize) -> PyResult<()> {
    guard(|| Ok(extract_swarm(swarm, dimension)?.validate(dimension)?))
}

/// Runs the swarm on `problem` and returns the raw result as a dict of numpy arrays and numbers.
// The keywords of Python's `optimize`, one to one: their flags are independent switches, not a state.
#[allow(clippy::fn_params_excessive_bools)]
#[pyfunction]
#[pyo3(signature = (
    problem, swarm, *, seed, method="pso", polish=true, starts=4, subspace=true, search_steps=None,
    parallel=true, callback=None, callback_every=10, samples=201, initial=None, fallback=true
))]
fn optimize<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    swarm: &Bound<'py, PyAny>,
    seed: u64,
    method: &str,
    polish: bool,
    starts: usize,
    subspace: bool,
    search_steps: Option<usize>,
    parallel: bool,
    callback: Option<Bound<'py, PyAny>>,
    callback_every: usize,
    samples: usize,
    initial: Option<PyReadonlyArray1<'py, f64>>,
    fallback: bool,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let initial = initial.map(|a| contiguous(&a)).transpose()?;
        let (problem, planner, options, swarm) = prepare(
            problem,
            swarm,
            run_options(
                seed,
                method,
                polish,
                starts,
                subspace,
                search_steps,
                parallel,
            )?,
        )?;
        let callback = callback.map(Bound::unbind);
        let mut watch = Watch::new(callback, callback_every.max(1));
        let outcome = py.detach(|| {
            // A warm start polishes `initial`; where that does not converge, the search runs as without one.
            let warm = match (&initial, options.polish) {
                (Some(start), Some(settings)) => warm_start(&problem, start, &settings)?,
                _ => None,
            };
            let warmed = warm.is_some();
            let (plan, phases) = match warm {
                Some(plan) => (plan, Phases::default()),
                // Without the fallback (a motion library's cells) a warm start that fails is no plan.
                None if initial.is_some() && !fallback => return Ok(None),
                None => optimize_timed(&problem, &swarm, options, |p| {
                    watch.observe(p.iteration, p.best_cost)
                })?,
            };
            let trajectory = planner.trajectory(&plan.params, samples)?;
            Ok::<_, crate::HoprsError>(Some((plan, phases, trajectory, warmed)))
        });
        watch.finish(py)?;
        let Some((plan, phases, trajectory, warmed)) = outcome? else {
            let out = PyDict::new(py);
            out.set_item("warm_start", "not converged")?;
            return Ok(out);
        };
        plan_dict(
            py,
            &planner,
            plan,
            phases,
            trajectory,
            initial.is_some().then_some(warmed),
        )
    })
}

/// The result of a run as a dict: the sampled motion, the plan's figures, where its time went and, where
/// the run had a warm start, whether its polish converged (`warmed`).
fn plan_dict<'py>(
    py: Python<'py>,
    planner: &Planner,
    plan: Plan,
    phases: Phases,
    trajectory: Trajectory,
    warmed: Option<bool>,
) -> PyResult<Bound<'py, PyDict>> {
    let out = trajectory_dict(py, planner, &plan.params, trajectory)?;
    out.set_item("cost", plan.cost)?;
    out.set_item("energy", plan.energy)?;
    out.set_item(
        "final_state",
        plan.final_state.as_slice().to_vec().into_pyarray(py),
    )?;
    out.set_item("history", plan.history.into_pyarray(py))?;
    out.set_item("evaluations", plan.evaluations)?;
    out.set_item("stopped", plan.stopped)?;
    out.set_item("swarms", plan.swarms)?;
    // Where the core's time went, for benches/cold_plan.py; no part of the result.
    out.set_item(
        "phases",
        (
            phases.setup,
            phases.search,
            phases.polish,
            phases.second_round,
            phases.fallback,
        ),
    )?;
    if let Some(warmed) = warmed {
        out.set_item(
            "warm_start",
            if warmed {
                "polished"
            } else {
                "fell back to the search"
            },
        )?;
    }
    if let Some(p) = &plan.polish {
        out.set_item("polish_converged", p.converged)?;
        out.set_item("polish_iterations", p.iterations)?;
        out.set_item("kkt_residual", p.kkt_residual)?;
        out.set_item(
            "multipliers",
            p.multipliers.as_slice().to_vec().into_pyarray(py),
        )?;
        out.set_item("violation", p.violation)?;
        let active: Vec<(String, bool, f64, f64)> = p
            .active
            .iter()
            .map(|a| (a.limit.name(), a.upper, a.time, a.multiplier))
            .collect();
        out.set_item("active_limits", active)?;
    }
    Ok(out)
}

/// The problem, its planner, the options and the swarm of a run, extracted and checked together (the
/// swarm's dimension depends on the options).
fn prepare(
    problem: &Bound<'_, PyAny>,
    swarm: &Bound<'_, PyAny>,
    options: RunOptions,
) -> PyResult<(crate::Problem, Planner, RunOptions, crate::SwarmConfig)> {
    let problem = extract_problem(problem)?;
    let planner = Planner::new(problem.clone())?;
    let dimension = search_dimension(&planner, &options);
    let swarm = extract_swarm(swarm, dimension)?;
    swarm.validate(dimension)?;
    Ok((problem, planner, options, swarm))
}

/// The core's options of a run from the keywords of `optimize`.
fn run_options(
    seed: u64,
    method: &str,
    polish: bool,
    starts: usize,
    subspace: bool,
    search_steps: Option<usize>,
    parallel: bool,
) -> PyResult<RunOptions> {
    let method = match method {
        "pso" => Method::Pso,
        "bfgs" => Method::Bfgs,
        "ga" => Method::Ga,
        other => {
            return Err(pyo3::exceptions::PyValueError::new_err(format!(
                "method must be \"pso\", \"bfgs\" or \"ga\", got {other:?}"
            )))
        }
    };
    Ok(RunOptions {
        seed,
        method,
        parallel,
        starts,
        subspace,
        polish: polish.then(PolishSettings::default),
        search_steps,
        // The polish needs only the basin; the paper's pure PSO runs every iteration.
        settle: polish.then_some(options::SETTLE),
    })
}

/// Integrates `problem` for the knot values `params` and returns the sampled motion and its energy.
#[pyfunction]
#[pyo3(signature = (problem, params, *, samples=201))]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
fn simulate<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    params: PyReadonlyArray1<'py, f64>,
    samples: usize,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let planner = Planner::new(extract_problem(problem)?)?;
        let params = contiguous(&params)?;
        planner.check_params(&params)?;
        let trajectory = py.detach(|| planner.trajectory(&params, samples));
        py.check_signals()?;
        let trajectory = trajectory?;
        let final_state = *trajectory
            .q
            .last()
            .expect("a trajectory has at least two samples");
        let energy = planner.energy(&params);
        let out = trajectory_dict(py, &planner, &params, trajectory)?;
        out.set_item("cost", planner.cost_from(energy, &final_state))?;
        out.set_item("energy", energy)?;
        out.set_item(
            "final_state",
            final_state.as_slice().to_vec().into_pyarray(py),
        )?;
        Ok(out)
    })
}

/// `dq(T) / dlambda` at `params`: the `3 x D` forward sensitivities, as a numpy array.
#[pyfunction]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
fn jacobian<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    params: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    guard(|| {
        let planner = Planner::new(extract_problem(problem)?)?;
        let params = contiguous(&params)?;
        let matrix =
            py.detach(|| crate::planning::derivatives::sensitivity::jacobian(&planner, &params));
        py.check_signals()?;
        let matrix = matrix?;
        let rows: Vec<f64> = matrix.transpose().as_slice().to_vec();
        Ok(shaped(rows, 3, matrix.ncols())?.into_pyarray(py))
    })
}

/// A copy of a one-dimensional float array.
fn contiguous(params: &PyReadonlyArray1<'_, f64>) -> PyResult<Vec<f64>> {
    Ok(params
        .as_slice()
        .map_err(|_| pyo3::exceptions::PyValueError::new_err("params must be contiguous"))?
        .to_vec())
}

/// The sampled motion, the knots and each control's cubic pieces as a dict of numpy arrays.
fn trajectory_dict<'py>(
    py: Python<'py>,
    planner: &Planner,
    params: &[f64],
    trajectory: Trajectory,
) -> PyResult<Bound<'py, PyDict>> {
    let Trajectory { t, q, u } = trajectory;
    let out = PyDict::new(py);
    let n = t.len();
    let q: Vec<f64> = q.iter().flat_map(|q| [q.x, q.y, q.z]).collect();
    let u: Vec<f64> = u.iter().flat_map(|u| [u.x, u.y]).collect();
    out.set_item("params", params.to_vec().into_pyarray(py))?;
    out.set_item("t", t.into_pyarray(py))?;
    out.set_item("q", shaped(q, n, 3)?.into_pyarray(py))?;
    out.set_item("u", shaped(u, n, 2)?.into_pyarray(py))?;
    // The exact extremes of every limited quantity (spline controls only; Python samples a Fourier basis).
    if let Some(limits) = planner.limit_set() {
        let extents: Vec<(String, f64, f64, f64, f64, f64, f64)> = limits
            .extents(params)
            .iter()
            .map(|e| {
                let b = e.bounded;
                (
                    b.limit.name(),
                    b.low,
                    b.high,
                    e.lowest.0,
                    e.lowest.1,
                    e.highest.0,
                    e.highest.1,
                )
            })
            .collect();
        out.set_item("limits", extents)?;
    }
    let basis = planner.basis();
    out.set_item("knots", basis.breakpoints().to_vec().into_pyarray(py))?;
    let (v1, v2) = planner.split(params);
    for (k, (name, values)) in [("u1_pieces", v1), ("u2_pieces", v2)]
        .into_iter()
        .enumerate()
    {
        // Only splines are piecewise cubic; a Fourier basis has no pieces (zero rows).
        let pieces: Vec<f64> = basis
            .spline()
            .map(|b| {
                b.control_spline(Some(k), values)
                    .pieces()
                    .iter()
                    .flatten()
                    .copied()
                    .collect()
            })
            .unwrap_or_default();
        let rows = pieces.len() / 4;
        out.set_item(name, shaped(pieces, rows, 4)?.into_pyarray(py))?;
    }
    Ok(out)
}

fn shaped(flat: Vec<f64>, rows: usize, columns: usize) -> PyResult<Array2<f64>> {
    Array2::from_shape_vec((rows, columns), flat)
        .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
}

/// The build of the hot loops this process runs (`"avx512"`, `"avx2"` or `"portable"`): the processor's widest
/// within `HOPRS_SIMD`'s cap.
#[pyfunction]
fn simd_build() -> &'static str {
    simd::chosen().name()
}

/// The compiled core of hoprs.
#[pymodule]
fn _hoprs(m: &Bound<'_, PyModule>) -> PyResult<()> {
    // A HOPRS_SIMD that names no build is refused at import (ValueError naming it), not ignored.
    simd::requested()?;
    // Load NumPy's C API now: loaded lazily, its import could meet a pending KeyboardInterrupt later, inside
    // a conversion, where the numpy crate can only panic.
    numpy::PyArray1::<f64>::zeros(m.py(), 0, false);
    m.add_function(wrap_pyfunction!(check_robot, m)?)?;
    m.add_function(wrap_pyfunction!(check_problem, m)?)?;
    m.add_function(wrap_pyfunction!(momentum_coefficients, m)?)?;
    m.add_class::<replan::ReplanCore>()?;
    m.add_class::<tree_replan::TreeReplanCore>()?;
    m.add_function(wrap_pyfunction!(check_swarm, m)?)?;
    m.add_function(wrap_pyfunction!(optimize, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(jacobian, m)?)?;
    m.add_function(wrap_pyfunction!(batch::plan_many, m)?)?;
    m.add_function(wrap_pyfunction!(batch::row_seed, m)?)?;
    m.add_function(wrap_pyfunction!(errors::trigger_internal_error, m)?)?;
    m.add_function(wrap_pyfunction!(tree::tree_momentum, m)?)?;
    m.add_function(wrap_pyfunction!(tree::tree_momentum_derivatives, m)?)?;
    m.add_function(wrap_pyfunction!(tree::tree_rate_jet, m)?)?;
    m.add_function(wrap_pyfunction!(tree::tree_flight, m)?)?;
    m.add_function(wrap_pyfunction!(tree::tree_plan, m)?)?;
    m.add_function(wrap_pyfunction!(simd_build, m)?)?;
    m.add(
        "InfeasibleError",
        m.py().get_type::<errors::InfeasibleError>(),
    )?;
    m.add(
        "UndecidedError",
        m.py().get_type::<errors::UndecidedError>(),
    )?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
