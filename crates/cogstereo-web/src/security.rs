//! The security model (docs/web.md): loopback by default; any other address only with
//! `--allow-remote`, and then a token on every request. Requests never name files.

use crate::error::WebError;
use axum::extract::{Request, State};
use axum::http::header::AUTHORIZATION;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use rand::RngCore;
use std::net::SocketAddr;
use std::sync::Arc;
use subtle::ConstantTimeEq;

/// The query parameter that carries the token where a header cannot (an `<img>`, an
/// `EventSource`).
pub const TOKEN_QUERY: &str = "token";
/// Random bytes in a generated token (hex: twice as many characters).
const TOKEN_BYTES: usize = 24;

/// Refuses an address that is not loopback unless remote access was asked for.
pub fn check_address(addr: SocketAddr, allow_remote: bool) -> Result<(), WebError> {
    if addr.ip().is_loopback() || allow_remote {
        Ok(())
    } else {
        Err(WebError::Start(format!(
            "refusing to listen on {addr}: it is not a loopback address, so other machines could \
             reach the server; give --allow-remote to allow it (every request then needs the token)"
        )))
    }
}

/// A fresh random token, hex.
pub fn new_token() -> String {
    let mut bytes = [0u8; TOKEN_BYTES];
    rand::rng().fill_bytes(&mut bytes);
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The token a request carries: `Authorization: Bearer T`, or `?token=T`.
fn presented(req: &Request) -> Option<String> {
    let header = req
        .headers()
        .get(AUTHORIZATION)
        .and_then(|v| v.to_str().ok())
        .and_then(|v| v.strip_prefix("Bearer "))
        .map(str::to_string);
    header.or_else(|| {
        req.uri().query().and_then(|q| {
            q.split('&')
                .filter_map(|kv| kv.split_once('='))
                .find(|(k, _)| *k == TOKEN_QUERY)
                .map(|(_, v)| v.to_string())
        })
    })
}

/// Middleware: every request must carry `token` (when there is one).
pub async fn require_token(State(token): State<Arc<Option<String>>>, req: Request, next: Next) -> Response {
    let Some(expected) = token.as_ref() else {
        return next.run(req).await;
    };
    match presented(&req) {
        Some(t) if bool::from(t.as_bytes().ct_eq(expected.as_bytes())) => next.run(req).await,
        Some(_) => WebError::Unauthorized("the token is wrong".into()).into_response(),
        None => WebError::Unauthorized(
            "this server needs its token (printed when it started): Authorization: Bearer TOKEN, or ?token=TOKEN"
                .into(),
        )
        .into_response(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_loopback_without_allow_remote() {
        let local: SocketAddr = "127.0.0.1:8080".parse().unwrap();
        let v6: SocketAddr = "[::1]:8080".parse().unwrap();
        let any: SocketAddr = "0.0.0.0:8080".parse().unwrap();
        assert!(check_address(local, false).is_ok());
        assert!(check_address(v6, false).is_ok());
        let refused = check_address(any, false).unwrap_err().to_string();
        assert!(
            refused.contains("--allow-remote") && refused.contains("0.0.0.0:8080"),
            "{refused}"
        );
        assert!(check_address(any, true).is_ok());
    }

    #[test]
    fn tokens_are_fresh_and_long() {
        let (a, b) = (new_token(), new_token());
        assert_ne!(a, b);
        assert_eq!(a.len(), 2 * TOKEN_BYTES);
    }
}
