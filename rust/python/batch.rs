//! The binding of batches: many rows of targets planned in parallel in the core, the GIL released, Ctrl-C
//! and the progress callback served from the driving thread while the rows run.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::time::{Duration, Instant};

use nalgebra::Vector3;
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyReadonlyArray1, PyReadonlyArray2};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::guard;
use super::{prepare, run_options};
use crate::error::Result;
use crate::optim::pso::SwarmConfig;
use crate::planning::problem::definition::Problem;
use crate::planning::problem::limits::bounded;
use crate::planning::problem::objective::Planner;
use crate::planning::run::batch::{self, Row};
use crate::planning::run::options::RunOptions;
use crate::planning::run::plan::Plan;

/// How often the driving thread checks signals and calls the progress callback.
const POLL: Duration = Duration::from_millis(20);

/// The seed of row `index` of a batch planned with `seed`.
#[pyfunction]
pub fn row_seed(seed: u64, index: u64) -> u64 {
    batch::row_seed(seed, index)
}

/// Rows of `(k, 3)` values, or `None`.
fn triples(
    array: Option<&PyReadonlyArray2<'_, f64>>,
    name: &str,
    rows: usize,
) -> PyResult<Option<Vec<Vector3<f64>>>> {
    let Some(array) = array else { return Ok(None) };
    let view = array.as_array();
    if view.shape() != [rows, 3] {
        return Err(PyValueError::new_err(format!(
            "{name} must have shape ({rows}, 3), got {:?}",
            view.shape()
        )));
    }
    Ok(Some(
        view.rows()
            .into_iter()
            .map(|r| Vector3::new(r[0], r[1], r[2]))
            .collect(),
    ))
}

/// Plans `problem` for every row of `targets` (and of `start_states`, `momenta`), in parallel over the
/// rows; returns per-row arrays, failed rows reported in `error` and left `NaN`.
// pyo3 hands the arrays over by value; they are only read.
#[allow(clippy::needless_pass_by_value)]
#[pyfunction]
#[pyo3(signature = (
    problem, swarm, targets, *, start_states=None, momenta=None, seed, method="pso", polish=true, starts=4,
    subspace=true, search_steps=None, parallel=true, callback=None, first_index=0
))]
pub fn plan_many<'py>(
    py: Python<'py>,
    problem: &Bound<'py, PyAny>,
    swarm: &Bound<'py, PyAny>,
    targets: PyReadonlyArray2<'py, f64>,
    start_states: Option<PyReadonlyArray2<'py, f64>>,
    momenta: Option<PyReadonlyArray1<'py, f64>>,
    seed: u64,
    method: &str,
    polish: bool,
    starts: usize,
    subspace: bool,
    search_steps: Option<usize>,
    parallel: bool,
    callback: Option<Bound<'py, PyAny>>,
    first_index: u64,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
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
        let rows = rows(&targets, start_states.as_ref(), momenta.as_ref())?;
        let batch = Batch {
            problem: &problem,
            swarm: &swarm,
            options,
            rows: &rows,
            first_index,
            parallel,
        };
        let callback = callback.map(Bound::unbind);
        let results = batch.plan(py, callback.as_ref())?;
        columns(py, &batch, planner.dimension(), results)
    })
}

/// The rows of a batch: `targets`, and `start_states` and `momenta` where given.
fn rows(
    targets: &PyReadonlyArray2<'_, f64>,
    start_states: Option<&PyReadonlyArray2<'_, f64>>,
    momenta: Option<&PyReadonlyArray1<'_, f64>>,
) -> PyResult<Vec<Row>> {
    let k = targets.as_array().nrows();
    let goals = triples(Some(targets), "targets", k)?.unwrap_or_default();
    let starts_given = triples(start_states, "start_states", k)?;
    let momenta_given = match momenta {
        Some(m) => {
            let values = m.as_array().to_vec();
            if values.len() != k {
                return Err(PyValueError::new_err(format!(
                    "momenta must have shape ({k},), got ({},)",
                    values.len()
                )));
            }
            Some(values)
        }
        None => None,
    };
    Ok((0..k)
        .map(|i| Row {
            target: goals[i],
            start: starts_given.as_ref().map(|s| s[i]),
            momentum: momenta_given.as_ref().map(|m| m[i]),
        })
        .collect())
}

/// A batch ready to plan: the core's settings and its rows.
struct Batch<'a> {
    problem: &'a Problem,
    swarm: &'a SwarmConfig,
    options: RunOptions,
    rows: &'a [Row],
    first_index: u64,
    parallel: bool,
}

