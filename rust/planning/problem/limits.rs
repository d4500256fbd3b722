//! The robot's limits as linear inequalities in the control values (SPEC "Structure worth exploiting").
//!
//! `u(t)` and `du/dt` are linear in `lambda`, and `psi(t) - psi_0`, `l(t) - l_0` are integrals of `u`, so a
//! servo's command `r + tau u` is linear in `lambda` too. On a
//! knot interval a spline control is a cubic, so each limited quantity is a polynomial of degree at most 4
//! whose extremes lie at the interval's ends or where its derivative (degree at most 3) changes sign. A
//! Fourier control and its slope are trigonometric polynomials over all of `[0, T]` (a position adds
//! `a_0 t`), whose extremes lie at `0`, at `T` (nothing pins them) or where the derivative, again a
//! trigonometric polynomial, changes sign ([`Trigonometric::sign_changes`]). At a given `lambda` the limits
//! are therefore exactly the finite set of inequalities `row . lambda <= rhs` at those points: the polish
//! enforces them at every instant, and the set is found anew at every iterate.

use nalgebra::DVector;

use crate::controls::basis::SplineBasis;
use crate::controls::fourier::FourierBasis;
use crate::controls::roots::sign_changes;
use crate::controls::spline::{piece_derivative, piece_integral, piece_value, Piece};
use crate::controls::trigonometric::Trigonometric;
use crate::controls::Controls;
use crate::dynamics::limits::Limits;
use crate::planning::problem::definition::Problem;

/// One limit of the robot on one control.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Limit {
    /// `psi(t)` within `Limits.hip`.
    Hip,
    /// `l(t)` within `Limits.leg`.
    Leg,
    /// `|u_k(t)| <= Limits.speed[k]`.
    Speed(usize),
    /// `|du_k/dt| <= Limits.acceleration[k]`.
    Acceleration(usize),
    /// Joint `k`'s servo command `r_k(t) + tau_k u_k(t)` within its range (`Limits.command_lead[k]`).
    Command(usize),
}

/// What of a control a limit bounds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Order {
    /// Its integral, the joint's position.
    Integral,
    /// Its integral led by a multiple of its value, `r + tau u`: a servo's position command.
    Led,
    /// Its value, the motor's speed.
    Value,
    /// Its slope, the motor's acceleration.
    Slope,
}

impl Order {
    /// The quantity and its second time derivative at `s` on a piece whose control is `p`, from `position`
    /// (the integral at the interval's start); `lead` is the `tau` of [`Order::Led`].
    fn value(self, p: &Piece, position: f64, s: f64, lead: f64) -> (f64, f64) {
        match self {
            Self::Integral => (position + piece_integral(p, s), piece_derivative(p, s)),
            Self::Led => (
                position + piece_integral(p, s) + lead * piece_value(p, s),
                piece_derivative(p, s) + lead * (2.0 * p[2] + 6.0 * p[3] * s),
            ),
            Self::Value => (piece_value(p, s), 2.0 * p[2] + 6.0 * p[3] * s),
            Self::Slope => (piece_derivative(p, s), 6.0 * p[3]),
        }
    }

    /// The quantity's time derivative as a polynomial of degree at most 3, whose sign changes are the
    /// quantity's interior extremes.
    fn slope(self, p: &Piece, lead: f64) -> [f64; 4] {
        match self {
            Self::Integral => *p,
            Self::Led => [
                p[0] + lead * p[1],
                p[1] + lead * 2.0 * p[2],
                p[2] + lead * 3.0 * p[3],
                p[3],
            ],
            Self::Value => [p[1], 2.0 * p[2], 3.0 * p[3], 0.0],
            Self::Slope => [2.0 * p[2], 6.0 * p[3], 0.0, 0.0],
        }
    }
}

impl Limit {
    /// The name of the limit in [`Limits`], with the control's index for the motors' bounds.
    pub fn name(self) -> String {
        match self {
            Self::Hip => "hip".into(),
            Self::Leg => "leg".into(),
            Self::Speed(k) => format!("speed[{k}]"),
            Self::Acceleration(k) => format!("acceleration[{k}]"),
            Self::Command(k) => format!("command[{k}]"),
        }
    }

    /// The control it bounds: 0 for `u1` and `psi`, 1 for `u2` and `l`.
    pub fn control(self) -> usize {
        match self {
            Self::Hip => 0,
            Self::Leg => 1,
            Self::Speed(k) | Self::Acceleration(k) | Self::Command(k) => k,
        }
    }

    fn order(self) -> Order {
        match self {
            Self::Hip | Self::Leg => Order::Integral,
            Self::Speed(_) => Order::Value,
            Self::Acceleration(_) => Order::Slope,
            Self::Command(_) => Order::Led,
        }
    }
}

/// A limit with its bounds `low <= f(t) <= high`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bounded {
    /// Which limit.
    pub limit: Limit,
    /// The lower bound.
    pub low: f64,
    /// The upper bound.
    pub high: f64,
    /// The servo's lag `tau` (s) a [`Limit::Command`] leads the joint by; zero for the others.
    pub lead: f64,
}

