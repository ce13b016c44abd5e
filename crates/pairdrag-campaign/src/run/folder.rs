//! What a run folder already holds, and the lock that keeps a second process out of it.

use super::error::{bad, RunError};
use pairdrag_core::config::Recorded;
use pairdrag_io::{
    decode_checkpoint, first_damaged_segment, is_done, read_checkpoint, remove_segments,
    segment_checkpoint, Checkpoint, CHECKPOINT_FILE,
};
use std::path::Path;

/// What an existing run folder holds, for resuming.
pub(super) enum Existing {
    Nothing,
    Done,
    Failed(String),
    /// Started; maybe with a checkpoint, and what was recovered from a damaged segment.
    Incomplete(Option<Box<Checkpoint>>, Option<String>),
}

pub(super) fn inspect(out: &Path, config_json: &str, resume: bool) -> Result<Existing, RunError> {
    if !out.exists() {
        return Ok(Existing::Nothing);
    }
    let entries: Vec<String> = std::fs::read_dir(out)
        .map_err(|e| bad(format!("{}: cannot read output folder: {e}", out.display())))?
        .filter_map(|e| e.ok().map(|e| e.file_name().to_string_lossy().into_owned()))
        .collect();
    if entries.is_empty() {
        return Ok(Existing::Nothing);
    }
    if !resume {
        return Err(bad(format!(
            "{}: output folder is not empty; choose a new folder, or pass --resume to continue \
             the run in it (nothing was written)",
            out.display()
        )));
    }
    let run_json = out.join("run.json");
    if !run_json.exists() {
        // killed before run.json was complete: only temporary files can be there
        if entries.iter().all(|e| e.ends_with(".tmp")) {
            return Ok(Existing::Nothing);
        }
        return Err(bad(format!(
            "{}: folder holds files but no run.json; it is not a pairdrag run folder",
            out.display()
        )));
    }
    let record: serde_json::Value =
        pairdrag_io::read_json(&run_json).map_err(|e| bad(e.to_string()))?;
    let ours: serde_json::Value = serde_json::from_str(config_json).expect("config JSON parses");
    // compare resolved configs, so that a folder written before a key existed (with that
    // key's default) still counts as the same run; its checkpoint, whose JSON differs, is
    // not used (its segments have the older columns): such a run restarts
    let same = record.get("config").and_then(resolved_config) == resolved_config(&ours);
    if !same {
        return Err(bad(format!(
            "{}: holds a run of a different configuration; it is left untouched",
            out.display()
        )));
    }
    if is_done(out) {
        return Ok(Existing::Done);
    }
    if let Ok(summary) = pairdrag_io::read_json::<serde_json::Value>(&out.join("summary.json")) {
        if summary["status"] == "failed" {
            let msg = summary["error"].as_str().unwrap_or("failed").to_string();
            return Ok(Existing::Failed(msg));
        }
    }
    let ckpt = read_checkpoint(out).map_err(|e| bad(e.to_string()))?;
    // segments before `digested` were parked into legs (`pairdrag park`) and are not needed
    let digested = pairdrag_io::legs::digested_segments(out).map_err(|e| bad(e.to_string()))?;
    let usable = |c: &pairdrag_io::Checkpoint| -> Result<(), String> {
        if init_n_free(&c.config_json) != init_n_free(config_json) {
            return Err("its config differs from this one's".into());
        }
        if c.segments < digested {
            return Err(format!(
                "it is older than the legs (segment {} < {digested})",
                c.segments
            ));
        }
        Ok(())
    };
    let mut recovered = None;
    let ckpt = match ckpt {
        Some(c) => match usable(&c) {
            Ok(()) => {
                let (c, note) = last_intact_point(out, c, digested, &usable)?;
                recovered = note;
                c.map(Box::new)
            }
            // the legs hold rows no restart would bring back: never drop them silently
            Err(why) if digested > 0 => {
                return Err(bad(format!(
                    "{}: has legs (segments 0..{digested} parked) but its checkpoint cannot \
                     be resumed: {why}; remove legs/ and checkpoint.bin to start it over",
                    out.display()
                )))
            }
            Err(_) => None,
        },
        None if digested > 0 => {
            return Err(bad(format!(
                "{}: has legs (segments 0..{digested} parked) but no checkpoint.bin; remove \
                 legs/ to start it over",
                out.display()
            )))
        }
        None => None,
    };
    if let Some(c) = ckpt
        .as_deref()
        .filter(|c| c.box_muller_noise && is_brownian(config_json))
    {
        let note = format!(
            "resumed at step {} from a checkpoint of the Box–Muller noise (before 2026-12-24): \
             the rest of the run draws the ziggurat's deviates, statistically the same but not \
             bit-identical to an uninterrupted run",
            c.snapshot.step
        );
        recovered = Some(match recovered {
            Some(earlier) => format!("{earlier}; {note}"),
            None => note,
        });
    }
    if ckpt.is_some() {
        // segments a leg holds, left by an interrupted park: never merge them twice
        pairdrag_io::remove_segments_below(out, digested).map_err(|e| bad(e.to_string()))?;
    }
    Ok(Existing::Incomplete(ckpt, recovered))
}

/// The resolved config has Brownian forces on.
fn is_brownian(config_json: &str) -> bool {
    serde_json::from_str::<serde_json::Value>(config_json)
        .is_ok_and(|v| v["model"]["brownian"] == serde_json::Value::Bool(true))
}

