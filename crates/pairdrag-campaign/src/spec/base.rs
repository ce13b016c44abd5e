//! The `[base]` run config: read, with its errors named by key, and its init path resolved.

use super::error::{invalid, CampaignError};
use super::table::insert_path;
use pairdrag_core::config::RunConfig;
use toml::{Table, Value};

/// `[base]` as a run config (defaults filled); refuses `base.system.seed` and names the key
/// of a bad field.
pub(super) fn base_config(base: &Table, source: &str) -> Result<RunConfig, CampaignError> {
    if let Some(Value::Table(sys)) = base.get("system") {
        if sys.contains_key("seed") {
            return Err(invalid(
                source,
                "base.system.seed",
                "run seeds derive from the campaign's top-level `seed` and the run id; \
                 set `seed` at the top of the file instead",
            ));
        }
    }
    base.clone().try_into().map_err(|e: toml::de::Error| {
        let (key, message) = locate_run_error(base, "base")
            .unwrap_or_else(|| ("base".into(), e.message().trim().to_string()));
        invalid(source, key, message)
    })
}

/// Finds the first leaf of `table` that alone fails to deserialise as a run config:
/// (`prefix.dotted.path`, message).
fn locate_run_error(table: &Table, prefix: &str) -> Option<(String, String)> {
    fn leaves(t: &Table, path: &mut Vec<String>, out: &mut Vec<(Vec<String>, Value)>) {
        for (k, v) in t {
            path.push(k.clone());
            match v {
                Value::Table(sub) if !sub.is_empty() => leaves(sub, path, out),
                _ => out.push((path.clone(), v.clone())),
            }
            path.pop();
        }
    }
    let mut all = Vec::new();
    leaves(table, &mut Vec::new(), &mut all);
    // a leaf is tried with the table's `model.law`, which decides the keys [model] takes
    let law = match table.get("model") {
        Some(Value::Table(m)) => m.get("law").cloned(),
        _ => None,
    };
    for (path, v) in all {
        let segs: Vec<&str> = path.iter().map(String::as_str).collect();
        let mut t = Table::new();
        if let Some(law) = &law {
            insert_path(&mut t, &["model", "law"], law.clone()).ok()?;
        }
        insert_path(&mut t, &segs, v).ok()?;
        if let Err(e) = t.try_into::<RunConfig>() {
            let message = e.message().trim();
            // messages that name their own key (`model.hs_spring_k: …`) keep only the rest
            let message = match message.split_once(": ") {
                Some((key, rest)) if key == path.join(".") => rest,
                _ => message,
            };
            return Some((format!("{prefix}.{}", path.join(".")), message.to_string()));
        }
    }
    None
}
