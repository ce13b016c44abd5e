//! Numbers that carry their allowed range: each `[model]` parameter is a newtype that checks
//! its value when the config is read, so a `ModelConfig` that exists is in range. The message
//! of a refused value gives the range; the TOML reader adds the key (see `toml_key.rs`).

use serde::{Deserialize, Serialize};

/// A value outside the range of its parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{value} is outside the allowed range {range}")]
pub struct OutOfRange {
    pub value: f64,
    pub range: &'static str,
}

/// `lo ≤ v ≤ hi` (`lo < v` when `lo_open`), and finite.
pub(crate) fn in_range(v: f64, lo: f64, lo_open: bool, hi: f64) -> bool {
    let above = if lo_open { v > lo } else { v >= lo };
    v.is_finite() && above && v <= hi
}

/// Declares a range-checked f64 newtype: `bounded!(Doc, Name, lo, open|closed, hi, default)`.
macro_rules! bounded {
    ($(#[$doc:meta])* $name:ident, $lo:literal, $open:ident, $hi:literal, $default:literal) => {
        $(#[$doc])*
        #[derive(Clone, Copy, Debug, PartialEq, PartialOrd, Serialize, Deserialize)]
        #[serde(try_from = "f64", into = "f64")]
        pub struct $name(f64);

        impl $name {
            /// The allowed range, as the error message writes it.
            pub const RANGE: &'static str = bounded!(@range $lo, $open, $hi);
            /// Checks `v` against [`Self::RANGE`].
            pub fn new(v: f64) -> Result<Self, OutOfRange> {
                if in_range(v, $lo, bounded!(@open $open), $hi) {
                    Ok($name(v))
                } else {
                    Err(OutOfRange { value: v, range: Self::RANGE })
                }
            }
            pub const fn get(self) -> f64 {
                self.0
            }
        }
        impl Default for $name {
            fn default() -> Self {
                $name($default)
            }
        }
        impl TryFrom<f64> for $name {
            type Error = OutOfRange;
            fn try_from(v: f64) -> Result<Self, OutOfRange> {
                $name::new(v)
            }
        }
        impl std::fmt::Display for $name {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                self.0.fmt(f)
            }
        }
        impl From<$name> for f64 {
            fn from(v: $name) -> f64 {
                v.0
            }
        }
    };
    (@open open) => { true };
    (@open closed) => { false };
    (@range $lo:literal, open, $hi:literal) => { concat!("(", stringify!($lo), ", ", stringify!($hi), "]") };
    (@range $lo:literal, closed, $hi:literal) => { concat!("[", stringify!($lo), ", ", stringify!($hi), "]") };
}

bounded!(
    /// Coat thickness δ in d, (0, 0.2]; default 0.01 [SEED]. Coats touch at h = 2δ.
    CoatThickness, 0.0, open, 0.2, 0.01
);
bounded!(
    /// Coat pore (Brinkman) length d_p in d, (0, 1]; default 0.0005 [SEED].
    PoreSize, 0.0, open, 1.0, 0.0005
);
bounded!(
    /// Compression exponent m of κ(H) = d_p²[(H/2δ)^m + κ₀], [0, 10]; default 2 [ASSUMED].
    PermeabilityExponent, 0.0, closed, 10.0, 2.0
);
bounded!(
    /// Permeability floor κ₀, [0, 1]; default 1e-3 [ASSUMED].
    PermeabilityFloor, 0.0, closed, 1.0, 1e-3
);
bounded!(
    /// Prefactor c of A = c (δ/d_p)² of the multiplicative coat form, [0, 1e6]; default 0.01
    /// [ASSUMED].
    MultiplicativePrefactor, 0.0, closed, 1e6, 0.01
);
bounded!(
    /// Exponent q of the multiplicative coat form, (0, 10]; default 2 [ASSUMED].
    MultiplicativeExponent, 0.0, open, 10.0, 2.0
);
bounded!(
    /// A spring stiffness in kT/d² (or kT/d³ for Winkler's modulus), [0, 1e12]; default 6.6e4,
    /// the calibrated coat spring k_c [ASSUMED, calibrated].
    Stiffness, 0.0, closed, 1e12, 6.6e4
);
bounded!(
    /// Power-law spring exponent p, [0, 10]; default 1 [ASSUMED].
    SpringExponent, 0.0, closed, 10.0, 1.0
);
bounded!(
    /// Pair-drag cutoff h_c in d, (0, 2]; default 0.25 (LF_DEM's 0.5 a) [ASSUMED].
    Cutoff, 0.0, open, 2.0, 0.25
);
bounded!(
    /// One-body drag relative to the affine flow, as a fraction of 6πηa, [0, 100]; default
    /// 0.01 [ASSUMED].
    DragFraction, 0.0, closed, 100.0, 0.01
);
bounded!(
    /// Reynolds regularisation ε in d of 1/(h + ε), [0, 0.1]; default 5e-4 (= 1e-3 a).
    Regularisation, 0.0, closed, 0.1, 5e-4
);
bounded!(
    /// Inner numerical guard h_min in d, (0, 1e-3]; default 1e-7: gaps at or below it are
    /// core overlap.
    MinGap, 0.0, open, 1e-3, 1e-7
);
bounded!(
    /// Range of the hard-sphere law's short spring in d, (0, 0.5]; default 0.01.
    SpringRange, 0.0, open, 0.5, 0.01
);

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_bounded_number_checks_its_range_and_names_it() {
        assert_eq!(CoatThickness::new(0.2).unwrap().get(), 0.2);
        let e = CoatThickness::new(0.0).unwrap_err();
        assert_eq!(e.to_string(), "0 is outside the allowed range (0.0, 0.2]");
        assert!(CoatThickness::new(f64::NAN).is_err());
        assert!(PermeabilityFloor::new(0.0).is_ok(), "closed at 0");
        assert!(Stiffness::new(1.1e12).is_err());
        assert_eq!(Cutoff::default().get(), 0.25);
        let json = toml::to_string(&std::collections::BTreeMap::from([(
            "c",
            Cutoff::default(),
        )]))
        .unwrap();
        assert_eq!(json, "c = 0.25\n");
    }
}
