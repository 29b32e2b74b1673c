//! Random draws built only from IEEE-exact operations (+ − × ÷ √) and the `libm` crate's
//! `log`, `exp` and `pow` (a pure-Rust port of musl's, compiled in): the same generator state gives the same bits on every machine and C
//! library, which the committed determinism digests rely on. (`rand_distr`'s samplers
//! call the platform's `exp` and `ln`, whose last bits differ between C libraries.)

use rand::Rng;

/// A uniform draw in (0, 1]: never 0, so that its logarithm is finite.
#[inline]
fn open_unit<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    1.0 - rng.random::<f64>()
}

/// Layers of the ziggurat.
const LAYERS: usize = 256;
/// Where the base layer's tail starts, for 256 layers (Marsaglia & Tsang 2000).
const TAIL_START: f64 = 3.654_152_885_361_009;
/// The area of each layer, for 256 layers.
const LAYER_AREA: f64 = 4.928_673_233_99e-3;

/// The ziggurat's layer edges `x[i]` (x[0] is the base's equivalent width, x[256] = 0)
/// and the ratios `x[i+1] / x[i]` under which a draw lies wholly inside layer i.
struct Ziggurat {
    x: [f64; LAYERS + 1],
    ratio: [f64; LAYERS],
}

fn half_gauss(x: f64) -> f64 {
    libm::exp(-0.5 * x * x)
}

fn ziggurat() -> &'static Ziggurat {
    static TABLE: std::sync::OnceLock<Ziggurat> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        let mut x = [0.0; LAYERS + 1];
        let mut f = half_gauss(TAIL_START);
        x[0] = LAYER_AREA / f;
        x[1] = TAIL_START;
        for i in 2..LAYERS {
            x[i] = (-2.0 * libm::log(LAYER_AREA / x[i - 1] + f)).sqrt();
            f = half_gauss(x[i]);
        }
        let mut ratio = [0.0; LAYERS];
        for i in 0..LAYERS {
            ratio[i] = x[i + 1] / x[i];
        }
        Ziggurat { x, ratio }
    })
}

/// One standard normal draw by the ziggurat method (Marsaglia & Tsang 2000, in Doornik's
/// 2005 form: the layer index and the uniform come from disjoint bits of one 64-bit
/// draw). About 99 % of draws cost one multiplication; the rest use `libm`'s `exp` and
/// `log`, so the result is the same everywhere.
#[inline]
pub fn standard_normal<R: Rng + ?Sized>(rng: &mut R) -> f64 {
    let z = ziggurat();
    loop {
        let bits = rng.next_u64();
        let i = (bits & 0xff) as usize;
        // 53 high bits: u uniform in [−1, 1).
        let u = 2.0 * ((bits >> 11) as f64 * (1.0 / (1u64 << 53) as f64)) - 1.0;
        if u.abs() < z.ratio[i] {
            return u * z.x[i];
        }
        if i == 0 {
            return tail(u < 0.0, rng);
        }
        let x = u * z.x[i];
        let f0 = libm::exp(-0.5 * (z.x[i] * z.x[i] - x * x));
        let f1 = libm::exp(-0.5 * (z.x[i + 1] * z.x[i + 1] - x * x));
        if f1 + rng.random::<f64>() * (f0 - f1) < 1.0 {
            return x;
        }
    }
}

/// A draw from the normal tail beyond `TAIL_START` (Marsaglia 1964), negated when `negative`.
fn tail<R: Rng + ?Sized>(negative: bool, rng: &mut R) -> f64 {
    loop {
        let x = libm::log(open_unit(rng)) / TAIL_START;
        let y = libm::log(open_unit(rng));
        if -2.0 * y >= x * x {
            return if negative {
                x - TAIL_START
            } else {
                TAIL_START - x
            };
        }
    }
}

/// Two independent standard normal draws.
#[inline]
pub fn standard_normal_pair<R: Rng + ?Sized>(rng: &mut R) -> (f64, f64) {
    let a = standard_normal(rng);
    (a, standard_normal(rng))
}

