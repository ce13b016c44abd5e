//! `campaign --only KEY=VALUE`: run a chosen part of a campaign (finish the cheap runs first,
//! give one run a core of its own) without editing the campaign file, whose text fixes the
//! run ids and seeds. Keys and values are those of the run ids (`phi=0.54/pe=1000/n=500/rep=0`):
//! a run is selected when, for every key named, its id holds one of the values given for that
//! key. The same key repeated means "or", different keys "and": `--only pe=50 --only pe=100
//! --only rep=2` is replica 2 of Pe 50 and of Pe 100. Values compare as numbers when both
//! sides parse as numbers (`pe=1e4` selects `pe=10000`), else as text.
//!
//! With `--shard K/N` the shards split the selected runs ([`RunSelection::runs_of_shard`]):
//! the selected run at position p (expansion order) is in shard p mod N. Without terms p is
//! the run's index, so `--shard` alone keeps meaning index mod N == K; with terms the
//! selection is spread evenly, so a Slurm array over part of a campaign has no idle array element.

use crate::spec::{Campaign, RunSpec, Shard};
use std::collections::BTreeSet;
use std::fmt;
use std::str::FromStr;

/// One `KEY=VALUE` term of `--only`.
#[derive(Clone, Debug, PartialEq)]
pub struct OnlyTerm {
    pub key: String,
    pub value: String,
}

/// An `--only` term that selects nothing in this campaign.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("--only {term:?}: {message}")]
pub struct SelectionError {
    pub term: String,
    pub message: String,
}

/// Parse errors are the message alone: clap (or the caller) names the flag and the value.
impl FromStr for OnlyTerm {
    type Err = String;

    fn from_str(s: &str) -> Result<OnlyTerm, String> {
        let usage = "expected KEY=VALUE as in the run ids, e.g. pe=1000 or rep=2".to_string();
        let (key, value) = s.split_once('=').ok_or_else(|| usage.clone())?;
        let (key, value) = (key.trim(), value.trim());
        if key.is_empty() || value.is_empty() || value.contains('/') {
            return Err(usage);
        }
        Ok(OnlyTerm {
            key: key.to_string(),
            value: value.to_string(),
        })
    }
}

impl fmt::Display for OnlyTerm {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}={}", self.key, self.value)
    }
}

/// The runs `--only` selects (no terms: every run).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RunSelection {
    terms: Vec<OnlyTerm>,
}

/// `value` of an id component equals the term's value: as numbers if both parse, else as text.
fn same_value(id_value: &str, wanted: &str) -> bool {
    match (id_value.parse::<f64>(), wanted.parse::<f64>()) {
        (Ok(a), Ok(b)) => a == b,
        _ => id_value == wanted,
    }
}

/// The value of `key` in a run id (`phi=0.54/pe=1000/n=500/rep=0`).
fn id_value<'a>(id: &'a str, key: &str) -> Option<&'a str> {
    id.split('/')
        .filter_map(|part| part.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

impl RunSelection {
    pub fn new(terms: Vec<OnlyTerm>) -> RunSelection {
        RunSelection { terms }
    }

    /// Every run (no terms).
    pub fn is_all(&self) -> bool {
        self.terms.is_empty()
    }

    /// The terms, in the order given (for passing on, e.g. into a Slurm script).
    pub fn terms(&self) -> &[OnlyTerm] {
        &self.terms
    }

    /// The selected runs of `shard`: those this selection keeps, in expansion order, the one
    /// at position p taken when p mod N == K (the module doc says why by position).
    pub fn runs_of_shard<'c>(&self, campaign: &'c Campaign, shard: Shard) -> Vec<&'c RunSpec> {
        campaign
            .runs()
            .iter()
            .filter(|s| self.contains(s))
            .enumerate()
            .filter(|(position, _)| shard.contains(*position))
            .map(|(_, s)| s)
            .collect()
    }

    /// For every key named, the run's id holds one of the values given for it.
    pub fn contains(&self, spec: &RunSpec) -> bool {
        let keys: BTreeSet<&str> = self.terms.iter().map(|t| t.key.as_str()).collect();
        keys.into_iter().all(|key| {
            id_value(&spec.id, key).is_some_and(|v| {
                self.terms
                    .iter()
                    .filter(|t| t.key == key)
                    .any(|t| same_value(v, &t.value))
            })
        })
    }

    /// Refuses a term whose key is in no run id or whose value no run has (a typo would
    /// otherwise select nothing and the campaign would "finish" at once), naming what exists.
    pub fn check(&self, campaign: &Campaign) -> Result<(), SelectionError> {
        for t in &self.terms {
            // in expansion order, each once
            let mut values: Vec<&str> = Vec::new();
            for v in campaign
                .runs()
                .iter()
                .filter_map(|s| id_value(&s.id, &t.key))
            {
                if !values.contains(&v) {
                    values.push(v);
                }
            }
            let err = |message: String| SelectionError {
                term: t.to_string(),
                message,
            };
            if values.is_empty() {
                let keys: Vec<&str> = campaign.runs().first().map_or(vec![], |s| {
                    s.id.split('/')
                        .filter_map(|p| p.split_once('='))
                        .map(|(k, _)| k)
                        .collect()
                });
                return Err(err(format!(
                    "no run id has the key {:?}; the keys are {}",
                    t.key,
                    keys.join(", ")
                )));
            }
            if !values.iter().any(|v| same_value(v, &t.value)) {
                return Err(err(format!(
                    "no run has {} = {}; its values are {}",
                    t.key,
                    t.value,
                    values.join(", ")
                )));
            }
        }
        Ok(())
    }
}

