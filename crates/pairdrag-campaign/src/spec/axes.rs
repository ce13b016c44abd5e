//! The grid axes: each key checked to be a scalar run-config field, each value to make a
//! valid run config and a folder-safe label, then the axes in expansion order.

use super::error::{invalid, CampaignError};
use super::file::{canonical_key, CampaignFile};
use super::table::{classify, format_value, insert_path, lookup, Target};
use pairdrag_core::config::RunConfig;
use std::collections::HashMap;
use toml::{Table, Value};

/// The axes that lead the expansion order and the folder path, in this order (a campaign
/// has `flow.pe` or, under stress control, `flow.shear_stress` in the second place).
pub(super) const LEADING: [&str; 4] = ["system.phi", "flow.pe", "flow.shear_stress", "system.n"];
/// Their folder names.
const LEADING_FOLDERS: [&str; 4] = ["phi", "pe", "shear_stress", "n"];

/// One grid axis, in expansion order.
#[derive(Clone, Debug, PartialEq)]
pub struct GridAxis {
    /// Canonical dotted path (`flow.pe`).
    pub key: String,
    /// The key as written in the file (`pe`).
    pub written: String,
    /// The values as written.
    pub values: Vec<Value>,
    /// The canonically formatted values (folder / grid-point labels), parallel to `values`.
    pub labels: Vec<String>,
    /// The folder segment name (`pe`, `spring_k`, or the dotted path on a clash).
    pub folder_key: String,
}

/// The checked axes of `file`'s grid in expansion order, with their folder names.
pub(super) fn grid_axes(file: &CampaignFile, source: &str) -> Result<Vec<GridAxis>, CampaignError> {
    let defaults = Table::try_from(RunConfig::default()).expect("RunConfig serialises to TOML");
    let mut axes: Vec<GridAxis> = Vec::new();
    for (written, list) in &file.grid {
        let axis = read_axis(&file.base, &defaults, written, list, source)?;
        if let Some(other) = axes.iter().find(|a| a.key == axis.key) {
            return Err(invalid(
                source,
                grid_key_name(written),
                format!(
                    "names the same field ({}) as {}",
                    axis.key,
                    grid_key_name(&other.written)
                ),
            ));
        }
        axes.push(axis);
    }
    axes.sort_by_key(|a| axis_rank(&a.key));
    assign_folder_keys(&mut axes);
    Ok(axes)
}

/// One `[grid]` entry as an axis (its folder name not yet assigned).
fn read_axis(
    base: &Table,
    defaults: &Table,
    written: &str,
    list: &Value,
    source: &str,
) -> Result<GridAxis, CampaignError> {
    let gkey = grid_key_name(written);
    let key = axis_key(defaults, written, &gkey, source)?;
    let values = axis_values(list, &gkey, source)?;
    let labels = axis_labels(base, &key, &gkey, &values, source)?;
    Ok(GridAxis {
        key,
        written: written.to_string(),
        values,
        labels,
        folder_key: String::new(),
    })
}

/// The canonical path of a grid key, refused unless it can name a scalar run-config field
/// other than the seed.
fn axis_key(
    defaults: &Table,
    written: &str,
    gkey: &str,
    source: &str,
) -> Result<String, CampaignError> {
    let err = |message: String| invalid(source, gkey, message);
    let key = match canonical_key(written) {
        Some(k) => k.to_string(),
        None if matches!(defaults.get(written), Some(Value::Table(_))) => {
            return Err(err(format!(
                "[{written}] is a table of the run config, not a scalar field; \
                 name a field such as \"{written}.<field>\""
            )))
        }
        None => {
            return Err(err(
                "not a run-config field; grid keys are phi, pe, n or quoted dotted paths \
                 such as \"model.spring_k\""
                    .into(),
            ))
        }
    };
    if key == "system.seed" {
        return Err(err(
            "seeds cannot be a grid axis: every run's seed derives from the campaign \
             `seed` and the run id; use `replicas` for independent repetitions"
                .into(),
        ));
    }
    let segs: Vec<&str> = key.split('.').collect();
    match classify(defaults, &segs) {
        Target::NotAField => return Err(err(format!("{key} is not a run-config field"))),
        Target::Table => {
            return Err(err(format!(
                "{key} is a table of the run config, not a scalar field; name a field \
                 such as \"{key}.<field>\""
            )))
        }
        Target::NotScalar => {
            return Err(err(format!(
                "{key} is not a scalar field and cannot be a grid axis"
            )))
        }
        Target::Scalar | Target::Absent => {}
    }
    Ok(key)
}

/// The list of a grid entry: a non-empty array.
fn axis_values(list: &Value, gkey: &str, source: &str) -> Result<Vec<Value>, CampaignError> {
    match list {
        Value::Array(a) if a.is_empty() => {
            Err(invalid(source, gkey, "empty list; give at least one value"))
        }
        Value::Array(a) => Ok(a.clone()),
        v => Err(invalid(
            source,
            gkey,
            format!("{v} must be a list of values, e.g. [{v}]"),
        )),
    }
}

