//! A plane-to-plane projective map (3×3 homography), fitted by the direct linear
//! transform from four or more point pairs. brids-vision uses it for pixel → arena cm
//! (the tracker) and arena cm → pixel (the synthetic camera).

use crate::VisionError;
use serde::{Deserialize, Serialize};

/// `(u, v) = ((h00 x + h01 y + h02) / w, (h10 x + h11 y + h12) / w)`,
/// `w = h20 x + h21 y + h22`. Row-major.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Homography(pub [[f64; 3]; 3]);

impl Homography {
    /// The identity map.
    pub const IDENTITY: Homography =
        Homography([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]);

    /// Scales by `(sx, sy)` then translates by `(tx, ty)`.
    pub fn affine_scale(sx: f64, sy: f64, tx: f64, ty: f64) -> Homography {
        Homography([[sx, 0.0, tx], [0.0, sy, ty], [0.0, 0.0, 1.0]])
    }

    /// Maps a point; `None` where the point goes to infinity (w ≈ 0).
    pub fn apply(&self, x: f64, y: f64) -> Option<(f64, f64)> {
        let h = &self.0;
        let w = h[2][0] * x + h[2][1] * y + h[2][2];
        if w.abs() < 1e-12 {
            return None;
        }
        Some((
            (h[0][0] * x + h[0][1] * y + h[0][2]) / w,
            (h[1][0] * x + h[1][1] * y + h[1][2]) / w,
        ))
    }

    /// `self` after `first`: `self.compose(first).apply(p) = self.apply(first.apply(p))`.
    pub fn compose(&self, first: &Homography) -> Homography {
        let (a, b) = (&self.0, &first.0);
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, cell) in row.iter_mut().enumerate() {
                *cell = (0..3).map(|k| a[i][k] * b[k][j]).sum();
            }
        }
        Homography(m).normalized()
    }

    /// Scaled so that the bottom-right entry is 1 (when it is not near 0).
    fn normalized(self) -> Homography {
        let s = self.0[2][2];
        if s.abs() < 1e-12 {
            return self;
        }
        Homography(self.0.map(|row| row.map(|v| v / s)))
    }

    /// The inverse map (adjugate over determinant).
    pub fn inverse(&self) -> Result<Homography, VisionError> {
        let m = &self.0;
        let cof = |r0: usize, r1: usize, c0: usize, c1: usize| {
            m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0]
        };
        let adj = [
            [cof(1, 2, 1, 2), -cof(0, 2, 1, 2), cof(0, 1, 1, 2)],
            [-cof(1, 2, 0, 2), cof(0, 2, 0, 2), -cof(0, 1, 0, 2)],
            [cof(1, 2, 0, 1), -cof(0, 2, 0, 1), cof(0, 1, 0, 1)],
        ];
        let det = m[0][0] * adj[0][0] + m[0][1] * adj[1][0] + m[0][2] * adj[2][0];
        let scale = m.iter().flatten().fold(0.0f64, |a, v| a.max(v.abs()));
        if !det.is_finite() || det.abs() <= 1e-12 * scale.powi(3) {
            return Err(VisionError::Homography(format!(
                "singular (determinant {det:e})"
            )));
        }
        Ok(Homography(adj.map(|row| row.map(|v| v / det))).normalized())
    }

    /// The least-squares homography taking each `from[i]` to `to[i]` (DLT with
    /// Hartley normalisation, h22 = 1). Needs at least four pairs, no three of the
    /// first four on one line.
    pub fn fit(from: &[(f64, f64)], to: &[(f64, f64)]) -> Result<Homography, VisionError> {
        if from.len() != to.len() {
            return Err(VisionError::Homography(format!(
                "{} source points but {} target points",
                from.len(),
                to.len()
            )));
        }
        if from.len() < 4 {
            return Err(VisionError::Homography(format!(
                "needs at least 4 point pairs, got {}",
                from.len()
            )));
        }
        if from
            .iter()
            .chain(to)
            .any(|p| !(p.0.is_finite() && p.1.is_finite()))
        {
            return Err(VisionError::Homography("a point is not finite".into()));
        }
        let (tf, nf) = normalizer(from)?;
        let (tt, nt) = normalizer(to)?;
        let h = solve_dlt(&nf, &nt)?;
        // H = T_to⁻¹ · Ĥ · T_from.
        Ok(tt.inverse()?.compose(&h.compose(&tf)))
    }

    /// Root-mean-square distance between `apply(from[i])` and `to[i]`.
    pub fn rms_error(&self, from: &[(f64, f64)], to: &[(f64, f64)]) -> f64 {
        let n = from.len().min(to.len()).max(1) as f64;
        let sum: f64 = from
            .iter()
            .zip(to)
            .map(|(&(x, y), &(u, v))| match self.apply(x, y) {
                Some((a, b)) => (a - u).powi(2) + (b - v).powi(2),
                None => f64::INFINITY,
            })
            .sum();
        (sum / n).sqrt()
    }
}

/// Moves points to mean 0 and mean distance √2 (Hartley); returns the map and the
/// mapped points.
fn normalizer(p: &[(f64, f64)]) -> Result<(Homography, Vec<(f64, f64)>), VisionError> {
    let n = p.len() as f64;
    let (mx, my) = p
        .iter()
        .fold((0.0, 0.0), |a, q| (a.0 + q.0 / n, a.1 + q.1 / n));
    let mean_d = p.iter().map(|q| (q.0 - mx).hypot(q.1 - my)).sum::<f64>() / n;
    if mean_d <= 1e-12 {
        return Err(VisionError::Homography("all points coincide".into()));
    }
    let s = std::f64::consts::SQRT_2 / mean_d;
    let t = Homography::affine_scale(s, s, -s * mx, -s * my);
    let mapped = p.iter().map(|q| (s * (q.0 - mx), s * (q.1 - my))).collect();
    Ok((t, mapped))
}

