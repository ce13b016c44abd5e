//! SIGTERM and SIGINT as a stop request to a running campaign or run.

use crate::failure::Failure;
use pairdrag_campaign::run::StopFlag;
use std::sync::atomic::AtomicUsize;
use std::sync::Arc;

/// SIGTERM (a Slurm time limit, `kill`) and SIGINT (Ctrl-C) ask a campaign (or `run`) to
/// stop: every running run checkpoints at its next sample and returns, and no other run
/// starts. A second signal ends the process at once. Returns the stop flag and the number of
/// the signal that set it (0 while none has).
pub(crate) fn stop_on_signals() -> Result<(StopFlag, Arc<AtomicUsize>), Failure> {
    install_stop_handlers()
        .map_err(|e| Failure::failed(format!("cannot install the SIGTERM/SIGINT handlers: {e}")))
}

/// Registers the handlers of [`stop_on_signals`].
fn install_stop_handlers() -> std::io::Result<(StopFlag, Arc<AtomicUsize>)> {
    use signal_hook::consts::{SIGINT, SIGTERM};
    let stop = StopFlag::default();
    let signal = Arc::new(AtomicUsize::new(0));
    for sig in [SIGTERM, SIGINT] {
        // handlers run in registration order: the shutdown sees the flag a first signal set
        signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, Arc::clone(&stop))?;
        // the number before the flag: whoever sees the flag set also sees which signal
        signal_hook::flag::register_usize(sig, Arc::clone(&signal), sig as usize)?;
        signal_hook::flag::register(sig, Arc::clone(&stop))?;
    }
    Ok((stop, signal))
}
