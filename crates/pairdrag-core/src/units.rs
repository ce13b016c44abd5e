//! Reduced units (docs/model.md §1.1): d = 1, kT = 1, τ_a = 6πηa³/kT = 1 with a = 1/2.

use std::f64::consts::PI;

/// Solvent viscosity η̃ = 4/(3π) (from 6πηa³ = kT τ_a, a = 1/2).
pub const ETA: f64 = 4.0 / (3.0 * PI);
/// Stokes drag of one sphere 6πηa = 4 in kT τ_a/d².
pub const STOKES_DRAG: f64 = 6.0 * PI * ETA * 0.5;
/// η_r − 1 = (3π/4) σ̃xy/Pe (docs/model.md §1.3).
pub const RELATIVE_VISCOSITY_FACTOR: f64 = 3.0 * PI / 4.0;
/// σ/Pe in kT/a³ is this many times smaller than in kT/d³ (a³ = d³/8).
pub const STRESS_D3_TO_A3: f64 = 1.0 / 8.0;

/// Volume of one sphere of unit diameter.
pub const SPHERE_VOLUME: f64 = PI / 6.0;

/// Cubic box edge for N unit spheres at volume fraction φ: L = (Nπ/(6φ))^(1/3).
pub fn cubic_box_length(n: usize, phi: f64) -> f64 {
    (n as f64 * SPHERE_VOLUME / phi).cbrt()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reduced_constants() {
        assert!((ETA - 0.424_413_181_578_387_6).abs() < 1e-15);
        assert!((STOKES_DRAG - 4.0).abs() < 1e-14);
        // docs/model.md §9.1 box sizes
        assert!((cubic_box_length(200, 0.54) - 5.79).abs() < 0.01);
        assert!((cubic_box_length(500, 0.54) - 7.86).abs() < 0.01);
        assert!((cubic_box_length(2000, 0.54) - 12.48).abs() < 0.01);
    }
}
