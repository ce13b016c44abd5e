//! The campaign file as written: its top level, and its canonical text.

use super::error::{invalid, CampaignError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeSet;
use toml::{Table, Value};

/// Top-level keys of a campaign file.
const TOP_KEYS: [&str; 5] = ["name", "replicas", "seed", "grid", "base"];

/// Short grid aliases → canonical dotted paths.
const ALIASES: [(&str, &str); 4] = [
    ("phi", "system.phi"),
    ("pe", "flow.pe"),
    ("shear_stress", "flow.shear_stress"),
    ("n", "system.n"),
];

/// The campaign file as written (after TOML parsing and the top-level checks).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CampaignFile {
    /// Folder name of the campaign: non-empty, `[A-Za-z0-9._-]+`, not `.` or `..`.
    pub name: String,
    /// Replicas per grid point (≥ 1).
    pub replicas: u32,
    /// Campaign seed (a non-negative TOML integer).
    pub seed: u64,
    /// Grid keys (as written) → lists of values. Missing = empty (one state point).
    #[serde(default)]
    pub grid: Table,
    /// The base run config table. Missing = all defaults.
    #[serde(default)]
    pub base: Table,
}

impl CampaignFile {
    /// Parses the TOML text and checks the top level only (keys, types, name, replicas);
    /// `source_name` is used in messages. Does not look into `[grid]`/`[base]` and reads no
    /// other file, so it is also the way to read back a campaign copy for
    /// [`CampaignFile::canonical_text`].
    pub fn from_toml(text: &str, source_name: &str) -> Result<CampaignFile, CampaignError> {
        let table = parse_table(text, source_name)?;
        check_top_keys(&table, source_name)?;
        let name = read_name(&table, source_name)?;
        let replicas = read_replicas(&table, source_name)?;
        let seed = read_seed(&table, source_name)?;
        let grid = read_subtable(&table, "grid", source_name)?;
        let base = read_subtable(&table, "base", source_name)?;
        Ok(CampaignFile {
            name,
            replicas,
            seed,
            grid,
            base,
        })
    }

    /// A normalised serialisation: JSON with every object's keys sorted, grid aliases replaced
    /// by their canonical dotted paths (`phi` → `system.phi`), no whitespace. Two files that
    /// differ only in whitespace, comments, key order, or table/dotted-key spelling give the same
    /// text; different values (including `100` vs `100.0`) give different texts.
    pub fn canonical_text(&self) -> String {
        let mut grid = Table::new();
        for (k, v) in &self.grid {
            grid.insert(canonical_key(k).unwrap_or(k).to_string(), v.clone());
        }
        let mut doc = Table::new();
        doc.insert("name".into(), Value::String(self.name.clone()));
        doc.insert("replicas".into(), Value::Integer(self.replicas as i64));
        // a u64 seed above i64::MAX cannot come from TOML, but keep it exact anyway
        doc.insert("seed".into(), Value::String(self.seed.to_string()));
        doc.insert("grid".into(), Value::Table(grid));
        doc.insert("base".into(), Value::Table(self.base.clone()));
        let mut out = String::new();
        write_json(&Value::Table(doc), &mut out);
        out
    }
}

/// The TOML text as a table; a syntax error names its line and column.
fn parse_table(text: &str, source_name: &str) -> Result<Table, CampaignError> {
    text.parse().map_err(|e: toml::de::Error| {
        let at = e
            .span()
            .map(|s| {
                let (line, col) = line_col(text, s.start);
                format!("line {line}, column {col}: ")
            })
            .unwrap_or_default();
        invalid(source_name, "toml", format!("{at}{}", e.message().trim()))
    })
}

/// Refuses a top-level key that is not one of [`TOP_KEYS`].
fn check_top_keys(table: &Table, source_name: &str) -> Result<(), CampaignError> {
    for k in table.keys() {
        if !TOP_KEYS.contains(&k.as_str()) {
            return Err(invalid(
                source_name,
                k.as_str(),
                format!(
                    "unknown key; a campaign file has only {} (run-config keys go in [base])",
                    TOP_KEYS.join(", ")
                ),
            ));
        }
    }
    Ok(())
}

