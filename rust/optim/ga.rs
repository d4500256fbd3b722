//! A real-coded genetic algorithm over a box, the GA of the paper's ref. \[8\]: tournament selection,
//! simulated binary crossover (SBX, Deb & Agrawal 1995), Gaussian mutation and elitism.
//!
//! SBX rather than BLX-alpha: both spread children in proportion to their parents' distance, so the search
//! narrows as the population converges, but SBX concentrates its children near the parents (more so as the
//! distribution index `eta_c` grows) where BLX-alpha draws them uniformly from a wider interval; that
//! refinement is what reaches the known minima of the test functions to `1e-3` and better.
//!
//! The run reports [`Progress`] and returns a [`SwarmResult`] like the swarm, so the planner can treat it as
//! one. Every random draw happens on the driving thread in a fixed order; only the pure cost evaluations run
//! in parallel, each landing at its individual's index, so the outcome does not depend on the thread count.

use std::f64::consts::TAU;
use std::ops::ControlFlow;

use rayon::prelude::*;

use super::rank;
use crate::error::{finite_slice, positive, HoprsError, Result};
use crate::optim::pso::{Progress, Stream, SwarmResult};
use crate::optim::Objective;

/// Settings of the genetic algorithm.
#[derive(Debug, Clone, PartialEq)]
pub struct GaConfig {
    /// Individuals per generation.
    pub population: usize,
    /// Generations bred after the initial population.
    pub generations: usize,
    /// Tournament size `k`: each parent is the fittest of `k` individuals drawn with replacement.
    pub tournament: usize,
    /// Probability that a pair of parents is crossed; otherwise the children are copies of the parents.
    pub crossover_probability: f64,
    /// SBX distribution index `eta_c`: larger keeps children closer to their parents.
    pub distribution_index: f64,
    /// Probability that each gene of a child is mutated.
    pub mutation_probability: f64,
    /// Standard deviation of a gene's Gaussian mutation, relative to the box width in that dimension.
    pub mutation_scale: f64,
    /// The fittest individuals carried unchanged into the next generation (and not evaluated again).
    pub elites: usize,
    /// Lower end of each dimension's range.
    pub lower: Vec<f64>,
    /// Upper end of each dimension's range.
    pub upper: Vec<f64>,
}

/// Largest population accepted; beyond it one generation's memory alone is hundreds of megabytes.
pub const MAX_POPULATION: usize = 1_000_000;
/// Largest generation count accepted.
pub const MAX_GENERATIONS: usize = 100_000_000;

impl GaConfig {
    /// Common settings on the box `[-range, range]^D`: 50 individuals over 150 generations (7250
    /// evaluations, close to the paper swarm's 7515), binary tournaments, SBX with probability 0.9 and
    /// `eta_c = 15`, two elites, and Gaussian mutation with `sigma` a tenth of the box width of one gene in
    /// every other child on average: on the test functions, mutating one gene per child (the textbook `1/D`)
    /// kept the best cost 100 to 1000 times higher, since most children then land too far from their parents
    /// for SBX's refinement to pay.
    pub fn new(dimension: usize, range: f64) -> Self {
        Self {
            population: 50,
            generations: 150,
            tournament: 2,
            crossover_probability: 0.9,
            distribution_index: 15.0,
            mutation_probability: 0.5 / dimension.max(1) as f64,
            mutation_scale: 0.1,
            elites: 2,
            lower: vec![-range; dimension],
            upper: vec![range; dimension],
        }
    }

    /// `D`.
    pub fn dimension(&self) -> usize {
        self.lower.len()
    }

    /// Checks every setting against `dimension`.
    pub fn validate(&self, dimension: usize) -> Result<()> {
        if dimension == 0 {
            return Err(HoprsError::invalid("Objective.dimension", ">= 1", 0));
        }
        if !(2..=MAX_POPULATION).contains(&self.population) {
            return Err(HoprsError::invalid(
                "Ga.population",
                &format!("an integer in [2, {MAX_POPULATION}]"),
                self.population,
            ));
        }
        if !(1..=MAX_GENERATIONS).contains(&self.generations) {
            return Err(HoprsError::invalid(
                "Ga.generations",
                &format!("an integer in [1, {MAX_GENERATIONS}]"),
                self.generations,
            ));
        }
        if !(1..=self.population).contains(&self.tournament) {
            return Err(HoprsError::invalid(
                "Ga.tournament",
                &format!("an integer in [1, Ga.population = {}]", self.population),
                self.tournament,
            ));
        }
        if self.elites >= self.population {
            return Err(HoprsError::invalid(
                "Ga.elites",
                &format!(
                    "an integer in [0, Ga.population - 1 = {}]",
                    self.population - 1
                ),
                self.elites,
            ));
        }
        for (name, value) in [
            ("Ga.crossover_probability", self.crossover_probability),
            ("Ga.mutation_probability", self.mutation_probability),
        ] {
            if !(value.is_finite() && (0.0..=1.0).contains(&value)) {
                return Err(HoprsError::invalid(name, "in [0, 1]", value));
            }
        }
        if !(self.distribution_index.is_finite() && self.distribution_index >= 0.0) {
            return Err(HoprsError::invalid(
                "Ga.distribution_index",
                "finite and >= 0",
                self.distribution_index,
            ));
        }
        positive("Ga.mutation_scale", self.mutation_scale)?;
        finite_slice("Ga.lower", &self.lower, dimension)?;
        finite_slice("Ga.upper", &self.upper, dimension)?;
        if let Some(d) = (0..dimension).find(|&d| self.lower[d] >= self.upper[d]) {
            return Err(HoprsError::invalid(
                &format!("Ga.upper[{d}]"),
                &format!("greater than Ga.lower[{d}] = {}", self.lower[d]),
                self.upper[d],
            ));
        }
        Ok(())
    }
}

