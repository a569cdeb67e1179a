//! The security model (docs/web.md), in one place: [`Policy::check`] runs before every request.
//!
//! - Loopback by default; any other address only with `--allow-remote`.
//! - The `Host` must name the server (a DNS-rebinding page names its own domain): 421.
//! - No CORS: an `OPTIONS` preflight is refused, and a write (any method but `GET`/`HEAD`)
//!   whose `Origin`, `Referer` or `Sec-Fetch-Site` says another origin sent it is refused: 403.
//! - A per-run secret, the token, on everything but the page, its assets, `/api/health` and
//!   `/api/openapi.json` (with `--allow-remote`: on everything): 401 without it. It counts from a
//!   header (`X-Cogstereo-Token`, `Authorization: Bearer`) or `?token=` always; from the page's
//!   cookie (sent by the browser by itself, so by other pages' requests too) only on a
//!   same-origin read: an `<img>` or the event stream of the page.
//!
//! Requests never name files.

use crate::error::WebError;
use axum::extract::{Request, State};
use axum::http::header::{self, HeaderMap, HeaderName, HeaderValue};
use axum::http::Method;
use axum::middleware::Next;
use axum::response::{IntoResponse, Response};
use rand::RngCore;
use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use subtle::ConstantTimeEq;

/// The query parameter that carries the token (a link to the page with `--allow-remote`).
pub const TOKEN_QUERY: &str = "token";
/// The header the page (and a script) sends the token in.
pub const TOKEN_HEADER: &str = "x-cogstereo-token";
/// The cookie set with the page, named per port: cookies are not kept apart by port.
const COOKIE_PREFIX: &str = "cogstereo-token-";
/// Random bytes in a generated token (hex: twice as many characters).
const TOKEN_BYTES: usize = 24;
/// What the page's HTML says where its token goes.
pub const TOKEN_PLACEHOLDER: &str = "{{TOKEN}}";
/// Paths served without the token on loopback: nothing private.
const PUBLIC_PATHS: &[&str] = &["/", "/api/health", "/api/openapi.json"];
/// The embedded assets' folder, public too.
const ASSETS_PREFIX: &str = "/assets/";
/// Added to every answer: no other page may frame this one (clickjacking), embed its answers
/// (`<img>`, `<script>`, no-cors `fetch`) or have them sniffed as another type.
const HARDENING: &[(&str, &str)] = &[
    ("x-frame-options", "DENY"),
    ("cross-origin-resource-policy", "same-origin"),
    ("x-content-type-options", "nosniff"),
    ("referrer-policy", "same-origin"),
];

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

/// Refuses a token (`--token`) that could not travel unchanged in a header, a cookie, a query
/// and the page's HTML: only ASCII letters, digits and `-._~`.
pub fn check_token(token: &str) -> Result<(), WebError> {
    let fits = |c: char| c.is_ascii_alphanumeric() || "-._~".contains(c);
    if !token.is_empty() && token.chars().all(fits) {
        Ok(())
    } else {
        Err(WebError::Start(format!(
            "--token {token:?}: use only ASCII letters, digits and - . _ ~ (it travels in a header, a cookie and a URL)"
        )))
    }
}

/// Writes the token to `path`, readable by its owner only (mode 0600), for scripts.
pub fn write_token_file(path: &Path, token: &str) -> Result<(), WebError> {
    let fail = |e: std::io::Error| WebError::Start(format!("--token-file {}: {e}", path.display()));
    let mut options = std::fs::OpenOptions::new();
    options.write(true).create(true).truncate(true);
    #[cfg(unix)]
    {
        use std::os::unix::fs::{OpenOptionsExt, PermissionsExt};
        options.mode(0o600);
        // An existing file keeps its mode through `open`: it is narrowed first.
        if path.exists() {
            std::fs::set_permissions(path, std::fs::Permissions::from_mode(0o600)).map_err(fail)?;
        }
    }
    use std::io::Write;
    let mut file = options.open(path).map_err(fail)?;
    writeln!(file, "{token}").map_err(fail)
}