/// Normal equations of the 2n × 8 DLT system with h22 = 1, solved by Gaussian
/// elimination with partial pivoting.
fn solve_dlt(from: &[(f64, f64)], to: &[(f64, f64)]) -> Result<Homography, VisionError> {
    let mut ata = [[0.0f64; 8]; 8];
    let mut atb = [0.0f64; 8];
    for (&(x, y), &(u, v)) in from.iter().zip(to) {
        let rows = [
            ([x, y, 1.0, 0.0, 0.0, 0.0, -u * x, -u * y], u),
            ([0.0, 0.0, 0.0, x, y, 1.0, -v * x, -v * y], v),
        ];
        for (a, b) in rows {
            for i in 0..8 {
                atb[i] += a[i] * b;
                for j in 0..8 {
                    ata[i][j] += a[i] * a[j];
                }
            }
        }
    }
    let h = gauss_solve(ata, atb).ok_or_else(|| {
        VisionError::Homography("degenerate points (three or more on a line?)".into())
    })?;
    Ok(Homography([
        [h[0], h[1], h[2]],
        [h[3], h[4], h[5]],
        [h[6], h[7], 1.0],
    ]))
}

/// Solves `a x = b` (N × N) by Gaussian elimination with partial pivoting; `None`
/// when `a` is singular (a pivot under 1e-10).
pub(crate) fn gauss_solve<const N: usize>(
    mut a: [[f64; N]; N],
    mut b: [f64; N],
) -> Option<[f64; N]> {
    for col in 0..N {
        let pivot = (col..N).max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))?;
        if a[pivot][col].abs() < 1e-10 {
            return None;
        }
        a.swap(col, pivot);
        b.swap(col, pivot);
        let pivot_row = a[col];
        for row in col + 1..N {
            let f = a[row][col] / pivot_row[col];
            for (v, p) in a[row][col..].iter_mut().zip(&pivot_row[col..]) {
                *v -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; N];
    for row in (0..N).rev() {
        let s: f64 = (row + 1..N).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    Some(x)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64), b: (f64, f64), tol: f64) -> bool {
        (a.0 - b.0).abs() < tol && (a.1 - b.1).abs() < tol
    }

    #[test]
    fn a_scale_and_shift_is_fitted_exactly_from_four_corners() {
        // Pixels (0,0),(1200,0),(1200,900),(0,900) → cm (0,90),(120,90),(120,0),(0,0):
        // x_cm = u / 10, y_cm = 90 - v / 10.
        let px = [(0.0, 0.0), (1200.0, 0.0), (1200.0, 900.0), (0.0, 900.0)];
        let cm = [(0.0, 90.0), (120.0, 90.0), (120.0, 0.0), (0.0, 0.0)];
        let h = Homography::fit(&px, &cm).unwrap();
        // (600, 450) → (60, 90 - 45) = (60, 45); (100, 800) → (10, 10).
        assert!(close(h.apply(600.0, 450.0).unwrap(), (60.0, 45.0), 1e-9));
        assert!(close(h.apply(100.0, 800.0).unwrap(), (10.0, 10.0), 1e-9));
        let e = [[0.1, 0.0, 0.0], [0.0, -0.1, 90.0], [0.0, 0.0, 1.0]];
        for (r, er) in h.0.iter().zip(e) {
            for (v, ev) in r.iter().zip(er) {
                assert!((v - ev).abs() < 1e-12, "{:?}", h.0);
            }
        }
    }

    #[test]
    fn a_perspective_map_is_recovered_and_inverted() {
        // H = [[2,0.1,5],[0.2,1.5,-3],[0.001,0.002,1]]; (10,20) → w = 1 + 0.01 + 0.04 =
        // 1.05, u = (20 + 2 + 5)/1.05 = 25.714..., v = (2 + 30 - 3)/1.05 = 27.619...
        let truth = Homography([[2.0, 0.1, 5.0], [0.2, 1.5, -3.0], [0.001, 0.002, 1.0]]);
        let (u, v) = truth.apply(10.0, 20.0).unwrap();
        assert!((u - 27.0 / 1.05).abs() < 1e-12 && (v - 29.0 / 1.05).abs() < 1e-12);
        let from: Vec<_> = [
            (0.0, 0.0),
            (100.0, 0.0),
            (100.0, 80.0),
            (0.0, 80.0),
            (40.0, 30.0),
        ]
        .into();
        let to: Vec<_> = from
            .iter()
            .map(|&(x, y)| truth.apply(x, y).unwrap())
            .collect();
        let fit = Homography::fit(&from, &to).unwrap();
        assert!(fit.rms_error(&from, &to) < 1e-9);
        let back = fit.inverse().unwrap();
        assert!(close(back.apply(u, v).unwrap(), (10.0, 20.0), 1e-9));
    }

    #[test]
    fn too_few_collinear_or_mismatched_points_are_refused() {
        let four = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        assert!(Homography::fit(&four[..3], &four[..3]).is_err());
        assert!(Homography::fit(&four, &four[..3]).is_err());
        let line = [(0.0, 0.0), (1.0, 0.0), (2.0, 0.0), (3.0, 0.0)];
        let err = Homography::fit(&line, &four).unwrap_err().to_string();
        assert!(err.contains("degenerate"), "{err}");
        assert!(
            Homography([[1.0, 2.0, 0.0], [2.0, 4.0, 0.0], [0.0, 0.0, 1.0]])
                .inverse()
                .is_err()
        );
    }
}
