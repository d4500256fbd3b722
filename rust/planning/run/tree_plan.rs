//! Planning a tree's motion end to end (SPEC, "Any planar tree"): independent swarms over the knot values
//! that meet every joint's end exactly, each best polished into the exact constrained optimum
//! ([`polish_tree`]) on the search's coarse integrator and then on the problem's own; the lowest converged
//! energy is kept. Stages of swarms go on until a polish converges; where none does, `theta(T)`'s reach within
//! the ranges ([`tree_reach`], from every swarm's best and where each polish stopped) refuses a target beyond
//! it, and the plan is undecided within it.
//!
//! The search's cost is Eq. 6's with the joints' ends exact: `E + mu (theta(T) - theta_f)^2 + mu sum breach^2`
//! (each bound's worst breach at the extremes of the position, the rate and its slope); a joint whose speed or
//! acceleration bound leaves no motion to its target is refused first ([`joints_admit`]), on a coarse integrator ([`SEARCH_STEPS_PER_INTERVAL`]
//! RK4 steps per interval): the swarms pick a basin.

use std::cell::RefCell;
use std::ops::ControlFlow;

use nalgebra::{DMatrix, DVector};

use crate::error::{HoprsError, Result};
use crate::optim::pso::{run_many_until, Stream, SwarmConfig};
use crate::optim::Objective;
use crate::planning::problem::tree::TreeProblem;
use crate::planning::run::options::SETTLE;
use crate::planning::run::rounds::Known;
use crate::planning::solvers::tree_admit::joints_admit;
use crate::planning::solvers::tree_polish::{
    polish_tree, polish_tree_bounded, polish_tree_until, TreeOutcome, TreePolished, MAX_ITERATIONS,
};
use crate::planning::solvers::tree_reach::tree_reach;

/// The search's penalty factor `mu`, the paper's.
const PENALTY: f64 = 1e6;

/// A target this far (rad) beyond the reach found is refused; nearer, the plan is undecided.
const REACHED: f64 = 1e-6;

/// Most stages of swarms (each of `starts`) before the plan is undecided.
const STAGES: usize = 4;

/// RK4 steps per knot interval of the search and of the first polish. The two-joint plans' 5 took 20% longer
/// on a cold plan of the quadruped (criterion, side by side) than 3, and 2 a third fewer flights' maps again
/// than 3, every seed of the slow tests' four examples still at the same optimum: the swarms need the basin
/// only, and the polish on the problem's own integrator goes on from the coarse optimum.
const SEARCH_STEPS_PER_INTERVAL: usize = 2;

/// Particles of each swarm: 12, not the paper's 15 (a fifth fewer evaluations). At 12 every one of 64 seeds of
/// the slow tests' four examples ended at the same optimum; at 10 and 8 a seed of the knee leg's 16 ended at
/// another (a basin the fewer particles missed), so 12 keeps a margin.
const PARTICLES: usize = 12;

/// How a tree's plan is searched.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TreeOptions {
    /// The seed of the swarms' streams: the same seed, the same plan, at any thread count.
    pub seed: u64,
    /// Independent swarms (12 particles, up to 100 iterations each, settling as the two-joint plans' do).
    pub starts: usize,
    /// Evaluate the particles in parallel.
    pub parallel: bool,
}

/// A tree's planned motion.
#[derive(Debug, Clone, PartialEq)]
pub struct TreePlan {
    /// The polish of the kept motion.
    pub polished: TreePolished,
    /// Swarms that searched.
    pub swarms: usize,
    /// Evaluations of the search's cost.
    pub evaluations: usize,
}

/// `lambda = lambda* + Z y`: the motions that meet every joint's end, `lambda*` the one of least energy.
struct EndSubspace {
    particular: DVector<f64>,
    basis: DMatrix<f64>,
}

impl EndSubspace {
    fn new(problem: &TreeProblem) -> Result<Self> {
        let controls = problem.basis()?;
        let (a, b) = problem.end_rows(&controls);
        let h = problem.energy_hessian(&controls);
        let h_inv = h
            .clone()
            .try_inverse()
            .ok_or_else(|| HoprsError::Numerical("the energy's Gram matrix is singular".into()))?;
        let m = (&a * &h_inv * a.transpose())
            .try_inverse()
            .ok_or_else(|| HoprsError::Numerical("the end rows are dependent".into()))?;
        let particular = &h_inv * a.transpose() * m * b;
        let eigen = (a.transpose() * &a).symmetric_eigen();
        let top = eigen.eigenvalues.amax().max(1e-300);
        let columns: Vec<DVector<f64>> = (0..a.ncols())
            .filter(|&i| eigen.eigenvalues[i] <= 1e-10 * top)
            .map(|i| eigen.eigenvectors.column(i).into_owned())
            .collect();
        Ok(Self {
            particular,
            basis: DMatrix::from_columns(&columns),
        })
    }