impl Bounded {
    /// The limit in words, e.g. `leg in [0, 0.5] m` or `speed |u1| <= 0.2 rad/s`.
    pub fn describe(&self) -> String {
        let unit = ["rad", "m"][self.limit.control()];
        match self.limit {
            Limit::Hip | Limit::Leg => {
                format!(
                    "{} in [{}, {}] {unit}",
                    self.limit.name(),
                    self.low,
                    self.high
                )
            }
            Limit::Speed(k) => format!("speed |u{}| <= {} {unit}/s", k + 1, self.high),
            Limit::Acceleration(k) => {
                format!("acceleration |du{}/dt| <= {} {unit}/s^2", k + 1, self.high)
            }
            Limit::Command(k) => format!(
                "{} {} + {} s u{} in [{}, {}] {unit}",
                self.limit.name(),
                ["psi", "l"][k],
                self.lead,
                k + 1,
                self.low,
                self.high
            ),
        }
    }
}

/// Every limit that is set, in a fixed order: hip, leg, speeds, accelerations, the servos' commands (a
/// command lead of zero, or one of a joint without a range, adds nothing).
pub fn bounded(limits: &Limits) -> Vec<Bounded> {
    let mut out = Vec::new();
    let mut push = |limit, (low, high)| {
        out.push(Bounded {
            limit,
            low,
            high,
            lead: 0.0,
        });
    };
    if let Some(r) = limits.hip {
        push(Limit::Hip, r);
    }
    if let Some(r) = limits.leg {
        push(Limit::Leg, r);
    }
    if let Some((s1, s2)) = limits.speed {
        push(Limit::Speed(0), (-s1, s1));
        push(Limit::Speed(1), (-s2, s2));
    }
    if let Some((a1, a2)) = limits.acceleration {
        push(Limit::Acceleration(0), (-a1, a1));
        push(Limit::Acceleration(1), (-a2, a2));
    }
    for (k, (range, lead)) in [limits.hip, limits.leg]
        .into_iter()
        .zip(limits.leads())
        .enumerate()
    {
        if let Some((low, high)) = range.filter(|_| lead > 0.0) {
            out.push(Bounded {
                limit: Limit::Command(k),
                low,
                high,
                lead,
            });
        }
    }
    out
}

/// How near a pinned end (relative to its knot interval) an interior extreme of a position is left to the
/// pinned slope ([`LimitSet::beside_pinned_end`]): a dip of at most `|c| (h / 50)^4 / 24`, which the polish
/// still sees in its exact violation and does not call converged.
const NEAR_PINNED_END: f64 = 2e-2;

/// True where a position `at` of an end of the motion is on `bound`'s upper (or lower) bound, to within the
/// margin at which the polish counts a limit active (`1e-9`): the end position is the target's, met only as
/// the polish converges.
fn on_bound(bound: &Bounded, at: f64, upper: bool) -> bool {
    let tolerance = 1e-9 * bound.low.abs().max(bound.high.abs()).max(1.0);
    if upper {
        at >= bound.high - tolerance
    } else {
        at <= bound.low + tolerance
    }
}

/// One inequality `row . lambda <= rhs` at a point where a limit may be at its worst.
#[derive(Debug, Clone, PartialEq)]
pub struct Constraint {
    /// Index of the limit in [`LimitSet::bounds`].
    pub limit: usize,
    /// True for the upper bound, false for the lower.
    pub upper: bool,
    /// The time of the point.
    pub time: f64,
    /// The coefficients over `lambda` (`D` entries).
    pub row: DVector<f64>,
    /// The right side.
    pub rhs: f64,
    /// `rhs - row . lambda` at the `lambda` the point was found for: `>= 0` where the limit holds.
    pub margin: f64,
    /// At an interior extreme: the Hessian of the constraint `max_t f(t; lambda) <= bound` in `lambda` as the
    /// point moves with `lambda`, `-a a^T / f''` with `a = d f'(t*) / d lambda` (the envelope theorem);
    /// `(a, -1 / f'')` signed for the side.
    pub turn: Option<(DVector<f64>, f64)>,
}

/// The lowest and highest value of a limited quantity over the motion, and when.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Extent {
    /// The limit and its bounds.
    pub bounded: Bounded,
    /// `min_t f(t)` and its time.
    pub lowest: (f64, f64),
    /// `max_t f(t)` and its time.
    pub highest: (f64, f64),
}

impl Extent {
    /// The worst margin, `min(lowest - low, high - highest)`: negative where the limit is broken.
    pub fn margin(&self) -> f64 {
        (self.lowest.0 - self.bounded.low).min(self.bounded.high - self.highest.0)
    }
}

/// The shape of the controls, which decides where a limited quantity can be at its extreme.
#[derive(Debug, Clone)]
enum Shape {
    /// Natural splines, pinned to zero at both ends: on each knot interval the quantity is a polynomial of
    /// degree at most 4. A point is a knot interval and the time within it.
    Spline {
        basis: SplineBasis,
        widths: Vec<f64>,
        /// `cumulative[i * n + j] = integral_0^{t_i} phi_j`.
        cumulative: Vec<f64>,
        /// `first_cumulative[i] = integral_0^{t_i} phi_0`, for a first knot value.
        first_cumulative: Vec<f64>,
    },
    /// A Fourier series, free at both ends: over all of `[0, T]` the quantity is a trigonometric polynomial
    /// (plus `a_0 t` for a position). A point is the one span `[0, T]` and the time.
    Fourier {
        basis: FourierBasis,
        /// The integrator's breakpoints, which place the samples.
        breakpoints: Vec<f64>,
    },
}

