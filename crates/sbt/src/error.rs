//! The error type of the crate.

use thiserror::Error;

/// Everything that can go wrong when building or analysing a stochastic behavior tree.
///
/// Messages are lower case, without a final full stop, and name the offending value.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum SbtError {
    /// A leaf parameter (probability, rate, duration) is out of its domain.
    #[error("{name}: {message}")]
    Parameter {
        /// The parameter's name as in the tree JSON (`p_success`, `mu`, `nu`, ...).
        name: &'static str,
        /// What was expected and what was found.
        message: String,
    },
    /// The tree's structure is invalid (an empty control node, too deep a nesting).
    #[error("{}", with_path(path, message))]
    Structure {
        /// Path of the offending node (`children[0].children[1]`; empty for the root).
        path: String,
        /// What is wrong.
        message: String,
    },
    /// A flattened successor graph is invalid (a successor pointing backwards or out of range).
    #[error("invalid flattened tree: {0}")]
    Flat(String),
    /// A time grid (t_max, Δt) is invalid.
    #[error("invalid time grid: {0}")]
    Grid(String),
    /// A leaf kernel or a grid-given leaf law is invalid.
    #[error("invalid kernel: {0}")]
    Kernel(String),
    /// A generator or uniformization argument is invalid.
    #[error("invalid generator: {0}")]
    Generator(String),
    /// Tree JSON is malformed or one of its fields is invalid.
    #[error("{}", with_path(path, message))]
    Json {
        /// JSON path of the offending value (`children[0].children[1].p_success`; empty for the
        /// document itself).
        path: String,
        /// What was expected and what was found.
        message: String,
    },
    /// A numerical post-check failed (negative probability, lost mass, decreasing curve).
    #[error("numerical check failed: {0}")]
    Numerical(String),
    /// An option is out of range (number of Monte Carlo runs, averaging over an empty horizon).
    #[error("invalid option: {0}")]
    Option(String),
}

fn with_path(path: &str, message: &str) -> String {
    if path.is_empty() {
        message.to_owned()
    } else {
        format!("{path}: {message}")
    }
}

/// The crate's result type.
pub type Result<T, E = SbtError> = std::result::Result<T, E>;
