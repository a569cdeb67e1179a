//! The web crate's errors: each maps to one HTTP status and a JSON body `{"error": "..."}` that
//! names the input and the problem. Nothing a client sends makes a 5xx; only the server's own
//! failures (the knowledge base file, a worker thread) do.

use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use cogstereo_store::StoreError;
use serde::Serialize;

#[derive(Debug, thiserror::Error)]
pub enum WebError {
    /// The server cannot start (an address, a source, a knowledge base).
    #[error("{0}")]
    Start(String),
    #[error("{0}")]
    BadRequest(String),
    #[error("{0}")]
    NotFound(String),
    #[error("{0}")]
    Unauthorized(String),
    /// Refused whoever asks: a write from another origin, a CORS preflight.
    #[error("{0}")]
    Forbidden(String),
    /// The `Host` does not name this server (DNS rebinding).
    #[error("{0}")]
    MisdirectedHost(String),
    #[error("{0}")]
    TooLarge(String),
    /// Well-formed, but the pipeline or the store refuses it (a box outside the image, a label
    /// that is not valid).
    #[error("{0}")]
    Unprocessable(String),
    /// The knowledge base stayed locked past the busy timeout: try again.
    #[error("{0}")]
    Conflict(String),
    #[error("{0}")]
    Internal(String),
}

/// The body of every error response.
#[derive(Serialize, utoipa::ToSchema)]
pub struct ErrorBody {
    pub error: String,
}

impl WebError {
    pub fn status(&self) -> StatusCode {
        match self {
            WebError::BadRequest(_) => StatusCode::BAD_REQUEST,
            WebError::NotFound(_) => StatusCode::NOT_FOUND,
            WebError::Unauthorized(_) => StatusCode::UNAUTHORIZED,
            WebError::Forbidden(_) => StatusCode::FORBIDDEN,
            WebError::MisdirectedHost(_) => StatusCode::MISDIRECTED_REQUEST,
            WebError::TooLarge(_) => StatusCode::PAYLOAD_TOO_LARGE,
            WebError::Unprocessable(_) => StatusCode::UNPROCESSABLE_ENTITY,
            WebError::Conflict(_) => StatusCode::CONFLICT,
            WebError::Start(_) | WebError::Internal(_) => StatusCode::INTERNAL_SERVER_ERROR,
        }
    }
}

impl IntoResponse for WebError {
    fn into_response(self) -> Response {
        let body = ErrorBody {
            error: self.to_string(),
        };
        (self.status(), axum::Json(body)).into_response()
    }
}

impl From<StoreError> for WebError {
    fn from(e: StoreError) -> Self {
        let text = e.to_string();
        match e {
            StoreError::UnknownLabel { .. } | StoreError::UnknownSession { .. } => WebError::NotFound(text),
            StoreError::InvalidLabel { .. }
            | StoreError::InvalidSession { .. }
            | StoreError::IncompatibleConfig { .. }
            | StoreError::LabelExists { .. }
            | StoreError::Lesson { .. } => WebError::Unprocessable(text),
            StoreError::NoEntities { .. } => WebError::NotFound(text),
            StoreError::Busy { .. } => WebError::Conflict(text),
            _ => WebError::Internal(text),
        }
    }
}

impl From<cogstereo::Error> for WebError {
    /// The core refuses its input: a box outside the image, an image too small.
    fn from(e: cogstereo::Error) -> Self {
        WebError::Unprocessable(e.to_string())
    }
}

pub type Result<T, E = WebError> = std::result::Result<T, E>;
