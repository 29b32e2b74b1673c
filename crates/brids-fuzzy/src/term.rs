//! Membership functions.
//!
//! Piecewise-linear shapes (triangle, trapezoid, ramp, rectangle, point lists) are all
//! read as a list of points `(x, m)` with the membership constant beyond the first and
//! last point (IEC 61131-7). Where two points share an `x` (a vertical step) the
//! membership *at* that `x` is the larger of the two: shoulders such as
//! `trapezoid(-10, -10, -6, -3)` are 1 at −10, and a rectangle is 1 at both ends.

use crate::number::Compact;

/// One membership function. Parameters are in the unit of the variable's universe.
#[derive(Debug, Clone, PartialEq)]
pub enum Term {
    /// 0 at `a`, 1 at `b`, 0 at `c` (`a ≤ b ≤ c`, `a < c`); 0 outside `[a, c]`.
    /// `a = b` or `b = c` gives a shoulder. FCL: `trian a b c`.
    Triangle {
        /// Left foot.
        a: f64,
        /// Peak.
        b: f64,
        /// Right foot.
        c: f64,
    },
    /// 0 at `a`, 1 on `[b, c]`, 0 at `d` (`a ≤ b ≤ c ≤ d`, `a < d`); 0 outside `[a, d]`.
    /// FCL: `trape a b c d`.
    Trapezoid {
        /// Left foot.
        a: f64,
        /// Left shoulder.
        b: f64,
        /// Right shoulder.
        c: f64,
        /// Right foot.
        d: f64,
    },
    /// 0 at and beyond `start`, 1 at and beyond `end` (`start ≠ end`; falling when
    /// `end < start`). FCL: `ramp start end`.
    Ramp {
        /// Where membership is 0.
        start: f64,
        /// Where membership reaches 1.
        end: f64,
    },
    /// 1 on `[start, end]`, 0 elsewhere (`start < end`). FCL: `rect start end`.
    Rectangle {
        /// Left edge.
        start: f64,
        /// Right edge.
        end: f64,
    },
    /// Linear between the points, constant beyond the first and last; `x` non-decreasing,
    /// at most two points per `x`, memberships in `[0, 1]`, at least two points.
    /// FCL: `(x1, m1) (x2, m2) ...`.
    Points(Vec<(f64, f64)>),
    /// 1 at exactly `x`, 0 elsewhere. FCL: a bare number, `TERM t := 2.5;`.
    Singleton(f64),
    /// `exp(-(u - mean)² / (2 sigma²))`, `sigma > 0`. FCL: `gauss mean sigma`.
    Gaussian {
        /// Centre.
        mean: f64,
        /// Standard deviation, > 0.
        sigma: f64,
    },
    /// Generalised bell `1 / (1 + |(u - c) / a|^(2b))`, `a > 0`, `b > 0`.
    /// FCL: `gbell a b c`.
    Bell {
        /// Half width (where membership is 1/2).
        a: f64,
        /// Slope exponent.
        b: f64,
        /// Centre.
        c: f64,
    },
    /// `1 / (1 + exp(-slope (u - center)))`, `slope ≠ 0`. FCL: `sigm slope center`.
    Sigmoid {
        /// Gain; negative for a falling sigmoid.
        slope: f64,
        /// Where membership is 1/2.
        center: f64,
    },
}

impl Term {
    /// The membership of `u`, in `[0, 1]`.
    #[inline]
    pub fn membership(&self, u: f64) -> f64 {
        match *self {
            Term::Triangle { a, b, c } => trapezoid(u, a, b, b, c),
            Term::Trapezoid { a, b, c, d } => trapezoid(u, a, b, c, d),
            Term::Ramp { start, end } => {
                let t = (u - start) / (end - start);
                t.clamp(0.0, 1.0)
            }
            Term::Rectangle { start, end } => {
                if u >= start && u <= end {
                    1.0
                } else {
                    0.0
                }
            }
            Term::Points(ref p) => points_eval(p, u),
            Term::Singleton(x) => {
                if u == x {
                    1.0
                } else {
                    0.0
                }
            }
            Term::Gaussian { mean, sigma } => {
                let z = (u - mean) / sigma;
                (-0.5 * z * z).exp()
            }
            Term::Bell { a, b, c } => 1.0 / (1.0 + ((u - c) / a).abs().powf(2.0 * b)),
            Term::Sigmoid { slope, center } => 1.0 / (1.0 + (-slope * (u - center)).exp()),
        }
    }