/// The checkpoint to resume from: `c` when its segments `digested..c.segments` are intact;
/// otherwise the checkpoint kept at the end of the last segment before the first damaged one
/// (or the latest earlier one that has a usable checkpoint), so the run loses only what it
/// wrote after that point, with a note naming the damaged file. `None` (start over) when no
/// segment before the damage has a usable checkpoint; an error when legs hold rows that a
/// restart would not bring back.
fn last_intact_point(
    out: &Path,
    c: Checkpoint,
    digested: u32,
    usable: &dyn Fn(&Checkpoint) -> Result<(), String>,
) -> Result<(Option<Checkpoint>, Option<String>), RunError> {
    let damage =
        first_damaged_segment(out, digested, c.segments).map_err(|e| bad(e.to_string()))?;
    let Some(d) = damage else {
        return Ok((Some(c), None));
    };
    let what = format!(
        "segment {} is damaged ({}: {})",
        d.segment,
        d.path.display(),
        d.why
    );
    // the checkpoint at the end of segment k − 1 resumes with k complete segments
    for k in (digested + 1..=d.segment).rev() {
        let path = segment_checkpoint(out, k - 1);
        let Ok(bytes) = std::fs::read(&path) else {
            continue;
        };
        match decode_checkpoint(&bytes) {
            Some(earlier) if earlier.segments == k && usable(&earlier).is_ok() => {
                let note = format!(
                    "{what}; resumed from the end of segment {} (step {}), the rows after it \
                     are simulated again",
                    k - 1,
                    earlier.snapshot.step
                );
                return Ok((Some(earlier), Some(note)));
            }
            _ => continue,
        }
    }
    if digested > 0 {
        return Err(bad(format!(
            "{}: {what}, and no checkpoint after the legs (segments 0..{digested} parked) \
             precedes it; remove legs/ and checkpoint.bin to start the run over",
            out.display()
        )));
    }
    Ok((
        None,
        Some(format!(
            "{what}; no earlier checkpoint, the run started over"
        )),
    ))
}

/// A config's JSON with `system.n` dropped when `system.init` is set: the file decides N, and
/// folders written before 2026-12-24 recorded the default n beside an init file.
fn init_n_free(config_json: &str) -> String {
    match serde_json::from_str::<serde_json::Value>(config_json) {
        Ok(mut v) if !v["system"]["init"].is_null() => {
            if let Some(system) = v["system"].as_object_mut() {
                system.remove("n");
            }
            v.to_string()
        }
        _ => config_json.to_string(),
    }
}

/// A recorded config with every default filled in and resolved (`None` if it does not parse).
fn resolved_config(v: &serde_json::Value) -> Option<serde_json::Value> {
    let mut cfg = serde_json::from_value::<Recorded>(v.clone())
        .ok()?
        .0
        .resolved();
    if cfg.system.init.is_some() {
        cfg.system.n = 0;
    }
    if !cfg.model.brownian {
        // keys that act only with Brownian forces: a run without them is the same run
        // whatever they say (their defaults changed on 2026-12-24)
        let d = pairdrag_core::config::RunControl::default();
        cfg.run.dt_brownian_fraction = d.dt_brownian_fraction;
        cfg.run.dt_one_body_fraction = d.dt_one_body_fraction;
        cfg.run.dt_free_fraction = d.dt_free_fraction;
        cfg.run.dt_brownian_gap_floor = d.dt_brownian_gap_floor;
    }
    serde_json::to_value(cfg).ok()
}

/// Removes what a kill between DONE (or a failure record) and the final clean-up left: the
/// checkpoint, the segments and temporary files.
pub(super) fn remove_leftovers(out: &Path) {
    let _ = std::fs::remove_file(out.join(CHECKPOINT_FILE));
    let _ = std::fs::remove_file(out.join(super::point::RESERVE_FILE));
    let _ = remove_segments(out);
    if let Ok(entries) = std::fs::read_dir(out) {
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().ends_with(".tmp") {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

/// An exclusive flock on the run folder, held while a process runs it.
pub(super) fn lock_folder(out: &Path) -> Result<std::fs::File, String> {
    let folder = std::fs::File::open(out)
        .map_err(|e| format!("{}: cannot open output folder: {e}", out.display()))?;
    match folder.try_lock() {
        Ok(()) => Ok(folder),
        Err(std::fs::TryLockError::WouldBlock) => Err(format!(
            "{}: another process is running this run folder (nothing was written)",
            out.display()
        )),
        Err(std::fs::TryLockError::Error(e)) => {
            Err(format!("{}: cannot lock output folder: {e}", out.display()))
        }
    }
}

#[cfg(test)]
mod tests {
    use super::resolved_config;
    use pairdrag_core::config::RunConfig;

    /// A run recorded with the Brownian fraction of before 2026-12-24 (0.005) is the same run
    /// without Brownian forces, and a different one with them.
    #[test]
    fn brownian_only_keys_do_not_split_a_non_brownian_run() {
        let record = |brownian: bool, c_b: f64| {
            let mut c = RunConfig::default();
            c.model.brownian = brownian;
            c.run.dt_brownian_fraction = c_b;
            resolved_config(&serde_json::to_value(c).unwrap()).unwrap()
        };
        assert_eq!(record(false, 0.005), record(false, 0.00125));
        assert_ne!(record(true, 0.005), record(true, 0.00125));
    }
}
