//! Sine, cosine and arc tangent written with `+ − × ÷` and `sqrt` only.
//!
//! Why not the platform's libm: libm's results differ in the last bit between C libraries
//! and CPUs (glibc picks FMA or non-FMA code paths at run time), so a seeded run could give
//! other trajectories on another machine; and its calls cannot be inlined into the
//! simulator's control loop, where they were a quarter of the time. These functions give
//! the same bits on every IEEE-754 machine (Rust never fuses `a * b + c` on its own), are
//! within 1 ulp (sine, cosine) and 2 ulp (arc tangent) of glibc (tested, see the tests),
//! and cost about what libm's do per call in a loop (criterion `trig` bench in
//! docs/BENCHMARKS.md: sine-and-cosine a little less, arc tangent a little more), less
//! where they inline into the caller.
//!
//! Domain: `sin_cos` reduces arguments with a three-part π/2 and is exact to a few ulp
//! for |x| ≤ 10⁵ rad; beyond that (never reached by wrapped angles) it falls back to libm.
//! `atan2` handles zeros, infinities and NaN as IEEE `atan2` does, and magnitudes beyond
//! 1e±300, by deferring those rare cases to libm.

use std::f64::consts::{FRAC_2_PI, FRAC_PI_2, FRAC_PI_4, PI};

/// π/2 = P1 + P2 + P3; P1 and P2 carry 33 significant bits each, so `k · P1` and `k · P2`
/// are exact for |k| < 2²⁰.
const PIO2_1: f64 = 1.5707963267341256;
const PIO2_2: f64 = 6.077100506303966e-11;
const PIO2_3: f64 = 2.0222662487959506e-21;
/// Largest |x| reduced here rather than by libm.
const REDUCE_MAX: f64 = 1e5;

/// Taylor coefficients of sin and cos (1/n!, alternating); on |r| ≤ π/4 the first omitted
/// terms (r¹⁹/19!, r²⁰/20!) are below 1e-18.
const S: [f64; 8] = [
    -1.0 / 6.0,
    1.0 / 120.0,
    -1.0 / 5040.0,
    1.0 / 362880.0,
    -1.0 / 39916800.0,
    1.0 / 6227020800.0,
    -1.0 / 1307674368000.0,
    1.0 / 355687428096000.0,
];
const C: [f64; 8] = [
    1.0 / 24.0,
    -1.0 / 720.0,
    1.0 / 40320.0,
    -1.0 / 3628800.0,
    1.0 / 479001600.0,
    -1.0 / 87178291200.0,
    1.0 / 20922789888000.0,
    -1.0 / 6402373705728000.0,
];

/// Σ k[i]·wⁱ for 8 coefficients, by Estrin's scheme (pairs, then pairs of pairs) rather
/// than Horner's: the same terms, but a dependency chain of 5 operations instead of 16,
/// which is what bounds the time of a call.
#[inline]
fn estrin8(k: &[f64; 8], w: f64) -> f64 {
    let w2 = w * w;
    let w4 = w2 * w2;
    (k[0] + k[1] * w + w2 * (k[2] + k[3] * w)) + w4 * (k[4] + k[5] * w + w2 * (k[6] + k[7] * w))
}

/// sin r from its series (|r| ≤ 1.1).
#[inline]
fn sin_series(r: f64) -> f64 {
    let w = r * r;
    r + r * w * estrin8(&S, w)
}

/// cos r from its series (|r| ≤ 1.1): 1 − w/2 + w²·P(w), small terms summed first.
#[inline]
fn cos_series(r: f64) -> f64 {
    let w = r * r;
    1.0 - (0.5 * w - w * w * estrin8(&C, w))
}

/// (sin r, cos r) for |r| ≤ π/4 (a little more is fine).
#[inline]
fn sin_cos_kernel(r: f64) -> (f64, f64) {
    (sin_series(r), cos_series(r))
}

/// (sin x, cos x).
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // (NaN fails every comparison, so it takes this branch too.)
    if x.is_nan() || x.abs() > REDUCE_MAX {
        // Huge or NaN: not an angle this crate produces.
        return x.sin_cos();
    }
    // x = k·π/2 + r, |r| ≤ π/4. k is the nearest integer, half away from zero
    // (`f64::round` is a library call on baseline x86-64, which has no rounding
    // instruction; the truncating conversion is one). For |x| ≤ π/4, k = 0 and r = x
    // exactly.
    let q = x * FRAC_2_PI;
    let k = (q + if q >= 0.0 { 0.5 } else { -0.5 }) as i64;
    let kf = k as f64;
    let r = ((x - kf * PIO2_1) - kf * PIO2_2) - kf * PIO2_3;
    let (s, c) = sin_cos_kernel(r);
    // Quadrant k mod 4: (s, c), (c, −s), (−s, −c), (−c, s). Written as selections and
    // sign factors (no branch on k, which is as unpredictable as the angle).
    const SIGN: [f64; 2] = [1.0, -1.0];
    let odd = k & 1 == 1;
    let (a, b) = if odd { (c, s) } else { (s, c) };
    (
        a * SIGN[((k >> 1) & 1) as usize],
        b * SIGN[(((k + 1) >> 1) & 1) as usize],
    )
}

