//! `system.start_from`: a run that starts from another run's last frame (docs/config.md).

use pairdrag_core::config::{ConfigError, RunConfig};
use pairdrag_io::LastFrame;
use std::path::Path;

/// Reads the frame `system.start_from` names (a resolved path) and records in `cfg` what it
/// decides: `system.n` (refused when the config gives another) and `system.box` (refused when
/// the config gives another box than the source's). `Ok(None)` without `start_from`.
pub fn resolve_start(cfg: &mut RunConfig) -> Result<Option<LastFrame>, ConfigError> {
    let Some(from) = cfg.system.start_from.clone() else {
        return Ok(None);
    };
    let last = pairdrag_io::read_last_frame(Path::new(&from)).map_err(|e| ConfigError {
        key: "system.start_from".into(),
        message: e.to_string(),
    })?;
    let lengths = last.start.lengths;
    if let Some(given) = cfg.system.box_lengths {
        if given != lengths {
            return Err(ConfigError {
                key: "system.box".into(),
                message: format!(
                    "{given:?}, but the run of system.start_from ({}) has the box {lengths:?}; \
                     drop system.box (the source decides it)",
                    last.file.display()
                ),
            });
        }
    }
    cfg.system.n = pairdrag_core::config::n_of_file(cfg, last.start.positions.len())?;
    cfg.system.box_lengths = Some(lengths);
    Ok(Some(last))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_missing_source_is_named_by_its_key() {
        let mut cfg = RunConfig::default();
        cfg.system.start_from = Some("/nonexistent/run".into());
        let e = resolve_start(&mut cfg).unwrap_err();
        assert_eq!(e.key, "system.start_from");
        assert!(e.message.contains("/nonexistent/run"), "{}", e.message);
        assert!(resolve_start(&mut RunConfig::default()).unwrap().is_none());
    }
}
