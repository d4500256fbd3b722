//! `hoprs.PlanarTree` across the binding: the tree's fields to a core [`PlanarTree`], its momentum map and
//! the body rate's derivatives back as numpy arrays.

use numpy::ndarray::{Array1, Array2, Array3};
use numpy::{IntoPyArray, PyArray1, PyArray2, PyArray3, PyReadonlyArray1};
use pyo3::exceptions::{PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use super::errors::guard;
use crate::controls::basis::SplineBasis;
use crate::dynamics::tree::flight::{TreeControls, MAX_INTERVALS};
use crate::dynamics::tree::{JointKind, Link, PlanarTree, TreeJoint};
use crate::planning::problem::tree::TreeProblem;
use crate::planning::run::tree_plan::{
    plan_tree, plan_tree_from, polish_tree_from, TreeOptions, TreePlan,
};
use crate::planning::solvers::tree_polish::MAX_ITERATIONS;

/// One field of a `hoprs.PlanarTree`, with a `TypeError` naming it when it has the wrong type.
fn field<'py, T: FromPyObjectOwned<'py>>(
    tree: &Bound<'py, PyAny>,
    name: &str,
    kind: &str,
) -> PyResult<T> {
    tree.getattr(name)?
        .extract()
        .map_err(|_| PyTypeError::new_err(format!("PlanarTree.{name} must be {kind}")))
}

/// A `hoprs.PlanarTree` as the core's tree, validated.
pub(super) fn extract_tree(tree: &Bound<'_, PyAny>) -> PyResult<PlanarTree> {
    let parents: Vec<Option<usize>> =
        field(tree, "parents", "a sequence of joint indices or None")?;
    let kinds: Vec<String> = field(tree, "kinds", "a sequence of 'hinge' or 'slide'")?;
    let axes: Vec<[f64; 2]> = field(tree, "axes", "a sequence of (z, x) pairs")?;
    let signs: Vec<f64> = field(tree, "signs", "a sequence of floats")?;
    let masses: Vec<f64> = field(tree, "masses", "a sequence of floats")?;
    let inertias: Vec<f64> = field(tree, "inertias", "a sequence of floats")?;
    let centres: Vec<[f64; 2]> = field(tree, "centres", "a sequence of (z, x) pairs")?;
    let k = kinds.len();
    for (name, len) in [
        ("parents", parents.len()),
        ("axes", axes.len()),
        ("signs", signs.len()),
    ] {
        if len != k {
            return Err(PyValueError::new_err(format!(
                "PlanarTree.{name} must have one entry per joint ({k}), got {len}"
            )));
        }
    }
    let links = masses
        .iter()
        .zip(&inertias)
        .zip(&centres)
        .map(|((&mass, &inertia), &centre)| Link {
            mass,
            inertia,
            centre,
        })
        .collect::<Vec<_>>();
    if inertias.len() != masses.len() || centres.len() != masses.len() {
        return Err(PyValueError::new_err(
            "PlanarTree.masses, inertias and centres must have one entry per link (the base, then one per joint)",
        ));
    }
    let joints = kinds
        .iter()
        .enumerate()
        .map(|(j, kind)| {
            let kind = match kind.as_str() {
                "hinge" => JointKind::Hinge {
                    anchor: axes[j],
                    sign: signs[j],
                },
                "slide" => JointKind::Slide { direction: axes[j] },
                other => {
                    return Err(PyValueError::new_err(format!(
                        "PlanarTree.kinds[{j}] must be 'hinge' or 'slide', got {other:?}"
                    )))
                }
            };
            Ok(TreeJoint {
                parent: parents[j],
                kind,
            })
        })
        .collect::<PyResult<Vec<_>>>()?;
    Ok(PlanarTree::new(joints, links)?)
}

/// The tree and the joint positions `r`, both checked.
fn positioned<'a>(
    tree: &Bound<'_, PyAny>,
    r: &'a PyReadonlyArray1<'_, f64>,
) -> PyResult<(PlanarTree, &'a [f64])> {
    let tree = extract_tree(tree)?;
    let r = r.as_slice()?;
    tree.check_positions(r)?;
    Ok((tree, r))
}

