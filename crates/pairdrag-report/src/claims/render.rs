//! The claims in Markdown: the claims table and the side tables of the other campaigns.

use std::collections::BTreeMap;
use std::fmt::Write;

use super::{at, num, points, Claim, Point, Verdict};
use crate::analysis::Analysis;

/// Side tables of the other campaigns: each extra campaign's points beside the main
/// campaign's point at the same Pe (σxy/Pe, N₁/Pe, Z_c), one table per campaign, each
/// followed by the notes file's reading of it (keyed by the campaign's name, e.g.
/// `"shear-modes" = "…"`), where there is one.
pub fn render_campaigns(main: &Analysis, extra: &[Analysis], notes: &Notes) -> String {
    let mut s = String::new();
    let main_pts = points(main);
    let keys = [
        ("σxy/Pe", "viscosity"),
        ("N₁/Pe", "n1_over_pe"),
        ("Z_c", "contact_coordination"),
    ];
    for a in extra {
        let name = a.campaign.as_deref().unwrap_or("?");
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
        "## The paper's claims (docs/model.md §9.2) side by side\n\n{} agree, {} disagree, {} not \
         measured yet. Criteria are fixed in `crates/pairdrag-report/claims/melrose2000.toml` \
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
        let reason = match (c.verdict, notes.get(&c.id)) {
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
            cell(&c.claim),
            cell(&c.paper),
            cell(&c.ours),
            cell(&c.criterion),
            cell(&reason)
        );
    }
    s
}
