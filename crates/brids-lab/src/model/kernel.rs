//! The ABC-SMC perturbation kernel: a multivariate normal around a particle whose
//! covariance is twice the weighted covariance of the previous population (Beaumont et
//! al. 2009; Filippi et al. 2013 show this factor minimises the Kullback–Leibler
//! divergence between proposal and target for a normal posterior), with its Cholesky
//! factor for drawing and for the kernel densities of the importance weights.

use brids_env::draw::standard_normal;
use rand::Rng;

/// A multivariate normal kernel N(·, Σ) through the lower Cholesky factor L of Σ.
#[derive(Debug, Clone, PartialEq)]
pub struct Kernel {
    /// L, row-major, `dim` × `dim`, zero above the diagonal.
    chol: Vec<f64>,
    dim: usize,
}

/// The weighted mean and covariance of `points` (each `dim` long) under `weights`
/// (normalised here); zeros for no points.
pub fn weighted_covariance(
    points: &[Vec<f64>],
    weights: &[f64],
    dim: usize,
) -> (Vec<f64>, Vec<f64>) {
    let total: f64 = weights.iter().sum::<f64>().max(f64::MIN_POSITIVE);
    let mut mean = vec![0.0; dim];
    for (x, w) in points.iter().zip(weights) {
        for (m, xi) in mean.iter_mut().zip(x) {
            *m += w / total * xi;
        }
    }
    let mut cov = vec![0.0; dim * dim];
    for (x, w) in points.iter().zip(weights) {
        for i in 0..dim {
            for j in 0..dim {
                cov[i * dim + j] += w / total * (x[i] - mean[i]) * (x[j] - mean[j]);
            }
        }
    }
    (mean, cov)
}

/// The lower Cholesky factor of the symmetric `dim` × `dim` matrix `a`, or `None` when
/// it is not positive definite.
pub fn cholesky(a: &[f64], dim: usize) -> Option<Vec<f64>> {
    let mut l = vec![0.0; dim * dim];
    for i in 0..dim {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i * dim + k] * l[j * dim + k]).sum();
            if i == j {
                let d = a[i * dim + i] - s;
                if !(d > 0.0 && d.is_finite()) {
                    return None;
                }
                l[i * dim + i] = d.sqrt();
            } else {
                l[i * dim + j] = (a[i * dim + j] - s) / l[j * dim + j];
            }
        }
    }
    Some(l)
}

impl Kernel {
    /// The kernel for a population: covariance `scale` × its weighted covariance, with
    /// a floor on the diagonal (`floor[i]`², e.g. a millionth of the prior's width) so
    /// that a population collapsed onto one value still moves.
    pub fn for_population(points: &[Vec<f64>], weights: &[f64], scale: f64, floor: &[f64]) -> Self {
        let dim = floor.len();
        let (_, mut cov) = weighted_covariance(points, weights, dim);
        for c in cov.iter_mut() {
            *c *= scale;
        }
        for (i, f) in floor.iter().enumerate() {
            cov[i * dim + i] += f * f;
        }
        // Rounding can leave a nearly singular matrix indefinite: fall back to its
        // diagonal, which the floor keeps positive.
        let chol = cholesky(&cov, dim).unwrap_or_else(|| {
            let diag: Vec<f64> = (0..dim * dim)
                .map(|k| if k % (dim + 1) == 0 { cov[k] } else { 0.0 })
                .collect();
            cholesky(&diag, dim).expect("a positive diagonal")
        });
        Kernel { chol, dim }
    }

    /// `centre` + L z, z standard normal.
    pub fn perturb<R: Rng + ?Sized>(&self, centre: &[f64], rng: &mut R) -> Vec<f64> {
        let z: Vec<f64> = (0..self.dim).map(|_| standard_normal(rng)).collect();
        (0..self.dim)
            .map(|i| {
                centre[i]
                    + (0..=i)
                        .map(|k| self.chol[i * self.dim + k] * z[k])
                        .sum::<f64>()
            })
            .collect()
    }

    /// −½ (x − c)ᵀ Σ⁻¹ (x − c): the log kernel density up to its constant, which is the
    /// same for every pair and cancels from normalised weights.
    pub fn log_density(&self, x: &[f64], c: &[f64]) -> f64 {
        // Forward substitution L y = x − c; (x − c)ᵀ Σ⁻¹ (x − c) = |y|².
        let d = self.dim;
        let mut y = vec![0.0; d];
        for i in 0..d {
            let s: f64 = (0..i).map(|k| self.chol[i * d + k] * y[k]).sum();
            y[i] = (x[i] - c[i] - s) / self.chol[i * d + i];
        }
        -0.5 * y.iter().map(|v| v * v).sum::<f64>()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn cholesky_by_hand() {
        // [[4, 2], [2, 3]] = L Lᵀ with L = [[2, 0], [1, √2]].
        let l = cholesky(&[4.0, 2.0, 2.0, 3.0], 2).unwrap();
        assert_eq!(l[0], 2.0);
        assert_eq!(l[1], 0.0);
        assert_eq!(l[2], 1.0);
        assert!((l[3] - 2f64.sqrt()).abs() < 1e-15);
        assert!(cholesky(&[1.0, 2.0, 2.0, 1.0], 2).is_none());
    }

    #[test]
    fn weighted_covariance_by_hand() {
        // Points 0 and 2 with weights 3 and 1: mean 0.5, variance 3/4·0.25 + 1/4·2.25 = 0.75.
        let (m, c) = weighted_covariance(&[vec![0.0], vec![2.0]], &[3.0, 1.0], 1);
        assert_eq!(m, vec![0.5]);
        assert_eq!(c, vec![0.75]);
    }

    #[test]
    fn perturbations_have_the_kernel_covariance() {
        // Population variance 0.75 (above), scale 2: draws around 0 have variance 1.5.
        let k = Kernel::for_population(&[vec![0.0], vec![2.0]], &[3.0, 1.0], 2.0, &[0.0]);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(7);
        let n = 20_000;
        let v: f64 = (0..n)
            .map(|_| k.perturb(&[0.0], &mut rng)[0].powi(2))
            .sum::<f64>()
            / n as f64;
        // Standard error of a variance estimate: σ² √(2/n) ≈ 0.015; allow 5 of them.
        assert!((v - 1.5).abs() < 0.075, "{v}");
        // log density at one standard deviation: −½.
        assert!((k.log_density(&[1.5f64.sqrt()], &[0.0]) + 0.5).abs() < 1e-12);
    }
}
