//! The page's assets, embedded in the binary (no CDN, no Node at run time): hand-written HTML,
//! CSS and JavaScript without a build step. Only these names are served; anything else, `..` or
//! encoded traversal included, is a 404.

use crate::security::{Policy, TOKEN_PLACEHOLDER};
use axum::extract::{Extension, Path};
use axum::http::{header, StatusCode};
use axum::response::{IntoResponse, Response};
use std::sync::Arc;

/// One embedded file.
pub struct Asset {
    pub name: &'static str,
    pub content_type: &'static str,
    pub body: &'static str,
}

/// The whole embedded set.
pub const ASSETS: &[Asset] = &[
    Asset {
        name: "app.js",
        content_type: "text/javascript; charset=utf-8",
        body: include_str!("../assets/app.js"),
    },
    Asset {
        name: "style.css",
        content_type: "text/css; charset=utf-8",
        body: include_str!("../assets/style.css"),
    },
];

/// The page; its token goes where it says [`TOKEN_PLACEHOLDER`].
pub const INDEX: &str = include_str!("../assets/index.html");

/// The page loads nothing from elsewhere, and no other page may frame it.
const CSP: &str =
    "default-src 'self'; img-src 'self' blob: data:; style-src 'self'; script-src 'self'; frame-ancestors 'none'";

fn respond(content_type: &'static str, body: &'static str) -> Response {
    (
        [
            (header::CONTENT_TYPE, content_type),
            (header::CONTENT_SECURITY_POLICY, CSP),
        ],
        body,
    )
        .into_response()
}

/// The page, with this run's token in its HTML (for the headers of its requests) and in its
/// cookie (for its images and its event stream); never cached.
pub async fn index(Extension(policy): Extension<Arc<Policy>>) -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8".to_string()),
            (header::CONTENT_SECURITY_POLICY, CSP.to_string()),
            (header::CACHE_CONTROL, "no-store".to_string()),
            (header::SET_COOKIE, policy.set_cookie()),
        ],
        INDEX.replace(TOKEN_PLACEHOLDER, policy.token()),
    )
        .into_response()
}

pub async fn asset(Path(name): Path<String>) -> Response {
    match ASSETS.iter().find(|a| a.name == name) {
        Some(a) => respond(a.content_type, a.body),
        None => (StatusCode::NOT_FOUND, "no such asset").into_response(),
    }
}
