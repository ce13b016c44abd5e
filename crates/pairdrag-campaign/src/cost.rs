//! The cost model: how many core-seconds a run will take, from measured rates. It orders a
//! campaign's runs (largest first) and prices `--dry-run` and `pairdrag status`. The numbers
//! and where each was measured are data, in `data/cost-model.toml`, compiled into the binary.

use std::sync::OnceLock;

use serde::Deserialize;

use crate::spec::RunSpec;

/// The measured rates of `data/cost-model.toml` (each field's provenance is there).
#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CostModel {
    /// Core-seconds per particle per strain unit of the default coated model at N = 500, by
    /// Pe: points (Pe, cost), Pe increasing.
    pub coated_by_pe: Vec<(f64, f64)>,
    /// The cost per particle grows as (N/500)^size_exponent.
    pub size_exponent: f64,
    /// Stress control over rate control (priced at Pe 1000).
    pub stress_control_factor: f64,
    /// Shear modes over squeeze only.
    pub shear_modes_factor: f64,
    /// The stale factor's speed-up over block Jacobi at N = 500, by Pe: points (Pe, speed-up).
    pub factor_speedup_by_pe: Vec<(f64, f64)>,
    /// Above N = 500 the speed-up falls as (500/N)^factor_speedup_size_exponent.
    pub factor_speedup_size_exponent: f64,
    /// Hard-sphere law: core-seconds per particle per strain unit at k/Pe =
    /// `hard_sphere_reference_k_per_pe`.
    pub hard_sphere_core_seconds: f64,
    pub hard_sphere_reference_k_per_pe: f64,
}

const COST_MODEL_TOML: &str = include_str!("../data/cost-model.toml");

/// The cost model compiled into the binary (parsed once; its test parses it).
pub fn cost_model() -> &'static CostModel {
    static MODEL: OnceLock<CostModel> = OnceLock::new();
    MODEL.get_or_init(|| {
        toml::from_str(COST_MODEL_TOML).expect("data/cost-model.toml is checked by its tests")
    })
}

/// The stale factor's speed-up over block Jacobi for a run at `pe` with `n` particles:
/// factor_speedup_by_pe(Pe) × min(1, (500/n)^factor_speedup_size_exponent).
pub fn factor_speedup(pe: f64, n: usize) -> f64 {
    let m = cost_model();
    let size = (500.0 / n as f64)
        .powf(m.factor_speedup_size_exponent)
        .min(1.0);
    log_log_interpolate(&m.factor_speedup_by_pe, pe) * size
}

/// coated_by_pe at `pe`: log-log interpolation between its points, its end values outside.
pub fn core_seconds_per_particle_strain(pe: f64) -> f64 {
    log_log_interpolate(&cost_model().coated_by_pe, pe)
}

/// `table` (points (Pe, value), Pe increasing) at `pe`: log-log interpolation between its
/// points, its end values outside (and for a NaN Pe, which validation refuses, the first).
fn log_log_interpolate(table: &[(f64, f64)], pe: f64) -> f64 {
    let (first, last) = (table[0], table[table.len() - 1]);
    if pe.is_nan() || pe <= first.0 {
        return first.1;
    }
    if pe >= last.0 {
        return last.1;
    }
    let k = table.partition_point(|&(p, _)| p <= pe);
    let ((p0, c0), (p1, c1)) = (table[k - 1], table[k]);
    let t = (pe / p0).ln() / (p1 / p0).ln();
    (c0.ln() + t * (c1 / c0).ln()).exp()
}