impl Batch<'_> {
    /// Plans every row in the core on a thread of its own, the GIL released; the driving thread checks
    /// signals and calls `callback(done, rows)` every [`POLL`], and stops the rows where either raises.
    fn plan(&self, py: Python<'_>, callback: Option<&Py<PyAny>>) -> PyResult<Vec<Result<Plan>>> {
        let k = self.rows.len();
        let (done, stop) = (AtomicUsize::new(0), AtomicBool::new(false));
        let mut interrupted: Option<PyErr> = None;
        let results = py.detach(|| {
            std::thread::scope(|scope| {
                let worker = scope.spawn(|| {
                    batch::plan_many(
                        self.problem,
                        self.swarm,
                        self.options,
                        self.rows,
                        self.first_index,
                        self.parallel,
                        &done,
                        &stop,
                    )
                });
                let mut last = Instant::now();
                while !worker.is_finished() {
                    std::thread::sleep(Duration::from_millis(1));
                    if last.elapsed() < POLL || interrupted.is_some() {
                        continue;
                    }
                    last = Instant::now();
                    let outcome = Python::attach(|py| -> PyResult<()> {
                        py.check_signals()?;
                        if let Some(f) = callback {
                            f.call1(py, (done.load(Ordering::Relaxed), k))?;
                        }
                        Ok(())
                    });
                    if let Err(e) = outcome {
                        interrupted = Some(e);
                        stop.store(true, Ordering::Relaxed);
                    }
                }
                worker
                    .join()
                    .unwrap_or_else(|panic| std::panic::resume_unwind(panic))
            })
        });
        match interrupted {
            Some(e) => Err(e),
            None => Ok(results),
        }
    }
}

/// The batch's `results` as per-row arrays of `d` knot values, figures and limit margins; failed rows are
/// reported in `error` and left `NaN`.
fn columns<'py>(
    py: Python<'py>,
    batch: &Batch<'_>,
    d: usize,
    results: Vec<Result<Plan>>,
) -> PyResult<Bound<'py, PyDict>> {
    let (problem, rows, k) = (batch.problem, batch.rows, batch.rows.len());
    let names: Vec<String> = bounded(&problem.robot.limits)
        .iter()
        .map(|b| b.limit.name())
        .collect();
    let (mut params, mut energy, mut cost) =
        (vec![f64::NAN; k * d], vec![f64::NAN; k], vec![f64::NAN; k]);
    let (mut final_state, mut kkt) = (vec![f64::NAN; k * 3], vec![f64::NAN; k]);
    let (mut converged, mut iterations, mut swarms) =
        (vec![false; k], vec![0_usize; k], vec![0_usize; k]);
    let mut margins = vec![f64::NAN; k * names.len()];
    let mut errors: Vec<Option<String>> = vec![None; k];
    for (i, result) in results.into_iter().enumerate() {
        match result {
            Ok(plan) => {
                params[i * d..(i + 1) * d].copy_from_slice(&plan.params);
                energy[i] = plan.energy;
                cost[i] = plan.cost;
                final_state[i * 3..i * 3 + 3].copy_from_slice(plan.final_state.as_slice());
                swarms[i] = plan.swarms;
                if let Some(p) = &plan.polish {
                    converged[i] = p.converged;
                    iterations[i] = p.iterations;
                    kkt[i] = p.kkt_residual;
                }
                let row_planner = Planner::new(rows[i].apply(problem))?;
                if let Some(limits) = row_planner.limit_set() {
                    for (j, e) in limits.extents(&plan.params).iter().enumerate() {
                        margins[i * names.len() + j] = e.margin();
                    }
                }
            }
            Err(e) => errors[i] = Some(format!("{}: {e}", error_kind(&e))),
        }
    }
    let out = PyDict::new(py);
    let shaped = |flat: Vec<f64>, columns: usize| {
        Array2::from_shape_vec((k, columns), flat)
            .map_err(|e| pyo3::exceptions::PyRuntimeError::new_err(e.to_string()))
    };
    out.set_item("params", shaped(params, d)?.into_pyarray(py))?;
    out.set_item("energy", energy.into_pyarray(py))?;
    out.set_item("cost", cost.into_pyarray(py))?;
    out.set_item("final_state", shaped(final_state, 3)?.into_pyarray(py))?;
    out.set_item("polish_converged", converged.into_pyarray(py))?;
    out.set_item("polish_iterations", iterations.into_pyarray(py))?;
    out.set_item("kkt_residual", kkt.into_pyarray(py))?;
    out.set_item("swarms", swarms.into_pyarray(py))?;
    out.set_item("limit_names", names.clone())?;
    out.set_item(
        "limit_margin",
        shaped(margins, names.len())?.into_pyarray(py),
    )?;
    out.set_item("error", errors)?;
    Ok(out)
}

/// The Python exception a row's error would have raised, for its message.
fn error_kind(error: &crate::HoprsError) -> &'static str {
    match error {
        crate::HoprsError::InvalidSetting { .. } | crate::HoprsError::Shape { .. } => "ValueError",
        crate::HoprsError::Infeasible(_) => "InfeasibleError",
        crate::HoprsError::Undecided(_) => "UndecidedError",
        crate::HoprsError::Numerical(_) => "RuntimeError",
    }
}