/// The coefficients over one control's Fourier coefficients of a limited quantity of `order` at `t`, and of
/// its first and second time derivatives: `1, cos(k w t), sin(k w t)` and their derivatives and integrals
/// (for a servo's command, the position's led by `lead` times the control's).
fn fourier_rows(basis: &FourierBasis, order: Order, t: f64, lead: f64) -> [DVector<f64>; 3] {
    if order == Order::Led {
        let [p, dp, ddp] = fourier_rows(basis, Order::Integral, t, 0.0);
        let [u, du, ddu] = fourier_rows(basis, Order::Value, t, 0.0);
        return [p + &u * lead, dp + du * lead, ddp + ddu * lead];
    }
    let n = basis.len();
    let omega = 2.0 * std::f64::consts::PI / basis.duration();
    // The derivatives of order -1 (the integral from 0) to 3 of the constant and of cos and sin.
    let first = match order {
        Order::Integral | Order::Led => 0,
        Order::Value => 1,
        Order::Slope => 2,
    };
    let mut rows = [DVector::zeros(n), DVector::zeros(n), DVector::zeros(n)];
    let constant = [t, 1.0, 0.0, 0.0, 0.0];
    for (r, row) in rows.iter_mut().enumerate() {
        row[0] = constant[first + r];
    }
    basis.harmonics_at(t, |k, cos, sin| {
        let kw = k as f64 * omega;
        let cos_derivatives = [sin / kw, cos, -kw * sin, -kw * kw * cos, kw * kw * kw * sin];
        let sin_derivatives = [
            (1.0 - cos) / kw,
            sin,
            kw * cos,
            -kw * kw * sin,
            -kw * kw * kw * cos,
        ];
        for (r, row) in rows.iter_mut().enumerate() {
            row[2 * k - 1] = cos_derivatives[first + r];
            row[2 * k] = sin_derivatives[first + r];
        }
    });
    rows
}

/// The limits of a problem, ready to be evaluated at any `lambda`.
#[derive(Debug, Clone)]
pub struct LimitSet {
    /// The limits that are set.
    pub bounds: Vec<Bounded>,
    shape: Shape,
    start: [f64; 2],
}

impl LimitSet {
    /// The limits of `problem`'s robot over the knot values of `controls`, its control basis; `None` where
    /// none is set.
    pub fn new(problem: &Problem, controls: &Controls) -> Option<Self> {
        let bounds = bounded(&problem.robot.limits);
        if bounds.is_empty() {
            return None;
        }
        let shape = match controls {
            Controls::Spline(basis) => {
                let knots = basis.knots();
                let widths: Vec<f64> = knots.windows(2).map(|w| w[1] - w[0]).collect();
                let n = basis.len();
                let mut cumulative = vec![0.0; (widths.len() + 1) * n];
                let mut first_cumulative = vec![0.0; widths.len() + 1];
                for (i, h) in widths.iter().enumerate() {
                    for j in 0..n {
                        cumulative[(i + 1) * n + j] =
                            cumulative[i * n + j] + piece_integral(basis.cardinal_piece(j, i), *h);
                    }
                    first_cumulative[i + 1] =
                        first_cumulative[i] + piece_integral(basis.first_piece(i), *h);
                }
                Shape::Spline {
                    basis: basis.clone(),
                    widths,
                    cumulative,
                    first_cumulative,
                }
            }
            Controls::Fourier { basis, breakpoints } => Shape::Fourier {
                basis: basis.clone(),
                breakpoints: breakpoints.clone(),
            },
        };
        Some(Self {
            bounds,
            shape,
            start: [problem.start.x, problem.start.y],
        })
    }

    /// Values per control.
    fn len(&self) -> usize {
        match &self.shape {
            Shape::Spline { basis, .. } => basis.len(),
            Shape::Fourier { basis, .. } => basis.len(),
        }
    }

    /// The time of the point `s` of `span`.
    fn time(&self, span: usize, s: f64) -> f64 {
        match &self.shape {
            Shape::Spline { basis, .. } => basis.knots()[span] + s,
            Shape::Fourier { .. } => s,
        }
    }

    /// True where the point `s` of `span` is inside it, not at an end.
    fn interior(&self, span: usize, s: f64) -> bool {
        match &self.shape {
            Shape::Spline { widths, .. } => s > 0.0 && s < widths[span],
            Shape::Fourier { basis, .. } => s > 0.0 && s < basis.duration(),
        }
    }

    /// The first knot value of control `k`: zero but for a spline that starts from a moving motor.
    fn start_control(&self, k: usize) -> f64 {
        match &self.shape {
            Shape::Spline { basis, .. } => basis.start(k),
            Shape::Fourier { .. } => 0.0,
        }
    }

    /// The limited quantity's value at `lambda = 0` at the point `s` of `span`: the start for a position,
    /// zero for the motors, plus the part of a first knot value `s_k phi_0`.
    fn offset(&self, bound: &Bounded, span: usize, s: f64) -> f64 {
        let order = bound.limit.order();
        let k = bound.limit.control();
        let base = if matches!(order, Order::Integral | Order::Led) {
            self.start[k]
        } else {
            0.0
        };
        let start = self.start_control(k);
        let Shape::Spline {
            basis,
            first_cumulative,
            ..
        } = &self.shape
        else {
            return base;
        };
        if start == 0.0 {
            return base;
        }
        let c = basis.first_piece(span);
        base + start
            * match order {
                Order::Integral => first_cumulative[span] + piece_integral(c, s),
                Order::Led => {
                    first_cumulative[span] + piece_integral(c, s) + bound.lead * piece_value(c, s)
                }
                Order::Value => piece_value(c, s),
                Order::Slope => piece_derivative(c, s),
            }
    }

