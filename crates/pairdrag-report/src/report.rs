//! `report.md`: the analysis as tables, with Table 1 beside the paper's values.

use std::fmt::Write;

use crate::figures::Figure;
use crate::labels::{num, pe_label};
use crate::results::Estimate;
use crate::{Analysis, PointEntry};
use pairdrag_io::format_f64;

/// The paper's Table 1 (docs/model.md §9.2 item 6): (Pe, class, N1/Pe, visco, x, y).
pub const PAPER_TABLE1: [(f64, &str, f64, f64, f64, f64); 8] = [
    (100.0, "compression", 0.7, 0.4, -0.43, 0.90),
    (100.0, "extension", -0.2, 0.06, 0.27, 0.95),
    (500.0, "compression", -4.0, 19.0, -0.75, 0.65),
    (500.0, "extension", -6.0, 9.0, 0.58, 0.81),
    (1000.0, "compression", -5.0, 34.0, -0.74, 0.66),
    (1000.0, "extension", -12.0, 19.0, 0.62, 0.78),
    (3000.0, "compression", -11.0, 55.0, -0.74, 0.68),
    (3000.0, "extension", -22.0, 37.0, 0.67, 0.74),
];

/// Table 1's subset rule (docs/model.md §7.4): bonds with |f_lub| above the threshold in the
/// ordered regime (Pe < 300 here), the contact network above it.
pub fn table1_subset(pe: f64) -> &'static str {
    if pe < 300.0 {
        "high_force"
    } else {
        "contact"
    }
}

fn est(e: Option<&Estimate>) -> String {
    match e {
        None => "–".into(),
        Some(e) => match e.err {
            Some(err) if err.is_finite() => format!("{} ± {}", num(e.mean), num(err)),
            _ => num(e.mean),
        },
    }
}

fn get<'a>(p: &'a PointEntry, key: &str) -> Option<&'a Estimate> {
    p.results.scalars.get(key)
}

fn sorted_points(a: &Analysis) -> Vec<&PointEntry> {
    let mut v: Vec<&PointEntry> = a.points.iter().collect();
    v.sort_by(|x, y| {
        x.phi
            .total_cmp(&y.phi)
            .then(x.n.cmp(&y.n))
            .then(x.pe.total_cmp(&y.pe))
    });
    v
}

/// The whole `report.md` text, section by section.
pub fn render(a: &Analysis, figures: &[Figure]) -> String {
    let mut s = String::new();
    let points = sorted_points(a);
    write_header(&mut s, a);
    write_flow_curve(&mut s, &points);
    write_voronoi_bonds(&mut s, &points);
    write_table1(&mut s, a, &points);
    write_table1_shares(&mut s, &points);
    write_force_distributions(&mut s, a, &points);
    write_gyration(&mut s, a, &points);
    write_deformation(&mut s, a, &points);
    write_structure(&mut s, a, &points);
    write_figures(&mut s, figures);
    s
}

