//! `sin` and `cos` together in plain arithmetic that a loop vectoriser turns into SIMD: the multibody hot loop
//! needs the hip's offset turned by `psi` at every RK4 stage, and a call into the C library per stage would
//! cost more than the rest of the stage.
//!
//! fdlibm's method: `x = n pi/2 + r` with `n` the nearest integer (Cody and Waite's reduction in two parts of
//! `pi/2`), then its minimax polynomials for `sin r` and `cos r` on `|r| <= pi/4`, and the quadrant `n mod 4`
//! chosen by arithmetic rather than branches. Within about 1e-16 of the correctly rounded values for
//! `|x| <= 1e6` (tested against the standard library), written without fused multiply-adds and in a fixed
//! order so that every build gives the same bits.

// fdlibm's constants, as published (their last digits are beyond f64's and round to the same values).
#![allow(clippy::excessive_precision)]

/// `1.5 * 2^52`: added to a float of magnitude below `2^51`, leaves its nearest integer in the low bits.
const ROUND: f64 = 6_755_399_441_055_744.0;
const TWO_OVER_PI: f64 = std::f64::consts::FRAC_2_PI;
/// `pi/2` as a 33-bit head (so that `n * PIO2_HI` is exact for `|n| < 2^20`) and the rest.
const PIO2_HI: f64 = 1.570_796_326_734_125_614_17;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;

const S: [f64; 6] = [
    -1.666_666_666_666_663_243_48e-01,
    8.333_333_333_322_489_461_24e-03,
    -1.984_126_982_985_794_931_34e-04,
    2.755_731_370_707_006_767_89e-06,
    -2.505_076_025_340_686_341_95e-08,
    1.589_690_995_211_550_102_21e-10,
];
const C: [f64; 6] = [
    4.166_666_666_666_660_190_37e-02,
    -1.388_888_888_887_410_957_49e-03,
    2.480_158_728_947_672_941_78e-05,
    -2.755_731_435_139_066_330_35e-07,
    2.087_572_321_298_174_827_90e-09,
    -1.135_964_755_778_819_482_65e-11,
];

/// `(sin x, cos x)` for `|x| <= 1e6`.
#[inline(always)]
#[allow(clippy::inline_always)] // called inside the multibody hot loop, which must be vectorised whole
pub fn sin_cos(x: f64) -> (f64, f64) {
    let shifted = x * TWO_OVER_PI + ROUND;
    let quadrant = shifted.to_bits();
    let n = shifted - ROUND;
    let r = (x - n * PIO2_HI) - n * PIO2_LO;
    let z = r * r;
    let sin = r + z * r * (S[0] + z * (S[1] + z * (S[2] + z * (S[3] + z * (S[4] + z * S[5])))));
    let cos = 1.0 - 0.5 * z
        + z * z * (C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5])))));
    // n mod 4: 0 (sin, cos), 1 (cos, -sin), 2 (-sin, -cos), 3 (-cos, sin).
    let odd = (quadrant & 1) as f64;
    let even = 1.0 - odd;
    let sin_sign = 1.0 - 2.0 * ((quadrant >> 1) & 1) as f64;
    let cos_sign = 1.0 - 2.0 * ((quadrant ^ (quadrant >> 1)) & 1) as f64;
    (
        sin_sign * (odd * cos + even * sin),
        cos_sign * (odd * sin + even * cos),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_the_standard_library() {
        let mut worst: f64 = 0.0;
        let mut x = -1e6_f64;
        let mut k = 0_u64;
        while x < 1e6 {
            for y in [x, x * 1e-6, x * 1e-3, -x * 1e-5] {
                let (s, c) = sin_cos(y);
                let (es, ec) = y.sin_cos();
                worst = worst.max((s - es).abs()).max((c - ec).abs());
            }
            // A quasi-random walk over the range, dense near zero through the scaled copies.
            k += 1;
            x += 0.987_654_321 * (1.0 + (k % 7) as f64);
        }
        assert!(worst < 2.5e-16, "{worst}");
        for quarter in -8..=8 {
            let y = f64::from(quarter) * std::f64::consts::FRAC_PI_4;
            let (s, c) = sin_cos(y);
            assert!((s - y.sin()).abs() < 2.5e-16 && (c - y.cos()).abs() < 2.5e-16);
        }
    }
}
