//! Fitting a lens: Brown's k1, k2 (principal point fixed at the image centre, ρ = 1 at
//! its corners) and the arena cm → pixel homography together, by Levenberg–Marquardt on
//! the pixel residuals of points at known arena positions (a printed grid of tags).
//! libapriltag has no camera calibration of its own, and OpenCV is not used here.

use crate::distortion::{self, LensDistortion};
use crate::homography::gauss_solve;
use crate::{Homography, VisionError};

/// Unknowns: eight homography entries (h22 = 1), k1, k2.
const P: usize = 10;
/// Levenberg–Marquardt iterations at most.
const MAX_ITER: usize = 200;
/// Forward-difference step for the Jacobian (parameters are O(1) after normalising).
const STEP: f64 = 1e-7;

/// A fitted lens and homography.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LensFit {
    /// Undistorted pixel → arena cm.
    pub px_to_cm: Homography,
    /// The lens.
    pub distortion: LensDistortion,
    /// Root-mean-square distance between each point's detected and predicted pixel.
    pub rms_px: f64,
    /// Iterations used.
    pub iterations: usize,
}

/// The points, normalised: arena cm moved to mean 0 and mean distance √2, pixels
/// relative to the image centre in units of the half diagonal.
struct Problem {
    cm: Vec<(f64, f64)>,
    q: Vec<(f64, f64)>,
}

impl Problem {
    /// Residuals (predicted − seen, normalised pixels) of parameters `t`, appended.
    fn residuals(&self, t: &[f64; P], out: &mut Vec<f64>) {
        out.clear();
        let h = Homography([[t[0], t[1], t[2]], [t[3], t[4], t[5]], [t[6], t[7], 1.0]]);
        for (&(x, y), &(qu, qv)) in self.cm.iter().zip(&self.q) {
            match h.apply(x, y) {
                Some((u, v)) => {
                    let r2 = u * u + v * v;
                    let f = 1.0 + t[8] * r2 + t[9] * r2 * r2;
                    out.extend([u * f - qu, v * f - qv]);
                }
                None => out.extend([1e6, 1e6]),
            }
        }
    }

    fn cost(&self, t: &[f64; P], buf: &mut Vec<f64>) -> f64 {
        self.residuals(t, buf);
        buf.iter().map(|r| r * r).sum()
    }

    /// The normal equations `JᵀJ`, `Jᵀr` at `t` (forward differences).
    fn normal(&self, t: &[f64; P]) -> ([[f64; P]; P], [f64; P]) {
        let (mut r0, mut r1) = (Vec::new(), Vec::new());
        self.residuals(t, &mut r0);
        let cols: Vec<Vec<f64>> = (0..P)
            .map(|j| {
                let mut tj = *t;
                tj[j] += STEP;
                self.residuals(&tj, &mut r1);
                r1.iter().zip(&r0).map(|(a, b)| (a - b) / STEP).collect()
            })
            .collect();
        let mut jtj = [[0.0; P]; P];
        let mut jtr = [0.0; P];
        for i in 0..P {
            jtr[i] = cols[i].iter().zip(&r0).map(|(a, b)| a * b).sum();
            for j in 0..P {
                jtj[i][j] = cols[i].iter().zip(&cols[j]).map(|(a, b)| a * b).sum();
            }
        }
        (jtj, jtr)
    }
}

/// Fits the lens and the homography taking `cm[i]` to the seen pixel `px[i]` in a
/// `width_px × height_px` image. Needs at least 6 points spread over the image (10
/// unknowns, two equations per point); the points near the image's edges carry the
/// distortion, so a grid that fills the picture fits best.
pub fn fit_lens(
    cm: &[(f64, f64)],
    px: &[(f64, f64)],
    width_px: u32,
    height_px: u32,
) -> Result<LensFit, VisionError> {
    if cm.len() != px.len() || cm.len() < 6 {
        return Err(VisionError::Homography(format!(
            "a lens fit needs at least 6 points with known positions, got {}",
            cm.len().min(px.len())
        )));
    }
    let lens0 = distortion::centred(0.0, 0.0, width_px, height_px);
    let (c, r) = ((lens0.cx_px, lens0.cy_px), lens0.radius_px);
    let to_q = Homography::affine_scale(1.0 / r, 1.0 / r, -c.0 / r, -c.1 / r);
    let (mx, my) = mean(cm);
    let spread = cm.iter().map(|p| (p.0 - mx).hypot(p.1 - my)).sum::<f64>() / cm.len() as f64;
    if spread <= 1e-9 {
        return Err(VisionError::Homography("all grid points coincide".into()));
    }
    let s = std::f64::consts::SQRT_2 / spread;
    let from_cm = Homography::affine_scale(s, s, -s * mx, -s * my);
    let problem = Problem {
        cm: cm
            .iter()
            .map(|p| (s * (p.0 - mx), s * (p.1 - my)))
            .collect(),
        q: px
            .iter()
            .map(|p| ((p.0 - c.0) / r, (p.1 - c.1) / r))
            .collect(),
    };
    let h0 = Homography::fit(&problem.cm, &problem.q)?.0;
    let mut t = [
        h0[0][0], h0[0][1], h0[0][2], h0[1][0], h0[1][1], h0[1][2], h0[2][0], h0[2][1], 0.0, 0.0,
    ];
    let (cost, iterations) = minimise(&problem, &mut t);
    let fitted = Homography([[t[0], t[1], t[2]], [t[3], t[4], t[5]], [t[6], t[7], 1.0]]);
    // cm → ideal pixel = (pixel ← q) · Ĥ · (normalised ← cm).
    let cm_to_px = to_q.inverse()?.compose(&fitted.compose(&from_cm));
    let lens = LensDistortion {
        k1: t[8],
        k2: t[9],
        ..lens0
    };
    distortion::check(&lens)?;
    Ok(LensFit {
        px_to_cm: cm_to_px.inverse()?,
        distortion: lens,
        rms_px: r * (cost / cm.len() as f64).sqrt(),
        iterations,
    })
}