/// Evaluates the individuals of `genes` (individual-major) into `costs`, in parallel when `parallel`.
fn evaluate(
    objective: &impl Objective,
    genes: &[f64],
    dimension: usize,
    parallel: bool,
    costs: &mut [f64],
) {
    if parallel {
        // A cost may take less time than handing it to another thread, so the batch is split into as few
        // pieces as keep every thread busy (as the swarm does).
        let piece = costs.len().div_ceil(rayon::current_num_threads());
        costs
            .par_iter_mut()
            .zip(genes.par_chunks(dimension))
            .with_min_len(piece)
            .for_each(|(c, x)| *c = objective.cost(x));
    } else {
        for (c, x) in costs.iter_mut().zip(genes.chunks(dimension)) {
            *c = objective.cost(x);
        }
    }
}

/// A uniform index in `0..n`.
fn pick(stream: &mut Stream, n: usize) -> usize {
    ((stream.uniform() * n as f64) as usize).min(n - 1)
}

/// A standard normal draw by the Box-Muller transform (two uniforms, one normal, so the draw count is fixed).
fn normal(stream: &mut Stream) -> f64 {
    let (u1, u2) = (stream.uniform(), stream.uniform());
    (-2.0 * (1.0 - u1).ln()).sqrt() * (TAU * u2).cos()
}

/// The fittest of `k` individuals drawn with replacement; the first drawn wins a tie.
fn tournament(costs: &[f64], k: usize, stream: &mut Stream) -> usize {
    let mut winner = pick(stream, costs.len());
    for _ in 1..k {
        let rival = pick(stream, costs.len());
        if rank(costs[rival]) < rank(costs[winner]) {
            winner = rival;
        }
    }
    winner
}

/// SBX (Deb & Agrawal 1995), gene by gene: the spread factor `beta` has density
/// `(eta_c + 1) beta^eta_c / 2` inside `[0, 1]` and `(eta_c + 1) / (2 beta^(eta_c + 2))` outside, and the
/// children `((1 +- beta) a + (1 -+ beta) b) / 2` sit symmetrically about the parents' mean.
fn crossover(
    eta: f64,
    a: &[f64],
    b: &[f64],
    stream: &mut Stream,
    one: &mut [f64],
    two: &mut [f64],
) {
    let exponent = 1.0 / (eta + 1.0);
    for d in 0..a.len() {
        let u = stream.uniform();
        let beta = if u <= 0.5 {
            (2.0 * u).powf(exponent)
        } else {
            (0.5 / (1.0 - u)).powf(exponent)
        };
        one[d] = 0.5 * ((1.0 + beta) * a[d] + (1.0 - beta) * b[d]);
        two[d] = 0.5 * ((1.0 - beta) * a[d] + (1.0 + beta) * b[d]);
    }
}

/// Gaussian mutation of each gene with probability `mutation_probability`, then clamping to the box.
fn mutate(config: &GaConfig, child: &mut [f64], stream: &mut Stream) {
    for (d, gene) in child.iter_mut().enumerate() {
        let (lo, hi) = (config.lower[d], config.upper[d]);
        if stream.uniform() < config.mutation_probability {
            *gene += config.mutation_scale * (hi - lo) * normal(stream);
        }
        *gene = gene.clamp(lo, hi);
    }
}

