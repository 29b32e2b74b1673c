//! The synthetic camera's named picture conditions and lens coefficients, for `brids
//! camera synth` and `brids fake-lab --camera` (always parsed; used only with the
//! `camera` feature).

use clap::ValueEnum;

/// Named picture conditions.
#[derive(Debug, Clone, Copy, ValueEnum)]
pub enum Quality {
    /// No noise, blur or uneven light.
    Clean,
    /// Some noise, blur, vignetting and shadows.
    Mild,
    /// More of each.
    Noisy,
}

#[cfg(feature = "camera")]
impl Quality {
    /// brids-vision's conditions of this name.
    pub fn conditions(self) -> brids_vision::Conditions {
        use brids_vision::Conditions;
        match self {
            Quality::Clean => Conditions::CLEAN,
            Quality::Mild => Conditions::MILD,
            Quality::Noisy => Conditions::NOISY,
        }
    }
}

/// A lens's `k1` or `k1,k2` (Brown radial coefficients) given to `option`; a missing
/// `k2` is 0.
pub fn parse_k(option: &str, text: &str) -> anyhow::Result<(f64, f64)> {
    let bad = || crate::usage(format!("{option} {text:?}: expected k1 or k1,k2 (numbers)"));
    let mut parts = text.split(',').map(|p| p.trim().parse::<f64>());
    let k1 = parts.next().and_then(Result::ok).ok_or_else(bad)?;
    let k2 = match parts.next() {
        None => 0.0,
        Some(k) => k.map_err(|_| bad())?,
    };
    if parts.next().is_some() || !(k1.is_finite() && k2.is_finite()) {
        return Err(bad());
    }
    Ok((k1, k2))
}

#[cfg(test)]
mod tests {
    use super::parse_k;

    #[test]
    fn lens_coefficients_parse_with_k2_optional() {
        assert_eq!(parse_k("--d", "-0.15").unwrap(), (-0.15, 0.0));
        assert_eq!(parse_k("--d", "-0.15, 0.02").unwrap(), (-0.15, 0.02));
        for bad in ["", "a", "0.1,", "0.1,0.2,0.3", "nan", "0.1,inf"] {
            let e = parse_k("--d", bad).unwrap_err().to_string();
            assert!(e.starts_with("--d "), "{e}");
        }
    }
}