fn mean(p: &[(f64, f64)]) -> (f64, f64) {
    let n = p.len() as f64;
    p.iter()
        .fold((0.0, 0.0), |a, q| (a.0 + q.0 / n, a.1 + q.1 / n))
}

/// Levenberg–Marquardt from `t` (updated in place): damping `λ · diag(JᵀJ)`, λ from
/// 1e-3, ×4 on a rejected step and ÷3 on an accepted one; stops when a step improves
/// the cost by less than 1e-14 relative, λ exceeds 1e12, or after 200 iterations.
/// Returns the final cost (sum of squared normalised residuals) and the iterations.
fn minimise(problem: &Problem, t: &mut [f64; P]) -> (f64, usize) {
    let mut buf = Vec::new();
    let mut cost = problem.cost(t, &mut buf);
    let mut lambda = 1e-3;
    for iter in 1..=MAX_ITER {
        let (jtj, jtr) = problem.normal(t);
        loop {
            let mut a = jtj;
            for (i, row) in a.iter_mut().enumerate() {
                row[i] += lambda * jtj[i][i].max(1e-12);
            }
            let step = gauss_solve(a, jtr.map(|v| -v));
            let trial = step.map(|d| std::array::from_fn(|i| t[i] + d[i]));
            let trial_cost = trial.map_or(f64::INFINITY, |tr| problem.cost(&tr, &mut buf));
            if let (Some(tr), true) = (trial, trial_cost < cost) {
                let gain = (cost - trial_cost) / cost.max(1e-300);
                *t = tr;
                cost = trial_cost;
                lambda = (lambda / 3.0).max(1e-12);
                if gain < 1e-14 {
                    return (cost, iter);
                }
                break;
            }
            lambda *= 4.0;
            if lambda > 1e12 {
                return (cost, iter);
            }
        }
    }
    (cost, MAX_ITER)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::distortion::distort;

    #[test]
    fn a_known_lens_and_homography_are_recovered_from_exact_points() {
        // 10 px per cm, rows down, seen through k1 = −0.12, k2 = 0.02 in a 1280 × 960
        // image: a 7 × 5 grid of points 15 cm apart over a 120 × 90 cm platform.
        let h = Homography::affine_scale(10.0, -10.0, 40.0, 930.0);
        let lens = distortion::centred(-0.12, 0.02, 1280, 960);
        let cm: Vec<(f64, f64)> = (0..7)
            .flat_map(|i| {
                (0..5).map(move |j| (15.0 + 15.0 * f64::from(i), 15.0 + 15.0 * f64::from(j)))
            })
            .collect();
        let px: Vec<(f64, f64)> = cm
            .iter()
            .map(|&(x, y)| distort(&lens, h.apply(x, y).unwrap()))
            .collect();
        let fit = fit_lens(&cm, &px, 1280, 960).unwrap();
        assert!(
            (fit.distortion.k1 + 0.12).abs() < 1e-6,
            "{:?}",
            fit.distortion
        );
        assert!(
            (fit.distortion.k2 - 0.02).abs() < 1e-5,
            "{:?}",
            fit.distortion
        );
        assert!(fit.rms_px < 1e-6, "{}", fit.rms_px);
        // (60, 45) cm → (640, 480) px, the image centre, where the lens does nothing.
        let (x, y) = fit.px_to_cm.apply(640.0, 480.0).unwrap();
        assert!(
            (x - 60.0).abs() < 1e-6 && (y - 45.0).abs() < 1e-6,
            "{x} {y}"
        );
        assert!(fit_lens(&cm[..5], &px[..5], 1280, 960).is_err());
    }
}