    /// Calls `visit(bound, span, s, f, f'')` at every point of the motion where a limited quantity `f`
    /// may be at its extreme: the ends of the spans where they are free and the interior points where `f'`
    /// changes sign; `s` is the time within the span.
    fn for_each_extreme(&self, lambda: &[f64], mut visit: impl FnMut(usize, usize, f64, f64, f64)) {
        let n = self.len();
        match &self.shape {
            Shape::Spline { basis, widths, .. } => {
                // The knots count but t_0, and t_N for a speed, where the spline is pinned.
                let last = widths.len() - 1;
                for (b, bound) in self.bounds.iter().enumerate() {
                    let k = bound.limit.control();
                    let values = &lambda[k * n..(k + 1) * n];
                    let order = bound.limit.order();
                    let mut position = self.start[k];
                    for (i, &h) in widths.iter().enumerate() {
                        let p = basis.control_piece(k, values, i);
                        let f = |s: f64| order.value(&p, position, s, bound.lead);
                        let slope = order.slope(&p, bound.lead);
                        if i > 0 || order == Order::Slope {
                            let (v, c) = f(0.0);
                            visit(b, i, 0.0, v, c);
                        }
                        let (roots, count) = sign_changes(&slope, 0.0, h);
                        for &s in &roots[..count] {
                            let (v, c) = f(s);
                            visit(b, i, s, v, c);
                        }
                        if i == last && order != Order::Value {
                            let (v, c) = f(h);
                            visit(b, i, h, v, c);
                        }
                        position += piece_integral(&p, h);
                    }
                }
            }
            Shape::Fourier { basis, .. } => {
                // Nothing pins a Fourier series: both ends count for every quantity.
                let duration = basis.duration();
                let omega = 2.0 * std::f64::consts::PI / duration;
                for (b, bound) in self.bounds.iter().enumerate() {
                    let k = bound.limit.control();
                    let values = DVector::from_column_slice(&lambda[k * n..(k + 1) * n]);
                    let order = bound.limit.order();
                    let control = Trigonometric::from_coefficients(omega, values.as_slice());
                    let slope = match order {
                        Order::Integral => control,
                        Order::Led => control.led(bound.lead),
                        Order::Value => control.derivative(),
                        Order::Slope => control.derivative().derivative(),
                    };
                    let offset = self.offset(bound, 0, 0.0);
                    let times = std::iter::once(0.0)
                        .chain(slope.sign_changes(0.0, duration))
                        .chain(std::iter::once(duration));
                    for t in times {
                        let [value, _, curve] = fourier_rows(basis, order, t, bound.lead);
                        visit(b, 0, t, offset + value.dot(&values), curve.dot(&values));
                    }
                }
            }
        }
    }

    /// The coefficients over `lambda` of the limit `bound`'s quantity at time `s` of `span`, and of its
    /// time derivative.
    fn rows(&self, bound: usize, span: usize, s: f64) -> (DVector<f64>, DVector<f64>) {
        let n = self.len();
        let Bounded { limit, lead, .. } = self.bounds[bound];
        let offset = limit.control() * n;
        let mut row = DVector::zeros(2 * n);
        let mut turn = DVector::zeros(2 * n);
        match &self.shape {
            Shape::Spline {
                basis, cumulative, ..
            } => {
                for j in 0..n {
                    let c: &Piece = basis.cardinal_piece(j, span);
                    let (value, slope) = match limit.order() {
                        Order::Integral => (
                            cumulative[span * n + j] + piece_integral(c, s),
                            piece_value(c, s),
                        ),
                        Order::Led => (
                            cumulative[span * n + j]
                                + piece_integral(c, s)
                                + lead * piece_value(c, s),
                            piece_value(c, s) + lead * piece_derivative(c, s),
                        ),
                        Order::Value => (piece_value(c, s), piece_derivative(c, s)),
                        Order::Slope => (piece_derivative(c, s), 2.0 * c[2] + 6.0 * c[3] * s),
                    };
                    row[offset + j] = value;
                    turn[offset + j] = slope;
                }
            }
            Shape::Fourier { basis, .. } => {
                let [value, slope, _] = fourier_rows(basis, limit.order(), s, lead);
                row.rows_mut(offset, n).copy_from(&value);
                turn.rows_mut(offset, n).copy_from(&slope);
            }
        }
        (row, turn)
    }

    /// The inequalities at `lambda`: at every candidate extreme, one for each bound it may break (an end of a
    /// span both, an interior maximum the upper, an interior minimum the lower).
    pub fn constraints(&self, lambda: &[f64]) -> Vec<Constraint> {
        let mut out = Vec::new();
        let mut points = Vec::new();
        self.for_each_extreme(lambda, |b, i, s, f, curve| points.push((b, i, s, f, curve)));
        for (b, i, s, f, curve) in points {
            let bound = self.bounds[b];
            let interior = self.interior(i, s);
            if interior && self.beside_pinned_end(b, i, s, lambda) {
                continue;
            }
            let (row, turn) = self.rows(b, i, s);
            if row.amax() == 0.0 {
                continue;
            }
            let offset = self.offset(&bound, i, s);
            for upper in [true, false] {
                if interior && ((upper && curve > 0.0) || (!upper && curve < 0.0)) {
                    continue;
                }
                let sign = if upper { 1.0 } else { -1.0 };
                let (rhs, margin) = if upper {
                    (bound.high - offset, bound.high - f)
                } else {
                    (offset - bound.low, f - bound.low)
                };
                // The envelope's curvature -a a^T / f'' for the signed quantity, where it is a strict extreme.
                let signed_curve = sign * curve;
                let turn =
                    (interior && signed_curve < 0.0).then(|| (&turn * sign, -1.0 / signed_curve));
                out.push(Constraint {
                    limit: b,
                    upper,
                    time: self.time(i, s),
                    row: &row * sign,
                    rhs,
                    margin,
                    turn,
                });
            }
        }
        self.pinned_slopes(lambda, &mut out);
        out
    }

