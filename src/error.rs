//! The one error type of the tracer, and the exit status each kind maps to.

use std::path::PathBuf;

/// Everything that can stop a run.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input — a malformed scene, a degenerate camera, an out-of-range flag. The
    /// message is complete (file, line, column, field, snippet where one applies).
    /// Detected before any output is written; exit status 2.
    #[error("{0}")]
    Input(String),
    /// Writing an output file failed; earlier good files are left as they were. Exit 1.
    #[error("error: cannot write {}: {source}", crate::text::printable_path(path))]
    Output {
        /// The file that could not be written.
        path: PathBuf,
        /// What the operating system or encoder said.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// The process exit status for this error: 2 for bad input, 1 otherwise.
    pub fn exit_code(&self) -> u8 {
        match self {
            Error::Input(_) => 2,
            Error::Output { .. } => 1,
        }
    }
}

/// `Result` with the tracer's [`Error`].
pub type Result<T, E = Error> = std::result::Result<T, E>;