/// `(J, a)` of the tree's angular momentum `L = J theta' + a . u` at the joint positions `r`.
#[pyfunction]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
pub fn tree_momentum<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    r: PyReadonlyArray1<'py, f64>,
) -> PyResult<(f64, Bound<'py, PyArray1<f64>>)> {
    guard(|| {
        let (tree, r) = positioned(tree, &r)?;
        let (inertia, coupling) = tree.momentum_map(r);
        Ok((inertia, Array1::from(coupling).into_pyarray(py)))
    })
}

/// `J`, `dJ/dr`, `d2J/dr2`, `a`, `da/dr` (row j: a_j's gradient) and `d2a/dr2` (one matrix per joint).
#[pyfunction]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
#[allow(clippy::type_complexity)]
pub fn tree_momentum_derivatives<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    r: PyReadonlyArray1<'py, f64>,
) -> PyResult<(
    f64,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray2<f64>>,
    Bound<'py, PyArray3<f64>>,
)> {
    guard(|| {
        let (tree, r) = positioned(tree, &r)?;
        let d = tree.momentum_derivatives(r);
        let k = r.len();
        let matrix = |m: &nalgebra::DMatrix<f64>| Array2::from_shape_fn((k, k), |(i, j)| m[(i, j)]);
        let hessians = Array3::from_shape_fn((k, k, k), |(j, i, l)| d.coupling_hessians[j][(i, l)]);
        Ok((
            d.inertia,
            Array1::from(d.inertia_gradient.as_slice().to_vec()).into_pyarray(py),
            matrix(&d.inertia_hessian).into_pyarray(py),
            Array1::from(d.coupling.as_slice().to_vec()).into_pyarray(py),
            matrix(&d.coupling_jacobian).into_pyarray(py),
            hessians.into_pyarray(py),
        ))
    })
}

/// A value, its gradient and its Hessian.
type Jet<'py> = (f64, Bound<'py, PyArray1<f64>>, Bound<'py, PyArray2<f64>>);

/// The body rate `g(r, u) = (L0 - a(r) . u) / J(r)` and its exact gradient and Hessian in `(r, u)`.
#[pyfunction]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
pub fn tree_rate_jet<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    r: PyReadonlyArray1<'py, f64>,
    u: PyReadonlyArray1<'py, f64>,
    momentum: f64,
) -> PyResult<Jet<'py>> {
    guard(|| {
        let tree = extract_tree(tree)?;
        let (r, u) = (r.as_slice()?, u.as_slice()?);
        tree.check_state(r, u)?;
        if !momentum.is_finite() {
            return Err(PyValueError::new_err(format!(
                "momentum must be finite, got {momentum}"
            )));
        }
        let (g, gradient, hessian) = tree.rate_jet(r, u, momentum);
        let n = 2 * r.len();
        Ok((
            g,
            Array1::from(gradient.as_slice().to_vec()).into_pyarray(py),
            Array2::from_shape_fn((n, n), |(i, j)| hessian[(i, j)]).into_pyarray(py),
        ))
    })
}

/// A flight of the tree under spline controls: the sampled motion, the end, the energy and `theta(T)`'s exact
/// gradient and Hessian in the knot values.
#[pyfunction]
#[pyo3(signature = (tree, params, *, duration, intervals, start, momentum, steps, samples, start_controls))]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
#[allow(clippy::too_many_arguments)]
pub fn tree_flight<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    params: PyReadonlyArray1<'py, f64>,
    duration: f64,
    intervals: usize,
    start: PyReadonlyArray1<'py, f64>,
    momentum: f64,
    steps: usize,
    samples: usize,
    start_controls: PyReadonlyArray1<'py, f64>,
) -> PyResult<Bound<'py, PyDict>> {
    guard(|| {
        let tree = extract_tree(tree)?;
        if !(duration.is_finite() && duration > 0.0) {
            return Err(PyValueError::new_err(format!(
                "duration must be finite and > 0, got {duration}"
            )));
        }
        if !(2..=1_000_001).contains(&samples) {
            return Err(PyValueError::new_err(format!(
                "samples must be an integer in [2, 1000001], got {samples}"
            )));
        }
        if !(2..=MAX_INTERVALS).contains(&intervals) {
            return Err(PyValueError::new_err(format!(
                "params must hold between 1 and {} knot values per joint, got {}",
                MAX_INTERVALS - 1,
                intervals.saturating_sub(1)
            )));
        }
        let basis = SplineBasis::uniform(duration, intervals)?;
        let controls = TreeControls {
            tree: &tree,
            basis: &basis,
            values: params.as_slice()?,
            start: start.as_slice()?,
            start_rates: start_controls.as_slice()?,
            momentum,
        };
        controls.check(steps)?;
        let (flight, motion) =
            py.detach(|| (controls.fly(steps, true), controls.sample(steps, samples)));
        let k = tree.joints();
        let d = flight.gradient.len();
        let dict = PyDict::new(py);
        dict.set_item(
            "final_state",
            Array1::from(flight.final_state).into_pyarray(py),
        )?;
        dict.set_item("energy", flight.energy)?;
        dict.set_item(
            "gradient",
            Array1::from(flight.gradient.as_slice().to_vec()).into_pyarray(py),
        )?;
        let hessian = flight
            .hessian
            .unwrap_or_else(|| nalgebra::DMatrix::zeros(d, d));
        dict.set_item(
            "hessian",
            Array2::from_shape_fn((d, d), |(i, j)| hessian[(i, j)]).into_pyarray(py),
        )?;
        dict.set_item("t", Array1::from(motion.times).into_pyarray(py))?;
        let rows = motion.states.len();
        dict.set_item(
            "q",
            Array2::from_shape_fn((rows, k + 1), |(i, j)| motion.states[i][j]).into_pyarray(py),
        )?;
        dict.set_item(
            "u",
            Array2::from_shape_fn((rows, k), |(i, j)| motion.rates[i][j]).into_pyarray(py),
        )?;
        Ok(dict)
    })
}

