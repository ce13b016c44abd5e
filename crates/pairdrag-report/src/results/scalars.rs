//! The flat `key → Estimate` scalars of a run or grid point, and their aggregation.

use std::collections::BTreeMap;
use std::path::Path;

use pairdrag_analysis::clusters::GyrationScaling;
use pairdrag_analysis::partial::{
    batch_means, ratio_of_means, BondSubset, HalfResult, PartialStress, Split,
};
use pairdrag_core::units::RELATIVE_VISCOSITY_FACTOR;

use super::types::{mean_err, Estimate, Results};
use crate::run::RunAccumulator;
use crate::{AnalyzeError, AnalyzeOptions};

fn put(map: &mut BTreeMap<String, Estimate>, key: impl Into<String>, e: Estimate) {
    map.insert(key.into(), e);
}

fn series(map: &mut BTreeMap<String, Estimate>, key: &str, values: &[f64], blocks: usize) {
    if let Ok(m) = batch_means(values, blocks) {
        put(map, key, m.into());
    }
}

pub fn subset_key(subset: &BondSubset, split: &Split) -> String {
    let s = match subset {
        BondSubset::Contact => "contact",
        BondSubset::ForceAbove(_) => "high_force",
        BondSubset::All => "all",
    };
    let p = match split {
        Split::LubricationClass => "lub_class",
        Split::NetForceSign => "net_sign",
    };
    format!("table1.{s}.{p}")
}

fn half(map: &mut BTreeMap<String, Estimate>, prefix: &str, h: &HalfResult) {
    put(map, format!("{prefix}.visco"), h.sigma_xy_over_pe.into());
    put(map, format!("{prefix}.n1_over_pe"), h.n1_over_pe.into());
    put(map, format!("{prefix}.n2_over_pe"), h.n2_over_pe.into());
    let exact = |v| Estimate { mean: v, err: None };
    put(
        map,
        format!("{prefix}.bonds_per_sample"),
        exact(h.mean_bonds),
    );
    if let Some(f) = h.fraction_of_all_bonds {
        put(map, format!("{prefix}.fraction_of_bonds"), exact(f));
    }
    if let Some(f) = &h.fabric {
        put(map, format!("{prefix}.fabric_x"), exact(f.axis[0]));
        put(map, format!("{prefix}.fabric_y"), exact(f.axis[1]));
        put(
            map,
            format!("{prefix}.fabric_angle_deg"),
            exact(f.angle_deg),
        );
    }
}

/// summary.json's whole-run means (and `<key>_err` errors) of a run folder; none without one.
pub fn summary_scalars(folder: &Path) -> BTreeMap<String, Estimate> {
    let mut map = BTreeMap::new();
    let summary_path = folder.join("summary.json");
    if let Ok(summary) = pairdrag_io::read_json::<serde_json::Value>(&summary_path) {
        for key in [
            "viscosity",
            "relative_viscosity",
            "n1_over_pe",
            "n2_over_pe",
            "brownian_viscosity",
            "cg_iterations_per_solve",
            "steps_per_strain",
            "wall_seconds_per_strain",
        ] {
            if let Some(mean) = summary.get(key).and_then(|v| v.as_f64()) {
                let err = summary.get(format!("{key}_err")).and_then(|v| v.as_f64());
                put(&mut map, key, Estimate { mean, err });
            }
        }
    }
    map
}

