//! Errors a user can cause: every variant names the file and, where one exists, the line or key.
//!
//! The CLI maps any [`Error`] to exit code 1; clap's own usage errors exit with 2.

use std::path::{Path, PathBuf};

/// An error that a user can fix: bad input, bad settings, or an output that cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// A problem in an input file. `location` is a line (`line 12`), a line and column, or a key
    /// (`[render] width`).
    #[error("{}{}: {message}", file.display(), location.as_ref().map(|l| format!(": {l}")).unwrap_or_default())]
    Input {
        file: PathBuf,
        location: Option<String>,
        message: String,
    },
    /// A setting given on the command line or by the API that is out of range.
    #[error("invalid setting {key}: {message}")]
    Setting { key: String, message: String },
    /// The output image cannot be written.
    #[error("{}: {message}", file.display())]
    Output { file: PathBuf, message: String },
    /// Part files that do not make one render (a part missing, sample ranges that overlap or
    /// leave samples out); a problem with one file is an [`Error::Input`] naming it.
    #[error("the parts do not make one render: {0}")]
    Parts(String),
    /// A warning the caller asked to treat as an error (the CLI's `--strict`).
    #[error("{0} (a warning treated as an error)")]
    Strict(String),
}

impl Error {
    pub fn input(
        file: &Path,
        location: impl Into<Option<String>>,
        message: impl Into<String>,
    ) -> Self {
        Error::Input {
            file: file.to_path_buf(),
            location: location.into(),
            message: message.into(),
        }
    }

    pub fn setting(key: impl Into<String>, message: impl Into<String>) -> Self {
        Error::Setting {
            key: key.into(),
            message: message.into(),
        }
    }

    /// A setting error found while reading `file`: the same message, located at the setting's
    /// key under `table` (`[render] spp`; `[camera]` for the camera, whose key is `camera`).
    /// Other errors are returned as they are.
    pub fn in_file(self, file: &Path, table: &str) -> Self {
        match self {
            Error::Setting { key, message } => {
                let location = if key == "camera" {
                    "[camera]".to_string()
                } else {
                    format!("{table} {key}")
                };
                Error::input(file, Some(location), message)
            }
            other => other,
        }
    }

    pub fn output(file: &Path, message: impl Into<String>) -> Self {
        Error::Output {
            file: file.to_path_buf(),
            message: message.into(),
        }
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;