/// The title and the paragraphs before the tables: the source, digests, stress control,
/// shear modes, skipped and failed runs.
fn write_header(s: &mut String, a: &Analysis) {
    let _ = writeln!(
        s,
        "# pairdrag analysis{}\n",
        a.campaign
            .as_ref()
            .map(|c| format!(": campaign `{c}`"))
            .unwrap_or_default()
    );
    let _ = writeln!(
        s,
        "Source `{}`: {} runs in {} grid points, {} bond rows analysed in {:.1} s ({:.2e} rows/s). \
         Values are means over the production window (strain ≥ warm-up); ± is the standard error \
         over replicas (batch means within the run when there is one replica). Units: kT, d, \
         τ_a = 6πηa³/kT; σ/Pe in kT/d³ (docs/model.md §1). Definitions and choices: docs/model.md \
         §7.4 and §8.\n",
        a.source.display(),
        a.runs.len(),
        a.points.len(),
        a.bond_rows,
        a.wall_seconds,
        a.bond_rows_per_second
    );
    let digested: Vec<&str> = a
        .runs
        .iter()
        .filter(|r| r.from_digest)
        .map(|r| r.id.as_str())
        .collect();
    if !digested.is_empty() {
        let _ = writeln!(
            s,
            "{} of the {} runs were merged from their digests (`digest.json.gz`: the run's \
             accumulators and scalars as written when its Parquet files were analysed; \
             docs/outputs.md, \"Digests and legs\"), so their bond rows were counted then; the rate \
             counts the rows read here.\n",
            digested.len(),
            a.runs.len()
        );
    }
    if a.points.iter().any(|p| p.shear_stress.is_some()) {
        let _ = writeln!(
            s,
            "Stress-controlled points (σxy imposed, in kT/d³): Pe is the time-averaged realised \
             shear rate Δγ/Δt over the production window, and every σ/Pe is a ratio of time \
             averages ⟨σ⟩_t/⟨γ̇⟩_t.\n"
        );
    }
    if a.points.iter().any(|p| p.shear_modes) {
        let _ = writeln!(
            s,
            "Points with shear modes: the bonds' σxy and N₁ include the tangential lubrication \
             force, but the bond table stores normal forces only, so N₂ of the bond subsets and \
             the per-particle stresses count the normal forces alone.\n"
        );
    }
    if !a.skipped.is_empty() {
        let _ = writeln!(
            s,
            "Skipped (unfinished) runs: {}.\n",
            a.skipped
                .iter()
                .map(|k| format!("`{}`", k.id))
                .collect::<Vec<_>>()
                .join(", ")
        );
    }

    for f in &a.failed {
        let _ = writeln!(s, "**Analysis failed** for `{}`: {}\n", f.id, f.reason);
    }
}

/// "Flow curve and contact network": σ/Pe, η_r, normal stress differences and Z_c per point.
fn write_flow_curve(s: &mut String, points: &[&PointEntry]) {
    let _ = writeln!(s, "## Flow curve and contact network\n");
    let _ = writeln!(s, "| φ | N | Pe | reps | σxy/Pe | η_r | N1/Pe | N2/Pe | coat-lub σxy/Pe | Z_c | contact fraction | percolating | ψ strings |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in points {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            format_f64(p.phi),
            p.n,
            pe_label(p),
            p.replicas,
            est(get(p, "viscosity")),
            est(get(p, "relative_viscosity")),
            est(get(p, "n1_over_pe")),
            est(get(p, "n2_over_pe")),
            est(get(p, "stress_parts.coat_lubrication.visco")),
            est(get(p, "contact_coordination")),
            est(get(p, "contact_fraction")),
            est(get(p, "percolating_fraction")),
            est(get(p, "string_order")),
        );
    }
}

/// Z_c and the neighbour counts over Voronoi-neighbour bonds only.
fn write_voronoi_bonds(s: &mut String, points: &[&PointEntry]) {
    let _ = writeln!(
        s,
        "\nZ_c = 2 N_contact/N and the contact fraction use every pair inside the drag cutoff \
         (every sample). Over Voronoi-neighbour bonds only (frames):\n"
    );
    let _ = writeln!(s, "| φ | N | Pe | Z_c (Voronoi bonds) | contact fraction (Voronoi bonds) | Voronoi neighbours per particle | pair terms that are Voronoi pairs | Voronoi pairs with a pair term | percolation dimension |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for p in points {
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            format_f64(p.phi),
            p.n,
            pe_label(p),
            est(get(p, "voronoi.contact_coordination")),
            est(get(p, "voronoi.contact_fraction")),
            est(get(p, "voronoi.coordination")),
            est(get(p, "voronoi.pair_terms_that_are_voronoi")),
            est(get(p, "voronoi.pairs_with_pair_term")),
            est(get(p, "percolation_dimension")),
        );
    }
}