/// How the server may be reached (`serve`'s `--addr`, `--allow-remote`, `--token`,
/// `--token-file`, `--allow-host`).
#[derive(Debug, Clone)]
pub struct Access {
    pub addr: SocketAddr,
    /// Any address, not only loopback; then every request needs the token.
    pub allow_remote: bool,
    /// The token; a fresh random one each run when `None`.
    pub token: Option<String>,
    /// Where to write the token for scripts (mode 0600).
    pub token_file: Option<PathBuf>,
    /// More names the `Host` may give besides the address bound (and, on loopback or every
    /// interface, `localhost`, `127.0.0.1`, `[::1]`).
    pub allow_hosts: Vec<String>,
}

impl Access {
    /// Checks the address, the token and the host names before anything is opened.
    pub fn check(&self) -> Result<(), WebError> {
        check_address(self.addr, self.allow_remote)?;
        if let Some(t) = &self.token {
            check_token(t)?;
        }
        for h in &self.allow_hosts {
            let fits = |c: char| c.is_ascii_alphanumeric() || "-.[]:".contains(c);
            if h.is_empty() || !h.chars().all(fits) {
                return Err(WebError::Start(format!(
                    "--allow-host {h:?}: give a host name or an address without the port (robot.local, 192.168.1.5)"
                )));
            }
        }
        Ok(())
    }
}

/// Who may ask what, fixed when the server has bound its address.
#[derive(Debug, Clone)]
pub struct Policy {
    /// The `Host` values that name this server, lower case (`127.0.0.1:8080`).
    hosts: Vec<String>,
    /// Any IP literal with the port names it too (bound to every interface).
    any_ip: bool,
    port: u16,
    token: String,
    /// Every request, the page included, needs the token (`--allow-remote`).
    everywhere: bool,
}

/// Why a request is refused before it reaches the API.
#[derive(Debug, Clone, PartialEq, Eq)]
enum Refusal {
    Host(String),
    Preflight,
    CrossOrigin { method: Method, from: String },
    NoToken,
    WrongToken,
}

impl Policy {
    /// The policy of a server bound to `bound` with `token`; `allow_remote` makes every request
    /// need the token; `allow_hosts` are more names the `Host` may give (a robot's `robot.local`).
    pub fn new(bound: SocketAddr, token: String, allow_remote: bool, allow_hosts: &[String]) -> Self {
        let port = bound.port();
        let ip = bound.ip();
        let mut names: Vec<String> = allow_hosts.iter().map(|h| h.to_ascii_lowercase()).collect();
        names.push(ip_host(ip));
        if ip.is_loopback() || ip.is_unspecified() {
            names.extend(["localhost", "127.0.0.1", "[::1]"].map(String::from));
        }
        // The address bound may be one of these.
        let mut seen = std::collections::HashSet::new();
        names.retain(|n| seen.insert(n.clone()));
        let mut hosts: Vec<String> = names.iter().map(|n| format!("{n}:{port}")).collect();
        // A browser leaves out the default port.
        if port == 80 {
            hosts.extend(names);
        }
        Self {
            hosts,
            any_ip: ip.is_unspecified(),
            port,
            token,
            everywhere: allow_remote,
        }
    }

    pub fn token(&self) -> &str {
        &self.token
    }

    /// Whether every request, the page included, needs the token (`--allow-remote`).
    pub fn everywhere(&self) -> bool {
        self.everywhere
    }

    fn cookie_name(&self) -> String {
        format!("{COOKIE_PREFIX}{}", self.port)
    }

    /// The `Set-Cookie` the page is served with: sent back only by requests of this site, never
    /// readable by a script.
    pub fn set_cookie(&self) -> String {
        format!(
            "{}={}; Path=/; HttpOnly; SameSite=Strict",
            self.cookie_name(),
            self.token
        )
    }