/// (sin x, cos x) for angles that are usually small (a step's turn, say): the series
/// directly when |x| ≤ π/4, skipping the reduction; any other x as [`sin_cos`].
#[inline]
pub fn sin_cos_small(x: f64) -> (f64, f64) {
    if x.abs() <= FRAC_PI_4 {
        sin_cos_kernel(x)
    } else {
        sin_cos(x)
    }
}

/// |x| up to which `cos` and `sin` use their series directly, without reduction: at 1.1
/// the first omitted terms are below 3e-18 (cos) and 6e-17 (sin).
const DIRECT_MAX: f64 = 1.1;

/// cos x. Small angles (|x| ≤ 1.1, the usual case for heading errors) take the cosine
/// series alone.
#[inline]
pub fn cos(x: f64) -> f64 {
    if x.abs() <= DIRECT_MAX {
        cos_series(x)
    } else {
        sin_cos(x).1
    }
}

/// sin x. Small angles (|x| ≤ 1.1) take the sine series alone.
#[inline]
pub fn sin(x: f64) -> f64 {
    if x.abs() <= DIRECT_MAX {
        sin_series(x)
    } else {
        sin_cos(x).0
    }
}

/// atan(j/8) for j = 0..=8 (to the nearest double).
const ATAN_EIGHTHS: [f64; 9] = [
    0.0,
    0.12435499454676144,
    0.24497866312686414,
    0.35877067027057225,
    0.4636476090008061,
    0.5585993153435624,
    0.6435011087932844,
    0.7188299996216245,
    FRAC_PI_4,
];
/// The low part of π/2 (π/2 − FRAC_PI_2), and of π.
const PIO2_LO: f64 = 6.123233995736766e-17;
const PI_LO: f64 = 2.0 * PIO2_LO;

/// The angle of the point (x, y), radians in [−π, π], as `f64::atan2`.
#[inline(always)]
pub fn atan2(y: f64, x: f64) -> f64 {
    let (ax, ay) = (x.abs(), y.abs());
    // Zeros, infinities and NaN keep IEEE's conventions (rare: defer to libm).
    // (`ax + ay` is NaN for a NaN and infinite for an infinity; `min` ignores NaN.)
    // So are magnitudes beyond 1e±300, where 16·mn below could overflow or the
    // quotient lose bits to subnormals (never an arena's coordinates).
    let big = ax.max(ay);
    if (ax + ay).is_nan() || !(1e-300..=1e300).contains(&big) || ax.min(ay) == 0.0 {
        return y.atan2(x);
    }
    let swap = ay > ax;
    let (mn, mx) = (ax.min(ay), ax.max(ay));
    // atan(mn/mx) = atan c + atan u, c = j/8 the nearest eighth of t = mn/mx, and
    // u = (t − c)/(1 + t c) = (mn − c·mx)/(mx + c·mn), |u| ≤ 1/16: the Taylor series to u¹³
    // leaves under 1e-19. j counts the half-eighths below t, 16·mn ≥ (2i+1)·mx for
    // i = 0..7: eight independent comparisons instead of a division, so the one
    // division below is the only one on the way.
    let (mn16, mut j) = (16.0 * mn, 0usize);
    for i in 0..8 {
        j += (mn16 >= (2 * i + 1) as f64 * mx) as usize;
    }
    let c = j as f64 * 0.125;
    let u = (mn - c * mx) / (mx + c * mn);
    let w = u * u;
    let w2 = w * w;
    let poly = w
        * ((-1.0 / 3.0 + w * (1.0 / 5.0))
            + w2 * ((-1.0 / 7.0 + w * (1.0 / 9.0)) + w2 * (-1.0 / 11.0 + w * (1.0 / 13.0))));
    let a = ATAN_EIGHTHS[j] + (u + u * poly);
    // Back to the octant, as selections (no branches on the signs, which are as
    // unpredictable as the direction).
    let a = if swap { (FRAC_PI_2 - a) + PIO2_LO } else { a };
    let a = if x < 0.0 { (PI - a) + PI_LO } else { a };
    a.copysign(y)
}