/// "Table 1": partial stress and fabric of the bond subsets beside the paper's values.
fn write_table1(s: &mut String, a: &Analysis, points: &[&PointEntry]) {
    let _ = writeln!(
        s,
        "\n## Table 1: partial stress and fabric of bond subsets\n"
    );
    let _ = writeln!(
        s,
        "Subset: the contact network (h < 2δ) for Pe ≥ 300, bonds with |f_lub| > {} kT/d below; \
         split by the lubrication class (approaching = compression). Paper values from \
         docs/model.md §9.2; x, y are the principal fabric axis (sign y > 0) of the 3D fabric, \
         |(x, y)| < 1 when it leaves the flow–gradient plane. \"visco\" is σxy/Pe in kT/d³ \
         (docs/model.md §1); the kT/a³ column (÷ 8) is the other convention of docs/model.md §1.3.\n",
        num(a.options.high_force)
    );
    let _ = writeln!(s, "| φ | N | Pe | subset | class | N1/Pe | paper | visco | visco in kT/a³ | paper | x | paper | y | paper | \\|(x, y)\\| | bonds/sample |");
    let _ = writeln!(s, "|{}", "---|".repeat(16));
    for p in points {
        let subset = table1_subset(p.pe);
        for class in ["compression", "extension"] {
            let k = format!("table1.{subset}.lub_class.{class}");
            let paper = PAPER_TABLE1
                .iter()
                .find(|r| (r.0 - p.pe).abs() < 1e-9 && r.1 == class);
            let pv = |v: Option<f64>| v.map(num).unwrap_or_else(|| "–".into());
            let visco_a3 = get(p, &format!("{k}.visco")).map(|e| Estimate {
                mean: e.mean / 8.0,
                err: e.err.map(|x| x / 8.0),
            });
            let xy = match (
                get(p, &format!("{k}.fabric_x")),
                get(p, &format!("{k}.fabric_y")),
            ) {
                (Some(x), Some(y)) => num(x.mean.hypot(y.mean)),
                _ => "–".into(),
            };
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                format_f64(p.phi),
                p.n,
                pe_label(p),
                subset,
                class,
                est(get(p, &format!("{k}.n1_over_pe"))),
                pv(paper.map(|r| r.2)),
                est(get(p, &format!("{k}.visco"))),
                est(visco_a3.as_ref()),
                pv(paper.map(|r| r.3)),
                est(get(p, &format!("{k}.fabric_x"))),
                pv(paper.map(|r| r.4)),
                est(get(p, &format!("{k}.fabric_y"))),
                pv(paper.map(|r| r.5)),
                xy,
                est(get(p, &format!("{k}.bonds_per_sample"))),
            );
        }
    }
}

/// The extension share of N1, and Table 1 under the net-sign split.
fn write_table1_shares(s: &mut String, points: &[&PointEntry]) {
    let _ = writeln!(s, "\nShare of the subset's N1 carried by extension bonds (paper: about 2/3), and the same table under the alternative split by the sign of the net normal force:\n");
    let _ = writeln!(s, "| φ | N | Pe | ext. share of N1 (lub. class) | ext. share (net sign) | comp. visco (net sign) | ext. visco (net sign) | comp. N1/Pe (net sign) | ext. N1/Pe (net sign) |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for p in points {
        let subset = table1_subset(p.pe);
        let lub = format!("table1.{subset}.lub_class");
        let net = format!("table1.{subset}.net_sign");
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            format_f64(p.phi),
            p.n,
            pe_label(p),
            est(get(p, &format!("{lub}.extension_n1_share"))),
            est(get(p, &format!("{net}.extension_n1_share"))),
            est(get(p, &format!("{net}.compression.visco"))),
            est(get(p, &format!("{net}.extension.visco"))),
            est(get(p, &format!("{net}.compression.n1_over_pe"))),
            est(get(p, &format!("{net}.extension.n1_over_pe"))),
        );
    }
}