/// Rough cost of one run in core-seconds:
/// N × strain (time at Pe = 0) × [`core_seconds_per_particle_strain`](Pe) × (N / 500)^size_exponent, divided by
/// `run.dt_scale` (the number of steps goes as 1/Δt), times shear_modes_factor with shear
/// modes and stress_control_factor under stress control (priced at Pe 1000), over
/// [`factor_speedup`] when the run uses the stale factor. The hard-sphere law replaces the Pe
/// table by hard_sphere_core_seconds × max(1, (k/Pe)/hard_sphere_reference_k_per_pe) (its own
/// measurements, with the factor); other switches are priced as the default model.
pub fn estimated_cost(spec: &RunSpec) -> f64 {
    let m = cost_model();
    let c = &spec.config;
    let modes = if c.model.shear_modes {
        m.shear_modes_factor
    } else {
        1.0
    };
    let (pe, control) = match c.flow.shear_stress {
        Some(_) => (1000.0, m.stress_control_factor),
        None => (c.flow.rate_pe().unwrap_or(1000.0), 1.0),
    };
    let speedup = if pairdrag_core::sim::uses_factor(c, spec.particles) {
        factor_speedup(pe, spec.particles)
    } else {
        1.0
    };
    // the spring the run will use (a config model_for_pairs refuses does not validate)
    let hard_sphere_k = c
        .model_for_pairs()
        .ok()
        .and_then(|m| m.law.hard_sphere().map(|h| h.spring_k.get()));
    let per_particle = match hard_sphere_k {
        // an equilibrium run is priced per τ_a as a run at the table's lowest Pe, whose
        // steps the Brownian limits set, whatever the rate: cost per strain × that Pe
        _ if c.equilibrium() => {
            let (lowest, per_strain) = cost_model().coated_by_pe[0];
            per_strain * lowest / speedup
        }
        Some(k) => {
            let rate = c.shear_rate().unwrap_or(1000.0);
            let k_per_pe = k / rate;
            m.hard_sphere_core_seconds
                * (k_per_pe / m.hard_sphere_reference_k_per_pe).max(1.0)
                * control
        }
        None => core_seconds_per_particle_strain(pe) * control / speedup,
    };
    let n = spec.particles as f64;
    n * c.run_length() * per_particle * (n / 500.0).powf(m.size_exponent) * modes / c.run.dt_scale
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::spec::Campaign;

    fn campaign(text: &str) -> Campaign {
        Campaign::from_toml(text, "test.toml").unwrap_or_else(|e| panic!("{e}"))
    }

    /// The data file parses, with tables in increasing Pe.
    #[test]
    fn the_cost_model_file_parses_with_increasing_pe() {
        let m: CostModel = toml::from_str(COST_MODEL_TOML).unwrap();
        for table in [&m.coated_by_pe, &m.factor_speedup_by_pe] {
            assert!(table.windows(2).all(|w| w[0].0 < w[1].0), "{table:?}");
        }
        assert_eq!(m.coated_by_pe[3], (1000.0, 0.045));
        assert_eq!(m.size_exponent, 0.64);
    }

    #[test]
    fn estimated_cost_scales_with_n_strain_and_pe() {
        let c = campaign(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [500]\n[base]\nrun.strain = 2.0\n\
             flow.pe = 1000.0\n",
        );
        let cost = estimated_cost(&c.runs()[0]);
        // the table's Pe 1000 point at N = 500 (block Jacobi, which "auto" uses above
        // N = 500 and with shear modes): 500 × 2 × 0.045, over 1.31 with the factor
        assert!((cost - 45.0 / 1.31).abs() < 1e-9, "{cost}");
        let c = campaign(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [500]\n[base]\nrun.strain = 2.0\n\
             flow.pe = 1000.0\nrun.preconditioner = \"block_jacobi\"\n",
        );
        let cost = estimated_cost(&c.runs()[0]);
        assert!((cost - 45.0).abs() < 1e-9, "{cost}");
        assert_eq!(c.runs().iter().map(estimated_cost).sum::<f64>(), cost);
        // halving Δt doubles it, shear modes multiply it
        let c = campaign(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [500]\n[base]\nrun.strain = 2.0\n\
             flow.pe = 1000.0\nrun.dt_scale = 0.5\nmodel.shear_modes = true\n",
        );
        let scaled = estimated_cost(&c.runs()[0]);
        assert!(
            (scaled - cost * 2.0 * cost_model().shear_modes_factor).abs() < 1e-9,
            "{scaled}"
        );
        // 4× the particles: 4 × 4^0.64 = 9.71×; Pe 10⁴ costs 2.9 / 0.045 = 64.4× Pe 1000
        let c = campaign(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [2000]\npe = [1000.0, 10000.0]\n\
             [base]\nrun.strain = 2.0\n",
        );
        let costs: Vec<f64> = c.runs().iter().map(estimated_cost).collect();
        assert!(
            (costs[0] / cost - 4.0 * 4f64.powf(0.64)).abs() < 1e-9,
            "{costs:?}"
        );
        assert!(
            (costs[1] / costs[0] - 2.9 / 0.045).abs() < 1e-9,
            "{costs:?}"
        );
        // hard spheres: 500 × 2 × 0.16 at k/Pe = 10⁵ whatever the Pe; k = 10⁷ fixed at
        // Pe 10⁴ (k/Pe = 10³) is still priced at 0.16, at Pe 10 (10⁶) at 10 × 0.16
        let hs = |model: &str, pe: f64| {
            let c = campaign(&format!(
                "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [500]\n[base]\n\
                 run.strain = 2.0\nflow.pe = {pe:?}\nmodel.law = \"hard_sphere\"\n{model}"
            ));
            estimated_cost(&c.runs()[0])
        };
        for pe in [100.0, 10000.0] {
            let cost = hs("model.hs_spring_k_per_pe = 1e5\n", pe);
            assert!((cost - 160.0).abs() < 1e-9, "{cost}");
        }
        assert!((hs("model.hs_spring_k = 1e7\n", 10000.0) - 160.0).abs() < 1e-9);
        assert!((hs("model.hs_spring_k = 1e7\n", 10.0) - 1600.0).abs() < 1e-9);
        // the factor chosen at N = 2000, Pe 3000: 2000 × 2 × 0.50 × 4^0.64 over
        // 3.0 · 4^−0.44 (factor_speedup), against 2000 × 2 × 0.50 × 4^0.64 with "auto"
        let text = "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [2000]\n[base]\n\
                    run.strain = 2.0\nflow.pe = 3000.0\n";
        let auto = estimated_cost(&campaign(text).runs()[0]);
        assert!((auto - 2000.0 * 4f64.powf(0.64)).abs() < 1e-9, "{auto}");
        let c = campaign(&format!("{text}run.preconditioner = \"factor\"\n"));
        let factor = estimated_cost(&c.runs()[0]);
        let expected = 2000.0 * 4f64.powf(0.64) / (3.0 * 4f64.powf(-0.44));
        assert!((factor - expected).abs() < 1e-9, "{factor}");
        // stress control: priced at Pe 1000, times the stress-control factor
        let c = campaign(
            "name = \"t\"\nreplicas = 1\nseed = 1\n[grid]\nn = [500]\n[base]\nrun.strain = 2.0\n\
             flow.shear_stress = 5000.0\nrun.preconditioner = \"block_jacobi\"\n",
        );
        let stress = estimated_cost(&c.runs()[0]);
        assert!(
            (stress - cost * cost_model().stress_control_factor).abs() < 1e-9,
            "{stress}"
        );
    }

    /// Log-log interpolation: exact at the table's points, the geometric mean of the costs at
    /// the geometric mean of two neighbouring Pe, the end values outside.
    #[test]
    fn cost_per_particle_strain_interpolates_the_measured_table() {
        for &(pe, cost) in &cost_model().coated_by_pe {
            assert!((core_seconds_per_particle_strain(pe) / cost - 1.0).abs() < 1e-12);
        }
        let mid = core_seconds_per_particle_strain((3000.0f64 * 10000.0).sqrt());
        assert!((mid - (0.50f64 * 2.9).sqrt()).abs() < 1e-12, "{mid}");
        assert_eq!(core_seconds_per_particle_strain(1.0), 1.36);
        assert_eq!(core_seconds_per_particle_strain(3e4), 2.9);
        assert_eq!(core_seconds_per_particle_strain(f64::NAN), 1.36);
        // the factor's speed-up between its points: Pe 2000 from 1.31 (1000) and 3.0 (3000)
        let t = 2f64.ln() / 3f64.ln();
        let mid = log_log_interpolate(&cost_model().factor_speedup_by_pe, 2000.0);
        assert!((mid - (1.31f64.ln() + t * (3.0f64 / 1.31).ln()).exp()).abs() < 1e-12);
        assert_eq!(
            log_log_interpolate(&cost_model().factor_speedup_by_pe, 1e5),
            3.8
        );
    }

    /// The factor's speed-up is the N = 500 table up to N = 500 and falls as N^−0.44 above:
    /// at N = 2000 and Pe 3000, 3.0 · 4^−0.44 = 1.6301 (the measured 1.63).
    #[test]
    fn factor_speedup_falls_with_size_above_500() {
        // (the table's own points come back to rounding: exp(ln 3.0))
        assert!((factor_speedup(3000.0, 50) - 3.0).abs() < 1e-12);
        assert!((factor_speedup(3000.0, 500) - 3.0).abs() < 1e-12);
        let at_2000 = factor_speedup(3000.0, 2000);
        assert!(
            (at_2000 - 3.0 * 4f64.powf(-0.44)).abs() < 1e-12,
            "{at_2000}"
        );
        assert!((at_2000 - 1.6301).abs() < 1e-4, "{at_2000}");
        assert!((factor_speedup(1000.0, 2000) - 0.7118).abs() < 1e-4);
    }
}
