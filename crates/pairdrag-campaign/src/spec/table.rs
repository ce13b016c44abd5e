//! Dotted paths into TOML tables, and the canonical text of a grid value.

use pairdrag_io::format_f64;
use toml::{Table, Value};

/// What a dotted path names in the serialised default config.
pub(super) enum Target {
    Scalar,
    Table,
    NotScalar,
    /// The parent table exists but the field has no default (an `Option` field such as
    /// `system.init`, or not a field at all): decided by deserialisation.
    Absent,
    NotAField,
}

/// What `segs` names in `defaults` (the serialised default config).
pub(super) fn classify(defaults: &Table, segs: &[&str]) -> Target {
    if segs.iter().any(|s| s.is_empty()) {
        return Target::NotAField;
    }
    let mut t = defaults;
    for (i, s) in segs.iter().enumerate() {
        let last = i + 1 == segs.len();
        match t.get(*s) {
            None if last && i > 0 => return Target::Absent,
            None => return Target::NotAField,
            Some(Value::Table(_)) if last => return Target::Table,
            Some(Value::Table(sub)) => t = sub,
            Some(Value::Array(_)) if last => return Target::NotScalar,
            Some(_) if last => return Target::Scalar,
            Some(_) => return Target::NotAField,
        }
    }
    Target::NotAField
}

/// The value at the dotted path `segs`, if every step is a table.
pub(super) fn lookup<'a>(t: &'a Table, segs: &[&str]) -> Option<&'a Value> {
    let (last, head) = segs.split_last()?;
    let mut t = t;
    for s in head {
        match t.get(*s)? {
            Value::Table(sub) => t = sub,
            _ => return None,
        }
    }
    t.get(*last)
}

/// Sets the value at `segs`, making the tables on the way; `Err` where a step is not a table.
pub(super) fn insert_path(t: &mut Table, segs: &[&str], v: Value) -> Result<(), ()> {
    let (last, head) = segs.split_last().ok_or(())?;
    let mut t = t;
    for s in head {
        let e = t
            .entry(s.to_string())
            .or_insert_with(|| Value::Table(Table::new()));
        match e {
            Value::Table(sub) => t = sub,
            _ => return Err(()),
        }
    }
    t.insert(last.to_string(), v);
    Ok(())
}

/// A value as it appears in a folder name (`1e5` → `100000`, strings unquoted).
pub(super) fn format_value(v: &Value) -> String {
    match v {
        Value::String(s) => s.clone(),
        Value::Integer(i) => i.to_string(),
        Value::Float(f) => format_f64(*f),
        Value::Boolean(b) => b.to_string(),
        other => other.to_string(),
    }
}