    /// Whether the term is piecewise linear (its centroid is then computed exactly).
    pub fn is_piecewise_linear(&self) -> bool {
        self.points().is_some()
    }

    /// Whether the term is a singleton.
    pub fn is_singleton(&self) -> bool {
        matches!(self, Term::Singleton(_))
    }

    /// The term as a point list (see the module doc), for piecewise-linear shapes.
    pub fn points(&self) -> Option<Vec<(f64, f64)>> {
        Some(match *self {
            Term::Triangle { a, b, c } => vec![(a, 0.0), (b, 1.0), (c, 0.0)],
            Term::Trapezoid { a, b, c, d } => vec![(a, 0.0), (b, 1.0), (c, 1.0), (d, 0.0)],
            Term::Ramp { start, end } => {
                if start < end {
                    vec![(start, 0.0), (end, 1.0)]
                } else {
                    vec![(end, 1.0), (start, 0.0)]
                }
            }
            Term::Rectangle { start, end } => {
                vec![(start, 0.0), (start, 1.0), (end, 1.0), (end, 0.0)]
            }
            Term::Points(ref p) => p.clone(),
            _ => return None,
        })
    }

    /// The FCL keyword of the shape (for messages).
    pub fn kind(&self) -> &'static str {
        match self {
            Term::Triangle { .. } => "trian",
            Term::Trapezoid { .. } => "trape",
            Term::Ramp { .. } => "ramp",
            Term::Rectangle { .. } => "rect",
            Term::Points(_) => "points",
            Term::Singleton(_) => "singleton",
            Term::Gaussian { .. } => "gauss",
            Term::Bell { .. } => "gbell",
            Term::Sigmoid { .. } => "sigm",
        }
    }

    /// Every problem with the term's own parameters (not its relation to a universe).
    pub(crate) fn check(&self) -> Vec<String> {
        match self {
            Term::Points(p) => check_points(p),
            Term::Gaussian { .. } | Term::Bell { .. } | Term::Sigmoid { .. } => {
                self.smooth_problem().into_iter().collect()
            }
            _ => self.linear_problem().into_iter().collect(),
        }
    }

    /// The problem with the parameters of a triangle, trapezoid, ramp, rectangle or
    /// singleton: not finite, or out of order.
    fn linear_problem(&self) -> Option<String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            Term::Triangle { a, b, c } => {
                if !finite(&[a, b, c]) {
                    Some("triangle parameters must be finite".into())
                } else if !(a <= b && b <= c && a < c) {
                    Some(format!(
                        "triangle needs a <= b <= c and a < c, got {} {} {}",
                        Compact(a),
                        Compact(b),
                        Compact(c)
                    ))
                } else {
                    None
                }
            }
            Term::Trapezoid { a, b, c, d } => {
                if !finite(&[a, b, c, d]) {
                    Some("trapezoid parameters must be finite".into())
                } else if !(a <= b && b <= c && c <= d && a < d) {
                    Some(format!(
                        "trapezoid needs a <= b <= c <= d and a < d, got {} {} {} {}",
                        Compact(a),
                        Compact(b),
                        Compact(c),
                        Compact(d)
                    ))
                } else {
                    None
                }
            }
            Term::Ramp { start, end } => {
                if !finite(&[start, end]) {
                    Some("ramp parameters must be finite".into())
                } else {
                    (start == end).then(|| {
                        format!(
                            "ramp needs start != end, got {} {}",
                            Compact(start),
                            Compact(end)
                        )
                    })
                }
            }
            Term::Rectangle { start, end } => {
                if !finite(&[start, end]) {
                    Some("rectangle parameters must be finite".into())
                } else {
                    (start >= end).then(|| {
                        format!(
                            "rectangle needs start < end, got {} {}",
                            Compact(start),
                            Compact(end)
                        )
                    })
                }
            }
            Term::Singleton(x) => {
                (!x.is_finite()).then(|| "singleton position must be finite".into())
            }
            _ => None,
        }
    }

    /// The problem with the parameters of a gaussian, bell or sigmoid.
    fn smooth_problem(&self) -> Option<String> {
        let finite = |v: &[f64]| v.iter().all(|x| x.is_finite());
        match *self {
            Term::Gaussian { mean, sigma } => {
                (!finite(&[mean, sigma]) || sigma <= 0.0).then(|| {
                    format!(
                        "gaussian needs finite mean and sigma > 0, got {} {}",
                        Compact(mean),
                        Compact(sigma)
                    )
                })
            }
            Term::Bell { a, b, c } => (!finite(&[a, b, c]) || a <= 0.0 || b <= 0.0).then(|| {
                format!(
                    "bell needs a > 0, b > 0 and finite c, got {} {} {}",
                    Compact(a),
                    Compact(b),
                    Compact(c)
                )
            }),
            Term::Sigmoid { slope, center } => {
                (!finite(&[slope, center]) || slope == 0.0).then(|| {
                    format!(
                        "sigmoid needs a finite slope != 0 and finite center, got {} {}",
                        Compact(slope),
                        Compact(center)
                    )
                })
            }
            _ => None,
        }
    }
}

