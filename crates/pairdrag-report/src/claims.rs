//! The paper's claims (physics.md §9.2, items 1–12) side by side with ours: the paper's value,
//! ours with its standard error, and a verdict by a criterion fixed here, in code, before the
//! production numbers were seen (ARCHITECTURE.md "Claims"). The reasons for a disagreement are
//! a scientist's reading of the numbers, so they come from a notes file (`--notes`), keyed by
//! the claim id; a disagreement without a note says so.
//!
//! Inputs are analysis.json documents as JSON values: the main campaign (the paper's grid,
//! `campaigns/melrose2000.toml`) and, by campaign name, `size-convergence`, `dt-check`,
//! `hard-sphere-control` and `shear-modes` (`--with DIR`).
//!
//! A point is picked by its Pe (and N or a grid key where it matters); every estimate is the
//! point's replica mean ± standard error. "Combined σ" of a difference is √(σ₁² + σ₂²).

use std::collections::BTreeMap;
use std::fmt::Write;

use serde::Serialize;
use serde_json::Value;

use crate::report::{table1_subset, PAPER_TABLE1};

#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub enum Verdict {
    Agree,
    Disagree,
    /// The points it needs are not (yet) in the analyses.
    NotMeasured,
}

#[derive(Clone, Debug, Serialize)]
pub struct Claim {
    /// Stable id: the §9.2 item and a letter (`5b`).
    pub id: &'static str,
    pub claim: &'static str,
    pub paper: String,
    pub ours: String,
    /// The test applied, in words.
    pub criterion: &'static str,
    pub verdict: Verdict,
}

/// An estimate read from analysis.json.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Est {
    pub mean: f64,
    pub err: f64,
}

impl Est {
    fn text(&self) -> String {
        if self.err > 0.0 && self.err.is_finite() {
            format!("{} ± {}", num(self.mean), num(self.err))
        } else {
            num(self.mean)
        }
    }
}

fn num(x: f64) -> String {
    if x == 0.0 || !x.is_finite() {
        return format!("{x}");
    }
    let a = x.abs();
    if !(1e-3..1e5).contains(&a) {
        format!("{x:.2e}")
    } else if a >= 100.0 {
        format!("{x:.0}")
    } else if a >= 10.0 {
        format!("{x:.1}")
    } else if a >= 1.0 {
        format!("{x:.2}")
    } else {
        format!("{x:.3}")
    }
}

/// One grid point of an analysis: its Pe, N, grid keys and scalars.
pub struct Point<'a> {
    pub pe: f64,
    pub n: u64,
    pub grid: BTreeMap<String, String>,
    scalars: &'a Value,
    results: &'a Value,
}

impl Point<'_> {
    pub fn get(&self, key: &str) -> Option<Est> {
        let v = self.scalars.get(key)?;
        let mean = v.get("mean")?.as_f64()?;
        let err = v.get("err").and_then(Value::as_f64).unwrap_or(0.0);
        mean.is_finite().then_some(Est { mean, err })
    }
}

/// The points of an analysis.json value, sorted by (N, Pe).
pub fn points(analysis: &Value) -> Vec<Point<'_>> {
    let mut v: Vec<Point> = analysis
        .get("points")
        .and_then(Value::as_array)
        .into_iter()
        .flatten()
        .filter_map(|p| {
            let grid = p
                .get("grid_point")?
                .as_array()?
                .iter()
                .filter_map(|kv| {
                    let kv = kv.as_array()?;
                    Some((
                        kv.first()?.as_str()?.to_string(),
                        kv.get(1)?.as_str()?.to_string(),
                    ))
                })
                .collect();
            Some(Point {
                pe: p.get("pe")?.as_f64()?,
                n: p.get("n")?.as_u64()?,
                grid,
                scalars: p.get("results")?.get("scalars")?,
                results: p.get("results")?,
            })
        })
        .collect();
    v.sort_by(|a, b| a.n.cmp(&b.n).then(a.pe.total_cmp(&b.pe)));
    v
}

fn campaign_name(a: &Value) -> Option<&str> {
    a.get("campaign").and_then(Value::as_str)
}

/// The point at Pe (relative 1e-9) among `pts`; with several N, the largest.
fn at<'a, 'b>(pts: &'b [Point<'a>], pe: f64) -> Option<&'b Point<'a>> {
    pts.iter()
        .filter(|p| (p.pe - pe).abs() <= 1e-9 * pe)
        .max_by_key(|p| p.n)
}

fn values(pts: &[Point], pes: &[f64], key: &str) -> Option<Vec<Est>> {
    pes.iter().map(|&pe| at(pts, pe)?.get(key)).collect()
}

fn list(pes: &[f64], vals: &[Est]) -> String {
    pes.iter()
        .zip(vals)
        .map(|(pe, v)| format!("{}: {}", num(*pe), v.text()))
        .collect::<Vec<_>>()
        .join("; ")
}

fn combined(a: Est, b: Est) -> f64 {
    (a.err * a.err + b.err * b.err).sqrt()
}

struct Builder {
    claims: Vec<Claim>,
}

impl Builder {
    fn push(
        &mut self,
        id: &'static str,
        claim: &'static str,
        paper: impl Into<String>,
        criterion: &'static str,
        result: Option<(String, bool)>,
    ) {
        let (ours, verdict) = match result {
            Some((ours, true)) => (ours, Verdict::Agree),
            Some((ours, false)) => (ours, Verdict::Disagree),
            None => ("–".into(), Verdict::NotMeasured),
        };
        self.claims.push(Claim {
            id,
            claim,
            paper: paper.into(),
            ours,
            criterion,
            verdict,
        });
    }
}

const THICK: [f64; 3] = [500.0, 1000.0, 3000.0];