/// Scalars of one run: summary.json's means, production-window series with batch-means errors,
/// Table 1 and the stress split by part.
pub fn run_scalars(
    acc: &RunAccumulator,
    opts: &AnalyzeOptions,
) -> Result<BTreeMap<String, Estimate>, AnalyzeError> {
    let folder = &acc.meta.folder;
    let mut map = summary_scalars(folder);
    let b = opts.blocks;
    series(&mut map, "contact_fraction", &acc.contact_fraction, b);
    series(
        &mut map,
        "contact_coordination",
        &acc.contact_coordination,
        b,
    );
    series(
        &mut map,
        "voronoi.contact_fraction",
        &acc.voronoi_contact_fraction,
        b,
    );
    series(
        &mut map,
        "voronoi.contact_coordination",
        &acc.voronoi_contact_coordination,
        b,
    );
    series(
        &mut map,
        "voronoi.coordination",
        &acc.voronoi_coordination,
        b,
    );
    series(
        &mut map,
        "voronoi.pairs_with_pair_term",
        &acc.voronoi_pairs_with_pair_term,
        b,
    );
    series(
        &mut map,
        "voronoi.pair_terms_that_are_voronoi",
        &acc.pair_terms_that_are_voronoi,
        b,
    );
    series(&mut map, "percolating_fraction", &acc.percolates, b);
    series(
        &mut map,
        "percolation_dimension",
        &acc.percolation_dimension,
        b,
    );
    series(
        &mut map,
        "largest_contact_cluster_fraction",
        &acc.largest_contact_cluster,
        b,
    );
    series(&mut map, "string_order", &acc.string_order, b);
    series(
        &mut map,
        "criterion.contact_gap_median",
        &acc.contact_gap_median,
        b,
    );
    series(&mut map, "criterion.gamma_tau_c", &acc.gamma_tau_c, b);
    for g in &acc.graphs {
        let key = format!("clusters.{}.wrapping_fraction", g.graph.name());
        series(&mut map, &key, &g.wrapping_fraction, b);
    }

    partial_scalars(&mut map, &acc.partial, &acc.meta, b)?;
    stress_part_scalars(&mut map, acc, b)?;
    Ok(map)
}

/// Table 1's scalars of the partial-stress accumulators (docs/model.md §7.4): each subset's
/// compression / extension / total σxy/Pe, N₁/Pe, N₂/Pe, bond counts and fabric, and the
/// extension share of N₁.
pub fn partial_scalars(
    map: &mut BTreeMap<String, Estimate>,
    partial: &[PartialStress],
    meta: &crate::run::RunMeta,
    blocks: usize,
) -> Result<(), AnalyzeError> {
    let volume = meta.volume();
    for p in partial {
        let r = p
            .finish(volume, meta.pe, blocks)
            .map_err(|e| AnalyzeError::analysis(e.to_string()).in_run(&meta.folder))?;
        let key = subset_key(&r.subset, &r.split);
        half(map, &format!("{key}.compression"), &r.compression);
        half(map, &format!("{key}.extension"), &r.extension);
        half(map, &format!("{key}.total"), &r.total);
        if let Some(s) = r.extension_n1_share {
            put(
                map,
                format!("{key}.extension_n1_share"),
                Estimate { mean: s, err: None },
            );
        }
    }
    Ok(())
}