/// Every problem with a point list: too few points, points not finite or outside
/// [0, 1], positions going back, more than two points at one position.
fn check_points(p: &[(f64, f64)]) -> Vec<String> {
    let mut out = Vec::new();
    if p.len() < 2 {
        out.push(format!(
            "a point list needs at least 2 points, got {}",
            p.len()
        ));
    }
    for (i, &(x, m)) in p.iter().enumerate() {
        if !x.is_finite() || !m.is_finite() {
            out.push(format!("point {} is not finite", i + 1));
        } else if !(0.0..=1.0).contains(&m) {
            out.push(format!(
                "point {} has membership {} outside [0, 1]",
                i + 1,
                Compact(m)
            ));
        }
    }
    for i in 1..p.len() {
        if p[i].0 < p[i - 1].0 {
            out.push(format!(
                "point {} has x = {} below the previous point's {}",
                i + 1,
                Compact(p[i].0),
                Compact(p[i - 1].0)
            ));
        }
        if i >= 2 && p[i].0 == p[i - 1].0 && p[i].0 == p[i - 2].0 {
            out.push(format!("more than two points at x = {}", Compact(p[i].0)));
        }
    }
    out
}

/// Trapezoid membership with `a ≤ b ≤ c ≤ d`; no division by zero on shoulders.
#[inline(always)]
pub(crate) fn trapezoid(u: f64, a: f64, b: f64, c: f64, d: f64) -> f64 {
    if u < a || u > d {
        0.0
    } else if u < b {
        (u - a) / (b - a)
    } else if u <= c {
        1.0
    } else {
        (d - u) / (d - c)
    }
}

/// A point list's membership at `u`, the larger value at a vertical step.
pub(crate) fn points_eval(p: &[(f64, f64)], u: f64) -> f64 {
    let n = p.len();
    if n == 0 {
        return 0.0;
    }
    if u < p[0].0 {
        return p[0].1;
    }
    if u > p[n - 1].0 {
        return p[n - 1].1;
    }
    let mut best = if n == 1 { p[0].1 } else { 0.0 };
    for w in p.windows(2) {
        let ((x0, m0), (x1, m1)) = (w[0], w[1]);
        if u >= x0 && u <= x1 {
            let v = if x1 == x0 {
                m0.max(m1)
            } else if u == x0 {
                m0
            } else if u == x1 {
                m1
            } else {
                m0 + (m1 - m0) * (u - x0) / (x1 - x0)
            };
            best = best.max(v);
        }
    }
    best
}