/// "Force distributions": the two-exponential fits of |f_lub| per class.
fn write_force_distributions(s: &mut String, a: &Analysis, points: &[&PointEntry]) {
    let _ = writeln!(s, "\n## Force distributions\n");
    let _ = writeln!(
        s,
        "Binned maximum-likelihood fit of P(f) = w/f₁ e^(−f/f₁) + (1−w)/f₂ e^(−f/f₂) to |f_lub| of \
         all pair-term bonds, replicas pooled (± from the inverse Fisher information). ΔAIC > 10 \
         decisively prefers two exponentials to one. \"contact share\" = N_contact/((1−w)N) is 1 \
         when the f₂ population is exactly the coat contacts; r₂ is the mean posterior \
         probability of the f₂ component over contact and other bonds. Tail: single exponential \
         above the {} quantile.\n",
        a.options.tail_quantile
    );
    let _ = writeln!(s, "| φ | N | Pe | class | bonds | w | f₁ | f₂ | ΔAIC | tail scale | contact-only scale | contact share | r₂ contact | r₂ other |");
    let _ = writeln!(
        s,
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
    );
    for p in points {
        for c in &p.results.forces.classes {
            let k = format!("pooled.force.{}", c.class);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                format_f64(p.phi),
                p.n,
                pe_label(p),
                c.class,
                c.bonds,
                est(get(p, &format!("{k}.weight1"))),
                est(get(p, &format!("{k}.f1"))),
                est(get(p, &format!("{k}.f2"))),
                est(get(p, &format!("{k}.delta_aic"))),
                est(get(p, &format!("{k}.tail_scale"))),
                est(get(p, &format!("{k}.contact_scale"))),
                est(get(p, &format!("{k}.contact_share_of_high_component"))),
                est(get(p, &format!("{k}.high_responsibility_contact"))),
                est(get(p, &format!("{k}.high_responsibility_other"))),
            );
        }
    }
}

/// "Clusters, deformation, stress history": gyration exponents per cluster graph.
fn write_gyration(s: &mut String, a: &Analysis, points: &[&PointEntry]) {
    let _ = writeln!(s, "\n## Clusters, deformation, stress history\n");
    let _ = writeln!(
        s,
        "Gyration eigenvalues λ₁ ≥ λ₂ ≥ λ₃ of clusters that do not wrap the box, fitted as \
         λᵢ ∝ M^νᵢ over M-bins with M ≥ 4 (paper, high thresholds: ν₁ ≈ 1, ν₂,₃ ≈ 1/2), and the \
         fraction of particles in clusters that wrap the box. Graphs: coats in contact; gap \
         h < {} d; |f_lub| above the {} quantiles of the run's |f_lub|.\n",
        num(a.options.gap_threshold),
        a.options
            .cluster_quantiles
            .iter()
            .map(|q| q.to_string())
            .collect::<Vec<_>>()
            .join(" / ")
    );
    let _ = writeln!(
        s,
        "| φ | N | Pe | graph | ν₁ | ν₂ | ν₃ | clusters (M ≥ 2) | particles in wrapping clusters |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|");
    for p in points {
        for g in &p.results.gyration {
            let nu = |i: usize| est(get(p, &format!("pooled.gyration.{}.nu{i}", g.name)));
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                format_f64(p.phi),
                p.n,
                pe_label(p),
                g.name,
                nu(1),
                nu(2),
                nu(3),
                g.scaling.bins.iter().map(|b| b.clusters).sum::<u64>(),
                est(get(p, &format!("clusters.{}.wrapping_fraction", g.name))),
            );
        }
    }
}