/// σxy/Pe and N1/Pe of each stress part over the production window (docs/model.md §7.3), with
/// Pe = the run's [`crate::run::RunMeta::pe`]. For a stress-controlled run these, and the
/// flow-curve scalars, are time averages over the production window: `viscosity` =
/// ⟨σxy⟩_t/⟨γ̇⟩_t, `relative_viscosity` = 1 + (3π/4)·that, `n1_over_pe`, `n2_over_pe`,
/// `brownian_viscosity` likewise, and `shear_rate` = Δγ/Δt (batch-means errors; the delta
/// method for the ratios).
fn stress_part_scalars(
    map: &mut BTreeMap<String, Estimate>,
    acc: &RunAccumulator,
    blocks: usize,
) -> Result<(), AnalyzeError> {
    let path = acc.meta.folder.join(pairdrag_io::STRESS_FILE);
    if !path.exists() {
        return Ok(());
    }
    let rows =
        pairdrag_io::read_stress(&path).map_err(|e| AnalyzeError::input(&path, e.to_string()))?;
    let warmup = acc.meta.config.run.warmup_strain;
    let pe = acc.meta.pe;
    let rows: Vec<_> = rows.into_iter().filter(|r| r.strain >= warmup).collect();
    type Part = fn(&pairdrag_io::StressRow) -> pairdrag_core::StressTensor;
    let parts: [(&str, Part); 4] = [
        ("coat_lubrication", |r| r.parts.coat_lubrication),
        ("outer_lubrication", |r| r.parts.outer_lubrication),
        ("spring", |r| r.parts.spring),
        ("brownian", |r| r.parts.brownian),
    ];
    if acc.meta.shear_stress.is_none() {
        for (name, part) in parts {
            let xy: Vec<f64> = rows.iter().map(|r| part(r).xy / pe).collect();
            let n1: Vec<f64> = rows.iter().map(|r| part(r).n1() / pe).collect();
            series(map, &format!("stress_parts.{name}.visco"), &xy, blocks);
            series(map, &format!("stress_parts.{name}.n1_over_pe"), &n1, blocks);
        }
        return Ok(());
    }
    // Stress control: samples are spaced in strain while the rate fluctuates, so averages
    // are over time. Sample i ≥ 1 stands for the interval (t_{i−1}, t_i] of duration Δt_i and
    // strain Δγ_i; ⟨x⟩_t/⟨γ̇⟩_t = Σ x_i Δt_i / Σ Δγ_i (as summary.json,
    // `pairdrag_core::summary::per_strain_time_average`). A plain mean over samples would
    // weight fast-flowing stretches by their strain instead of their duration.
    let dt: Vec<f64> = rows.windows(2).map(|w| w[1].time - w[0].time).collect();
    let dg: Vec<f64> = rows.windows(2).map(|w| w[1].strain - w[0].strain).collect();
    let later = rows.get(1..).unwrap_or(&[]);
    let per_strain = |of: &dyn Fn(&pairdrag_io::StressRow) -> f64| {
        let x: Vec<f64> = later.iter().zip(&dt).map(|(r, t)| of(r) * t).collect();
        ratio_of_means(&x, &dg, blocks).ok()
    };
    if let Ok(m) = ratio_of_means(&dg, &dt, blocks) {
        put(map, "shear_rate", m.into());
    }
    for (name, part) in parts {
        if let Some(m) = per_strain(&|r| part(r).xy) {
            put(map, format!("stress_parts.{name}.visco"), m.into());
        }
        if let Some(m) = per_strain(&|r| part(r).n1()) {
            put(map, format!("stress_parts.{name}.n1_over_pe"), m.into());
        }
    }
    type Of = fn(&pairdrag_io::StressRow) -> f64;
    let ratios: [(&str, Of); 4] = [
        ("viscosity", |r| r.total.xy),
        ("n1_over_pe", |r| r.total.n1()),
        ("n2_over_pe", |r| r.total.n2()),
        ("brownian_viscosity", |r| r.parts.brownian.xy),
    ];
    // summary.json's values are replaced by these (the same definition, recomputed from the
    // file so that every scalar of the analysis has one source)
    for key in ratios.iter().map(|r| r.0).chain(["relative_viscosity"]) {
        map.remove(key);
    }
    for (key, of) in ratios {
        if let Some(m) = per_strain(&of) {
            if key == "viscosity" {
                let relative = Estimate {
                    mean: 1.0 + RELATIVE_VISCOSITY_FACTOR * m.mean,
                    err: m.err.map(|e| RELATIVE_VISCOSITY_FACTOR * e),
                };
                put(map, "relative_viscosity", relative);
            }
            put(map, key, m.into());
        }
    }
    Ok(())
}

/// Mean over replicas with the standard error of that mean (spread / √R) when R ≥ 2; a single
/// replica keeps its own (batch-means) error.
pub fn aggregate(runs: &[&BTreeMap<String, Estimate>]) -> BTreeMap<String, Estimate> {
    let mut keys: Vec<&String> = runs.iter().flat_map(|m| m.keys()).collect();
    keys.sort();
    keys.dedup();
    let mut out = BTreeMap::new();
    for key in keys {
        let values: Vec<Estimate> = runs.iter().filter_map(|m| m.get(key)).copied().collect();
        let e = if values.len() == 1 {
            values[0]
        } else {
            let means: Vec<f64> = values.iter().map(|v| v.mean).collect();
            mean_err(&means).expect("non-empty")
        };
        out.insert(key.clone(), e);
    }
    out
}

/// Scalars taken from the histogram-based results (fits, peaks, exponents), so they are
/// averaged over replicas like the others.
pub fn fit_scalars(map: &mut BTreeMap<String, Estimate>, r: &Results) {
    fit_scalars_prefixed(map, r, "");
}

/// The same scalars from a grid point's pooled (merged) histograms, under `pooled.`.
pub fn fit_scalars_pooled(r: &mut Results) {
    let mut map = std::mem::take(&mut r.scalars);
    fit_scalars_prefixed(&mut map, r, "pooled.");
    r.scalars = map;
}

