//! How far `theta(T)` can go within the limits, searched as the optimum is: swarms over the motions that meet
//! `psi(T) = psi_f` and `l(T) = l_f` ([`Subspace`]), each pushing `theta(T)` one way against the search's
//! penalty on the limits, then the SQP of [`extreme`] from the most extreme of their bests.
//!
//! One SQP from one start finds a local extreme: the motion within the limits that a refusal once started from
//! reaches a `theta(T)` that other motions pass (a hop whose reach from there ends at 0.0083 rad plans 0.009).
//! A refusal rests on these extremes, so they are sought with the optimum's care: as many swarms, on streams
//! of their own.

use std::ops::ControlFlow;

use rayon::prelude::*;

use crate::error::Result;
use crate::optim::pso::{first_min, rank, Settle, Stream, SwarmConfig};
use crate::optim::Objective;
use crate::planning::problem::limits::LimitSet;
use crate::planning::problem::objective::Planner;
use crate::planning::problem::subspace::Subspace;
use crate::planning::solvers::extreme::{extreme, extreme_sampled, Extreme};
use crate::planning::solvers::polish::PolishSettings;
use crate::planning::solvers::search::{Method, Search};

/// Most starts, the most extreme first, from which [`extreme`] runs on the search's integrator; the one that
/// goes furthest is run once more on the problem's. Where one start in three reaches the furthest extreme
/// (the hop of `tests/test_limits.py`), all 24 miss it about once in 17,000 refusals.
pub const REACH_STARTS: usize = 24;

/// Sample times per knot interval of the limits in the steps of the SQPs from the starts, on the search's
/// integrator: a quarter of the reported extreme's, which starts from the furthest of them.
const START_SAMPLES: usize = 8;

/// Where two extremes of `theta(T)` are one: their values this close (radians).
const SAME_THETA: f64 = 1e-9;

/// `theta(T)` with a sign, plus the search's penalty on the limits: what a reach swarm minimises, over the
/// subspace's coordinates.
struct SignedTheta<'a> {
    planner: &'a Planner,
    subspace: &'a Subspace,
    sign: f64,
}

impl Objective for SignedTheta<'_> {
    fn dimension(&self) -> usize {
        self.subspace.dimension()
    }

    fn cost(&self, y: &[f64]) -> f64 {
        self.subspace.with_lifted(y, |lambda| {
            self.planner.final_state(lambda).map_or(f64::INFINITY, |q| {
                rank(self.sign * q.z + self.planner.limit_penalty(lambda, None))
            })
        })
    }
}

/// The swarms and SQPs of one reach search.
pub struct ReachSearch<'a> {
    /// The problem's planner, for the extreme that is reported.
    pub planner: &'a Planner,
    /// The search's planner (coarse, with the limit penalty), for the swarms and the first SQPs.
    pub searcher: &'a Planner,
    /// The limits.
    pub limits: &'a LimitSet,
    /// The swarm.
    pub swarm: &'a SwarmConfig,
    /// When a swarm has settled.
    pub settle: Option<Settle>,
    /// Evaluate in parallel.
    pub parallel: bool,
    /// The polish's tolerances, for the SQPs.
    pub settings: &'a PolishSettings,
}

impl ReachSearch<'_> {
    /// The highest (or lowest) `theta(T)` found within the limits: [`extreme`] from `within` (a motion within
    /// them) on the problem's integrator, and on the search's from [`REACH_STARTS`] starts: the most extreme
    /// (by the swarms' cost) half of `known` (the optimum search's bests: motions pushed toward the target),
    /// then the most extreme bests of one swarm per stream; the furthest of those is polished once more on the
    /// problem's. Of the converged extremes the furthest is kept (`within`'s where none converged).
    pub fn extreme(
        &self,
        within: &[f64],
        highest: bool,
        streams: Vec<Stream>,
        known: &[Vec<f64>],
    ) -> Result<Extreme> {
        let subspace = Subspace::new(self.planner)?;
        let sign = if highest { -1.0 } else { 1.0 };
        let objective = SignedTheta {
            planner: self.searcher,
            subspace: &subspace,
            sign,
        };
        let starts = self.starts(&objective, &subspace, streams, known)?;
        let further = |e: &Extreme, than: &Extreme| sign * (e.theta - than.theta) < -SAME_THETA;
        let from_within = extreme(self.planner, self.limits, within, highest, self.settings)?;
        let one = |s: &Vec<f64>| {
            extreme_sampled(
                self.searcher,
                self.limits,
                s,
                highest,
                self.settings,
                START_SAMPLES,
            )
        };
        let coarse: Vec<Extreme> = if self.parallel {
            starts.par_iter().map(one).collect::<Result<_>>()?
        } else {
            starts.iter().map(one).collect::<Result<_>>()?
        };
        let converged: Vec<&Extreme> = coarse.iter().filter(|e| e.converged).collect();
        let mut kept = from_within;
        if !converged.is_empty() {
            let k = first_min(converged.iter().map(|e| sign * e.theta));
            let refined = extreme(
                self.planner,
                self.limits,
                &converged[k].params,
                highest,
                self.settings,
            )?;
            if refined.converged && (!kept.converged || further(&refined, &kept)) {
                kept = refined;
            }
        }
        Ok(kept)
    }

    /// Up to [`REACH_STARTS`] distinct starts for the SQPs: half the most extreme of `known` by `objective`'s
    /// cost, then the bests of one swarm on `objective` per stream, the most extreme first.
    fn starts(
        &self,
        objective: &SignedTheta<'_>,
        subspace: &Subspace,
        streams: Vec<Stream>,
        known: &[Vec<f64>],
    ) -> Result<Vec<Vec<f64>>> {
        let search = Search {
            method: Method::Pso,
            swarm: self.swarm,
            settle: self.settle,
            streams,
            parallel: self.parallel,
        };
        let no_gradient = |_: &[f64], _: &mut [f64]| f64::INFINITY;
        let runs = search.run(objective, &no_gradient, |_| ControlFlow::Continue(()))?;
        // Half the starts from each source, the most extreme of each first (a stable sort: among equal costs
        // the earlier one, whatever the thread count): the optimum's bests all lean toward the target and
        // often into one basin, the reach's swarms spread wider.
        let ranked = |mut candidates: Vec<(f64, Vec<f64>)>| {
            candidates.sort_by(|a, b| a.0.total_cmp(&b.0));
            candidates.into_iter().map(|(_, lambda)| lambda)
        };
        let from_known = ranked(
            known
                .iter()
                .map(|lambda| (objective.cost(&subspace.project(lambda)), lambda.clone()))
                .collect(),
        );
        let from_swarms = ranked(
            runs.iter()
                .map(|r| (r.best_cost, subspace.lift(&r.best)))
                .collect(),
        );
        let mut starts: Vec<Vec<f64>> = Vec::new();
        for lambda in from_known.take(REACH_STARTS / 2).chain(from_swarms) {
            if starts.len() == REACH_STARTS {
                break;
            }
            if !starts.contains(&lambda) {
                starts.push(lambda);
            }
        }
        Ok(starts)
    }
}