/// The next generation into `next`: the `elites` fittest of `population` (their costs copied into
/// `next_costs`), then children pair by pair: two tournaments, a crossover draw (and the SBX draws when it
/// crosses), mutation of the first child, then of the second unless the generation is already full.
fn breed(
    config: &GaConfig,
    population: &[f64],
    costs: &[f64],
    stream: &mut Stream,
    next: &mut [f64],
    next_costs: &mut [f64],
) {
    let d = config.dimension();
    let mut order: Vec<usize> = (0..costs.len()).collect();
    order.sort_by(|&i, &j| rank(costs[i]).total_cmp(&rank(costs[j])));
    for (e, &i) in order[..config.elites].iter().enumerate() {
        next[e * d..(e + 1) * d].copy_from_slice(&population[i * d..(i + 1) * d]);
        next_costs[e] = costs[i];
    }
    let (mut one, mut two) = (vec![0.0; d], vec![0.0; d]);
    for pair in next[config.elites * d..].chunks_mut(2 * d) {
        let a = &population[tournament(costs, config.tournament, stream) * d..][..d];
        let b = &population[tournament(costs, config.tournament, stream) * d..][..d];
        if stream.uniform() < config.crossover_probability {
            crossover(config.distribution_index, a, b, stream, &mut one, &mut two);
        } else {
            one.copy_from_slice(a);
            two.copy_from_slice(b);
        }
        for (child, genes) in pair.chunks_mut(d).zip([&mut one, &mut two]) {
            mutate(config, genes, stream);
            child.copy_from_slice(genes);
        }
    }
}

/// The individual with the lowest cost (the first on ties).
fn fittest(costs: &[f64]) -> usize {
    crate::optim::pso::first_min(costs.iter().copied())
}

