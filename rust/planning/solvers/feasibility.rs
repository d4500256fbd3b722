//! Whether any motion within the robot's limits can meet the linear part of a request.
//!
//! Everything but `theta(T)` is linear in the knot values: `psi(T) = psi_f` and `l(T) = l_f` are the affine
//! set of [`Subspace`], and each limit at a fixed time is a half-space. Finding a point of their intersection
//! is a least distance program over the subspace; the limits at sample times are a relaxation of the exact
//! set, so a program without solution proves that no motion exists, and one with a solution is refined by
//! adding the exact extremes it breaks. `theta(T)` is then the one nonlinear condition
//! ([`continuation`](crate::planning::solvers::continuation)).

use nalgebra::DVector;

use crate::error::{HoprsError, Result};
use crate::optim::nnls::least_distance;
use crate::planning::problem::limits::{Bounded, LimitSet};
use crate::planning::problem::objective::Planner;
use crate::planning::problem::subspace::Subspace;

/// Sample times per knot interval of the first relaxation.
const SAMPLES: usize = 8;

/// A limit counts as held when broken by at most this much.
pub(crate) const HELD: f64 = 1e-12;

/// The `lambda` nearest the affine set's origin that meets the linear terminal conditions and every limit
/// but `skip`, or `None` where the limits at sample times already exclude every motion (a proof that none
/// exists). Where the rounds of refinement run out before every extreme holds, the last point is returned.
fn linear_point(
    limits: &LimitSet,
    subspace: &Subspace,
    skip: Option<usize>,
) -> Option<DVector<f64>> {
    let (origin, z) = (subspace.origin(), subspace.basis());
    let mut rows = limits.sample_rows(SAMPLES, skip);
    let mut lambda = origin.clone();
    for _ in 0..30 {
        let g = nalgebra::DMatrix::from_rows(
            &rows.iter().map(|(r, _)| r.transpose()).collect::<Vec<_>>(),
        );
        let f = DVector::from_iterator(rows.len(), rows.iter().map(|(r, h)| h - r.dot(origin)));
        let ld = least_distance(&(&g * z), &f)?;
        lambda = origin + z * ld.z;
        let broken: Vec<_> = limits
            .constraints(lambda.as_slice())
            .into_iter()
            .filter(|c| Some(c.limit) != skip && c.margin < -HELD)
            .collect();
        if broken.is_empty() {
            break;
        }
        rows.extend(broken.into_iter().map(|c| (c.row, c.rhs)));
    }
    Some(lambda)
}

/// A `lambda` that meets `psi(T) = psi_f`, `l(T) = l_f` and every limit, or [`HoprsError::Infeasible`]
/// naming the limits without which a motion would exist.
pub fn within_limits(planner: &Planner, limits: &LimitSet) -> Result<DVector<f64>> {
    let subspace = Subspace::new(planner)?;
    if let Some(lambda) = linear_point(limits, &subspace, None) {
        return Ok(lambda);
    }
    let in_way: Vec<String> = (0..limits.bounds.len())
        .filter(|&b| linear_point(limits, &subspace, Some(b)).is_some())
        .map(|b| limits.bounds[b].describe())
        .collect();
    let p = planner.problem();
    let reason = if in_way.is_empty() {
        format!(
            "the limits together ({})",
            limits
                .bounds
                .iter()
                .map(Bounded::describe)
                .collect::<Vec<_>>()
                .join(", ")
        )
    } else {
        in_way.join(" and ")
    };
    Err(HoprsError::Infeasible(format!(
        "no motion within the robot's limits moves psi from {} to {} rad and l from {} to {} m in {} s: \
         {reason} {} in the way",
        short(p.start.x),
        short(p.target.x),
        short(p.start.y),
        short(p.target.y),
        short(p.duration),
        if in_way.len() == 1 { "is" } else { "are" }
    )))
}

/// `x` to four decimals without trailing zeros, for messages: `-0.7854`, `0.25`, `5`.
pub(crate) fn short(x: f64) -> String {
    let text = format!("{x:.4}");
    let text = text.trim_end_matches('0').trim_end_matches('.');
    if text == "-0" {
        "0".into()
    } else {
        text.into()
    }
}