/// The labels of an axis's values, refusing two values with the same label.
fn axis_labels(
    base: &Table,
    key: &str,
    gkey: &str,
    values: &[Value],
    source: &str,
) -> Result<Vec<String>, CampaignError> {
    let segs: Vec<&str> = key.split('.').collect();
    let mut labels: Vec<String> = Vec::with_capacity(values.len());
    for (i, v) in values.iter().enumerate() {
        let vkey = format!("{gkey}[{i}]");
        let label = value_label(base, key, &segs, gkey, &vkey, v, source)?;
        if let Some(j) = labels.iter().position(|l| *l == label) {
            return Err(invalid(
                source,
                vkey,
                format!("= {v} duplicates {gkey}[{j}] (both are {label})"),
            ));
        }
        labels.push(label);
    }
    Ok(labels)
}

/// The label of one grid value, read back from the run config it makes over `base` (so
/// `1e5` and `100000.0` agree); refused if not a scalar, not a valid field value, or not
/// folder-safe.
fn value_label(
    base: &Table,
    key: &str,
    segs: &[&str],
    gkey: &str,
    vkey: &str,
    v: &Value,
    source: &str,
) -> Result<String, CampaignError> {
    if !matches!(
        v,
        Value::String(_) | Value::Integer(_) | Value::Float(_) | Value::Boolean(_)
    ) {
        return Err(invalid(
            source,
            vkey,
            format!("{v} is not a scalar (a string, number or boolean)"),
        ));
    }
    let mut t = base.clone();
    if insert_path(&mut t, segs, v.clone()).is_err() {
        return Err(invalid(
            source,
            gkey,
            format!("{key} is not a run-config field"),
        ));
    }
    let cfg: RunConfig = match t.try_into() {
        Ok(c) => c,
        Err(e) => {
            let m = e.message().trim().to_string();
            if m.contains("unknown field") {
                return Err(invalid(
                    source,
                    gkey,
                    format!("{key} is not a run-config field ({m})"),
                ));
            }
            let m = m.strip_prefix(&format!("{key}: ")).unwrap_or(&m);
            return Err(invalid(source, vkey, format!("= {v}: {key}: {m}")));
        }
    };
    let label = if key == "system.init" || key == "system.start_from" {
        format_value(v)
    } else {
        let ser = Table::try_from(&cfg).expect("RunConfig serialises to TOML");
        lookup(&ser, segs)
            .map(format_value)
            .unwrap_or_else(|| format_value(v))
    };
    if !is_safe_label(&label) {
        return Err(invalid(
            source,
            vkey,
            format!(
                "= {v}: cannot be used in a folder name `{}={label}`; strings may \
                 only hold letters, digits, '.', '_', '+' and '-'",
                segs.last().unwrap_or(&"")
            ),
        ));
    }
    Ok(label)
}

/// `grid.pe` or `grid."model.spring_k"` (TOML spelling of the key).
pub(super) fn grid_key_name(written: &str) -> String {
    let bare = !written.is_empty()
        && written
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-');
    if bare {
        format!("grid.{written}")
    } else {
        format!("grid.{written:?}")
    }
}

/// Sort key of an axis: phi, pe, n first, then the canonical paths in byte order.
fn axis_rank(key: &str) -> (usize, String) {
    match LEADING.iter().position(|l| *l == key) {
        Some(p) => (p, String::new()),
        None => (LEADING.len(), key.to_string()),
    }
}

/// Folder names: the leading axes' short names, others their last path segment unless two
/// share it (then the full dotted path).
fn assign_folder_keys(axes: &mut [GridAxis]) {
    let last = |k: &str| k.rsplit('.').next().unwrap_or(k).to_string();
    let mut count: HashMap<String, usize> = HashMap::new();
    for name in ["phi", "pe", "shear_stress", "n", "rep"] {
        *count.entry(name.to_string()).or_default() += 1;
    }
    for a in axes.iter().filter(|a| !LEADING.contains(&a.key.as_str())) {
        *count.entry(last(&a.key)).or_default() += 1;
    }
    for a in axes.iter_mut() {
        a.folder_key = match LEADING.iter().position(|l| *l == a.key) {
            Some(p) => LEADING_FOLDERS[p].to_string(),
            None if count[&last(&a.key)] > 1 => a.key.clone(),
            None => last(&a.key),
        };
    }
}

fn is_safe_label(s: &str) -> bool {
    !s.is_empty()
        && s != "."
        && s != ".."
        && s.chars()
            .all(|c| c.is_ascii_alphanumeric() || matches!(c, '.' | '_' | '-' | '+'))
}