    fn lift(&self, y: &[f64]) -> DVector<f64> {
        &self.particular + &self.basis * DVector::from_column_slice(y)
    }
}

/// The search's cost over the subspace.
struct SearchCost<'a> {
    problem: &'a TreeProblem,
    coarse: TreeProblem,
    basis: crate::controls::basis::SplineBasis,
    subspace: &'a EndSubspace,
}

impl Objective for SearchCost<'_> {
    fn dimension(&self) -> usize {
        self.subspace.basis.ncols()
    }

    fn cost(&self, y: &[f64]) -> f64 {
        let lambda = self.subspace.lift(y);
        let k = self.problem.tree.joints();
        let controls = self.coarse.controls(&self.basis, lambda.as_slice());
        let miss = controls.fly_theta(self.coarse.steps) - self.problem.target[k];
        let mut breaches = 0.0;
        let mut add = |high: f64, low: f64| {
            breaches += high.max(0.0).powi(2) + low.max(0.0).powi(2);
        };
        self.coarse
            .range_breaches(&self.basis, lambda.as_slice(), &mut add);
        self.coarse
            .motor_breaches(&self.basis, lambda.as_slice(), &mut add);
        controls.energy() + PENALTY * (miss * miss + breaches)
    }
}

/// Plans `problem` from the warm start `initial` (knot values, e.g. a nearby target's plan): the polish alone
/// from there, moved onto the motions that meet every joint's end (its nearest one); where that polish does
/// not converge, [`plan_tree`] as without it.
pub fn plan_tree_from(
    problem: &TreeProblem,
    options: TreeOptions,
    initial: &[f64],
) -> Result<TreePlan> {
    let polished = polish_tree_from(problem, initial, MAX_ITERATIONS)?;
    if polished.converged {
        return Ok(TreePlan {
            polished,
            swarms: 0,
            evaluations: 0,
        });
    }
    plan_tree(problem, options)
}

/// The polish alone of `problem` from the warm start `initial` (knot values), moved onto the motions that meet
/// every joint's end (its nearest one), within `max_iterations` SQP iterations: converged or not, as
/// [`polish_tree_bounded`] left it (a replan's step).
pub fn polish_tree_from(
    problem: &TreeProblem,
    initial: &[f64],
    max_iterations: usize,
) -> Result<TreePolished> {
    problem.validate()?;
    crate::error::finite_slice("initial", initial, problem.dimension())?;
    let subspace = EndSubspace::new(problem)?;
    let offset = DVector::from_column_slice(initial) - &subspace.particular;
    let start = subspace.lift((subspace.basis.transpose() * offset).as_slice());
    polish_tree_bounded(problem, start.as_slice(), max_iterations)
}

/// Plans `problem`: the kept polish, or [`HoprsError::Undecided`] where no polish converged (the search could
/// not tell whether a motion within the ranges meets the target).
pub fn plan_tree(problem: &TreeProblem, options: TreeOptions) -> Result<TreePlan> {
    problem.validate()?;
    if !(1..=256).contains(&options.starts) {
        return Err(HoprsError::invalid(
            "starts",
            "an integer in [1, 256]",
            options.starts,
        ));
    }
    joints_admit(problem)?;
    let subspace = EndSubspace::new(problem)?;
    let coarse = TreeProblem {
        steps: SEARCH_STEPS_PER_INTERVAL * problem.intervals,
        ..problem.clone()
    };
    let cost = SearchCost {
        problem,
        basis: problem.basis()?,
        coarse,
        subspace: &subspace,
    };
    let k = problem.tree.joints();
    let reach = (0..=k)
        .map(|j| (problem.target[j] - problem.start[j]).abs())
        .fold(0.0_f64, f64::max);
    // Rates [rad/s or m/s] of a swing across the motion's reach, or a turn, within the flight.
    let range = (2.0 * std::f64::consts::PI).max(4.0 * reach) / problem.duration;
    let swarm = SwarmConfig {
        iterations: 100,
        particles: PARTICLES,
        ..SwarmConfig::paper(cost.dimension(), range, range)
    };
    let mut root = Stream::new(options.seed);
    let (mut best, mut last): (Option<TreePolished>, Option<TreePolished>) = (None, None);
    let (mut swarms, mut evaluations) = (0, 0);
    // Stages of `starts` swarms until one's polish converges: where the ranges leave a thin feasible set, a
    // swarm's best may sit in a basin from which the polish cannot reach it, and more swarms find one that can.
    let mut bests: Vec<Vec<f64>> = vec![subspace.particular.as_slice().to_vec()];
    let mut optima = Optima::default();
    for _ in 0..STAGES {
        let streams = (0..options.starts).map(|_| root.split()).collect();
        let runs = run_many_until(
            &cost,
            &swarm,
            streams,
            options.parallel,
            Some(SETTLE),
            |_| ControlFlow::Continue(()),
        )?;
        swarms += runs.len();
        evaluations += runs.iter().map(|r| r.evaluations).sum::<usize>();
        for run in &runs {
            bests.push(subspace.lift(&run.best).as_slice().to_vec());
            let polished = polish_coarse_first(
                problem,
                &cost.coarse,
                subspace.lift(&run.best).as_slice(),
                &mut optima,
            )?;
            if polished.converged && best.as_ref().is_none_or(|b| polished.energy < b.energy) {
                best = Some(polished);
            } else if !polished.converged {
                // Where a polish stopped, short of the target or beyond a range, is a start for the reach.
                bests.push(polished.params.clone());
                last = Some(polished);
            }
        }
        if best.is_some() {
            break;
        }
    }
    if let Some(polished) = best {
        return Ok(TreePlan {
            polished,
            swarms,
            evaluations,
        });
    }
    Err(verdict(problem, &bests, swarms, last.as_ref())?)
}