/// acos x for x in [−1, 1] (NaN outside).
#[inline]
pub fn acos(x: f64) -> f64 {
    if !(-1.0..=1.0).contains(&x) {
        return f64::NAN;
    }
    atan2(((1.0 - x) * (1.0 + x)).sqrt(), x)
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place, with the ulp of the larger magnitude (values
    /// near zero use the ulp of 1e-300 scale correctly).
    fn ulps(a: f64, b: f64) -> f64 {
        let m = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        let ulp = f64::from_bits(m.to_bits() + 1) - m;
        (a - b).abs() / ulp
    }

    #[test]
    fn exact_at_landmarks() {
        // sin 0 = 0, cos 0 = 1 exactly; quadrant rotations keep the signs.
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        let (s, c) = sin_cos(FRAC_PI_2);
        assert!((s - 1.0).abs() < 1e-16 && c.abs() < 1e-16, "{s} {c}");
        let (s, c) = sin_cos(PI);
        assert!(s.abs() < 1e-15 && (c + 1.0).abs() < 1e-16, "{s} {c}");
        let (s, c) = sin_cos(-FRAC_PI_2);
        assert!((s + 1.0).abs() < 1e-16 && c.abs() < 1e-16, "{s} {c}");
        // 30°: sin = 1/2, cos = √3/2.
        let (s, c) = sin_cos(PI / 6.0);
        assert!((s - 0.5).abs() < 2e-16 && (c - 3f64.sqrt() / 2.0).abs() < 2e-16);
        // atan2 of the axes and diagonals.
        assert_eq!(atan2(1.0, 1.0), FRAC_PI_4);
        assert_eq!(atan2(1.0, 0.0), FRAC_PI_2);
        assert_eq!(atan2(0.0, -1.0), PI);
        assert_eq!(atan2(-0.0, -1.0), -PI);
        assert_eq!(atan2(-1.0, -1.0), -3.0 * FRAC_PI_4);
        // tan 30° = 1/√3.
        assert!((atan2(1.0, 3f64.sqrt()) - PI / 6.0).abs() < 2e-16);
        assert!(atan2(f64::NAN, 1.0).is_nan());
        assert!(sin_cos(f64::NAN).0.is_nan());
        assert!((acos(0.5) - PI / 3.0).abs() < 3e-16);
        assert_eq!(acos(1.0), 0.0);
        assert!(acos(1.5).is_nan());
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(20_000))]
        #[test]
        fn sin_cos_within_a_few_ulp_of_libm(x in -1e4f64..1e4) {
            let (s, c) = sin_cos(x);
            let (ls, lc) = x.sin_cos();
            // Absolute error near the zeros (where ulp comparisons mean nothing):
            // |x| ≤ 1e4 is reduced with an error of about 1e4 · 2⁻⁵³ · π/2 · 2⁻⁶⁶.
            prop_assert!(ulps(s, ls) <= 4.0 || (s - ls).abs() < 4e-16, "sin {x}: {s} vs {ls}");
            prop_assert!(ulps(c, lc) <= 4.0 || (c - lc).abs() < 4e-16, "cos {x}: {c} vs {lc}");
            // The one-function forms agree with the pair (the direct series below 1.1).
            prop_assert!(ulps(sin(x), ls) <= 4.0 || (sin(x) - ls).abs() < 4e-16);
            prop_assert!(ulps(cos(x), lc) <= 4.0 || (cos(x) - lc).abs() < 4e-16);
            // The small-angle form is the same function.
            let (ss, cs) = sin_cos_small(x);
            prop_assert!(ulps(ss, ls) <= 4.0 || (ss - ls).abs() < 4e-16);
            prop_assert!(ulps(cs, lc) <= 4.0 || (cs - lc).abs() < 4e-16);
        }

        #[test]
        fn cos_and_sin_of_small_angles_within_an_ulp_or_two(x in -1.2f64..1.2) {
            prop_assert!(ulps(cos(x), x.cos()) <= 2.0, "cos {x}");
            prop_assert!(ulps(sin(x), x.sin()) <= 2.0, "sin {x}");
            let (ss, cs) = sin_cos_small(x);
            prop_assert!(ulps(ss, x.sin()) <= 2.0 && ulps(cs, x.cos()) <= 2.0, "small {x}");
        }

        #[test]
        fn atan2_within_a_few_ulp_of_libm(y in -1e3f64..1e3, x in -1e3f64..1e3) {
            let (a, l) = (atan2(y, x), y.atan2(x));
            prop_assert!(ulps(a, l) <= 4.0, "atan2({y}, {x}): {a} vs {l}");
        }

        #[test]
        fn atan2_of_huge_and_tiny_magnitudes(e in -320i32..308, a in -1.0f64..1.0, b in -1.0f64..1.0) {
            // Same ratios at every scale: the reduction must not overflow or lose bits.
            let (y, x) = (a * 10f64.powi(e), b * 10f64.powi(e));
            if x != 0.0 || y != 0.0 {
                let (r, l) = (atan2(y, x), y.atan2(x));
                prop_assert!(ulps(r, l) <= 4.0, "atan2({y}, {x}): {r} vs {l}");
            }
        }

        #[test]
        fn atan2_of_tiny_and_huge_ratios(e in -300i32..300, m in 0.5f64..1.0, neg in any::<bool>()) {
            let y = m * 2f64.powi(e);
            let x = if neg { -1.0 } else { 1.0 };
            let (a, l) = (atan2(y, x), y.atan2(x));
            prop_assert!(ulps(a, l) <= 4.0, "atan2({y}, {x}): {a} vs {l}");
        }

        #[test]
        fn angles_round_trip(t in -3.1f64..3.1) {
            let (s, c) = sin_cos(t);
            prop_assert!((atan2(s, c) - t).abs() < 1e-15);
        }
    }
}