    /// Whether `host` (a `Host` header) names this server.
    fn names_us(&self, host: &str) -> bool {
        let host = host.to_ascii_lowercase();
        if self.hosts.contains(&host) {
            return true;
        }
        // Bound to every interface: any address of the machine, never a name (a rebinding
        // page's own domain).
        self.any_ip
            && host
                .rsplit_once(':')
                .filter(|(_, p)| p.parse() == Ok(self.port))
                .is_some_and(|(ip, _)| {
                    ip.trim_start_matches('[')
                        .trim_end_matches(']')
                        .parse::<IpAddr>()
                        .is_ok()
                })
    }

    /// Whether `origin` (`http://HOST`) is this server's own.
    fn our_origin(&self, origin: &str) -> bool {
        origin
            .to_ascii_lowercase()
            .strip_prefix("http://")
            .is_some_and(|host| self.names_us(host))
    }

    /// The other origin a request says it comes from, if any: `Sec-Fetch-Site` (set by the
    /// browser), then `Origin`, then the `Referer`'s origin.
    fn foreign_origin(&self, headers: &HeaderMap) -> Option<String> {
        let text = |name: HeaderName| {
            headers
                .get(name)
                .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned())
        };
        if let Some(site) = text(HeaderName::from_static("sec-fetch-site")) {
            if site == "cross-site" || site == "same-site" {
                let from = text(header::ORIGIN).or_else(|| text(header::REFERER).map(|r| origin_of(&r)));
                return Some(from.unwrap_or_else(|| format!("Sec-Fetch-Site: {site}")));
            }
        }
        if let Some(origin) = text(header::ORIGIN) {
            return (!self.our_origin(&origin)).then_some(origin);
        }
        let referer = origin_of(&text(header::REFERER)?);
        (!self.our_origin(&referer)).then_some(referer)
    }

    /// The token a request presents, and whether it came from the cookie only.
    fn presented(&self, req: &Request) -> Option<(String, bool)> {
        let headers = req.headers();
        let header_token = headers
            .get(TOKEN_HEADER)
            .and_then(|v| v.to_str().ok())
            .map(str::to_string)
            .or_else(|| {
                headers
                    .get(header::AUTHORIZATION)
                    .and_then(|v| v.to_str().ok())
                    .and_then(|v| v.strip_prefix("Bearer "))
                    .map(str::to_string)
            });
        let query_token = || {
            req.uri().query().and_then(|q| {
                q.split('&')
                    .filter_map(|kv| kv.split_once('='))
                    .find(|(k, _)| *k == TOKEN_QUERY)
                    .map(|(_, v)| v.to_string())
            })
        };
        let cookie_token = || {
            let name = self.cookie_name();
            headers
                .get_all(header::COOKIE)
                .iter()
                .filter_map(|v| v.to_str().ok())
                .flat_map(|v| v.split(';'))
                .filter_map(|kv| kv.trim().split_once('='))
                .find(|(k, _)| *k == name)
                .map(|(_, v)| v.to_string())
        };
        header_token
            .or_else(query_token)
            .map(|t| (t, false))
            .or_else(|| cookie_token().map(|t| (t, true)))
    }

    fn refusal(&self, req: &Request) -> Option<Refusal> {
        let host = req
            .headers()
            .get(header::HOST)
            .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned())
            .or_else(|| req.uri().authority().map(|a| a.to_string()));
        match host {
            Some(h) if self.names_us(&h) => {}
            other => return Some(Refusal::Host(other.unwrap_or_default())),
        }
        let method = req.method();
        if method == Method::OPTIONS {
            return Some(Refusal::Preflight);
        }
        let read = method == Method::GET || method == Method::HEAD;
        let foreign = self.foreign_origin(req.headers());
        if !read {
            if let Some(from) = foreign.clone() {
                return Some(Refusal::CrossOrigin {
                    method: method.clone(),
                    from,
                });
            }
        }
        let path = req.uri().path();
        if !self.everywhere && (PUBLIC_PATHS.contains(&path) || path.starts_with(ASSETS_PREFIX)) {
            return None;
        }
        // The cookie comes with every request of this site; it counts for this page's reads.
        let counts = |from_cookie: bool| !from_cookie || (read && foreign.is_none());
        match self.presented(req) {
            Some((t, from_cookie)) if counts(from_cookie) => {
                (!bool::from(t.as_bytes().ct_eq(self.token.as_bytes()))).then_some(Refusal::WrongToken)
            }
            _ => Some(Refusal::NoToken),
        }
    }

    /// Checks one request against the policy: `Ok` lets it through.
    pub fn check(&self, req: &Request) -> Result<(), WebError> {
        let Some(refusal) = self.refusal(req) else {
            return Ok(());
        };
        Err(match refusal {
            Refusal::Host(host) => WebError::MisdirectedHost(format!(
                "Host {host:?} does not name this server (it answers to {}); a page that rebinds its own name to this address is refused",
                self.hosts.join(", ")
            )),
            Refusal::Preflight => WebError::Forbidden(
                "OPTIONS: cross-origin requests are refused (this server sends no CORS headers)".into(),
            ),
            Refusal::CrossOrigin { method, from } => WebError::Forbidden(format!(
                "{method} from another origin ({from}) is refused: only this server's own page may change anything"
            )),
            Refusal::NoToken => WebError::Unauthorized(format!(
                "this request needs the server's token (printed when it started, or in --token-file): \
                 {TOKEN_HEADER}: TOKEN, Authorization: Bearer TOKEN, or ?{TOKEN_QUERY}=TOKEN"
            )),
            Refusal::WrongToken => WebError::Unauthorized("the token is wrong".into()),
        })
    }
}

