//! Helpers shared by the integration tests.

/// Largest deviation, in sampling standard deviations, of the sample covariance of
/// `draw(step)` (one flat forcing vector per step, Δt = 1) from 2R (docs/model.md §5.1:
/// ⟨F_B F_Bᵀ⟩ = 2kT R/Δt). The sd of a product mean of Gaussians with covariance 2R is
/// √((4 R_aa R_bb + (2R_ab)²)/samples).
pub fn worst_noise_covariance_deviation(
    r: &[Vec<f64>],
    samples: u64,
    mut draw: impl FnMut(u64) -> Vec<f64>,
) -> f64 {
    let dim = r.len();
    let mut cov = vec![vec![0.0; dim]; dim];
    for step in 0..samples {
        let flat = draw(step);
        for (a, row) in cov.iter_mut().enumerate() {
            for (b, c) in row.iter_mut().enumerate() {
                *c += flat[a] * flat[b];
            }
        }
    }
    let mut worst: f64 = 0.0;
    for a in 0..dim {
        for b in 0..dim {
            let got = cov[a][b] / samples as f64;
            let want = 2.0 * r[a][b];
            let sd = ((4.0 * r[a][a] * r[b][b] + want * want) / samples as f64).sqrt();
            worst = worst.max((got - want).abs() / sd);
        }
    }
    worst
}
