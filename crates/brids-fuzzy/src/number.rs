//! Numbers as people read them in messages and tables: short, and exact.

use std::fmt;

/// Displays `self.0` as the shortest text that reads back as exactly the same `f64`:
/// positional for magnitudes in `[1e-5, 1e16)` (and zero), exponent form outside it,
/// where positional text would run to hundreds of digits (`1e308`, not 309 digits).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Compact(pub f64);

impl fmt::Display for Compact {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let v = self.0;
        let a = v.abs();
        if a != 0.0 && a.is_finite() && !(1e-5..1e16).contains(&a) {
            write!(f, "{v:e}")
        } else {
            write!(f, "{v}")
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Compact;

    #[test]
    fn short_exact_text_in_both_forms() {
        let text = |v: f64| Compact(v).to_string();
        assert_eq!(text(0.0), "0");
        assert_eq!(text(-2.5), "-2.5");
        assert_eq!(text(-7.0 / 22.0), "-0.3181818181818182");
        assert_eq!(text(1e15), "1000000000000000");
        assert_eq!(text(1e16), "1e16");
        assert_eq!(text(1.4e154), "1.4e154");
        assert_eq!(text(-1e308), "-1e308");
        assert_eq!(text(f64::MAX), "1.7976931348623157e308");
        assert_eq!(text(1e-5), "0.00001");
        assert_eq!(text(9e-6), "9e-6");
        assert_eq!(text(5e-324), "5e-324");
        assert_eq!(text(f64::INFINITY), "inf");
        // every form reads back exactly
        for v in [1.4e154, -7.0 / 22.0, 9e-6, f64::MAX, 5e-324, 123456.789] {
            assert_eq!(text(v).parse::<f64>().unwrap().to_bits(), v.to_bits());
        }
    }
}