/// `http://[::1]:8080` from an address; an IPv6 one in brackets.
fn ip_host(ip: IpAddr) -> String {
    match ip {
        IpAddr::V4(v4) => v4.to_string(),
        IpAddr::V6(v6) => format!("[{v6}]"),
    }
}

/// The origin (`scheme://authority`) of a URL such as a `Referer`.
fn origin_of(url: &str) -> String {
    match url.split_once("://") {
        Some((scheme, rest)) => {
            let authority = rest.split(['/', '?', '#']).next().unwrap_or_default();
            format!("{scheme}://{authority}")
        }
        None => url.to_string(),
    }
}

/// Adds the hardening headers to an answer.
fn harden(mut res: Response) -> Response {
    for (name, value) in HARDENING {
        res.headers_mut()
            .insert(HeaderName::from_static(name), HeaderValue::from_static(value));
    }
    res
}

/// Middleware: [`Policy::check`] on every request; the policy is handed on to the handlers
/// (the page puts its token in its HTML and its cookie).
pub async fn enforce(State(policy): State<Arc<Policy>>, mut req: Request, next: Next) -> Response {
    if let Err(refused) = policy.check(&req) {
        return harden(refused.into_response());
    }
    req.extensions_mut().insert(Arc::clone(&policy));
    harden(next.run(req).await)
}

