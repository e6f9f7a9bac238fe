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
        /// Dotted TOML path of the offending value, such as `surface.alpha` or `beam.incident`.
        field: String,
        /// The value as given (or as read), formatted for the message.
        value: String,
        /// What the field accepts: a range, a list of choices, or the rule it breaks.
        expected: String,
    },
    /// The scene text is not valid TOML or does not match the schema (unknown keys, wrong types).
    #[error("scene {origin}: {message}")]
    SceneSyntax {
        /// Where the text came from: the scene file's path, or `"<default>"` for the built-in
        /// scene.
        origin: String,
        /// The TOML parser's message, naming the key and line; or why the file was not read
        /// in full (larger than [`crate::scene::MAX_SCENE_BYTES`], not UTF-8).
        message: String,
    },
    /// A file could not be read or written.
    #[error("{action} {}: {source}", path.display())]
    Io {
        /// What was being done, as a verb for the message: `"reading"`, `"writing"`,
        /// `"inspecting"`.
        action: &'static str,
        /// The file or directory acted on (as given; may be relative to the output directory).
        path: PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// The run would need more memory than the machine has.
    #[error(
        "run too large: it needs about {needed_mib} MiB but {available_mib} MiB is available ({what}); reduce {hint}"
    )]
    TooLarge {
        /// Estimated peak memory of the run or surface, in MiB (2^20 bytes).
        needed_mib: u64,
        /// Memory the command may use, in MiB: Linux `MemAvailable`, lowered to
        /// [`MEMORY_LIMIT_VAR`](crate::tile::MEMORY_LIMIT_VAR) when that is set.
        available_mib: u64,
        /// What the estimate was made for, such as the number of surface points and the table
        /// size.
        what: String,
        /// The scene keys to reduce to make it fit, such as `surface.points`.
        hint: String,
    },
    /// The surface could not be triangulated into a valid torus.
    #[error("triangulation failed: {0}")]
    Triangulation(String),
    /// An output could not be encoded.
    #[error("writing {what}: {message}")]
    Encode {
        /// The output being written, by file name: `"compare.json"`, `"table.csv"`, a plot.
        what: String,
        /// The encoder's message (serde_json, the EXR or PLY writer, plotters), or what in the
        /// data cannot be written (a value that is not finite, a tally whose channel count does
        /// not match the material).
        message: String,
    },
    /// A run directory, or one of its files, cannot be read back: `path` names the directory or
    /// file and `message` what is wrong with it (with a line number where there is one).
    #[error("{}: {message}", path.display())]
    RunFile {
        /// The run directory, or the file inside it, that cannot be read back.
        path: PathBuf,
        /// What is wrong with it, with a line number where there is one.
        message: String,
    },
    /// A heightmap file named by `surface.heightmap` cannot be used: it is missing, truncated,
    /// not in the format its name says, holds no pixels or NaN pixels the scene did not ask to
    /// fill, or carries an implausible pixel size.
    #[error("surface.heightmap = {}: {message}", path.display())]
    Heightmap {
        /// The heightmap file as the scene names it (relative to the scene file's directory).
        path: PathBuf,
        /// What is wrong with it, naming the header key, offset or pixel where there is one.
        message: String,
    },
    /// The output directory cannot be used.
    #[error("output directory {}: {message}", path.display())]
    OutputDir {
        /// The output directory as given.
        path: PathBuf,
        /// Why it cannot be used: not empty and not provably a previous output, not a
        /// directory, no final name component, or interrupted before it was installed.
        message: String,
    },
}

impl Error {
    /// The same error with an [`Error::InvalidField`]'s field renamed by `names` (pairs of
    /// library name and the name the caller knows it by, such as `("alphas", "--alphas")` on a
    /// command line); any other error, or a field not in `names`, is unchanged.
    pub fn with_field_names(self, names: &[(&str, &str)]) -> Self {
        match self {
            Error::InvalidField {
                field,
                value,
                expected,
            } => {
                let field = names
                    .iter()
                    .find(|(from, _)| *from == field)
                    .map_or(field, |(_, to)| (*to).to_string());
                Error::InvalidField {
                    field,
                    value,
                    expected,
                }
            }
            other => other,
        }
    }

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