/// Evaluates every claim on the main analysis and the extra ones (matched by campaign name).
pub fn evaluate(main: &Value, extra: &[Value]) -> Vec<Claim> {
    let pts = points(main);
    let named = |name: &str| extra.iter().find(|a| campaign_name(a) == Some(name));
    let mut b = Builder { claims: Vec::new() };

    // 1. Flow curve
    let low = [50.0, 100.0, 200.0];
    b.push(
        "1a",
        "σxy/Pe roughly flat below Pe 200",
        "flat for Pe < 200",
        "largest/smallest σxy/Pe over Pe 50, 100, 200 ≤ 1.5",
        values(&pts, &low, "viscosity").map(|v| {
            let hi = v.iter().map(|e| e.mean).fold(f64::MIN, f64::max);
            let lo = v.iter().map(|e| e.mean).fold(f64::MAX, f64::min);
            (
                format!("{} (ratio {})", list(&low, &v), num(hi / lo)),
                lo > 0.0 && hi / lo <= 1.5,
            )
        }),
    );
    let grid: Vec<f64> = pts
        .iter()
        .filter(|p| pts.iter().filter(|q| q.pe == p.pe).map(|q| q.n).max() == Some(p.n))
        .map(|p| p.pe)
        .collect::<Vec<f64>>();
    let mut grid = grid;
    grid.sort_by(f64::total_cmp);
    grid.dedup();
    b.push(
        "1b",
        "order → disorder change between Pe 200 and 500",
        "strings along x below Pe 200, disordered from 500",
        "the string order ψ falls most between Pe 200 and 500 of all consecutive grid Pe, by > 3 combined σ",
        values(&pts, &grid, "string_order").and_then(|v| {
            let i200 = grid.iter().position(|&p| p == 200.0)?;
            let i500 = grid.iter().position(|&p| p == 500.0)?;
            (i500 == i200 + 1).then_some(())?;
            let drops: Vec<f64> = v.windows(2).map(|w| w[0].mean - w[1].mean).collect();
            let biggest = drops.iter().cloned().fold(f64::MIN, f64::max);
            let d = drops[i200];
            Some((
                list(&grid, &v),
                d == biggest && d > 3.0 * combined(v[i200], v[i500]),
            ))
        }),
    );
    b.push(
        "1c",
        "continued thickening in the disordered state",
        "σxy/Pe rises from Pe 500 to 3000",
        "σxy/Pe(500) < (1000) < (3000) and the 500→3000 rise > 2 combined σ",
        values(&pts, &THICK, "viscosity").map(|v| {
            (
                list(&THICK, &v),
                v[0].mean < v[1].mean
                    && v[1].mean < v[2].mean
                    && v[2].mean - v[0].mean > 2.0 * combined(v[0], v[2]),
            )
        }),
    );
    b.push(
        "1d",
        "thickening weakens near Pe 10⁴",
        "weaker near 10⁴",
        "log slope of σxy/Pe from 3000 to 10⁴ below the slope from 500 to 3000",
        values(&pts, &[500.0, 3000.0, 10000.0], "viscosity").map(|v| {
            let s_mid = (v[1].mean / v[0].mean).ln() / 6f64.ln();
            let s_hi = (v[2].mean / v[1].mean).ln() / (10.0f64 / 3.0).ln();
            (
                format!("slopes {} (500–3000), {} (3000–10⁴)", num(s_mid), num(s_hi)),
                s_hi < s_mid,
            )
        }),
    );

    // 2. Criterion
    b.push(
        "2a",
        "γ̇τ_c > 1 from about Pe 200 into the thousands",
        "> 1 from Pe ≈ 200 to ≈ 10⁴",
        "γ̇τ_c < 1 at Pe 100 and > 1 at Pe 500, 1000, 3000 (mean ± 2σ)",
        values(
            &pts,
            &[100.0, 500.0, 1000.0, 3000.0],
            "criterion.gamma_tau_c",
        )
        .map(|v| {
            (
                list(&[100.0, 500.0, 1000.0, 3000.0], &v),
                v[0].mean + 2.0 * v[0].err < 1.0
                    && v[1..].iter().all(|e| e.mean - 2.0 * e.err > 1.0),
            )
        }),
    );
    b.push(
        "2b",
        "γ̇τ_c back to about 1 near Pe 10⁴",
        "≈ 1 near 10⁴",
        "γ̇τ_c(10⁴) within a factor 2 of 1",
        at(&pts, 1e4)
            .and_then(|p| p.get("criterion.gamma_tau_c"))
            .map(|e| (e.text(), (0.5..=2.0).contains(&e.mean))),
    );

    // 3. Normal stresses
    b.push(
        "3a",
        "N₁ < 0 in the thickening regime",
        "N₁ < 0",
        "N₁/Pe + 2σ < 0 at Pe 500, 1000, 3000",
        values(&pts, &THICK, "n1_over_pe").map(|v| {
            (
                list(&THICK, &v),
                v.iter().all(|e| e.mean + 2.0 * e.err < 0.0),
            )
        }),
    );
    b.push(
        "3b",
        "N₁ dominated by the coat lubrication",
        "dominated by coat lubrication",
        "the coat-lubrication part is more than half of N₁/Pe at Pe 500, 1000, 3000",
        values(&pts, &THICK, "n1_over_pe").and_then(|tot| {
            let coat = values(&pts, &THICK, "stress_parts.coat_lubrication.n1_over_pe")?;
            let shares: Vec<f64> = coat
                .iter()
                .zip(&tot)
                .map(|(c, t)| c.mean / t.mean)
                .collect();
            Some((
                format!(
                    "coat share {}",
                    THICK
                        .iter()
                        .zip(&shares)
                        .map(|(p, s)| format!("{}: {}", num(*p), num(*s)))
                        .collect::<Vec<_>>()
                        .join("; ")
                ),
                shares.iter().all(|&s| s > 0.5),
            ))
        }),
    );
    b.push(
        "3c",
        "|N₁|/Pe of the contact bonds grows with Pe",
        "contact-bond N₁/Pe −10, −17, −33 at Pe 500, 1000, 3000",
        "|N₁/Pe| of the contact bonds (Table 1 split) increases from 500 to 1000 to 3000",
        values(&pts, &THICK, "table1.contact.lub_class.total.n1_over_pe").map(|v| {
            (
                list(&THICK, &v),
                v[0].mean.abs() < v[1].mean.abs() && v[1].mean.abs() < v[2].mean.abs(),
            )
        }),
    );

    // 4. Force distributions (Voronoi bonds, physics.md §8.1–8.2)
    // (minor weight, f₂/f₁, ΔAIC) of a class's two-exponential fit. ΔAIC grows with the
    // number of bonds (10⁵–10⁶ here), so it cannot say "one exponential"; the weight of the
    // minor component and the ratio of the two scales can.
    let two_exp = |p: &Point, class: &str| -> Option<(f64, f64, f64)> {
        let k = |what: &str| {
            p.get(&format!("voronoi_force.{class}.{what}"))
                .map(|e| e.mean)
        };
        let w = k("weight1")?;
        let (f1, f2) = (k("f1")?, k("f2")?);
        Some((w.min(1.0 - w), f2.max(f1) / f2.min(f1), k("delta_aic")?))
    };
    let one = |(minor, ratio, _): (f64, f64, f64), weight: f64| minor < weight || ratio < 2.0;
    b.push(
        "4a",
        "Pe 100: one exponential for extension (essentially one for compression)",
        "single exponential",
        "extension: the minor component's weight < 0.1 or the two scales within a factor 2; compression (\"essentially\"): weight < 0.2 or scales within 2",
        at(&pts, 100.0).and_then(|p| {
            let ext = two_exp(p, "extension")?;
            let comp = two_exp(p, "compression")?;
            Some((
                format!(
                    "extension: minor weight {}, f₂/f₁ {}; compression: {}, {}",
                    num(ext.0),
                    num(ext.1),
                    num(comp.0),
                    num(comp.1)
                ),
                one(ext, 0.1) && one(comp, 0.2),
            ))
        }),
    );
    b.push(
        "4b",
        "Pe 500–3000: two exponentials, the high-force one = coats in contact",
        "sum of two exponentials; high-force component = contact bonds",
        "both classes: ΔAIC > 10, minor weight ≥ 0.1, scales f₂/f₁ ≥ 2, contacts / high-component bonds in [0.7, 1.4], and the high component claims contacts more than other bonds",
        THICK
            .iter()
            .map(|&pe| {
                let p = at(&pts, pe)?;
                let mut ok = true;
                let mut parts = Vec::new();
                for class in ["compression", "extension"] {
                    let fit = two_exp(p, class)?;
                    let share = p
                        .get(&format!("voronoi_force.{class}.contact_share_of_high_component"))
                        .map(|e| e.mean);
                    let rc = p
                        .get(&format!("voronoi_force.{class}.high_responsibility_contact"))
                        .map(|e| e.mean);
                    let ro = p
                        .get(&format!("voronoi_force.{class}.high_responsibility_other"))
                        .map(|e| e.mean);
                    ok &= fit.2 > 10.0
                        && !one(fit, 0.1)
                        && share.is_some_and(|s| (0.7..=1.4).contains(&s))
                        && matches!((rc, ro), (Some(c), Some(o)) if c > o);
                    parts.push(format!(
                        "{} {}: share {}",
                        num(pe),
                        &class[..4],
                        share.map_or("–".into(), num)
                    ));
                }
                Some((parts.join(", "), ok))
            })
            .collect::<Option<Vec<_>>>()
            .map(|r| {
                (
                    r.iter().map(|x| x.0.clone()).collect::<Vec<_>>().join("; "),
                    r.iter().all(|x| x.1),
                )
            }),
    );

    // 5. Contact network
    b.push(
        "5a",
        "45–50 % of (Voronoi) bonds in contact",
        "45–50 % at Pe 500–3000",
        "Voronoi contact fraction within [0.45, 0.50] ± 2σ at Pe 500, 1000, 3000",
        values(&pts, &THICK, "voronoi.contact_fraction").map(|v| {
            (
                list(&THICK, &v),
                v.iter()
                    .all(|e| e.mean + 2.0 * e.err >= 0.45 && e.mean - 2.0 * e.err <= 0.50),
            )
        }),
    );
    let zc = [5.2, 5.7, 5.9];
    b.push(
        "5b",
        "contact coordination Z_c = 5.2, 5.7, 5.9 at Pe 500, 1000, 3000",
        "5.2 / 5.7 / 5.9",
        "|Z_c − paper| ≤ 0.3 at each Pe",
        values(&pts, &THICK, "contact_coordination").map(|v| {
            (
                list(&THICK, &v),
                v.iter().zip(zc).all(|(e, z)| (e.mean - z).abs() <= 0.3),
            )
        }),
    );
    b.push(
        "5c",
        "the contact network percolates when thickened",
        "percolating",
        "percolating in ≥ 90 % of the frames at Pe 500, 1000, 3000",
        values(&pts, &THICK, "percolating_fraction")
            .map(|v| (list(&THICK, &v), v.iter().all(|e| e.mean >= 0.9))),
    );
    b.push(
        "5d",
        "ordered regime: percolating with Z_c ≈ 3",
        "Z_c ≈ 3, percolating (Pe 100)",
        "at Pe 100: |Z_c − 3| ≤ 0.5 and percolating in ≥ 90 % of the frames",
        at(&pts, 100.0).and_then(|p| {
            let z = p.get("contact_coordination")?;
            let perc = p.get("percolating_fraction")?;
            Some((
                format!("Z_c {}, percolating {}", z.text(), perc.text()),
                (z.mean - 3.0).abs() <= 0.5 && perc.mean >= 0.9,
            ))
        }),
    );

    // 6. Table 1
    let t1 = |pe: f64, class: &str, what: &str| {
        at(&pts, pe)?.get(&format!(
            "table1.{}.lub_class.{class}.{what}",
            table1_subset(pe)
        ))
    };
    // the rows that were measured (the Pe 100 high-force subset can be empty)
    let present: Vec<_> = PAPER_TABLE1
        .iter()
        .filter_map(|&(pe, class, n1, visco, x, y)| {
            Some((
                (pe, class, n1, visco, x, y),
                t1(pe, class, "n1_over_pe")?,
                t1(pe, class, "visco")?,
                t1(pe, class, "fabric_x")?,
                t1(pe, class, "fabric_y")?,
            ))
        })
        .collect();
    let rows = (!present.is_empty()).then_some(present);
    b.push(
        "6a",
        "Table 1: signs of N₁/Pe and visco of every subset",
        "16 signs (8 rows × 2)",
        "every sign of the measured rows equal to the paper's (a sign of 0 counts as neither)",
        rows.as_ref().map(|rows| {
            let same_sign = |a: f64, b: f64| a * b > 0.0;
            let same = rows
                .iter()
                .map(|((_, _, n1, v, _, _), on1, ov, _, _)| {
                    same_sign(*n1, on1.mean) as usize + same_sign(*v, ov.mean) as usize
                })
                .sum::<usize>();
            let total = 2 * rows.len();
            (
                format!(
                    "{same}/{total} signs agree ({} of 8 rows measured)",
                    rows.len()
                ),
                same == total,
            )
        }),
    );
    b.push(
        "6b",
        "Table 1: fabric principal eigenvectors (x, y)",
        "8 eigenvectors",
        "|x − paper| ≤ 0.05 and |y − paper| ≤ 0.05 in every measured row",
        rows.as_ref().map(|rows| {
            let within = rows
                .iter()
                .filter(|((_, _, _, _, x, y), _, _, ox, oy)| {
                    (ox.mean - x).abs() <= 0.05 && (oy.mean - y).abs() <= 0.05
                })
                .count();
            let worst = rows
                .iter()
                .map(|((_, _, _, _, x, y), _, _, ox, oy)| {
                    (ox.mean - x).abs().max((oy.mean - y).abs())
                })
                .fold(0.0, f64::max);
            (
                format!(
                    "{within}/{} rows within 0.05 (largest deviation {})",
                    rows.len(),
                    num(worst)
                ),
                within == rows.len(),
            )
        }),
    );
    b.push(
        "6c",
        "extension bonds carry ≈ 2/3 of N₁, compression ≈ 1/3",
        "2/3 : 1/3",
        "extension share of the contact bonds' N₁ within 0.67 ± 0.1 at Pe 500, 1000, 3000",
        values(&pts, &THICK, "table1.contact.lub_class.extension_n1_share").map(|v| {
            (
                list(&THICK, &v),
                v.iter().all(|e| (e.mean - 2.0 / 3.0).abs() <= 0.1),
            )
        }),
    );
    b.push(
        "6d",
        "both classes add to σxy",
        "visco > 0 for compression and extension",
        "visco > 0 for both classes of the contact bonds at Pe 500, 1000, 3000",
        THICK
            .iter()
            .map(|&pe| {
                Some((
                    t1(pe, "compression", "visco")?,
                    t1(pe, "extension", "visco")?,
                ))
            })
            .collect::<Option<Vec<_>>>()
            .map(|v| {
                (
                    v.iter()
                        .zip(THICK)
                        .map(|((c, e), pe)| format!("{}: {} / {}", num(pe), c.text(), e.text()))
                        .collect::<Vec<_>>()
                        .join("; "),
                    v.iter().all(|(c, e)| c.mean > 0.0 && e.mean > 0.0),
                )
            }),
    );

    // 7. Cluster geometry
    b.push(
        "7",
        "high-threshold clusters are branched: λ₁ ∝ M, λ₂,₃ ∝ √M",
        "ν₁ = 1, ν₂ = ν₃ = 1/2",
        "q0.99 force clusters at Pe 1000 and 3000: |ν₁ − 1| ≤ 0.2 and |ν₂,₃ − 0.5| ≤ 0.2",
        [1000.0, 3000.0]
            .iter()
            .map(|&pe| {
                let p = at(&pts, pe)?;
                let nu = |k: u32| p.get(&format!("gyration.force_above_q0.99.nu{k}"));
                Some((pe, nu(1)?, nu(2)?, nu(3)?))
            })
            .collect::<Option<Vec<_>>>()
            .map(|v| {
                (
                    v.iter()
                        .map(|(pe, a, b, c)| {
                            format!("{}: {}, {}, {}", num(*pe), a.text(), b.text(), c.text())
                        })
                        .collect::<Vec<_>>()
                        .join("; "),
                    v.iter().all(|(_, a, b, c)| {
                        (a.mean - 1.0).abs() <= 0.2
                            && (b.mean - 0.5).abs() <= 0.2
                            && (c.mean - 0.5).abs() <= 0.2
                    }),
                )
            }),
    );

    // 8. Kinetics
    b.push(
        "8a",
        "no rigid clusters; some large clusters deform at ≈ 1/4 of the affine rate",
        "|E_c| down to ≈ 1/4 of affine",
        "large high-force clusters at Pe 3000: smallest affine ratio in [0.1, 0.4] and the mean above it",
        at(&pts, 3000.0).and_then(|p| {
            let min = p.get("deformation.force.min_affine_ratio_large")?;
            let mean = p.get("deformation.force.affine_ratio_large")?;
            Some((
                format!("smallest {}, mean {}", min.text(), mean.text()),
                (0.1..=0.4).contains(&min.mean) && mean.mean > min.mean,
            ))
        }),
    );
    b.push(
        "8b",
        "per-particle stress eigenvalues change over ≈ 10 % strain at Pe 3000",
        "≈ 0.1 strain",
        "stress-history correlation strain in [0.05, 0.2] at Pe 3000",
        at(&pts, 3000.0)
            .and_then(|p| p.get("stress_history.correlation_strain"))
            .map(|e| (e.text(), (0.05..=0.2).contains(&e.mean))),
    );

    // 9. Structure
    // The map's maximum on the low-q disc 0 < |q| ≤ 0.7·2π/d (well inside the first ring at
    // qd ≈ 7), and the median S over the disc.
    let low_q = |map: &Value| -> Option<((f64, f64, f64), f64)> {
        let mut disc: Vec<(f64, f64, f64)> = map
            .as_array()?
            .iter()
            .filter_map(|m| {
                Some((
                    m.get("qx")?.as_f64()?,
                    m.get("qy")?.as_f64()?,
                    m.get("s")?.as_f64()?,
                ))
            })
            .filter(|&(qx, qy, _)| {
                let q = qx.hypot(qy);
                q > 0.0 && q <= 0.7 * 2.0 * std::f64::consts::PI
            })
            .collect();
        let best = *disc.iter().max_by(|a, b| a.2.total_cmp(&b.2))?;
        disc.sort_by(|a, b| a.2.total_cmp(&b.2));
        Some((best, disc[disc.len() / 2].2))
    };
    b.push(
        "9",
        "low-q S(q) peaks along the flow inside the nearest-neighbour ring (all and high-force)",
        "peaks along x inside the first ring",
        "Pe 1000, S(q) and the high-force S_P(q): the largest value on 0 < |q| ≤ 0.7·2π/d lies within 30° of the flow axis and is ≥ 1.5 × the median over that disc",
        at(&pts, 1000.0).and_then(|p| {
            let mut ok = true;
            let mut parts = Vec::new();
            for (name, k) in [("all", "map"), ("high-force", "high_force_map")] {
                let ((qx, qy, s_max), median) = low_q(p.results.get("structure")?.get(k)?)?;
                let along_x = qy.abs() <= (30f64.to_radians()).tan() * qx.abs();
                ok &= along_x && s_max >= 1.5 * median;
                parts.push(format!(
                    "{name}: max {} at (q_x, q_y) = ({}, {}), median {}",
                    num(s_max),
                    num(qx),
                    num(qy),
                    num(median)
                ));
            }
            Some((parts.join("; "), ok))
        }),
    );

    // 10. Local volume fraction
    b.push(
        "10",
        "local φ peaks at 0.54 (all) and 0.58–0.60 (high-force particles)",
        "0.54; 0.58–0.60",
        "Pe 500, 1000, 3000: all-particle peak within 0.54 ± 0.01, high-force peak in [0.58, 0.60]",
        THICK
            .iter()
            .map(|&pe| {
                let p = at(&pts, pe)?;
                Some((
                    p.get("local_phi.peak")?,
                    p.get("local_phi.high_force_peak")?,
                ))
            })
            .collect::<Option<Vec<_>>>()
            .map(|v| {
                (
                    v.iter()
                        .zip(THICK)
                        .map(|((a, h), pe)| {
                            format!("{}: {} / {}", num(pe), num(a.mean), num(h.mean))
                        })
                        .collect::<Vec<_>>()
                        .join("; "),
                    v.iter().all(|(a, h)| {
                        (a.mean - 0.54).abs() <= 0.01 && (0.58..=0.60).contains(&h.mean)
                    }),
                )
            }),
    );

    // 11. Numerics
    b.push(
        "11a",
        "results independent of N above 500",
        "N-independent above 500",
        "size-convergence campaign: σxy/Pe and Z_c at N = 2000 within 3 combined σ of N = 500 at every Pe where both have finished (3σ: several comparisons, few replicas)",
        named("size-convergence").and_then(|a| {
            let pts = points(a);
            let mut pes: Vec<f64> = pts.iter().map(|p| p.pe).collect();
            pes.sort_by(f64::total_cmp);
            pes.dedup();
            let mut parts = Vec::new();
            let mut unfinished = Vec::new();
            let mut ok = true;
            for pe in pes {
                let find = |n| pts.iter().find(|p| p.pe == pe && p.n == n);
                // a Pe whose N = 500 or 2000 runs have not finished (say only its cheap
                // small boxes have) is listed, not judged
                let (Some(small), Some(big)) = (find(500), find(2000)) else {
                    unfinished.push(num(pe));
                    continue;
                };
                for key in ["viscosity", "contact_coordination"] {
                    let (s, l) = (small.get(key)?, big.get(key)?);
                    ok &= (s.mean - l.mean).abs() <= 3.0 * combined(s, l);
                    parts.push(format!("Pe {} {key}: {} vs {}", num(pe), s.text(), l.text()));
                }
            }
            if parts.is_empty() {
                return None; // no Pe has both sizes yet
            }
            if !unfinished.is_empty() {
                parts.push(format!(
                    "Pe {}: N = 500 or 2000 not finished",
                    unfinished.join(", ")
                ));
            }
            Some((parts.join("; "), ok))
        }),
    );
    b.push(
        "11b",
        "results independent of Δt (checked over Δt halved to doubled)",
        "independent over a decade",
        "dt-check campaign: σxy/Pe, N₁/Pe and Z_c with the Δt limits halved and doubled within 3 combined σ of the default",
        named("dt-check").and_then(|a| {
            let pts = points(a);
            let by = |s: &str| {
                pts.iter()
                    .find(|p| p.grid.get("run.dt_scale").map(String::as_str) == Some(s))
            };
            let base = by("1")?;
            let mut parts = Vec::new();
            let mut ok = true;
            for s in ["0.5", "2"] {
                let p = by(s)?;
                for key in ["viscosity", "n1_over_pe", "contact_coordination"] {
                    let (x, y) = (p.get(key)?, base.get(key)?);
                    ok &= (x.mean - y.mean).abs() <= 3.0 * combined(x, y);
                    parts.push(format!("×{s} {key}: {} vs {}", x.text(), y.text()));
                }
            }
            Some((parts.join("; "), ok))
        }),
    );

    // 12. Hard-sphere control
    b.push(
        "12",
        "hard-sphere control (Reynolds drag + short springs): only weak, log-like thickening",
        "weak thickening",
        "hard-sphere-control campaign: σxy/Pe(10⁴)/σxy/Pe(100) < 2, and below the coated ratio",
        named("hard-sphere-control").and_then(|a| {
            let hs = points(a);
            let v = values(&hs, &[100.0, 1e4], "viscosity")?;
            let ratio = v[1].mean / v[0].mean;
            let coated = values(&pts, &[100.0, 1e4], "viscosity").map(|c| c[1].mean / c[0].mean);
            Some((
                format!(
                    "{} (ratio {}; coated ratio {})",
                    list(&[100.0, 1e4], &v),
                    num(ratio),
                    coated.map_or("–".into(), num)
                ),
                ratio < 2.0 && coated.is_none_or(|c| ratio < c),
            ))
        }),
    );
    b.claims
}