    /// The first term of the position near each end of the motion, `q_end + (r . lambda) c(t)` with `c >= 0`,
    /// as `(span, s, r)`: for a spline, pinned to zero there, `r = u'` and `c = (t - t_end)^2 / 2`; for a
    /// Fourier series `r = u(0)`, `c = t` at the start and `r = -u(T)`, `c = T - t` at the end.
    fn end_slopes(&self, k: usize) -> [(usize, f64, DVector<f64>); 2] {
        let n = self.len();
        let row = |coefficients: &dyn Fn(usize) -> f64| {
            let mut row = DVector::zeros(2 * n);
            for j in 0..n {
                row[k * n + j] = coefficients(j);
            }
            row
        };
        match &self.shape {
            Shape::Spline { basis, widths, .. } => {
                let last = widths.len() - 1;
                [(0, 0.0), (last, widths[last])].map(|(interval, s)| {
                    let r = row(&|j| piece_derivative(basis.cardinal_piece(j, interval), s));
                    (interval, s, r)
                })
            }
            Shape::Fourier { basis, .. } => {
                let duration = basis.duration();
                let mut phi = vec![0.0; n];
                basis.values_at(0.0, &mut phi);
                let start = row(&|j| phi[j]);
                basis.values_at(duration, &mut phi);
                let end = -row(&|j| phi[j]);
                [(0, 0.0, start), (0, duration, end)]
            }
        }
    }

    /// The net change of control `k`'s integral, `w . lambda_k`.
    fn integral(&self, k: usize, lambda: &[f64]) -> f64 {
        let n = self.len();
        let weights = match &self.shape {
            Shape::Spline { basis, .. } => basis.weights(),
            Shape::Fourier { basis, .. } => basis.weights(),
        };
        weights.dot(&DVector::from_column_slice(&lambda[k * n..(k + 1) * n]))
    }

    /// Where the start or the target sits on a bound of the hip or the leg, the position's first term must
    /// point inside ([`LimitSet::end_slopes`]): near `t_0` a spline's position is `q_0 + u'(t_0) t^2 / 2` (the
    /// control starts at zero), a Fourier series' `q_0 + u(0) t`, and likewise near `t_N`. Without these rows
    /// the extreme next to the end shrinks into it as the motion approaches the bound, and its row vanishes
    /// with it.
    /// The position of control `k` at `t_N` and the slope there of a first knot value's fixed part.
    fn end_position(&self, k: usize, lambda: &[f64]) -> (f64, f64) {
        // The position at t_N is the start plus the control's integral, w . lambda_k.
        let start = self.start_control(k);
        let mut end = self.start[k] + self.integral(k, lambda);
        // A control that starts from a first knot value moves the position by `s_k t` at once (it points
        // inside, Problem says), and its fixed part turns the end's slope.
        let mut fixed_slope = 0.0;
        if let Shape::Spline { basis, widths, .. } = &self.shape {
            if start != 0.0 {
                end += basis.start_integral(k);
                let last = widths.len() - 1;
                fixed_slope = start * piece_derivative(basis.first_piece(last), widths[last]);
            }
        }
        (end, fixed_slope)
    }

    /// True for an interior extreme of a spline's position within [`NEAR_PINNED_END`] of an end where the
    /// control is pinned to zero and the position is on a bound. There the position is
    /// `q_end + a tau^2 / 2 + c tau^4 / 24 + ...` (`a` the pinned slope of [`Self::pinned_slopes`], `s'' = 0`
    /// at the ends): an extreme at a tiny `tau` exists only where `a` has the wrong sign, which the pinned
    /// slope's own row already refuses, or dips below the bound by at most `|c| tau^4 / 24`. Its row is that
    /// slope's times `tau^2 / 2` and its curvature vanishes with `tau`: kept, it draws the multiplier of the
    /// slope onto a row a millionth its size, and the polish's merit penalty and envelope Hessian with it.
    fn beside_pinned_end(&self, b: usize, span: usize, s: f64, lambda: &[f64]) -> bool {
        let Shape::Spline { widths, .. } = &self.shape else {
            return false;
        };
        let bound = self.bounds[b];
        if bound.limit.order() != Order::Integral {
            return false;
        }
        let k = bound.limit.control();
        let on_bound = |at: f64| on_bound(&bound, at, false) || on_bound(&bound, at, true);
        let h = widths[span];
        let last = widths.len() - 1;
        (span == 0
            && s < NEAR_PINNED_END * h
            && self.start_control(k) == 0.0
            && on_bound(self.start[k]))
            || (span == last
                && h - s < NEAR_PINNED_END * h
                && on_bound(self.end_position(k, lambda).0))
    }

