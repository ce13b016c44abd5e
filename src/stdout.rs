//! What the commands print on stdout, where a closed pipe ends the output, not the command.

use crate::failure::{Failure, Outcome};

/// `println!` that treats a closed stdout (`pairdrag … | head`, or a `tee` killed by the same
/// Ctrl-C) as the end of output instead of panicking: the messages are informational, the
/// exit code stays the command's.
macro_rules! say {
    ($($arg:tt)*) => {{
        let _ = $crate::stdout::print_stdout(&format!("{}\n", format_args!($($arg)*)));
    }};
}
pub(crate) use say;

/// Writes `text` to stdout. A reader that has gone (`pairdrag status DIR | head`) is not an
/// error: the rest is dropped, where `println!` would panic on the closed pipe.
pub(crate) fn print_stdout(text: &str) -> Outcome {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    match out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        Ok(()) => Ok(0),
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => Ok(0),
        Err(e) => Err(Failure::failed(format!("cannot write to stdout: {e}"))),
    }
}