/// Table entries of [`exp`]: 2^(j/64), j = 0..64.
const EXP_TABLE_SIZE: usize = 64;
/// ln 2 / 64 split so that k · `LN2_64_HI` is exact for |k| < 2^17 (fdlibm's split of
/// ln 2, divided by 64: a power of two, so exactly).
const LN2_64_HI: f64 = f64::from_bits(0x3fe6_2e42_fee0_0000) / 64.0;
const LN2_64_LO: f64 = f64::from_bits(0x3dea_39ef_3579_3c76) / 64.0;

fn exp_table() -> &'static [f64; EXP_TABLE_SIZE] {
    static TABLE: std::sync::OnceLock<[f64; EXP_TABLE_SIZE]> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| std::array::from_fn(|j| libm::exp2(j as f64 / EXP_TABLE_SIZE as f64)))
}

/// `y.round() as i64` for |y| < 2^62, without the call to `round` (not an instruction
/// on baseline x86-64; it cost about 1 % of a two-robot episode): the truncation and the
/// fraction it drops are exact, and a fraction of a half or more rounds away from zero,
/// as `round` does.
#[inline]
fn round_half_away(y: f64) -> i64 {
    let t = y as i64;
    let frac = y - t as f64;
    t + i64::from(frac >= 0.5) - i64::from(frac <= -0.5)
}

/// e^x, the same bits on every machine, within 1 ulp of libm's (tested).
///
/// Table-driven, as the fast C libraries do: x = (64n + j) · ln2/64 + r with
/// |r| ≤ ln2/128, e^x = 2^n · 2^(j/64) · e^r, e^r by its Taylor series to r⁶ (the
/// remainder r⁷/7! < 3e-20). Outside (−708, 709), and for NaN, the careful `libm::exp`
/// (subnormal results, overflow); both paths are deterministic. About twice as fast as
/// `libm::exp`, which cost the simulator 4 % in `experiment_b`.
#[inline]
pub fn exp(x: f64) -> f64 {
    if !(x > -708.0 && x < 709.0) {
        return libm::exp(x);
    }
    let ki = round_half_away(x * (EXP_TABLE_SIZE as f64 / std::f64::consts::LN_2));
    let k = ki as f64;
    let r = (x - k * LN2_64_HI) - k * LN2_64_LO;
    let t = exp_table()[(ki & (EXP_TABLE_SIZE as i64 - 1)) as usize];
    let p = r + r
        * r
        * (0.5 + r * (1.0 / 6.0 + r * (1.0 / 24.0 + r * (1.0 / 120.0 + r * (1.0 / 720.0)))));
    // n in [−1022, 1023] for x in (−708, 709): 2^n is a normal number.
    let n = ki >> 6;
    (t + t * p) * f64::from_bits(((n + 1023) as u64) << 52)
}

/// ln x, the same bits on every machine.
#[inline]
pub fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// A Gamma(shape, 1) draw, shape > 0 (Marsaglia & Tsang 2000; shape < 1 boosted as
/// Gamma(shape + 1) · U^{1/shape}).
pub fn gamma<R: Rng + ?Sized>(shape: f64, rng: &mut R) -> f64 {
    if shape < 1.0 {
        let g = gamma(shape + 1.0, rng);
        return g * libm::pow(open_unit(rng), 1.0 / shape);
    }
    let d = shape - 1.0 / 3.0;
    let c = 1.0 / (9.0 * d).sqrt();
    loop {
        let x = standard_normal(rng);
        let t = 1.0 + c * x;
        if t <= 0.0 {
            continue;
        }
        let v = t * t * t;
        let u = open_unit(rng);
        let x2 = x * x;
        if u < 1.0 - 0.0331 * x2 * x2 || ln(u) < 0.5 * x2 + d * (1.0 - v + ln(v)) {
            return d * v;
        }
    }
}