/// Side tables of the other campaigns: each extra campaign's points beside the main
/// campaign's point at the same Pe (σxy/Pe, N₁/Pe, Z_c), one table per campaign, each
/// followed by the notes file's reading of it (keyed by the campaign's name, e.g.
/// `"shear-modes" = "…"`), where there is one.
pub fn render_campaigns(main: &Value, extra: &[Value], notes: &Notes) -> String {
    let mut s = String::new();
    let main_pts = points(main);
    let keys = [
        ("σxy/Pe", "viscosity"),
        ("N₁/Pe", "n1_over_pe"),
        ("Z_c", "contact_coordination"),
    ];
    for a in extra {
        let name = campaign_name(a).unwrap_or("?");
        let pts = points(a);
        if pts.is_empty() {
            continue;
        }
        let _ =
            writeln!(
            s,
            "### Campaign `{name}` beside the main campaign\n\n| Pe | N | grid | {} | main: {} |",
            keys.iter().map(|k| k.0).collect::<Vec<_>>().join(" | "),
            keys.iter().map(|k| k.0).collect::<Vec<_>>().join(" | main: ")
        );
        let _ = writeln!(s, "|---|---|---|{}", "---|".repeat(2 * keys.len()));
        for p in &pts {
            let grid: Vec<String> = p
                .grid
                .iter()
                .filter(|(k, _)| !["system.phi", "flow.pe", "system.n"].contains(&k.as_str()))
                .map(|(k, v)| format!("{k} = {v}"))
                .collect();
            let cell = |p: Option<&Point>, key: &str| {
                p.and_then(|p| p.get(key)).map_or("–".into(), |e| e.text())
            };
            let m = at(&main_pts, p.pe);
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                num(p.pe),
                p.n,
                grid.join(", "),
                keys.iter()
                    .map(|k| cell(Some(p), k.1))
                    .collect::<Vec<_>>()
                    .join(" | "),
                keys.iter()
                    .map(|k| cell(m, k.1))
                    .collect::<Vec<_>>()
                    .join(" | ")
            );
        }
        let _ = writeln!(s);
        if let Some(note) = notes.get(name) {
            let _ = writeln!(s, "{note}\n");
        }
    }
    s
}