    fn pinned_slopes(&self, lambda: &[f64], out: &mut Vec<Constraint>) {
        for (b, bound) in self.bounds.iter().enumerate() {
            if bound.limit.order() != Order::Integral {
                continue;
            }
            let k = bound.limit.control();
            let start = self.start_control(k);
            let (end, fixed_slope) = self.end_position(k, lambda);
            let [first, last] = self.end_slopes(k);
            for (index, ((span, s, slope), at)) in [(first, self.start[k]), (last, end)]
                .into_iter()
                .enumerate()
            {
                if index == 0 && start != 0.0 {
                    continue;
                }
                let c = if index == 1 { fixed_slope } else { 0.0 };
                for upper in [true, false] {
                    if !on_bound(bound, at, upper) {
                        continue;
                    }
                    // Upper bound: r <= 0; lower bound: r >= 0, as -r <= 0.
                    let row = if upper { slope.clone() } else { -&slope };
                    let rhs = if c == 0.0 {
                        0.0
                    } else if upper {
                        -c
                    } else {
                        c
                    };
                    let along = row.dot(&DVector::from_column_slice(lambda));
                    let margin = if c == 0.0 { -along } else { rhs - along };
                    out.push(Constraint {
                        limit: b,
                        upper,
                        time: self.time(span, s),
                        row,
                        rhs,
                        margin,
                        turn: None,
                    });
                }
            }
        }
    }

    /// The total violation `sum max(0, f - high) + max(0, low - f)` over every candidate extreme at `lambda`:
    /// zero exactly where every limit holds at every instant.
    pub fn violation(&self, lambda: &[f64]) -> f64 {
        let mut total = 0.0;
        self.for_each_extreme(lambda, |b, _, _, f, _| {
            let bound = self.bounds[b];
            total += (f - bound.high).max(0.0) + (bound.low - f).max(0.0);
        });
        total
    }

    /// The total by which the pinned slopes at the ends are broken ([`Self::pinned_slopes`]): a position on
    /// its bound at an end leaves it inward only where its first term points inward. The position itself
    /// breaks the bound there by only the square of the time, so [`Self::violation`] barely sees it; a merit
    /// function needs both.
    pub fn end_slope_violation(&self, lambda: &[f64]) -> f64 {
        let mut rows = Vec::new();
        self.pinned_slopes(lambda, &mut rows);
        rows.iter().map(|r| (-r.margin).max(0.0)).sum()
    }

    /// The lowest and highest value of each limited quantity over the whole motion at `lambda`.
    pub fn extents(&self, lambda: &[f64]) -> Vec<Extent> {
        let mut out: Vec<Extent> = self
            .bounds
            .iter()
            .map(|&bounded| {
                // A spline's quantities are pinned at t_0 (a slope passes through zero between the
                // pinned ends); a Fourier series' are all visited at both ends.
                let at_start = match (&self.shape, bounded.limit.order()) {
                    (Shape::Fourier { .. }, _) => (f64::INFINITY, f64::NEG_INFINITY),
                    (Shape::Spline { .. }, Order::Integral) => {
                        let q = self.start[bounded.limit.control()];
                        (q, q)
                    }
                    (Shape::Spline { .. }, Order::Led) => {
                        let k = bounded.limit.control();
                        let c = self.start[k] + bounded.lead * self.start_control(k);
                        (c, c)
                    }
                    (Shape::Spline { .. }, Order::Value) => {
                        let u = self.start_control(bounded.limit.control());
                        (u, u)
                    }
                    (Shape::Spline { .. }, Order::Slope)
                        if self.start_control(bounded.limit.control()) != 0.0 =>
                    {
                        (f64::INFINITY, f64::NEG_INFINITY)
                    }
                    (Shape::Spline { .. }, Order::Slope) => (0.0, 0.0),
                };
                Extent {
                    bounded,
                    lowest: (at_start.0, 0.0),
                    highest: (at_start.1, 0.0),
                }
            })
            .collect();
        self.for_each_extreme(lambda, |b, i, s, f, _| {
            let time = self.time(i, s);
            let e = &mut out[b];
            if f < e.lowest.0 {
                e.lowest = (f, time);
            }
            if f > e.highest.0 {
                e.highest = (f, time);
            }
        });
        out
    }

    /// Calls `visit(bound, row, offset)` with the row of every limit but `skip` at `per_interval` equally
    /// spaced times of every knot (or breakpoint) interval and at `t_N` (rows that are all zero, where the
    /// quantity is pinned, left out); `offset` is the quantity's value at `lambda = 0`.
    fn for_each_sample(
        &self,
        per_interval: usize,
        skip: Option<usize>,
        mut visit: impl FnMut(usize, DVector<f64>, f64),
    ) {
        for (b, bound) in self.bounds.iter().enumerate() {
            if Some(b) == skip {
                continue;
            }
            let mut sample = |span: usize, s: f64| {
                let (row, _) = self.rows(b, span, s);
                if row.amax() > 0.0 {
                    visit(b, row, self.offset(bound, span, s));
                }
            };
            match &self.shape {
                Shape::Spline { widths, .. } => {
                    for (i, &h) in widths.iter().enumerate() {
                        let ends = per_interval + usize::from(i == widths.len() - 1);
                        for m in 0..ends {
                            sample(i, h * m as f64 / per_interval as f64);
                        }
                    }
                }
                Shape::Fourier { breakpoints, .. } => {
                    let last = breakpoints.len() - 2;
                    for (i, w) in breakpoints.windows(2).enumerate() {
                        let h = w[1] - w[0];
                        for m in 0..per_interval + usize::from(i == last) {
                            sample(0, w[0] + h * m as f64 / per_interval as f64);
                        }
                    }
                }
            }
        }
    }

