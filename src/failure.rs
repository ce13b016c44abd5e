//! The one error type of the binary: a message and the exit code it ends the process with.

use pairdrag_campaign::spec::CampaignError;
use pairdrag_campaign::RunError;
use pairdrag_report::AnalyzeError;

/// Why a command failed: printed once, after `error: `, by `main`, which exits with `code`
/// (2 bad input, 1 a failed run or analysis).
pub struct Failure {
    pub code: i32,
    pub message: String,
}

/// What a command ends with when it did not fail: its exit code (0; 1 when some runs of a
/// campaign or analysis failed, listed already; 128 + the signal that stopped it).
pub type Outcome = Result<i32, Failure>;

impl Failure {
    pub fn bad_input(message: impl Into<String>) -> Self {
        Failure {
            code: 2,
            message: message.into(),
        }
    }
    pub fn failed(message: impl Into<String>) -> Self {
        Failure {
            code: 1,
            message: message.into(),
        }
    }
}

/// The library errors, each of which knows its exit code.
trait CodedError: std::fmt::Display {
    fn code(&self) -> i32;
}

macro_rules! coded {
    ($($t:ty),*) => {$(
        impl CodedError for $t {
            fn code(&self) -> i32 {
                self.exit_code()
            }
        }
    )*};
}
coded!(RunError, CampaignError, AnalyzeError);

impl<E: CodedError> From<E> for Failure {
    fn from(e: E) -> Self {
        Failure {
            code: e.code(),
            message: e.to_string(),
        }
    }
}
