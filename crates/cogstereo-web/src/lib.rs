//! # cogstereo-web
//!
//! cogstereo's local web UI, served by the binary itself: `cogstereo serve`. Four
//! pages in one embedded document (no CDN, no Node at run time): **Live** plays the source with
//! each detection's box, label, track, possibility and Z over the left image, the matched box
//! over the right one, a bird's-eye plot of the 3D points and the ms per frame; **Teach** learns
//! a box drawn with the mouse as one session; **Knowledge** lists entities, sessions and samples
//! and renames, forgets and exports; **Inspect** shows why one detection was decided.
//!
//! The JSON API lives under `/api` ([`api`]), described by the OpenAPI 3 document at
//! `/api/openapi.json`; live updates are server-sent events at `/api/events`. The security model
//! ([`security`], docs/web.md): loopback by default, any other address only with
//! `--allow-remote`; the `Host` must name the server, writes come only from its own page, and
//! a per-run token guards every write and private read (with `--allow-remote`, every request);
//! no request names a file; uploads are limited in bytes and in pixels; every write is one of
//! the store's transactions.

pub mod api;
pub mod assets;
pub mod dto;
pub mod error;
pub mod frames;
pub mod inspect;
pub mod security;
pub mod state;
pub mod teach;

pub use error::{Result, WebError};
pub use frames::{Frames, Pair};
pub use security::{Access, Policy};
pub use state::{App, Limits, ServeConfig, DEFAULT_MAX_PIXELS, DEFAULT_MAX_UPLOAD_BYTES};

use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post};
use axum::Router;
use std::sync::Arc;

/// Slack above the upload limit for the multipart form's other fields and boundaries.
const FORM_OVERHEAD_BYTES: usize = 64 * 1024;

/// The whole site: the page, its assets, the API; every request through the policy's check.
pub fn router(app: Arc<App>, policy: Policy) -> Router {
    let limit = app.limits.max_upload_bytes + FORM_OVERHEAD_BYTES;
    Router::new()
        .route("/", get(assets::index))
        .route("/assets/{name}", get(assets::asset))
        .route("/api/openapi.json", get(api::openapi))
        .route("/api/health", get(api::health))
        .route("/api/source", get(api::source))
        .route("/api/entities", get(api::entities))
        .route("/api/entities/{label}", get(api::entity).delete(api::forget_entity))
        .route("/api/entities/{label}/rename", post(api::rename))
        .route("/api/sessions/{id}", axum::routing::delete(api::forget_session))
        .route("/api/sessions/{id}/samples/{j}", get(api::sample_image))
        .route("/api/export", get(api::export))
        .route("/api/undo", post(api::undo))
        .route("/api/learn", post(api::learn))
        .route("/api/recognize", post(api::recognize))
        .route("/api/frames/{i}", get(api::frame_png))
        .route("/api/frames/{i}/detections", get(api::frame_detections))
        .route("/api/frames/{i}/inspect", get(api::frame_inspect))
        .route("/api/player", get(api::player).post(api::control_player))
        .route("/api/events", get(api::events))
        .fallback(|| async { WebError::NotFound("no such page or API path".into()) })
        .layer(DefaultBodyLimit::max(limit))
        .with_state(Arc::clone(&app))
        .layer(axum::middleware::from_fn_with_state(
            Arc::new(policy),
            security::enforce,
        ))
}

/// Serves `app` on `listener` until Ctrl-C; the player runs beside it.
pub async fn serve(app: Arc<App>, policy: Policy, listener: tokio::net::TcpListener) -> std::io::Result<()> {
    tokio::spawn(api::play(Arc::clone(&app)));
    axum::serve(listener, router(app, policy))
        .with_graceful_shutdown(async {
            // Without a Ctrl-C handler the server runs until killed.
            if tokio::signal::ctrl_c().await.is_err() {
                std::future::pending::<()>().await;
            }
        })
        .await
}

/// `cogstereo serve`: checks the address, binds it, prints `listening on http://ADDR` as the
/// first line on stderr and the token on the second (written to the token file too, when
/// asked), and serves until Ctrl-C.
pub fn run(config: ServeConfig, access: Access) -> Result<()> {
    access.check()?;
    let token = access.token.clone().unwrap_or_else(security::new_token);
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .enable_all()
        .build()
        .map_err(|e| WebError::Start(format!("cannot start the server's runtime: {e}")))?;
    let app = Arc::new(App::new(config)?);
    let addr = access.addr;
    runtime.block_on(async move {
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| WebError::Start(format!("cannot listen on {addr}: {e}")))?;
        let bound = listener
            .local_addr()
            .map_err(|e| WebError::Start(format!("cannot read the address bound: {e}")))?;
        if let Some(path) = &access.token_file {
            security::write_token_file(path, &token)?;
        }
        eprintln!("listening on http://{bound}");
        if access.allow_remote {
            eprintln!("every request needs the token: open http://{bound}/?token={token}");
        } else {
            eprintln!(
                "token {token}: the page gets it by itself; a script sends it as {}: TOKEN",
                security::TOKEN_HEADER
            );
        }
        let policy = Policy::new(bound, token, access.allow_remote, &access.allow_hosts);
        serve(app, policy, listener)
            .await
            .map_err(|e| WebError::Internal(format!("the server stopped: {e}")))
    })
}
