//! The synthetic camera's named picture conditions, for `brids camera synth` and
//! `brids fake-lab --camera` (always parsed; used only with the `camera` feature).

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
