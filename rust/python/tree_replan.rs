//! A tree's closed loop across the binding: `hoprs.TreeReplanner` keeps one `TreeReplanCore` and calls `step`
//! once per tick.

use numpy::ndarray::Array1;
use numpy::{IntoPyArray, PyArray1, PyReadonlyArray1};
use pyo3::prelude::*;

use super::errors::guard;
use super::replan::ticked;
use super::tree::extract_tree;

use crate::closed_loop::tree_replanner::{TreeReplanner, TreeSettings};
use crate::closed_loop::tree_segment::TreeSegment;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::run::tree_plan::TreeOptions;
use crate::planning::solvers::tree_polish::MAX_ITERATIONS;

/// The replanner of one tree's flight (see `hoprs.TreeReplanner`, which checks every setting first).
#[pyclass(module = "hoprs._hoprs")]
pub struct TreeReplanCore {
    inner: TreeReplanner,
}

/// A vector as a numpy array.
fn array(py: Python<'_>, values: Vec<f64>) -> Bound<'_, PyArray1<f64>> {
    Array1::from(values).into_pyarray(py)
}

#[pymethods]
impl TreeReplanCore {
    #[new]
    // pyo3 hands extracted arguments over by value; the keywords are independent settings, not a state.
    #[allow(
        clippy::needless_pass_by_value,
        clippy::too_many_arguments,
        clippy::fn_params_excessive_bools
    )]
    #[pyo3(signature = (
        tree, params, *, joints, duration, intervals, start, target, start_controls, momentum, ranges, steps,
        hold, tolerance, from_reference, rk4_steps, servo_lag, fit_lag, budget, iterations, search,
        speeds=None, accelerations=None, fit_masses=false
    ))]
    fn new(
        tree: &Bound<'_, PyAny>,
        params: PyReadonlyArray1<'_, f64>,
        joints: Vec<String>,
        duration: f64,
        intervals: usize,
        start: Vec<f64>,
        target: Vec<f64>,
        start_controls: Vec<f64>,
        momentum: f64,
        ranges: Vec<Option<(f64, f64)>>,
        steps: usize,
        hold: f64,
        tolerance: f64,
        from_reference: bool,
        rk4_steps: usize,
        servo_lag: f64,
        fit_lag: bool,
        budget: Option<f64>,
        iterations: Option<usize>,
        search: bool,
        speeds: Option<Vec<Option<f64>>>,
        accelerations: Option<Vec<Option<f64>>>,
        fit_masses: bool,
    ) -> PyResult<Self> {
        guard(|| {
            let tree = extract_tree(tree)?;
            let k = tree.joints();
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
            let settings = TreeSettings {
                joints,
                hold,
                tolerance,
                from_reference,
                rk4_steps,
                servo_lag,
                fit_lag,
                fit_masses,
                budget,
                iterations: iterations.unwrap_or(MAX_ITERATIONS),
                search: search.then_some(TreeOptions {
                    seed: 0,
                    starts: 4,
                    parallel: false,
                }),
            };
            let params = params.as_slice()?.to_vec();
            Ok(Self {
                inner: TreeReplanner::new(problem, params, settings)?,
            })
        })
    }

    /// `(r, u)` of the plan in force at flight time `t`.
    fn reference<'py>(
        &self,
        py: Python<'py>,
        t: f64,
    ) -> (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>) {
        let (r, u) = self.inner.reference(t);
        (array(py, r), array(py, u))
    }

    /// The servos' position command at flight time `t`.
    fn command<'py>(&self, py: Python<'py>, t: f64) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.command(t))
    }

    /// The lags (s) the commands lead each joint's servo by.
    fn servo_lags<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.servo_lags())
    }

    /// The scales on the problem's link masses, then on their inertias, as fitted so far (the base first).
    fn link_scales<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f64>> {
        array(py, self.inner.link_scales().to_vec())
    }

    /// One tick with the measured `(r, theta, u, theta')`; returns `(kind, why, momentum, energy_left,
    /// replan_time, iterations)`. The GIL is released while the core plans.
    #[allow(clippy::needless_pass_by_value)] // pyo3 hands extracted arguments over by value
    fn step(
        &mut self,
        py: Python<'_>,
        t: f64,
        measured: PyReadonlyArray1<'_, f64>,
    ) -> PyResult<(&'static str, String, f64, f64, f64, usize)> {
        let inner = &mut self.inner;
        guard(|| {
            let measured = measured.as_slice()?.to_vec();
            let tick = py.detach(|| inner.step(t, &measured))?;
            Ok(ticked(tick))
        })
    }

    /// How many plans have been put in force, the first included.
    fn __len__(&self) -> usize {
        self.inner.segments().len()
    }

    /// Plan `index` in force (negative from the last): `(start time, params, start, start_controls, momentum,
    /// duration)`.
    #[allow(clippy::type_complexity)]
    fn segment<'py>(
        &self,
        py: Python<'py>,
        index: isize,
    ) -> PyResult<(
        f64,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        Bound<'py, PyArray1<f64>>,
        f64,
        f64,
    )> {
        let s = self.plan(index)?;
        let p = &s.problem;
        Ok((
            s.motion.start,
            array(py, s.params.clone()),
            array(py, p.start.clone()),
            array(py, p.start_controls.clone()),
            p.momentum,
            p.duration,
        ))
    }

    /// The masses and inertias of the tree plan `index` in force (negative from the last) was planned with:
    /// the problem's, or as fitted by then.
    #[allow(clippy::type_complexity)]
    fn segment_links<'py>(
        &self,
        py: Python<'py>,
        index: isize,
    ) -> PyResult<(Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>)> {
        let links = self.plan(index)?.problem.tree.links();
        Ok((
            array(py, links.iter().map(|l| l.mass).collect()),
            array(py, links.iter().map(|l| l.inertia).collect()),
        ))
    }
}

impl TreeReplanCore {
    /// Plan `index` in force, negative from the last.
    fn plan(&self, index: isize) -> PyResult<&TreeSegment> {
        super::replan::nth_plan(self.inner.segments(), index)
    }
}