    /// The inequalities `row . lambda <= rhs` of both bounds of every limit but `skip` at `per_interval`
    /// equally spaced times of every knot interval and at `t_N`: a relaxation of the exact set, as each of
    /// them must hold.
    pub fn sample_rows(
        &self,
        per_interval: usize,
        skip: Option<usize>,
    ) -> Vec<(DVector<f64>, f64)> {
        let mut out = Vec::new();
        self.for_each_sample(per_interval, skip, |b, row, offset| {
            let bound = self.bounds[b];
            out.push((row.clone(), bound.high - offset));
            out.push((-row, offset - bound.low));
        });
        out
    }

    /// The same samples as [`LimitSet::sample_rows`], kept per control for the search's penalty: a cheap
    /// relaxation of the exact set, which the polish then enforces.
    pub fn sampled(&self, per_interval: usize) -> SampledLimits {
        let n = self.len();
        let mut rows = Vec::new();
        let mut coefficients = Vec::new();
        self.for_each_sample(per_interval, None, |b, row, offset| {
            let bound = self.bounds[b];
            let k = bound.limit.control();
            coefficients.extend_from_slice(&row.as_slice()[k * n..(k + 1) * n]);
            rows.push(SampledRow {
                control: k,
                low: bound.low - offset,
                high: bound.high - offset,
            });
        });
        SampledLimits {
            n,
            rows,
            coefficients,
        }
    }
}

/// One sampled limit: `low <= coefficients . lambda_k <= high`, its coefficients those of its place in
/// [`SampledLimits::coefficients`].
#[derive(Debug, Clone, PartialEq)]
struct SampledRow {
    control: usize,
    low: f64,
    high: f64,
}

/// The limits at fixed sample times: the search's penalty `sum max(0, violation)^2`.
#[derive(Debug, Clone, PartialEq)]
pub struct SampledLimits {
    n: usize,
    rows: Vec<SampledRow>,
    /// Every row's `n` coefficients one after the other: one slice for the search's hot loop.
    coefficients: Vec<f64>,
}