/// Plans a minimum-energy motion of the tree to `target` (joints then theta) within the joints' `ranges`,
/// `speeds` and `accelerations` (one bound or `None` per joint each).
#[pyfunction]
#[pyo3(signature = (tree, *, duration, intervals, start, target, momentum, ranges, steps, seed, starts, parallel, initial=None, start_controls=None, speeds=None, accelerations=None, fallback=true))]
#[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
#[allow(clippy::too_many_arguments)]
pub fn tree_plan<'py>(
    py: Python<'py>,
    tree: &Bound<'py, PyAny>,
    duration: f64,
    intervals: usize,
    start: Vec<f64>,
    target: Vec<f64>,
    momentum: f64,
    ranges: Vec<Option<(f64, f64)>>,
    steps: usize,
    seed: u64,
    starts: usize,
    parallel: bool,
    initial: Option<Vec<f64>>,
    start_controls: Option<Vec<f64>>,
    speeds: Option<Vec<Option<f64>>>,
    accelerations: Option<Vec<Option<f64>>>,
    fallback: bool,
) -> PyResult<Option<Bound<'py, PyDict>>> {
    guard(|| {
        let tree = extract_tree(tree)?;
        let k = tree.joints();
        let start_controls = start_controls.unwrap_or_else(|| vec![0.0; k]);
        let problem = TreeProblem {
            tree,
            duration,
            intervals,
            start,
            target,
            start_controls,
            momentum,
            ranges,
            speeds: speeds.unwrap_or_else(|| vec![None; k]),
            accelerations: accelerations.unwrap_or_else(|| vec![None; k]),
            steps,
        };
        let options = TreeOptions {
            seed,
            starts,
            parallel,
        };
        // Without the fallback a warm start is the polish alone, `None` where it does not converge (a motion
        // library's continuation tries its next neighbour rather than search).
        let plan = py.detach(|| match &initial {
            Some(values) if !fallback => {
                polish_tree_from(&problem, values, MAX_ITERATIONS).map(|polished| {
                    polished.converged.then_some(TreePlan {
                        polished,
                        swarms: 0,
                        evaluations: 0,
                    })
                })
            }
            Some(values) => plan_tree_from(&problem, options, values).map(Some),
            None => plan_tree(&problem, options).map(Some),
        })?;
        let Some(plan) = plan else {
            return Ok(None);
        };
        let p = plan.polished;
        let dict = PyDict::new(py);
        dict.set_item("params", Array1::from(p.params).into_pyarray(py))?;
        dict.set_item("energy", p.energy)?;
        dict.set_item("final_state", Array1::from(p.final_state).into_pyarray(py))?;
        dict.set_item("multiplier", p.multiplier)?;
        dict.set_item("breach", p.breach)?;
        dict.set_item("iterations", p.iterations)?;
        dict.set_item("swarms", plan.swarms)?;
        dict.set_item("evaluations", plan.evaluations)?;
        Ok(Some(dict))
    })
}
