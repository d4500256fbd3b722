//! Where a polynomial piece of degree at most 3 changes sign on an interval: the critical points of the
//! controls and of their integrals, so that a limit can be checked at every instant and not at samples.

/// `c[0] + c[1] s + c[2] s^2 + c[3] s^3` by Horner's rule.
#[inline]
fn value(c: &[f64; 4], s: f64) -> f64 {
    ((c[3] * s + c[2]) * s + c[1]) * s + c[0]
}

/// The real roots of `a s^2 + b s + c` (any of them zero), by the formula that avoids cancellation.
fn quadratic_roots(a: f64, b: f64, c: f64) -> ([f64; 2], usize) {
    if a == 0.0 {
        return if b == 0.0 {
            ([0.0; 2], 0)
        } else {
            ([-c / b, 0.0], 1)
        };
    }
    let discriminant = b * b - 4.0 * a * c;
    if discriminant < 0.0 {
        return ([0.0; 2], 0);
    }
    let q = -0.5 * (b + discriminant.sqrt().copysign(b));
    if q == 0.0 {
        return ([0.0, 0.0], 1);
    }
    ([q / a, c / q], 2)
}

/// `c[1] + 2 c[2] s + 3 c[3] s^2`, the derivative of [`value`].
#[inline]
fn slope(c: &[f64; 4], s: f64) -> f64 {
    (3.0 * c[3] * s + 2.0 * c[2]) * s + c[1]
}

/// The segments of `(low, high)` between the turning points of `c[0] + c[1] s + c[2] s^2 + c[3] s^3`, on each
/// of which it is monotone: their ends, `low` first and `high` last, and how many segments.
fn monotone_segments(c: &[f64; 4], low: f64, high: f64) -> ([f64; 4], usize) {
    let (turns, count) = quadratic_roots(3.0 * c[3], 2.0 * c[2], c[1]);
    let mut ends = [low; 4];
    let mut n = 1;
    let mut sorted = turns;
    // Two values at most: a swap, where a general sort cost 8% of a replan of the robot as built.
    if count == 2 && sorted[1].total_cmp(&sorted[0]).is_lt() {
        sorted.swap(0, 1);
    }
    for &t in &sorted[..count] {
        if t > low && t < high && t > ends[n - 1] {
            ends[n] = t;
            n += 1;
        }
    }
    ends[n] = high;
    (ends, n)
}

/// The points of `(low, high)` where `c[0] + c[1] s + c[2] s^2 + c[3] s^3` changes sign, in increasing order,
/// each to the last bit by bisection on a segment where the polynomial is monotone. A root where the sign
/// does not change (a tangency) is not one: an extreme of the integral needs a sign change of its derivative.
pub fn sign_changes(c: &[f64; 4], low: f64, high: f64) -> ([f64; 3], usize) {
    let (ends, n) = monotone_segments(c, low, high);
    let mut roots = [0.0; 3];
    let mut found = 0;
    for w in ends[..=n].windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (value(c, a), value(c, b));
        let straddles = fa * fb < 0.0;
        if !straddles {
            continue;
        }
        let rising = fb > fa;
        loop {
            let mid = 0.5 * (a + b);
            if mid <= a || mid >= b {
                break;
            }
            if (value(c, mid) < 0.0) == rising {
                a = mid;
            } else {
                b = mid;
            }
        }
        roots[found] = 0.5 * (a + b);
        found += 1;
    }
    (roots, found)
}

/// The sign changes of [`sign_changes`], each by Newton's method kept inside its bracket (a bisection where a
/// step would leave it) until a step is below `1e-9` of `high - low`: a root to about the square of that, in
/// a handful of steps where bisection to the last bit takes some fifty. For a value at an extreme of the
/// integral, flat there (the search's breach of a range): its error is the root's squared.
pub fn sign_changes_fast(c: &[f64; 4], low: f64, high: f64) -> ([f64; 3], usize) {
    let (ends, n) = monotone_segments(c, low, high);
    let tolerance = 1e-9 * (high - low);
    let mut roots = [0.0; 3];
    let mut found = 0;
    for w in ends[..=n].windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        let (fa, fb) = (value(c, a), value(c, b));
        if fa * fb >= 0.0 {
            continue;
        }
        let rising = fb > fa;
        // Regula falsi's point first: on a near-linear piece, the root already.
        let mut x = a - fa * (b - a) / (fb - fa);
        for _ in 0..100 {
            let fx = value(c, x);
            if fx == 0.0 {
                break;
            }
            if (fx < 0.0) == rising {
                a = x;
            } else {
                b = x;
            }
            let newton = x - fx / slope(c, x);
            let next = if newton > a && newton < b {
                newton
            } else {
                0.5 * (a + b)
            };
            let moved = (next - x).abs();
            x = next;
            if moved <= tolerance {
                break;
            }
        }
        roots[found] = x;
        found += 1;
    }
    (roots, found)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_each_sign_change_of_a_cubic() {
        // (s - 0.2)(s - 0.5)(s - 0.9), expanded.
        let c = [-0.09, 0.73, -1.6, 1.0];
        let (roots, n) = sign_changes(&c, 0.0, 1.0);
        assert_eq!(n, 3);
        for (r, want) in roots.iter().zip([0.2, 0.5, 0.9]) {
            assert!((r - want).abs() < 1e-15, "{r}");
        }
        // Only those inside the interval, and none for a tangency: (s - 0.5)^2.
        assert_eq!(sign_changes(&c, 0.3, 0.8).1, 1);
        assert_eq!(sign_changes(&[0.25, -1.0, 1.0, 0.0], 0.0, 1.0).1, 0);
        // Lower degrees: a line and a constant.
        let (r, n) = sign_changes(&[-1.0, 4.0, 0.0, 0.0], 0.0, 1.0);
        assert!(n == 1 && (r[0] - 0.25).abs() < 1e-16);
        assert_eq!(sign_changes(&[1.0, 0.0, 0.0, 0.0], 0.0, 1.0).1, 0);
    }

    #[test]
    fn newton_finds_the_same_sign_changes_as_bisection() {
        let cubics = [
            [-0.09, 0.73, -1.6, 1.0],
            [0.25, -1.0, 1.0, 0.0],
            [-1.0, 4.0, 0.0, 0.0],
            [0.3, -7.0, 2.0, 40.0],
            [1e-3, -2.0, -30.0, 150.0],
        ];
        for c in &cubics {
            let (exact, n) = sign_changes(c, 0.0, 1.0);
            let (fast, m) = sign_changes_fast(c, 0.0, 1.0);
            assert_eq!(n, m, "{c:?}");
            for (a, b) in exact[..n].iter().zip(&fast[..m]) {
                assert!((a - b).abs() < 1e-14, "{c:?}: {a} against {b}");
            }
        }
    }
}