/// Runs the genetic algorithm from `stream`: a uniform initial population in the box (individual by
/// individual, dimension by dimension), then `generations` rounds of `breed` and evaluation of the
/// children. The best individual ever evaluated is kept apart from the population, so it survives even
/// with no elites. `observe` is called on this thread after every generation and may stop the run by
/// returning `ControlFlow::Break`.
pub fn ga(
    objective: &impl Objective,
    config: &GaConfig,
    stream: &Stream,
    parallel: bool,
    mut observe: impl FnMut(Progress<'_>) -> ControlFlow<()>,
) -> Result<SwarmResult> {
    let d = objective.dimension();
    config.validate(d)?;
    let mut stream = stream.clone();
    let n = config.population;
    let mut population: Vec<f64> = (0..n * d)
        .map(|j| stream.between(config.lower[j % d], config.upper[j % d]))
        .collect();
    let mut costs = vec![0.0; n];
    evaluate(objective, &population, d, parallel, &mut costs);
    let g = fittest(&costs);
    let mut best = population[g * d..(g + 1) * d].to_vec();
    let mut best_cost = rank(costs[g]);
    let (mut next, mut next_costs) = (population.clone(), costs.clone());
    let mut history = Vec::with_capacity(config.generations);
    let mut stopped = false;
    for k in 0..config.generations {
        breed(
            config,
            &population,
            &costs,
            &mut stream,
            &mut next,
            &mut next_costs,
        );
        let e = config.elites;
        evaluate(objective, &next[e * d..], d, parallel, &mut next_costs[e..]);
        std::mem::swap(&mut population, &mut next);
        std::mem::swap(&mut costs, &mut next_costs);
        let g = fittest(&costs);
        if rank(costs[g]) < best_cost {
            best_cost = rank(costs[g]);
            best.copy_from_slice(&population[g * d..(g + 1) * d]);
        }
        history.push(best_cost);
        let flow = observe(Progress {
            iteration: k + 1,
            best_cost,
            best: &best,
        });
        if flow.is_break() && k + 1 < config.generations {
            stopped = true;
            break;
        }
    }
    Ok(SwarmResult {
        best,
        best_cost,
        evaluations: n + history.len() * (n - config.elites),
        history,
        stopped,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::optim::testing::{stop_at, Counted, NanRight, Rastrigin, Rosenbrock, Slope, Sphere};

    fn run(
        objective: &impl Objective,
        config: &GaConfig,
        seed: u64,
        parallel: bool,
    ) -> SwarmResult {
        ga(objective, config, &Stream::new(seed), parallel, |_| {
            ControlFlow::Continue(())
        })
        .unwrap()
    }

    fn config(dimension: usize, range: f64, generations: usize) -> GaConfig {
        GaConfig {
            generations,
            ..GaConfig::new(dimension, range)
        }
    }

    #[test]
    fn finds_the_minimum_of_the_sphere() {
        let sphere = Sphere {
            dimension: 4,
            shift: 0.5,
        };
        let r = run(&sphere, &GaConfig::new(4, 2.0), 1, true);
        assert!(r.best_cost < 1e-6, "{}", r.best_cost);
        assert!(
            r.best.iter().all(|v| (v - 0.5).abs() < 1e-3),
            "{:?}",
            r.best
        );
        assert!(r.history.windows(2).all(|w| w[1] <= w[0]));
        assert_eq!(r.history.len(), 150);
    }

    #[test]
    fn finds_the_minimum_of_rosenbrock() {
        let r = run(&Rosenbrock(2), &config(2, 2.0, 400), 3, true);
        assert!(r.best_cost < 1e-4, "{}", r.best_cost);
        assert!(
            r.best.iter().all(|v| (v - 1.0).abs() < 1e-2),
            "{:?}",
            r.best
        );
    }

    #[test]
    fn finds_the_global_minimum_of_rastrigin() {
        // 4850 evaluations from the standard box `[-5.12, 5.12]^2`, with 100 local minima in it.
        let r = run(&Rastrigin(2), &config(2, 5.12, 100), 5, true);
        assert!(r.best_cost < 1e-3, "{}", r.best_cost);
        assert!(r.best.iter().all(|v| v.abs() < 3e-3), "{:?}", r.best);
    }

    #[test]
    fn parallel_and_serial_runs_are_identical() {
        let c = config(4, 5.12, 60);
        let a = run(&Rastrigin(4), &c, 9, true);
        let b = run(&Rastrigin(4), &c, 9, false);
        assert_eq!(a, b);
        let c = GaConfig {
            population: 37,
            elites: 0,
            ..c
        };
        assert_eq!(
            run(&Rastrigin(4), &c, 9, true),
            run(&Rastrigin(4), &c, 9, false)
        );
    }

    #[test]
    fn same_seed_same_result_other_seed_other_result() {
        let c = config(3, 2.0, 40);
        let f = Rosenbrock(3);
        assert_eq!(run(&f, &c, 11, true), run(&f, &c, 11, true));
        assert_ne!(run(&f, &c, 11, true).best, run(&f, &c, 12, true).best);
    }

    #[test]
    fn evaluations_count_every_cost_call() {
        let f = Counted::new(Rosenbrock(2));
        let c = GaConfig {
            population: 21,
            elites: 3,
            ..config(2, 2.0, 30)
        };
        let r = run(&f, &c, 0, true);
        assert_eq!(r.evaluations, f.calls());
        assert_eq!(r.evaluations, 21 + 30 * 18);
    }

    #[test]
    fn stays_in_the_box_and_observer_stops() {
        let mut calls = 0;
        let r = ga(
            &Slope(2),
            &config(2, 2.0, 100),
            &Stream::new(0),
            false,
            stop_at(10, &mut calls),
        )
        .unwrap();
        assert!(r.stopped && calls == 10 && r.history.len() == 10);
        assert!(r.best.iter().all(|&v| v <= 2.0));
        assert!((r.best_cost + 4.0).abs() < 0.1, "{}", r.best_cost);
    }

    #[test]
    fn nan_costs_never_win() {
        for elites in [0, 2] {
            let c = GaConfig {
                elites,
                ..config(1, 2.0, 50)
            };
            let r = run(&NanRight, &c, 2, false);
            assert!(r.best_cost.is_finite() && r.best[0] <= 0.0, "{r:?}");
            assert!(r.best_cost < 1e-3, "{r:?}");
        }
    }

    #[test]
    fn refuses_bad_settings() {
        let f = Rosenbrock(2);
        let base = config(2, 2.0, 10);
        let cases = [
            (
                GaConfig {
                    population: 1,
                    ..base.clone()
                },
                "Ga.population",
            ),
            (
                GaConfig {
                    generations: 0,
                    ..base.clone()
                },
                "Ga.generations",
            ),
            (
                GaConfig {
                    tournament: 51,
                    ..base.clone()
                },
                "Ga.tournament",
            ),
            (
                GaConfig {
                    elites: 50,
                    ..base.clone()
                },
                "Ga.elites",
            ),
            (
                GaConfig {
                    crossover_probability: 1.5,
                    ..base.clone()
                },
                "Ga.crossover_probability",
            ),
            (
                GaConfig {
                    mutation_probability: f64::NAN,
                    ..base.clone()
                },
                "Ga.mutation_probability",
            ),
            (
                GaConfig {
                    distribution_index: -1.0,
                    ..base.clone()
                },
                "Ga.distribution_index",
            ),
            (
                GaConfig {
                    mutation_scale: 0.0,
                    ..base.clone()
                },
                "Ga.mutation_scale",
            ),
            (
                GaConfig {
                    lower: vec![0.0],
                    ..base.clone()
                },
                "Ga.lower",
            ),
            (
                GaConfig {
                    upper: vec![2.0, -2.0],
                    ..base.clone()
                },
                "Ga.upper[1]",
            ),
        ];
        for (c, field) in cases {
            let e = ga(
                &f,
                &c,
                &Stream::new(0),
                false,
                |_| ControlFlow::Continue(()),
            )
            .unwrap_err();
            assert!(e.to_string().contains(field), "{field}: {e}");
        }
        assert!(ga(
            &f,
            &base,
            &Stream::new(0),
            false,
            |_| ControlFlow::Continue(())
        )
        .is_ok());
    }
}
