//! Coat calibration (docs/model.md §3.3): from analysed calibration campaigns (grids over Pe,
//! `model.spring_k` and one of `model.permeability_floor` / `model.spring_p`, see
//! `campaigns/calibration*.toml`) to the stiffness k_c whose thickening criterion γ̇τ_c first
//! reaches 1 at the target Pe (200), and the κ₀ or p that brings it back to 1 at the top of
//! the Pe grid (10⁴). At most these three parameters are calibrated.
//!
//! Procedure (the four steps of §3.3):
//! 1. Tabulate F_c(h) and τ_c(h) = α_c(h)/k(h) for every (κ₀, p, k_c) of the grids.
//! 2. Per run, per production sample, the median contact-bond gap h\* and the criterion
//!    Pe·τ̃_c(h\*) (`criterion.contact_gap_median`, `criterion.gamma_tau_c` of analysis.json;
//!    F_c is monotone so h\* is also the gap of the median contact-bond spring load).
//! 3. Per (κ₀, p) setting and stiffness, the Pe where the replica-mean criterion first
//!    reaches 1 ([`upward_crossing`], log–log); then the stiffness whose crossing is the
//!    target Pe ([`interpolate_log_log`] in k_c), rounded to two significant digits. If no
//!    stiffness of the grid brackets the target and the grid reaches an end of the allowed
//!    range 3×10⁴ … 3×10⁵ kT/d² on the side the target lies beyond, that end.
//! 4. The criterion at the highest Pe, interpolated log–log in k_c to each setting's
//!    stiffness; then [`choose`] the setting along the κ₀ axis or the p axis where it is 1.
//!
//! Reads `DIR/analysis.json` (written by `pairdrag analyze DIR`) and each point's run.json for
//! its law; writes `REPORT.md` and `calibration.json` into the output folder.

mod fit;
mod read;
mod render;

pub use fit::{
    choose, fit_calibration, round_two_digits, Calibration, CalibrationPoint, Chosen, Measured,
    SettingCalibration, StiffnessCurve, SPRING_K_RANGE,
};
pub use read::calibrate;
pub use render::{render, FIGURE_FILE};

use std::path::{Path, PathBuf};

use crate::AnalyzeError;

/// Calibrates `dirs` and writes `REPORT.md` and its figure (with `notes`, a person's reading of the numbers,
/// appended as its last section) and `calibration.json` into `out`.
pub fn calibrate_and_write(
    dirs: &[PathBuf],
    out: &Path,
    target_pe: f64,
    notes: Option<&str>,
) -> Result<Calibration, AnalyzeError> {
    let c = calibrate(dirs, target_pe)?;
    std::fs::create_dir_all(out)
        .map_err(|e| AnalyzeError::input(out, format!("cannot create the output folder: {e}")))?;
    pairdrag_io::write_json_atomic(&out.join("calibration.json"), &c)
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    render::figure(&c, &out.join(FIGURE_FILE))?;
    let mut text = render(&c);
    if let Some(n) = notes {
        text.push_str("\n## Reading\n\n");
        text.push_str(n);
    }
    pairdrag_io::write_bytes_atomic(&out.join("REPORT.md"), text.as_bytes())
        .map_err(|e| AnalyzeError::input(out, e.to_string()))?;
    Ok(c)
}

#[cfg(test)]
mod tests;
