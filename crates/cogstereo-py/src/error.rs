//! The errors of the bindings, and how they reach Python: every one is a `cogstereo.Error`
//! (a `ValueError`) whose message is the one the CLI prints, without its `error: ` prefix.

use pyo3::PyErr;

pyo3::create_exception!(
    cogstereo,
    Error,
    pyo3::exceptions::PyValueError,
    "A bad input or a failed computation; the message is the one the cogstereo CLI prints."
);

/// Everything that can go wrong in a call from Python.
#[derive(Debug, thiserror::Error)]
pub enum BindError {
    #[error(transparent)]
    Core(#[from] cogstereo::Error),

    #[error(transparent)]
    Store(#[from] cogstereo_store::StoreError),

    #[error(transparent)]
    Stream(#[from] cogstereo_stream::StreamError),

    /// An argument that is not what the function takes (a numpy array of the wrong dtype or
    /// shape, a rect that is not four integers, an unknown option).
    #[error("{name}: {reason}")]
    Argument { name: String, reason: String },

    /// A lower error with what was being done, as the CLI's `with_context` joins it.
    #[error("{context}: {error}")]
    Context { context: String, error: Box<BindError> },

    #[error("cannot serialise the result: {0}")]
    Json(#[from] serde_json::Error),
}

impl BindError {
    /// A bad argument `name`.
    pub fn argument(name: impl Into<String>, reason: impl Into<String>) -> Self {
        Self::Argument {
            name: name.into(),
            reason: reason.into(),
        }
    }
}

/// Adds what was being done to an error, as `anyhow::Context` does in the CLI.
pub trait Context<T> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T>;
}

impl<T, E: Into<BindError>> Context<T> for std::result::Result<T, E> {
    fn context(self, what: impl FnOnce() -> String) -> Result<T> {
        self.map_err(|e| BindError::Context {
            context: what(),
            error: Box::new(e.into()),
        })
    }
}

impl From<BindError> for PyErr {
    fn from(e: BindError) -> Self {
        Error::new_err(e.to_string())
    }
}

/// Result with the bindings' [`BindError`].
pub type Result<T> = std::result::Result<T, BindError>;