/// The one-sided limit of a point list at `u`: from the right when `right`, else from
/// the left. Exact at the points themselves.
pub(crate) fn points_limit(p: &[(f64, f64)], u: f64, right: bool) -> f64 {
    let n = p.len();
    if right {
        if u < p[0].0 {
            return p[0].1;
        }
        // last k with x_k <= u
        let k = p.iter().rposition(|&(x, _)| x <= u).unwrap_or(0);
        if k == n - 1 {
            return p[n - 1].1;
        }
        interp(p[k], p[k + 1], u)
    } else {
        if u > p[n - 1].0 {
            return p[n - 1].1;
        }
        // first k with x_k >= u
        let k = p.iter().position(|&(x, _)| x >= u).unwrap_or(n - 1);
        if k == 0 {
            return p[0].1;
        }
        interp(p[k - 1], p[k], u)
    }
}

fn interp((x0, m0): (f64, f64), (x1, m1): (f64, f64), u: f64) -> f64 {
    if u == x0 {
        m0
    } else if u == x1 {
        m1
    } else {
        m0 + (m1 - m0) * (u - x0) / (x1 - x0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shoulders_are_one_at_their_edge() {
        let t = Term::Trapezoid {
            a: -10.0,
            b: -10.0,
            c: -6.0,
            d: -3.0,
        };
        assert_eq!(t.membership(-10.0), 1.0);
        assert_eq!(t.membership(-6.0), 1.0);
        // (−4.5 − (−3)) / (−6 − (−3)) = 0.5
        assert_eq!(t.membership(-4.5), 0.5);
        assert_eq!(t.membership(-3.0), 0.0);
        let p = Term::Points(t.points().unwrap());
        for u in [-11.0, -10.0, -8.0, -6.0, -5.0, -4.5, -3.0, 0.0] {
            assert!((p.membership(u) - t.membership(u)).abs() < 1e-15, "u = {u}");
        }
    }

    #[test]
    fn point_lists_are_constant_beyond_their_ends() {
        let p = Term::Points(vec![(0.0, 0.25), (1.0, 0.75)]);
        assert_eq!(p.membership(-5.0), 0.25);
        assert_eq!(p.membership(5.0), 0.75);
        assert_eq!(p.membership(0.5), 0.5);
    }

    #[test]
    fn one_sided_limits_at_a_step() {
        let r = Term::Rectangle {
            start: 1.0,
            end: 2.0,
        }
        .points()
        .unwrap();
        assert_eq!(points_limit(&r, 1.0, false), 0.0);
        assert_eq!(points_limit(&r, 1.0, true), 1.0);
        assert_eq!(points_limit(&r, 2.0, false), 1.0);
        assert_eq!(points_limit(&r, 2.0, true), 0.0);
        assert_eq!(points_eval(&r, 1.0), 1.0);
        assert_eq!(points_eval(&r, 2.0), 1.0);
    }

    #[test]
    fn smooth_terms() {
        let g = Term::Gaussian {
            mean: 1.0,
            sigma: 2.0,
        };
        // exp(-0.5 * (2/2)^2) = exp(-0.5)
        assert!((g.membership(3.0) - (-0.5f64).exp()).abs() < 1e-15);
        let b = Term::Bell {
            a: 2.0,
            b: 3.0,
            c: 0.0,
        };
        assert_eq!(b.membership(2.0), 0.5);
        let s = Term::Sigmoid {
            slope: -4.0,
            center: 1.0,
        };
        assert_eq!(s.membership(1.0), 0.5);
        assert!(s.membership(3.0) < 0.01);
    }
}