#[cfg(test)]
mod tests {
    use super::*;
    use axum::body::Body;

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
        assert!(check_token(&a).is_ok());
        for bad in ["", "a b", "a;b", "\"x\"", "é"] {
            assert!(check_token(bad).is_err(), "{bad:?}");
        }
    }

    #[test]
    fn hosts_that_name_the_server() {
        let p = Policy::new("127.0.0.1:8080".parse().unwrap(), "t".into(), false, &[]);
        for ok in ["127.0.0.1:8080", "localhost:8080", "LOCALHOST:8080", "[::1]:8080"] {
            assert!(p.names_us(ok), "{ok}");
        }
        for no in [
            "evil.example:8080",
            "127.0.0.1:8081",
            "localhost",
            "127.0.0.1",
            "10.0.0.1:8080",
            "",
        ] {
            assert!(!p.names_us(no), "{no}");
        }
        let any = Policy::new("0.0.0.0:80".parse().unwrap(), "t".into(), true, &["robot.local".into()]);
        for ok in [
            "192.168.1.5:80",
            "[fe80::1]:80",
            "robot.local",
            "robot.local:80",
            "localhost",
        ] {
            assert!(any.names_us(ok), "{ok}");
        }
        for no in ["evil.example:80", "192.168.1.5:81", "rebind.example"] {
            assert!(!any.names_us(no), "{no}");
        }
    }

    #[test]
    fn the_origin_of_a_referer() {
        assert_eq!(origin_of("http://127.0.0.1:5/a/b?c#d"), "http://127.0.0.1:5");
        assert_eq!(origin_of("http://h:1?x"), "http://h:1");
        assert_eq!(origin_of("null"), "null");
    }

    fn request(method: &str, path: &str, headers: &[(&str, &str)]) -> Request {
        let mut b = Request::builder()
            .method(method)
            .uri(path)
            .header("host", "127.0.0.1:8080");
        for (k, v) in headers {
            b = b.header(*k, *v);
        }
        b.body(Body::empty()).unwrap()
    }

    #[test]
    fn the_cookie_counts_only_for_this_pages_reads() {
        let p = Policy::new("127.0.0.1:8080".parse().unwrap(), "t0k".into(), false, &[]);
        let cookie = ("cookie", "other=1; cogstereo-token-8080=t0k");
        let same = ("sec-fetch-site", "same-origin");
        assert_eq!(p.refusal(&request("GET", "/api/export", &[cookie, same])), None);
        // Another loopback port is the same site: its requests carry the cookie too.
        let sibling = [cookie, ("sec-fetch-site", "same-site")];
        assert_eq!(
            p.refusal(&request("GET", "/api/export", &sibling)),
            Some(Refusal::NoToken)
        );
        let referer = [cookie, ("referer", "http://127.0.0.1:9999/attack.html")];
        assert_eq!(
            p.refusal(&request("GET", "/api/export", &referer)),
            Some(Refusal::NoToken)
        );
        // A write needs the token in a header (or the query), never the cookie alone.
        assert_eq!(
            p.refusal(&request("POST", "/api/undo", &[cookie, same])),
            Some(Refusal::NoToken)
        );
        assert_eq!(
            p.refusal(&request("POST", "/api/undo", &[("x-cogstereo-token", "t0k")])),
            None
        );
        assert_eq!(
            p.refusal(&request("POST", "/api/undo", &[("x-cogstereo-token", "t0")])),
            Some(Refusal::WrongToken)
        );
    }

    #[test]
    fn writes_from_another_origin_are_refused_whatever_they_carry() {
        let p = Policy::new("127.0.0.1:8080".parse().unwrap(), "t0k".into(), false, &[]);
        let token = ("x-cogstereo-token", "t0k");
        for from in [
            ("origin", "http://evil.example"),
            ("origin", "null"),
            ("origin", "http://127.0.0.1:9999"),
            ("origin", "https://127.0.0.1:8080"),
            ("referer", "http://evil.example/page"),
            ("sec-fetch-site", "cross-site"),
        ] {
            for method in ["POST", "DELETE", "PUT", "PATCH"] {
                let refusal = p.refusal(&request(method, "/api/learn", &[token, from]));
                assert!(
                    matches!(refusal, Some(Refusal::CrossOrigin { .. })),
                    "{method} {from:?}: {refusal:?}"
                );
            }
        }
        let own = [
            token,
            ("origin", "http://localhost:8080"),
            ("referer", "http://localhost:8080/"),
        ];
        assert_eq!(p.refusal(&request("POST", "/api/learn", &own)), None);
        assert_eq!(
            p.refusal(&request("OPTIONS", "/api/learn", &own)),
            Some(Refusal::Preflight)
        );
    }
}