impl fmt::Display for RunSelection {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let terms: Vec<String> = self.terms.iter().map(|t| t.to_string()).collect();
        write!(f, "{}", terms.join(" "))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const FILE: &str = r#"
name = "sel"
replicas = 3
seed = 1
[grid]
pe = [50.0, 100.0, 1000.0, 10000.0]
n = [64]
"#;

    fn campaign() -> Campaign {
        Campaign::from_toml(FILE, "sel.toml").unwrap()
    }

    fn select(terms: &[&str]) -> RunSelection {
        RunSelection::new(terms.iter().map(|t| t.parse().unwrap()).collect())
    }

    fn selected(sel: &RunSelection) -> Vec<String> {
        let c = campaign();
        c.runs()
            .iter()
            .filter(|s| sel.contains(s))
            .map(|s| s.id.clone())
            .collect()
    }

    #[test]
    fn no_terms_select_every_run() {
        assert_eq!(selected(&select(&[])).len(), 12);
        assert!(select(&[]).is_all());
    }

    #[test]
    fn the_same_key_is_or_and_different_keys_are_and() {
        let ids = selected(&select(&["pe=50", "pe=100", "rep=2"]));
        assert_eq!(
            ids,
            vec![
                "phi=0.54/pe=50/n=64/rep=2".to_string(),
                "phi=0.54/pe=100/n=64/rep=2".to_string()
            ]
        );
    }

    #[test]
    fn values_compare_as_numbers_so_pe_100_is_not_pe_1000() {
        let ids = selected(&select(&["pe=1e4", "rep=0"]));
        assert_eq!(ids, vec!["phi=0.54/pe=10000/n=64/rep=0".to_string()]);
        let ids = selected(&select(&["pe=100"]));
        assert_eq!(ids.len(), 3);
        assert!(ids.iter().all(|id| id.contains("/pe=100/")), "{ids:?}");
    }

    #[test]
    fn a_term_that_selects_nothing_is_refused_naming_what_exists() {
        let c = campaign();
        let e = select(&["temperature=3"]).check(&c).unwrap_err();
        assert_eq!(e.term, "temperature=3");
        assert!(e.message.contains("phi, pe, n, rep"), "{}", e.message);
        let e = select(&["pe=200"]).check(&c).unwrap_err();
        assert!(e.message.contains("50, 100, 1000, 10000"), "{}", e.message);
        assert!(select(&["pe=1e4", "rep=2"]).check(&c).is_ok());
    }

    /// A dotted grid key is named in the ids (and so in `--only`) by its last part, as long
    /// as no other grid key ends the same way (spec.rs `assign_folder_keys`).
    #[test]
    fn a_dotted_grid_key_is_selected_by_its_folder_name() {
        let c = Campaign::from_toml(
            "name = \"k\"\nreplicas = 1\nseed = 1\n[grid]\npe = [1000.0]\n\
             \"model.spring_k\" = [100000.0, 200000.0]\n",
            "k.toml",
        )
        .unwrap();
        let sel = select(&["spring_k=2e5"]);
        assert!(sel.check(&c).is_ok());
        let ids: Vec<&str> = c
            .runs()
            .iter()
            .filter(|s| sel.contains(s))
            .map(|s| s.id.as_str())
            .collect();
        assert_eq!(ids, vec!["phi=0.54/pe=1000/n=200/spring_k=200000/rep=0"]);
        let e = select(&["model.spring_k=2e5"]).check(&c).unwrap_err();
        assert!(
            e.message.contains("phi, pe, n, spring_k, rep"),
            "{}",
            e.message
        );
    }

    /// Shards split the selection by position, so three shards of `rep=0` (indices 0, 3, 6,
    /// 9: all ≡ 0 mod 3) get two runs, one and one, not four, none and none; without terms a
    /// shard is still index mod N.
    #[test]
    fn shards_split_the_selected_runs_evenly() {
        let c = campaign();
        let ids = |sel: &RunSelection, k: usize, n: usize| -> Vec<String> {
            sel.runs_of_shard(&c, Shard { k, n })
                .iter()
                .map(|s| s.id.clone())
                .collect()
        };
        let rep0 = select(&["rep=0"]);
        assert_eq!(
            ids(&rep0, 0, 3),
            vec![
                "phi=0.54/pe=50/n=64/rep=0".to_string(),
                "phi=0.54/pe=10000/n=64/rep=0".to_string()
            ]
        );
        assert_eq!(
            ids(&rep0, 1, 3),
            vec!["phi=0.54/pe=100/n=64/rep=0".to_string()]
        );
        assert_eq!(
            ids(&rep0, 2, 3),
            vec!["phi=0.54/pe=1000/n=64/rep=0".to_string()]
        );
        let all = select(&[]);
        let indices: Vec<usize> = all
            .runs_of_shard(&c, Shard { k: 1, n: 5 })
            .iter()
            .map(|s| s.index)
            .collect();
        assert_eq!(indices, vec![1, 6, 11]);
    }

    #[test]
    fn malformed_terms_are_refused() {
        for bad in ["pe", "=3", "pe=", "pe=1/rep=2"] {
            assert!(bad.parse::<OnlyTerm>().is_err(), "{bad}");
        }
        let t: OnlyTerm = " rep = 2 ".parse().unwrap();
        assert_eq!(t.to_string(), "rep=2");
    }
}