impl SampledLimits {
    /// `weight sum max(0, violation)^2` at `lambda`, and its gradient added into `gradient` when one is given.
    pub fn penalty(&self, lambda: &[f64], weight: f64, mut gradient: Option<&mut [f64]>) -> f64 {
        let mut total = 0.0;
        for (r, coefficients) in self.rows.iter().zip(self.coefficients.chunks_exact(self.n)) {
            let values = &lambda[r.control * self.n..(r.control + 1) * self.n];
            let v: f64 = coefficients.iter().zip(values).map(|(c, x)| c * x).sum();
            let excess = (v - r.high).max(0.0) - (r.low - v).max(0.0);
            if excess != 0.0 {
                total += excess * excess;
                if let Some(g) = gradient.as_deref_mut() {
                    for (j, c) in coefficients.iter().enumerate() {
                        g[r.control * self.n + j] += 2.0 * weight * excess * c;
                    }
                }
            }
        }
        weight * total
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::controls::spline::Spline;
    use crate::controls::BasisKind;
    use crate::Robot;

    /// The limits of a valid problem, over the knot values of its own basis.
    fn limit_set(problem: &Problem) -> LimitSet {
        problem.validate().unwrap();
        LimitSet::new(problem, &problem.controls().unwrap()).unwrap()
    }

    fn fourier(limits: Limits) -> LimitSet {
        let problem = Problem {
            robot: Robot {
                limits,
                ..Robot::default()
            },
            basis: BasisKind::Fourier { harmonics: 2 },
            ..Problem::default()
        };
        limit_set(&problem)
    }

    #[test]
    fn a_first_knot_value_offsets_every_row_by_its_fixed_part() {
        let limits = Limits {
            leg: Some((0.0, 0.5)),
            hip: Some((-0.9, 0.2)),
            speed: Some((0.5, 0.3)),
            acceleration: Some((1.0, 0.5)),
            command_lead: Some((0.05, 0.1)),
        };
        let set = limit_set(&Problem {
            robot: Robot {
                limits,
                ..Robot::default()
            },
            start: nalgebra::Vector3::new(0.2, 0.1, 0.0),
            start_controls: nalgebra::Vector2::new(-0.3, 0.2),
            ..Problem::default()
        });
        let lambda = [0.3, -0.2, 0.1, 0.25, 0.05, -0.1, 0.2, -0.15];
        let x = DVector::from_column_slice(&lambda);
        let constraints = set.constraints(&lambda);
        // Each row's margin, found from the control with its fixed part, is rhs - row . lambda: the offset of
        // every row is the fixed part's value at its point.
        assert!(constraints.len() > 20);
        for c in &constraints {
            assert!((c.rhs - c.row.dot(&x) - c.margin).abs() < 1e-12, "{c:?}");
        }
        // And the extents start where the motion does: u(0) is the first knot value.
        let extents = set.extents(&lambda);
        let speed = extents
            .iter()
            .find(|e| e.bounded.limit == Limit::Speed(0))
            .unwrap();
        assert!(speed.lowest.0 <= -0.3 && speed.highest.0 >= -0.3);
        for (limit, at) in [(Limit::Hip, 0.2), (Limit::Leg, 0.1)] {
            let e = extents.iter().find(|e| e.bounded.limit == limit).unwrap();
            assert!(e.lowest.0 <= at && e.highest.0 >= at);
        }
    }

    #[test]
    fn a_servo_command_is_at_its_extremes_where_a_dense_search_finds_them() {
        let (tau, duration, intervals) = ([0.4, 0.3], 5.0, 5);
        let set = limit_set(&Problem {
            robot: Robot {
                limits: Limits {
                    hip: Some((-0.9, 0.9)),
                    command_lead: Some((tau[0], tau[1])),
                    ..Limits::default()
                },
                ..Robot::default()
            },
            ..Problem::default()
        });
        let lambda = [0.3, -0.2, 0.1, 0.25, 0.05, -0.1, 0.2, -0.15];
        // The controls as natural splines through the knot values (pinned to zero at both ends), their
        // integrals by the trapezoidal rule on a fine grid: r + tau u, sampled.
        let knots: Vec<f64> = (0..=intervals)
            .map(|i| duration * f64::from(i) / f64::from(intervals))
            .collect();
        let steps = 200_000;
        let h = duration / f64::from(steps);
        for (k, values) in lambda.chunks(4).enumerate() {
            let mut all = vec![0.0];
            all.extend_from_slice(values);
            all.push(0.0);
            let u = Spline::natural(&knots, &all).unwrap();
            let (mut r, mut lowest, mut highest) = (0.0, f64::INFINITY, f64::NEG_INFINITY);
            for i in 0..=steps {
                let t = h * f64::from(i);
                if i > 0 {
                    r += 0.5 * h * (u.value(t - h) + u.value(t));
                }
                let command = r + tau[k] * u.value(t);
                lowest = lowest.min(command);
                highest = highest.max(command);
            }
            let e = set
                .extents(&lambda)
                .into_iter()
                .find(|e| e.bounded.limit == Limit::Command(k))
                .unwrap();
            assert!((e.lowest.0 - lowest).abs() < 1e-9, "{e:?} against {lowest}");
            assert!(
                (e.highest.0 - highest).abs() < 1e-9,
                "{e:?} against {highest}"
            );
        }
        // No lead, no limit: the ranges alone.
        let plain = bounded(&Limits {
            command_lead: Some((0.0, 0.3)),
            ..Limits::default()
        });
        assert_eq!(plain.last().unwrap().limit, Limit::Command(1));
        assert_eq!(plain.len(), 2);
    }

    #[test]
    fn a_fourier_series_is_limited_at_both_ends_and_between() {
        let limits = fourier(Limits {
            leg: Some((0.0, 0.5)),
            speed: Some((0.25, 0.25)),
            acceleration: Some((1.0, 1.0)),
            ..Limits::NONE
        });
        let (duration, omega) = (5.0, 2.0 * std::f64::consts::PI / 5.0);
        // u1 = 0.1 + 0.2 cos(w t): highest 0.3 at both ends (nothing pins them), lowest -0.1 at T / 2; its
        // slope -0.2 w sin(w t) is at its extremes at T / 4 and 3 T / 4. u2 = 0.
        let lambda = [0.1, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let extents = limits.extents(&lambda);
        let speed = extents[1];
        assert_eq!(speed.bounded.limit, Limit::Speed(0));
        assert!((speed.highest.0 - 0.3).abs() < 1e-15 && speed.highest.1 == 0.0);
        assert!((speed.lowest.0 + 0.1).abs() < 1e-15 && (speed.lowest.1 - 2.5).abs() < 1e-12);
        let slope = extents[3];
        assert!((slope.lowest.0 + 0.2 * omega).abs() < 1e-15);
        assert!((slope.lowest.1 - duration / 4.0).abs() < 1e-12);
        // The speed breaks its bound at both ends, and the inequalities there say so.
        let ends: Vec<Constraint> = limits
            .constraints(&lambda)
            .into_iter()
            .filter(|c| c.limit == 1 && c.upper && c.margin < 0.0)
            .collect();
        let times: Vec<f64> = ends.iter().map(|c| c.time).collect();
        assert_eq!(times, [0.0, duration]);
        for c in &ends {
            assert!((c.row.dot(&DVector::from_column_slice(&lambda)) - 0.3).abs() < 1e-15);
        }
        assert!((limits.violation(&lambda) - 0.1).abs() < 1e-15);
    }

    #[test]
    fn a_start_on_a_bound_pins_the_first_speed_of_a_series() {
        let limits = fourier(Limits::default());
        // The leg starts at 0, its lower bound: l(t) = u2(0) t + ..., so u2(0) >= 0 is a row, met here with
        // u2 = -0.1 + 0.1 cos(w t) (u2(0) = 0), whose l falls to -0.5 at T (u2's tangency at T is only
        // resolved to rounding: the lowest time is T to 1e-8).
        let lambda = [0.0, 0.0, 0.0, 0.0, 0.0, -0.1, 0.1, 0.0, 0.0, 0.0];
        let constraints = limits.constraints(&lambda);
        let pinned = constraints
            .iter()
            .find(|c| c.rhs == 0.0 && c.time == 0.0 && !c.upper)
            .expect("the row of u2(0)");
        let mut phi = [0.0; 5];
        FourierBasis::new(5.0, 2).unwrap().values_at(0.0, &mut phi);
        assert_eq!(pinned.row.as_slice()[5..], phi.map(|v| -v));
        assert!(pinned.margin.abs() < 1e-15);
        let leg = limits.extents(&lambda)[0];
        assert!(
            (leg.lowest.0 + 0.5).abs() < 1e-12 && (leg.lowest.1 - 5.0).abs() < 1e-7,
            "{leg:?}"
        );
        // The sampled penalty sees the series at t = 0, where a spline's rows vanish.
        assert!(limits.sampled(4).penalty(&lambda, 1.0, None) > 0.0);
    }
}