/// A Beta(a, b) draw, a, b > 0: X / (X + Y) with X ~ Gamma(a), Y ~ Gamma(b).
pub fn beta<R: Rng + ?Sized>(a: f64, b: f64, rng: &mut R) -> f64 {
    let x = gamma(a, rng);
    let y = gamma(b, rng);
    x / (x + y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;

    fn mean_var(v: &[f64]) -> (f64, f64) {
        let n = v.len() as f64;
        let m = v.iter().sum::<f64>() / n;
        (
            m,
            v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0),
        )
    }

    #[test]
    fn normal_draws_have_mean_0_variance_1_and_normal_tails() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let v: Vec<f64> = (0..200_000).map(|_| standard_normal(&mut rng)).collect();
        let (m, var) = mean_var(&v);
        // se of the mean 1/√200000 = 0.0022; of the variance √(2/200000) = 0.0032.
        assert!(m.abs() < 0.01, "{m}");
        assert!((var - 1.0).abs() < 0.015, "{var}");
        // P(|Z| > 1.96) = 0.05: se √(0.05 · 0.95 / 200000) = 0.00049.
        let tail = v.iter().filter(|z| z.abs() > 1.96).count() as f64 / v.len() as f64;
        assert!((tail - 0.05).abs() < 0.0025, "{tail}");
        // Beyond the base layer's edge (3.654): P(|Z| > 3.654) = 2.58e-4, about 52 of
        // 200 000 (sd 7): the tail branch is taken and right.
        let far = v.iter().filter(|z| z.abs() > TAIL_START).count();
        assert!((25..=80).contains(&far), "{far}");
        // The pair's two halves are uncorrelated.
        let pairs: Vec<(f64, f64)> = (0..50_000)
            .map(|_| standard_normal_pair(&mut rng))
            .collect();
        let r = pairs.iter().map(|(a, b)| a * b).sum::<f64>() / pairs.len() as f64;
        assert!(r.abs() < 0.02, "{r}");
    }

    #[test]
    fn beta_and_gamma_draws_have_their_moments() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        // Beta(6, 2): mean 6/8 = 0.75, variance ab/((a+b)²(a+b+1)) = 12/576 = 0.020833.
        let v: Vec<f64> = (0..100_000).map(|_| beta(6.0, 2.0, &mut rng)).collect();
        let (m, var) = mean_var(&v);
        assert!((m - 0.75).abs() < 0.003, "{m}");
        assert!((var - 12.0 / 576.0).abs() < 0.0008, "{var}");
        assert!(v.iter().all(|x| (0.0..=1.0).contains(x)));
        // Gamma(0.5): mean 0.5, variance 0.5 (the boosted branch).
        let g: Vec<f64> = (0..100_000).map(|_| gamma(0.5, &mut rng)).collect();
        let (m, var) = mean_var(&g);
        assert!(
            (m - 0.5).abs() < 0.01 && (var - 0.5).abs() < 0.03,
            "{m} {var}"
        );
    }

    #[test]
    fn every_ziggurat_layer_has_the_same_area() {
        // Layer i (1 ≤ i < 255) is the rectangle x[i] × (f(x[i+1]) − f(x[i])); the base
        // is the rectangle x[1] × f(x[1]) plus the tail, whose area x[0] · f(x[1]) equals
        // by construction. Each must be LAYER_AREA; the top layer closes at f(0) = 1.
        let z = ziggurat();
        for i in 1..LAYERS - 1 {
            let a = z.x[i] * (half_gauss(z.x[i + 1]) - half_gauss(z.x[i]));
            assert!((a - LAYER_AREA).abs() < 1e-12, "layer {i}: {a}");
        }
        let top = z.x[LAYERS - 1] * (1.0 - half_gauss(z.x[LAYERS - 1]));
        assert!((top - LAYER_AREA).abs() < 1e-9, "top layer {top}");
        assert!((z.x[0] * half_gauss(TAIL_START) - LAYER_AREA).abs() < 1e-15);
        assert_eq!(z.x[LAYERS], 0.0);
    }

    /// Distance in units in the last place between two finite doubles of one sign.
    fn ulps(a: f64, b: f64) -> u64 {
        (a.to_bits() as i64 - b.to_bits() as i64).unsigned_abs()
    }

    #[test]
    fn rounding_without_round_is_round() {
        // Halves go away from zero; the doubles next to 0.5 stay on their side
        // (0.49999999999999994 is the largest double below 0.5, which `(y + 0.5).floor()`
        // would get wrong); -0.3 rounds to (-)0.
        let edges = [
            0.0,
            -0.0,
            0.5,
            -0.5,
            1.5,
            -1.5,
            2.5,
            -2.5,
            0.49999999999999994,
            -0.49999999999999994,
            0.5000000000000001,
            -0.5000000000000001,
            -0.3,
            65_535.5,
            -65_535.5,
            65_535.499_999_999_99,
            4_503_599_627_370_495.5,
        ];
        for y in edges {
            assert_eq!(round_half_away(y), y.round() as i64, "{y}");
        }
        // exp's whole fast range, (−708, 709) · 64/ln 2, and a dense band near 0.
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for i in 0..200_000 {
            let y = if i % 2 == 0 {
                (rng.random::<f64>() - 0.5) * 131_000.0
            } else {
                (rng.random::<f64>() - 0.5) * 8.0
            };
            assert_eq!(round_half_away(y), y.round() as i64, "{y}");
        }
    }

    #[test]
    fn exp_is_within_one_ulp_of_libm_everywhere() {
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut worst = 0;
        for i in 0..400_000 {
            // Dense where the model lives, and across the whole fast range.
            let x = if i % 2 == 0 {
                (rng.random::<f64>() - 0.5) * 100.0
            } else {
                -708.0 + rng.random::<f64>() * 1417.0
            };
            let (a, b) = (exp(x), libm::exp(x));
            worst = worst.max(ulps(a, b));
            assert!(ulps(a, b) <= 1, "exp({x}) = {a}, libm {b}");
        }
        assert!(worst <= 1);
        // The split of ln 2 is fdlibm's: hi has its low 21 bits clear, hi + lo = ln 2.
        assert_eq!(LN2_64_HI.to_bits() & 0x1f_ffff, 0);
        assert_eq!((LN2_64_HI + LN2_64_LO) * 64.0, std::f64::consts::LN_2);
        // Exact and special values.
        assert_eq!(exp(0.0), 1.0);
        assert_eq!(exp(-0.0), 1.0);
        assert_eq!(exp(1.0), std::f64::consts::E);
        assert!(exp(f64::NAN).is_nan());
        assert_eq!(exp(f64::INFINITY), f64::INFINITY);
        assert_eq!(exp(f64::NEG_INFINITY), 0.0);
        assert_eq!(exp(710.0), f64::INFINITY);
        assert_eq!(exp(-800.0), 0.0);
        // Around the switch to libm, both sides agree to 1 ulp.
        for x in [-708.0 - 1e-9, -707.999_999, 708.999_999, 709.0] {
            assert!(ulps(exp(x), libm::exp(x)) <= 1, "{x}");
        }
    }

    #[test]
    fn draws_are_pinned_bit_for_bit() {
        // The first draws from seed 7, as every platform must give them; a change of
        // algorithm or of the libm crate's results fails here.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let got = [
            standard_normal(&mut rng),
            beta(6.0, 2.0, &mut rng),
            exp(0.5),
            ln(3.0),
        ];
        let bits: Vec<u64> = got.iter().map(|x| x.to_bits()).collect();
        assert_eq!(bits, PINNED, "draws {got:?}");
    }

    const PINNED: [u64; 4] = [
        13_828_531_185_899_078_649,
        4_603_374_245_934_795_354,
        4_610_103_999_673_009_820,
        4_607_626_529_066_517_258,
    ];
}