fn fit_scalars_prefixed(map: &mut BTreeMap<String, Estimate>, r: &Results, prefix: &str) {
    let with = |mean: f64, err: f64| Estimate {
        mean,
        err: err.is_finite().then_some(err),
    };
    let exact = |mean: f64| Estimate { mean, err: None };
    for (set, forces) in [("force", &r.forces), ("voronoi_force", &r.voronoi_forces)] {
        for c in &forces.classes {
            let k = format!("{prefix}{set}.{}", c.class);
            if let Some(f) = &c.two_exponentials {
                put(map, format!("{k}.weight1"), with(f.weight1, f.weight1_err));
                put(map, format!("{k}.f1"), with(f.f1, f.f1_err));
                put(map, format!("{k}.f2"), with(f.f2, f.f2_err));
                put(map, format!("{k}.delta_aic"), exact(f.delta_aic));
            }
            if let Some(t) = &c.tail {
                put(map, format!("{k}.tail_scale"), with(t.scale, t.scale_err));
            }
            if let Some(t) = &c.contact_only {
                put(
                    map,
                    format!("{k}.contact_scale"),
                    with(t.scale, t.scale_err),
                );
            }
            if let Some(s) = c.contact_share_of_high_component {
                put(
                    map,
                    format!("{k}.contact_share_of_high_component"),
                    exact(s),
                );
            }
            if let Some(s) = c.high_component_responsibility_contact {
                put(map, format!("{k}.high_responsibility_contact"), exact(s));
            }
            if let Some(s) = c.high_component_responsibility_other {
                put(map, format!("{k}.high_responsibility_other"), exact(s));
            }
        }
    }
    let phi = &r.local_phi;
    for (key, v) in [
        ("local_phi.mean", phi.mean),
        ("local_phi.harmonic_mean", phi.harmonic_mean),
        ("local_phi.volume_fraction", phi.volume_fraction),
        ("local_phi.peak", phi.peak),
        ("local_phi.high_force_mean", phi.high_force_mean),
        ("local_phi.high_force_peak", phi.high_force_peak),
    ] {
        if let Some(v) = v {
            put(map, format!("{prefix}{key}"), exact(v));
        }
    }
    for (key, p) in [
        ("sq.peak", &r.structure.peak),
        ("sq.high_force_peak", &r.structure.high_force_peak),
    ] {
        if let Some(p) = p {
            put(map, format!("{prefix}{key}.s"), exact(p.s));
            put(map, format!("{prefix}{key}.qx"), exact(p.qx));
            put(map, format!("{prefix}{key}.qy"), exact(p.qy));
        }
    }
    let graphs: Vec<(String, &GyrationScaling)> = r
        .gyration
        .iter()
        .map(|g| (format!("gyration.{}", g.name), &g.scaling))
        .collect();
    for (key, g) in graphs {
        for (i, fit) in g.fits.iter().enumerate() {
            if let Some(f) = fit {
                put(
                    map,
                    format!("{prefix}{key}.nu{}", i + 1),
                    with(f.exponent, f.exponent_err),
                );
            }
        }
    }
    for (name, d) in ["contact", "force"].iter().zip(&r.deformation) {
        let k = format!("{prefix}deformation.{name}");
        if let Some(e) = d.affine_ratio_large {
            put(map, format!("{k}.affine_ratio_large"), e);
        }
        if let Some(e) = d.affine_ratio {
            put(map, format!("{k}.affine_ratio"), e);
        }
        if let Some(e) = d.rotation_ratio {
            put(map, format!("{k}.rotation_ratio"), e);
        }
        if let Some(v) = d.min_affine_ratio_large {
            put(map, format!("{k}.min_affine_ratio_large"), exact(v));
        }
    }
    if let Some(c) = r
        .stress_history
        .as_ref()
        .and_then(|h| h.extreme_correlation_strain)
    {
        put(
            map,
            format!("{prefix}stress_history.extreme_correlation_strain"),
            exact(c),
        );
    }
    if let Some(c) = r.stress_history.as_ref().and_then(|h| h.correlation_strain) {
        put(
            map,
            format!("{prefix}stress_history.correlation_strain"),
            exact(c),
        );
    }
}
