//! The log backend and the quiet switch: `-v` raises the level of the libraries' `log`
//! messages (warn by default; info, debug, trace), `--quiet` keeps errors only and turns the
//! progress display off. RUST_LOG, when set, refines the level per module.

use std::sync::atomic::{AtomicBool, Ordering};

static QUIET: AtomicBool = AtomicBool::new(false);

/// The level for `-v` given `verbose` times, or for `--quiet`.
pub fn level(verbose: u8, quiet: bool) -> log::LevelFilter {
    match (quiet, verbose) {
        (true, _) => log::LevelFilter::Error,
        (false, 0) => log::LevelFilter::Warn,
        (false, 1) => log::LevelFilter::Info,
        (false, 2) => log::LevelFilter::Debug,
        (false, _) => log::LevelFilter::Trace,
    }
}

/// Installs the logger on stderr: `[LEVEL module] message`, no clock (the progress lines
/// carry the elapsed time).
pub fn init(verbose: u8, quiet: bool) {
    QUIET.store(quiet, Ordering::Relaxed);
    env_logger::Builder::new()
        .filter_level(level(verbose, quiet))
        .parse_env("RUST_LOG")
        .format_timestamp(None)
        .target(env_logger::Target::Stderr)
        .init();
}

/// `--quiet` was given: no progress output.
pub fn quiet() -> bool {
    QUIET.load(Ordering::Relaxed)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_v_raises_the_level_and_quiet_keeps_errors() {
        assert_eq!(level(0, false), log::LevelFilter::Warn);
        assert_eq!(level(1, false), log::LevelFilter::Info);
        assert_eq!(level(2, false), log::LevelFilter::Debug);
        assert_eq!(level(5, false), log::LevelFilter::Trace);
        assert_eq!(level(0, true), log::LevelFilter::Error);
    }
}
