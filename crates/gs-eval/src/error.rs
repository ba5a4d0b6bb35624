//! The error type of gs-eval.

use std::path::PathBuf;

/// Everything that can go wrong while reading data or computing metrics.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A file could not be read or written (the cause follows in the error chain).
    #[error("{}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// The cause.
        source: std::io::Error,
    },
    /// A line of a text file could not be parsed.
    #[error("{}:{line}: {message}", path.display())]
    Parse {
        /// The file (or "<text>" for in-memory input).
        path: PathBuf,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        message: String,
    },
    /// The input is well-formed but cannot be evaluated (e.g. duplicate ids, no matches).
    #[error("invalid input: {0}")]
    Invalid(String),
    /// The assignment solver failed.
    #[error("assignment failed: {0}")]
    Assignment(String),
    /// Drawing a plot failed.
    #[error("plot {}: {message}", path.display())]
    Plot {
        /// The output file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

impl EvalError {
    /// An I/O error on `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }

    /// A parse error at `line` (1-based) of `path`.
    pub fn parse(path: impl Into<PathBuf>, line: usize, message: impl Into<String>) -> Self {
        Self::Parse {
            path: path.into(),
            line,
            message: message.into(),
        }
    }
}