/// `name`: a string that is a safe folder name.
fn read_name(table: &Table, source_name: &str) -> Result<String, CampaignError> {
    let err = |message: String| invalid(source_name, "name", message);
    let name = match table.get("name") {
        Some(Value::String(s)) => s.clone(),
        Some(v) => return Err(err(format!("{v} must be a string"))),
        None => return Err(err("missing (the campaign's folder name)".into())),
    };
    if !is_safe_name(&name) {
        return Err(err(format!(
            "{name:?} must be a non-empty folder name of letters, digits, '.', '_' and '-'"
        )));
    }
    Ok(name)
}

/// `replicas`: an integer in [1, u32::MAX].
fn read_replicas(table: &Table, source_name: &str) -> Result<u32, CampaignError> {
    let err = |message: String| invalid(source_name, "replicas", message);
    match table.get("replicas") {
        Some(Value::Integer(i)) if *i >= 1 && *i <= u32::MAX as i64 => Ok(*i as u32),
        Some(Value::Integer(i)) => Err(err(format!(
            "{i} is outside the allowed range [1, {}]",
            u32::MAX
        ))),
        Some(v) => Err(err(format!("{v} must be an integer >= 1"))),
        None => Err(err("missing (replicas per grid point, >= 1)".into())),
    }
}

/// `seed`: a non-negative integer.
fn read_seed(table: &Table, source_name: &str) -> Result<u64, CampaignError> {
    let err = |message: String| invalid(source_name, "seed", message);
    match table.get("seed") {
        Some(Value::Integer(i)) if *i >= 0 => Ok(*i as u64),
        Some(v) => Err(err(format!(
            "{v} must be a non-negative integer (the campaign seed)"
        ))),
        None => Err(err("missing (the campaign seed, an integer >= 0)".into())),
    }
}

/// `[grid]` or `[base]`: a table, empty when missing.
fn read_subtable(table: &Table, key: &str, source_name: &str) -> Result<Table, CampaignError> {
    match table.get(key) {
        None => Ok(Table::new()),
        Some(Value::Table(t)) => Ok(t.clone()),
        Some(v) => Err(invalid(
            source_name,
            key,
            format!("{v} must be a table ([{key}])"),
        )),
    }
}

/// The canonical dotted path of a grid key as written (`pe` → `flow.pe`); `None` for a bare
/// word that is not an alias.
pub(super) fn canonical_key(written: &str) -> Option<&str> {
    if let Some((_, c)) = ALIASES.iter().find(|(a, _)| *a == written) {
        return Some(c);
    }
    if written == "seed" {
        return Some("system.seed");
    }
    if written.contains('.') {
        Some(written)
    } else {
        None
    }
}

fn is_safe_name(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-'))
}

fn line_col(text: &str, offset: usize) -> (usize, usize) {
    let before = &text[..offset.min(text.len())];
    let line = before.matches('\n').count() + 1;
    let col = before.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
    (line, col)
}

/// JSON with sorted object keys and no whitespace, independent of the map's own order.
fn write_json(v: &Value, out: &mut String) {
    let quote = |s: &str| serde_json::to_string(s).expect("strings serialise");
    match v {
        Value::String(s) => out.push_str(&quote(s)),
        Value::Integer(i) => out.push_str(&i.to_string()),
        Value::Float(f) if f.is_finite() => {
            out.push_str(&serde_json::to_string(f).expect("finite floats serialise"))
        }
        Value::Float(f) => out.push_str(&quote(&format!("{f}"))),
        Value::Boolean(b) => out.push_str(if *b { "true" } else { "false" }),
        Value::Datetime(d) => out.push_str(&quote(&d.to_string())),
        Value::Array(a) => {
            out.push('[');
            for (i, x) in a.iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                write_json(x, out);
            }
            out.push(']');
        }
        Value::Table(t) => {
            let keys: BTreeSet<&String> = t.keys().collect();
            out.push('{');
            for (i, k) in keys.into_iter().enumerate() {
                if i > 0 {
                    out.push(',');
                }
                out.push_str(&quote(k));
                out.push(':');
                write_json(&t[k.as_str()], out);
            }
            out.push('}');
        }
    }
}