/// Reasons for disagreements, by claim id, and readings of the side campaigns, by campaign
/// name (`--notes FILE`: a TOML table `id = "text"`).
pub type Notes = BTreeMap<String, String>;

/// The claims table, with a count line.
pub fn render(claims: &[Claim], notes: &Notes) -> String {
    let mut s = String::new();
    let count = |v: Verdict| claims.iter().filter(|c| c.verdict == v).count();
    let _ = writeln!(
        s,
        "## The paper's claims (physics.md §9.2) side by side\n\n{} agree, {} disagree, {} not \
         measured yet. Criteria are fixed in `crates/pairdrag-campaign/src/analyze/claims.rs` \
         (chosen before the production numbers were seen); ± is one standard error; reasons \
         for disagreements are the notes file's.\n",
        count(Verdict::Agree),
        count(Verdict::Disagree),
        count(Verdict::NotMeasured)
    );
    let _ = writeln!(
        s,
        "| # | claim | paper | ours | criterion | verdict | most likely reason |"
    );
    let _ = writeln!(s, "|---|---|---|---|---|---|---|");
    for c in claims {
        let verdict = match c.verdict {
            Verdict::Agree => "agree",
            Verdict::Disagree => "**disagree**",
            Verdict::NotMeasured => "not measured",
        };
        let reason = match (c.verdict, notes.get(c.id)) {
            (_, Some(n)) => n.clone(),
            (Verdict::Disagree, None) => "(no note yet)".into(),
            _ => String::new(),
        };
        // a `|` inside a cell (|N₁|) would end it
        let cell = |t: &str| t.replace('|', "\\|");
        let _ = writeln!(
            s,
            "| {} | {} | {} | {} | {} | {verdict} | {} |",
            c.id,
            cell(c.claim),
            cell(&c.paper),
            cell(&c.ours),
            cell(c.criterion),
            cell(&reason)
        );
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use serde_json::json;

    fn point(pe: f64, n: u64, scalars: &[(&str, f64, f64)]) -> Value {
        let mut m = serde_json::Map::new();
        for (k, mean, err) in scalars {
            m.insert(k.to_string(), json!({"mean": mean, "err": err}));
        }
        json!({"pe": pe, "n": n, "grid_point": [["flow.pe", pe.to_string()]],
               "results": {"scalars": Value::Object(m)}})
    }

    fn by_id<'a>(c: &'a [Claim], id: &str) -> &'a Claim {
        c.iter().find(|c| c.id == id).unwrap()
    }

    #[test]
    fn flow_curve_claims_follow_their_criteria() {
        let mk = |visc: [f64; 6]| {
            let pes = [50.0, 100.0, 200.0, 500.0, 1000.0, 3000.0];
            json!({"campaign": "melrose2000", "points": pes.iter().zip(visc).map(|(&pe, v)|
                point(pe, 500, &[("viscosity", v, 0.1), ("n1_over_pe", -1.0, 0.1)])).collect::<Vec<_>>()})
        };
        let c = evaluate(&mk([2.0, 2.2, 2.8, 8.0, 12.0, 16.0]), &[]);
        assert_eq!(by_id(&c, "1a").verdict, Verdict::Agree); // 2.8/2 = 1.4
        assert_eq!(by_id(&c, "1c").verdict, Verdict::Agree);
        assert_eq!(by_id(&c, "3a").verdict, Verdict::Agree);
        assert_eq!(by_id(&c, "1d").verdict, Verdict::NotMeasured); // no Pe 1e4
        assert_eq!(by_id(&c, "12").verdict, Verdict::NotMeasured);
        let c = evaluate(&mk([2.0, 2.2, 3.2, 8.0, 12.0, 11.0]), &[]);
        assert_eq!(by_id(&c, "1a").verdict, Verdict::Disagree); // 1.6
        assert_eq!(by_id(&c, "1c").verdict, Verdict::Disagree);
    }

    #[test]
    fn coordination_and_size_convergence() {
        let main = json!({"campaign": "melrose2000", "points": [
            point(500.0, 500, &[("contact_coordination", 5.4, 0.02)]),
            point(1000.0, 500, &[("contact_coordination", 5.95, 0.02)]),
            point(3000.0, 500, &[("contact_coordination", 6.1, 0.02)]),
        ]});
        let size = json!({"campaign": "size-convergence", "points": [
            point(1000.0, 500, &[("viscosity", 12.0, 0.5), ("contact_coordination", 5.9, 0.02)]),
            point(1000.0, 2000, &[("viscosity", 13.0, 0.5), ("contact_coordination", 5.93, 0.02)]),
        ]});
        let c = evaluate(&main, &[size]);
        // 5.4 − 5.2 = 0.2, 5.95 − 5.7 = 0.25, 6.1 − 5.9 = 0.2: all within 0.3
        assert_eq!(by_id(&c, "5b").verdict, Verdict::Agree);
        // |12 − 13| = 1 ≤ 3·√0.5 = 2.1; |5.9 − 5.93| = 0.03 ≤ 0.085
        assert_eq!(by_id(&c, "11a").verdict, Verdict::Agree);
        let size = json!({"campaign": "size-convergence", "points": [
            point(1000.0, 500, &[("viscosity", 12.0, 0.2), ("contact_coordination", 5.9, 0.02)]),
            point(1000.0, 2000, &[("viscosity", 13.0, 0.2), ("contact_coordination", 5.93, 0.02)]),
        ]});
        // 1 > 3·√0.08 = 0.85
        assert_eq!(
            by_id(&evaluate(&main, &[size]), "11a").verdict,
            Verdict::Disagree
        );
        // a Pe with only its small boxes finished is listed, not judged; with no Pe
        // having both sizes the claim is not measured
        let small_only = point(
            3000.0,
            50,
            &[
                ("viscosity", 80.0, 1.0),
                ("contact_coordination", 6.0, 0.01),
            ],
        );
        let size = json!({"campaign": "size-convergence", "points": [
            point(1000.0, 500, &[("viscosity", 12.0, 0.5), ("contact_coordination", 5.9, 0.02)]),
            point(1000.0, 2000, &[("viscosity", 13.0, 0.5), ("contact_coordination", 5.93, 0.02)]),
            small_only.clone(),
        ]});
        let c = evaluate(&main, &[size]);
        assert_eq!(by_id(&c, "11a").verdict, Verdict::Agree);
        assert!(by_id(&c, "11a")
            .ours
            .ends_with("Pe 3000: N = 500 or 2000 not finished"));
        let size = json!({"campaign": "size-convergence", "points": [small_only]});
        assert_eq!(
            by_id(&evaluate(&main, &[size]), "11a").verdict,
            Verdict::NotMeasured
        );
    }

    /// A synthetic analysis built to the paper's numbers: every claim agrees; then single
    /// changes flip single claims. This checks every key and every criterion at once.
    fn paper_like() -> (Value, Vec<Value>) {
        let mut by_pe: BTreeMap<u64, Vec<(String, f64, f64)>> = BTreeMap::new();
        let mut put = |pe: f64, k: &str, mean: f64, err: f64| {
            by_pe
                .entry(pe.to_bits())
                .or_default()
                .push((k.to_string(), mean, err));
        };
        let pes = [50.0, 100.0, 200.0, 500.0, 1000.0, 3000.0, 1e4];
        let visc = [2.0, 2.1, 2.3, 8.0, 12.0, 16.0, 17.0];
        let psi = [0.5, 0.5, 0.45, 0.05, 0.04, 0.04, 0.04];
        for ((&pe, v), p) in pes.iter().zip(visc).zip(psi) {
            put(pe, "viscosity", v, 0.1);
            put(pe, "string_order", p, 0.01);
        }
        for (pe, g) in [
            (100.0, 0.5),
            (500.0, 2.0),
            (1000.0, 3.0),
            (3000.0, 2.0),
            (1e4, 1.2),
        ] {
            put(pe, "criterion.gamma_tau_c", g, 0.01);
        }
        for (class, w) in [("extension", 0.95), ("compression", 0.85)] {
            put(100.0, &format!("voronoi_force.{class}.weight1"), w, 0.01);
            put(100.0, &format!("voronoi_force.{class}.f1"), 100.0, 1.0);
            put(100.0, &format!("voronoi_force.{class}.f2"), 300.0, 1.0);
            put(
                100.0,
                &format!("voronoi_force.{class}.delta_aic"),
                100.0,
                0.0,
            );
        }
        put(100.0, "contact_coordination", 3.0, 0.05);
        put(100.0, "percolating_fraction", 1.0, 0.0);
        for (i, pe) in THICK.into_iter().enumerate() {
            put(pe, "n1_over_pe", [-4.0, -6.0, -10.0][i], 0.5);
            put(
                pe,
                "stress_parts.coat_lubrication.n1_over_pe",
                [-3.0, -5.0, -8.0][i],
                0.5,
            );
            put(
                pe,
                "table1.contact.lub_class.total.n1_over_pe",
                [-10.0, -17.0, -33.0][i],
                1.0,
            );
            put(
                pe,
                "table1.contact.lub_class.extension_n1_share",
                0.66,
                0.02,
            );
            put(pe, "contact_coordination", [5.2, 5.7, 5.9][i], 0.02);
            put(pe, "voronoi.contact_fraction", 0.47, 0.005);
            put(pe, "percolating_fraction", 1.0, 0.0);
            put(pe, "local_phi.peak", 0.54, 0.0);
            put(pe, "local_phi.high_force_peak", 0.59, 0.0);
            for class in ["compression", "extension"] {
                let k = |what: &str| format!("voronoi_force.{class}.{what}");
                put(pe, &k("weight1"), 0.6, 0.01);
                put(pe, &k("f1"), 200.0, 1.0);
                put(pe, &k("f2"), 2000.0, 10.0);
                put(pe, &k("delta_aic"), 500.0, 0.0);
                put(pe, &k("contact_share_of_high_component"), 1.0, 0.0);
                put(pe, &k("high_responsibility_contact"), 0.8, 0.0);
                put(pe, &k("high_responsibility_other"), 0.2, 0.0);
            }
        }
        for &(pe, class, n1, v, x, y) in PAPER_TABLE1.iter() {
            let k = |what: &str| format!("table1.{}.lub_class.{class}.{what}", table1_subset(pe));
            put(pe, &k("n1_over_pe"), n1, 0.1);
            put(pe, &k("visco"), v, 0.1);
            put(pe, &k("fabric_x"), x, 0.01);
            put(pe, &k("fabric_y"), y, 0.01);
        }
        for pe in [1000.0, 3000.0] {
            put(pe, "gyration.force_above_q0.99.nu1", 1.05, 0.05);
            put(pe, "gyration.force_above_q0.99.nu2", 0.5, 0.05);
            put(pe, "gyration.force_above_q0.99.nu3", 0.45, 0.05);
        }
        put(
            3000.0,
            "deformation.force.min_affine_ratio_large",
            0.25,
            0.0,
        );
        put(3000.0, "deformation.force.affine_ratio_large", 0.8, 0.1);
        put(3000.0, "stress_history.correlation_strain", 0.1, 0.01);
        put(1000.0, "sq.peak.qx", 2.0, 0.1);
        put(1000.0, "sq.peak.qy", 0.5, 0.1);
        put(1000.0, "sq.high_force_peak.qx", 1.5, 0.1);
        put(1000.0, "sq.high_force_peak.qy", 0.0, 0.1);
        let mut main = json!({"campaign": "melrose2000", "points": by_pe.iter().map(|(pe, sc)| {
            let sc: Vec<(&str, f64, f64)> = sc.iter().map(|(k, m, e)| (k.as_str(), *m, *e)).collect();
            point(f64::from_bits(*pe), 500, &sc)
        }).collect::<Vec<_>>()});
        // S(q) maps at Pe 1000: a peak S = 3 at (2, 0.5) (within 30° of x) on a flat S = 1
        // low-q disc, the first ring at |q| = 7 outside the disc
        let map = json!([
            {"qx": 2.0, "qy": 0.5, "s": 3.0}, {"qx": 0.0, "qy": 2.0, "s": 1.0},
            {"qx": -1.0, "qy": -1.0, "s": 1.0}, {"qx": 3.0, "qy": -2.0, "s": 1.2},
            {"qx": 7.0, "qy": 0.0, "s": 5.0}]);
        for p in main["points"].as_array_mut().unwrap() {
            if p["pe"] == 1000.0 {
                p["results"]["structure"] = json!({"map": map, "high_force_map": map});
            }
        }
        let vze = |v: f64, z: f64| [("viscosity", v, 0.5), ("contact_coordination", z, 0.02)];
        let size = json!({"campaign": "size-convergence", "points": [
            point(1000.0, 500, &vze(12.0, 5.7)), point(1000.0, 2000, &vze(12.4, 5.71))]});
        let dt = |scale: &str, v: f64| {
            let mut p = point(
                1000.0,
                500,
                &[
                    ("viscosity", v, 0.5),
                    ("n1_over_pe", -6.0, 0.5),
                    ("contact_coordination", 5.7, 0.02),
                ],
            );
            p["grid_point"] = json!([["flow.pe", "1000"], ["run.dt_scale", scale]]);
            p
        };
        let dt = json!({"campaign": "dt-check", "points": [dt("0.5", 12.2), dt("1", 12.0), dt("2", 11.6)]});
        let hs = json!({"campaign": "hard-sphere-control", "points": [
            point(100.0, 500, &[("viscosity", 2.0, 0.1)]), point(1e4, 500, &[("viscosity", 2.6, 0.1)])]});
        (main, vec![size, dt, hs])
    }

    #[test]
    fn a_paper_like_analysis_agrees_with_every_claim_and_single_changes_flip_single_claims() {
        let (main, extra) = paper_like();
        let c = evaluate(&main, &extra);
        assert_eq!(c.len(), 27);
        let not_agree: Vec<_> = c.iter().filter(|c| c.verdict != Verdict::Agree).collect();
        assert!(not_agree.is_empty(), "{not_agree:#?}");
        let ids: std::collections::BTreeSet<&str> = c.iter().map(|c| c.id).collect();
        assert_eq!(ids.len(), c.len());

        let flipped = |path: &[&str], key: &str, mean: f64| {
            let mut m = main.clone();
            let pts = m["points"].as_array_mut().unwrap();
            let pe: f64 = path[0].parse().unwrap();
            let p = pts
                .iter_mut()
                .find(|p| p["pe"].as_f64() == Some(pe))
                .unwrap();
            p["results"]["scalars"][key]["mean"] = json!(mean);
            let changed: Vec<&'static str> = evaluate(&m, &extra)
                .into_iter()
                .filter(|c| c.verdict != Verdict::Agree)
                .map(|c| c.id)
                .collect();
            changed
        };
        assert_eq!(flipped(&["1000"], "contact_coordination", 6.1), ["5b"]);
        assert_eq!(
            flipped(
                &["500"],
                "table1.contact.lub_class.compression.fabric_x",
                -0.69
            ),
            ["6b"]
        );
        assert_eq!(
            flipped(&["500"], "table1.contact.lub_class.extension.visco", -1.0),
            ["6a", "6d"]
        );
        assert_eq!(flipped(&["10000"], "criterion.gamma_tau_c", 40.0), ["2b"]);
        assert_eq!(
            flipped(&["3000"], "local_phi.high_force_peak", 0.56),
            ["10"]
        );
        assert_eq!(flipped(&["1000"], "voronoi.contact_fraction", 0.60), ["5a"]);
        assert_eq!(flipped(&["200"], "string_order", 0.1), ["1b"]);
        assert_eq!(
            flipped(&["100"], "voronoi_force.extension.weight1", 0.7),
            ["4a"]
        );
        assert_eq!(
            flipped(&["1000"], "voronoi_force.compression.f2", 300.0),
            ["4b"]
        );
        assert_eq!(
            flipped(
                &["3000"],
                "table1.contact.lub_class.extension_n1_share",
                0.5
            ),
            ["6c"]
        );
        assert_eq!(
            flipped(&["1000"], "gyration.force_above_q0.99.nu2", 0.9),
            ["7"]
        );
        assert_eq!(
            flipped(&["3000"], "deformation.force.min_affine_ratio_large", 0.9),
            ["8a"]
        );
        assert_eq!(flipped(&["500"], "criterion.gamma_tau_c", 0.9), ["2a"]);
        assert_eq!(
            flipped(&["1000"], "stress_parts.coat_lubrication.n1_over_pe", -2.0),
            ["3b"]
        );
        assert_eq!(
            flipped(&["3000"], "stress_history.correlation_strain", 0.5),
            ["8b"]
        );
        // a peak off the flow axis, or no peak above the disc's median, fails claim 9
        for (qy, s) in [(2.0, 3.0), (0.5, 1.1)] {
            let mut m = main.clone();
            for p in m["points"].as_array_mut().unwrap() {
                if p["pe"] == 1000.0 {
                    p["results"]["structure"]["map"][0] = json!({"qx": 2.0, "qy": qy, "s": s});
                }
            }
            let c = evaluate(&m, &extra);
            assert_eq!(by_id(&c, "9").verdict, Verdict::Disagree, "{qy} {s}");
        }
        // Δt and hard-sphere control
        let mut e = extra.clone(); // 3 above 12 > 3·√(0.25 + 0.25) = 2.1
        e[1]["points"][0]["results"]["scalars"]["viscosity"]["mean"] = json!(15.0);
        assert_eq!(
            by_id(&evaluate(&main, &e), "11b").verdict,
            Verdict::Disagree
        );
        let mut e = extra.clone();
        e[2]["points"][1]["results"]["scalars"]["viscosity"]["mean"] = json!(5.0);
        assert_eq!(by_id(&evaluate(&main, &e), "12").verdict, Verdict::Disagree);
        // without the extra campaigns their claims are not measured
        let c = evaluate(&main, &[]);
        let missing: Vec<&str> = c
            .iter()
            .filter(|c| c.verdict == Verdict::NotMeasured)
            .map(|c| c.id)
            .collect();
        assert_eq!(missing, ["11a", "11b", "12"]);
    }

    #[test]
    fn rendering_counts_verdicts_and_flags_unexplained_disagreements() {
        let c = vec![
            Claim {
                id: "1a",
                claim: "c",
                paper: "p".into(),
                ours: "o".into(),
                criterion: "k",
                verdict: Verdict::Disagree,
            },
            Claim {
                id: "2b",
                claim: "c",
                paper: "p".into(),
                ours: "o".into(),
                criterion: "k",
                verdict: Verdict::Disagree,
            },
        ];
        let notes: Notes = [("2b".to_string(), "the floor".to_string())].into();
        let text = render(&c, &notes);
        assert!(text.contains("0 agree, 2 disagree, 0 not measured"));
        assert!(text.contains("| **disagree** | (no note yet) |"));
        assert!(text.contains("| **disagree** | the floor |"));
        let c = vec![Claim {
            claim: "|N₁| grows",
            ..c[0].clone()
        }];
        assert!(render(&c, &notes).contains("| 1a | \\|N₁\\| grows |"));
    }

    #[test]
    fn side_tables_put_each_campaign_beside_the_main_point_at_its_pe_with_its_note() {
        let main = json!({"campaign": "melrose2000", "points": [
            point(100.0, 500, &[("viscosity", 1.63, 0.013), ("contact_coordination", 2.67, 0.016)]),
            point(1000.0, 500, &[("viscosity", 57.6, 1.65)])]});
        let modes = json!({"campaign": "shear-modes", "points": [
            point(100.0, 500, &[("viscosity", 4.81, 0.273)]),
            point(200.0, 500, &[("viscosity", 12.7, 0.173)])]});
        let empty = json!({"campaign": "dt-check", "points": []});
        let notes: Notes = [("shear-modes".to_string(), "Thicker at low Pe.".to_string())].into();
        let text = render_campaigns(&main, &[modes, empty], &notes);
        assert!(text.contains("### Campaign `shear-modes` beside the main campaign"));
        // Pe 100 has a main point, Pe 200 none; N₁/Pe is missing on both sides
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| l.starts_with("| 1") || l.starts_with("| 2"))
            .collect();
        assert_eq!(rows.len(), 2, "{text}");
        assert!(rows[0].starts_with("| 100 | 500 |"), "{}", rows[0]);
        assert!(
            rows[0].contains("| 4.81 ± 0.273 | – | – | 1.63 ± 0.013 | – | 2.67 ± 0.016 |"),
            "{}",
            rows[0]
        );
        assert!(
            rows[1].ends_with("| 12.7 ± 0.173 | – | – | – | – | – |"),
            "{}",
            rows[1]
        );
        assert!(text.contains("\nThicker at low Pe.\n"));
        // a campaign with no points gets no table, and a campaign with no note no text
        assert!(!text.contains("dt-check"));
        let bare = render_campaigns(
            &main,
            &[json!({"campaign": "shear-modes", "points": [
            point(100.0, 500, &[("viscosity", 4.81, 0.273)])]})],
            &Notes::new(),
        );
        assert!(!bare.contains("Thicker"));
    }
}