/// The coarse optima a plan has found, where the coarse polishes that led to them passed, and each one's
/// polish on the problem's own integrator.
#[derive(Default)]
struct Optima {
    known: Known,
    fine: Vec<TreePolished>,
}

/// The polish of `start` on the search's coarse integrator, then on the problem's own from there (a step or two:
/// the two optima differ by RK4's error), each Hessian flight of the first a fraction of the second's; from
/// `start` on the problem's own where the coarse polish does not converge. The bests of one basin meet at its
/// coarse optimum: a coarse polish that comes near one found before, or near where an earlier polish passed on
/// its way to one ([`Known::joined`], the two-joint plans' radii), stops there and ends at that optimum's
/// polish, and each coarse optimum is polished once on the problem's own.
fn polish_coarse_first(
    problem: &TreeProblem,
    coarse: &TreeProblem,
    start: &[f64],
    optima: &mut Optima,
) -> Result<TreePolished> {
    let path = RefCell::new(Vec::new());
    let joins = |x: &[f64]| {
        path.borrow_mut().push(x.to_vec());
        optima.known.joined(x)
    };
    let led_to = match polish_tree_until(coarse, start, joins)? {
        TreeOutcome::Joined(k) => k,
        TreeOutcome::Polished(first) if first.converged => {
            let fine = polish_tree(problem, &first.params)?;
            if !fine.converged {
                return polish_tree(problem, start);
            }
            optima.known.optima.push((first.params, first.energy));
            optima.fine.push(fine);
            optima.fine.len() - 1
        }
        TreeOutcome::Polished(_) => return polish_tree(problem, start),
    };
    optima
        .known
        .passed
        .extend(path.into_inner().into_iter().map(|x| (x, led_to)));
    Ok(optima.fine[led_to].clone())
}

/// The error of a plan no polish converged on: [`HoprsError::Infeasible`] where theta(T)'s reach within the
/// ranges from `starts` falls short of the target, [`HoprsError::Undecided`] (with the reach found) where not.
fn verdict(
    problem: &TreeProblem,
    starts: &[Vec<f64>],
    swarms: usize,
    last: Option<&TreePolished>,
) -> Result<HoprsError> {
    let k = problem.tree.joints();
    // The messages name the speed and acceleration bounds only where there are some.
    let limits = if problem.motors().is_empty() {
        "range"
    } else {
        "range, speed and acceleration bound"
    };
    // No polish met the target within the ranges: where theta(T)'s reach from every start falls short of it,
    // the request is refused with the reach found.
    let reach = if problem.limited() {
        let found = tree_reach(problem, starts)?;
        if found.starts > 0
            && !(found.low - REACHED..=found.high + REACHED).contains(&problem.target[k])
        {
            return Ok(HoprsError::Infeasible(format!(
                "theta target {:.6} rad is out of reach: within every joint's {limits} theta(T) spans \
                 [{:.8}, {:.8}] rad (its extremes found by SQP ascent from {} starts: the least-energy motion \
                 that meets the joints' ends, the {} swarms' bests and where their polishes stopped)",
                problem.target[k], found.low, found.high, found.starts, swarms
            )));
        }
        Some(found)
    } else {
        None
    };
    Ok(HoprsError::Undecided(format!(
            "no polish of {} swarms' bests converged to a motion that meets the target within every joint's \
             {limits} (the last stopped {:.3e} rad from theta_f, {:.3e} beyond a range){}: the search cannot \
             tell whether one exists",
            swarms,
            last.map_or(f64::NAN, |p| (p.final_state[k] - problem.target[k]).abs()),
            last.map_or(f64::NAN, |p| p.breach),
            reach.map_or(String::new(), |r| format!(
                "; theta(T) reaches [{:.8}, {:.8}] rad within the ranges from {} starts",
                r.low, r.high, r.starts
            )),
    )))
}
