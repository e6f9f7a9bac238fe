//! The library's typed error. Every variant names what went wrong in words a user can act on.

use std::path::PathBuf;

/// Everything that can go wrong in microsurf's library code. New kinds of error may be added in
/// later versions, so a `match` on it needs a catch-all arm.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A scene value is missing, malformed or out of range. `field` is the dotted TOML path.
    #[error("{field} = {value}: {expected}")]
    InvalidField {
        field: String,
        value: String,
        expected: String,
    },
    /// The scene text is not valid TOML or does not match the schema (unknown keys, wrong types).
    #[error("scene {origin}: {message}")]
    SceneSyntax { origin: String, message: String },
    /// A file could not be read or written.
    #[error("{action} {}: {source}", path.display())]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },
    /// The run would need more memory than the machine has.
    #[error(
        "run too large: it needs about {needed_mib} MiB but {available_mib} MiB is available ({what}); reduce {hint}"
    )]
    TooLarge {
        needed_mib: u64,
        available_mib: u64,
        what: String,
        hint: String,
    },
    /// The surface could not be triangulated into a valid torus.
    #[error("triangulation failed: {0}")]
    Triangulation(String),
    /// An output could not be encoded.
    #[error("writing {what}: {message}")]
    Encode { what: String, message: String },
    /// A run directory, or one of its files, cannot be read back: `path` names the directory or
    /// file and `message` what is wrong with it (with a line number where there is one).
    #[error("{}: {message}", path.display())]
    RunFile { path: PathBuf, message: String },
    /// The output directory cannot be used.
    #[error("output directory {}: {message}", path.display())]
    OutputDir { path: PathBuf, message: String },
}

impl Error {
    /// Shorthand for [`Error::InvalidField`].
    pub fn field(
        field: impl Into<String>,
        value: impl ToString,
        expected: impl Into<String>,
    ) -> Self {
        Error::InvalidField {
            field: field.into(),
            value: value.to_string(),
            expected: expected.into(),
        }
    }

    /// Shorthand for [`Error::Io`].
    pub fn io(action: &'static str, path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            action,
            path: path.into(),
            source,
        }
    }
}

/// The library's result type.
pub type Result<T, E = Error> = std::result::Result<T, E>;