/// Effective deformation of clusters, and the stress-history correlation strain.
fn write_deformation(s: &mut String, a: &Analysis, points: &[&PointEntry]) {
    let _ = writeln!(
        s,
        "\nEffective deformation (docs/model.md §8.5) of clusters with M ≥ 4 that do not wrap the box, \
         followed from one frame to the next when the frames are at most {} strain apart: \
         max|eig E_c|/(Δγ/2) (1 = affine, 0 = rigid; \"large\" = M ≥ 10) and the rotation \
         ½(A_xy − A_yx)/(Δγ/2) (1 = affine vorticity). Contact clusters and clusters of bonds \
         above the {} quantile. Correlation strain: where the autocorrelation of the most \
         compressive per-particle stress eigenvalue (last {} strain units) falls below 1/e, \
         for the tracked particles' own λ_min (mean over them) and for the system's extreme.\n",
        a.options.deformation_window_max, a.options.high_force_quantile, a.options.history_window
    );
    let _ = writeln!(s, "| φ | N | Pe | graph | clusters | mean window | affine ratio | large | min large | rotation ratio | correlation strain | extreme's |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in points {
        for (g, name) in ["contact", "force"].iter().enumerate() {
            let d = &p.results.deformation[g];
            let k = format!("pooled.deformation.{name}");
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
                format_f64(p.phi),
                p.n,
                pe_label(p),
                name,
                d.clusters,
                d.mean_window.map(num).unwrap_or_else(|| "–".into()),
                est(get(p, &format!("{k}.affine_ratio"))),
                est(get(p, &format!("{k}.affine_ratio_large"))),
                est(get(p, &format!("{k}.min_affine_ratio_large"))),
                est(get(p, &format!("{k}.rotation_ratio"))),
                est(get(p, "pooled.stress_history.correlation_strain")),
                est(get(p, "pooled.stress_history.extreme_correlation_strain")),
            );
        }
    }
}

/// "Structure and local volume fraction": S(q) peaks, ψ and local φ.
fn write_structure(s: &mut String, a: &Analysis, points: &[&PointEntry]) {
    let _ = writeln!(s, "\n## Structure and local volume fraction\n");
    let _ = writeln!(
        s,
        "Largest frame-averaged S(q) with |q| ≤ 2π/d in the flow–gradient plane (all particles and \
         high-force particles: the {} of each frame's particles with the largest maximum bond |f_lub|); ψ = largest S(q)/N over gradient–vorticity \
         wavevectors with |q| ≤ {:.2}/d (1 for strings along x on a lattice, O(1/N) for a liquid). \
         Local φᵢ = (π/6)/Vᵢ from the Voronoi cells; peak = fullest 0.01 bin.{}\n",
        a.options.high_force_particle_fraction,
        a.options.q_ring,
        if a.points.iter().any(|p| p.results.local_phi.volume_fraction.is_some()) {
            " With unequal radii φᵢ = (4/3)π aᵢ³/Vᵢ over the radical (power) cells, and \
             Σ(4/3)π aᵢ³/ΣVᵢ (= the box φ when the cells tile the box) is `local_phi.volume_fraction`."
        } else {
            ""
        }
    );
    let _ = writeln!(s, "| φ | N | Pe | frames | S peak | at (q_x, q_y) | S_P peak | at (q_x, q_y) | ψ | φ_local mean | peak | high-force peak | high-force particles |");
    let _ = writeln!(s, "|---|---|---|---|---|---|---|---|---|---|---|---|---|");
    for p in points {
        let at = |pk: &Option<pairdrag_analysis::structure::SqPoint>| {
            pk.map(|q| format!("({:.2}, {:.2})", q.qx, q.qy))
                .unwrap_or_else(|| "–".into())
        };
        let st = &p.results.structure;
        let lp = &p.results.local_phi;
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            format_f64(p.phi),
            p.n,
            pe_label(p),
            st.frames,
            st.peak.map(|q| num(q.s)).unwrap_or_else(|| "–".into()),
            at(&st.peak),
            st.high_force_peak
                .map(|q| num(q.s))
                .unwrap_or_else(|| "–".into()),
            at(&st.high_force_peak),
            est(get(p, "string_order")),
            lp.mean.map(num).unwrap_or_else(|| "–".into()),
            lp.peak.map(num).unwrap_or_else(|| "–".into()),
            lp.high_force_peak.map(num).unwrap_or_else(|| "–".into()),
            lp.high_force_particles,
        );
    }
}

/// "Figures": each figure with its caption.
fn write_figures(s: &mut String, figures: &[Figure]) {
    let _ = writeln!(s, "\n## Figures\n");
    for fig in figures {
        let _ = writeln!(
            s,
            "![{}](figures/{})\n\n{}\n",
            fig.file, fig.file, fig.caption
        );
    }
}
