//! A served synthetic stereo pair (a red buoy on the sea, with its calibration) or the first
//! frames of its stream, and requests through the router without a socket.

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use axum::body::Body;
use axum::http::{HeaderValue, Method, Request, StatusCode};
use cogstereo::synthetic::{ObjectKind, Sequence, SequenceConfig};
use cogstereo::Rect;
use cogstereo_web::{App, Frames, Limits, Pair, Policy, ServeConfig};
use http_body_util::BodyExt;
use serde_json::Value;
use std::sync::Arc;
use tower::ServiceExt;

/// The address the served router is told it is bound to.
pub const HOST: &str = "127.0.0.1:8080";
/// Its origin, that of its page.
pub const ORIGIN: &str = "http://127.0.0.1:8080";
/// The token of a server on loopback (where no `--token` can be given, it is random).
pub const LOOPBACK_TOKEN: &str = "a1b2c3d4e5f6";

pub struct Served {
    pub dir: tempfile::TempDir,
    pub app: Arc<App>,
    /// Requests through it are sent as the page sends them: to its own `Host`, from its own
    /// origin, with the token.
    pub router: axum::Router,
    /// Requests through it are sent as they are written.
    pub bare: axum::Router,
    pub token: String,
    /// The red buoy's box in the left image.
    pub buoy: Rect,
    pub left_png: Vec<u8>,
}

/// The drifting buoy at 480 x 360 in a sequence of `length` frames, and the buoy's box in each
/// of the first `frames` left ones.
fn buoy_frames(length: usize, frames: usize) -> (Sequence, Vec<Rect>) {
    let mut c = SequenceConfig::drifting_buoys();
    (c.width, c.height, c.supersampling, c.frames) = (480, 360, 1, length);
    let seq = Sequence::new(c).unwrap();
    let boxes = (0..frames)
        .map(|i| {
            let f = seq.frame(i).unwrap();
            f.truth
                .iter()
                .find(|t| t.kind == ObjectKind::RedBuoy)
                .and_then(|t| t.rect_left)
                .unwrap()
        })
        .collect();
    (seq, boxes)
}

/// One synthetic pair served.
pub fn serve(limits: Limits, token: Option<&str>) -> Served {
    let dir = tempfile::tempdir().unwrap();
    let (seq, boxes) = buoy_frames(1, 1);
    let f = seq.frame(0).unwrap();
    let (left, right) = (dir.path().join("left.png"), dir.path().join("right.png"));
    f.scene.left.save(&left).unwrap();
    f.scene.right.save(&right).unwrap();
    let left_png = std::fs::read(&left).unwrap();
    let frames = Frames::Pair(Pair::open(left, right, Some(f.scene.rig.clone())).unwrap());
    served(dir, frames, boxes[0], left_png, limits, token)
}

/// The drifting buoy's first `frames` frames (of its 120: it approaches slowly) served as a
/// stream (a left/right folder), and the buoy's box in each.
pub fn serve_stream(frames: usize) -> (Served, Vec<Rect>) {
    let dir = tempfile::tempdir().unwrap();
    let (seq, boxes) = buoy_frames(SequenceConfig::drifting_buoys().frames, frames);
    for side in ["left", "right"] {
        std::fs::create_dir(dir.path().join(side)).unwrap();
    }
    for i in 0..frames {
        let f = seq.frame(i).unwrap();
        f.scene.left.save(dir.path().join(format!("left/{i:03}.png"))).unwrap();
        f.scene
            .right
            .save(dir.path().join(format!("right/{i:03}.png")))
            .unwrap();
    }
    let rig = seq.frame(0).unwrap().scene.rig;
    let source = cogstereo_stream::Source::open(dir.path(), Some(rig)).unwrap();
    let left_png = std::fs::read(dir.path().join("left/000.png")).unwrap();
    let served = served(dir, Frames::Stream(source), boxes[0], left_png, Limits::default(), None);
    (served, boxes)
}

/// `frames` served from a knowledge base in `dir`, with the default preset.
fn served(
    dir: tempfile::TempDir,
    frames: Frames,
    buoy: Rect,
    left_png: Vec<u8>,
    limits: Limits,
    token: Option<&str>,
) -> Served {
    let config = ServeConfig {
        kb: dir.path().join("kb.db"),
        frames,
        preset: cogstereo::pipeline::Preset::Default,
        stream: cogstereo_stream::StreamConfig {
            pipeline: cogstereo::pipeline::Preset::Default.config(),
            ..Default::default()
        },
        limits,
    };
    let app = Arc::new(App::new(config).unwrap());
    let remote = token.is_some();
    let token = token.unwrap_or(LOOPBACK_TOKEN).to_string();
    let bare = cogstereo_web::router(Arc::clone(&app), policy(&token, remote));
    Served {
        dir,
        app,
        router: as_the_page(bare.clone(), &token),
        bare,
        token,
        buoy,
        left_png,
    }
}

/// The policy of a server bound to [`HOST`].
pub fn policy(token: &str, remote: bool) -> Policy {
    Policy::new(HOST.parse().unwrap(), token.to_string(), remote, &[])
}

/// `router` with every request made as the page makes it (what it leaves unset): `Host` and,
/// for a write, `Origin` naming the server, `Sec-Fetch-Site: same-origin`, the token header.
pub fn as_the_page(router: axum::Router, token: &str) -> axum::Router {
    let token = HeaderValue::from_str(token).unwrap();
    router.layer(tower::util::MapRequestLayer::new(move |mut req: Request<Body>| {
        let write = !matches!(*req.method(), Method::GET | Method::HEAD);
        let h = req.headers_mut();
        h.entry("host").or_insert(HeaderValue::from_static(HOST));
        h.entry("sec-fetch-site")
            .or_insert(HeaderValue::from_static("same-origin"));
        h.entry("x-cogstereo-token").or_insert(token.clone());
        if write {
            h.entry("origin").or_insert(HeaderValue::from_static(ORIGIN));
        }
        req
    }))
}

/// A request to [`HOST`] with `headers` and nothing else.
pub fn request(method: &str, uri: &str, headers: &[(&str, &str)], body: Body) -> Request<Body> {
    let mut b = Request::builder().method(method).uri(uri).header("host", HOST);
    for (k, v) in headers {
        b = b.header(*k, *v);
    }
    b.body(body).unwrap()
}

pub fn rect_text(r: Rect) -> String {
    format!("{},{},{},{}", r.x, r.y, r.w, r.h)
}

/// A multipart form: text fields, and files as (name, file name, bytes).
pub fn multipart(texts: &[(&str, &str)], files: &[(&str, &str, &[u8])]) -> (String, Vec<u8>) {
    let boundary = "cogstereo-test-boundary";
    let mut body = Vec::new();
    for (name, value) in texts {
        body.extend(
            format!("--{boundary}\r\nContent-Disposition: form-data; name=\"{name}\"\r\n\r\n{value}\r\n").bytes(),
        );
    }
    for (name, file, bytes) in files {
        body.extend(
            format!("--{boundary}\r\nContent-Disposition: form-data; name=\"{name}\"; filename=\"{file}\"\r\nContent-Type: application/octet-stream\r\n\r\n").bytes(),
        );
        body.extend_from_slice(bytes);
        body.extend(b"\r\n");
    }
    body.extend(format!("--{boundary}--\r\n").bytes());
    (format!("multipart/form-data; boundary={boundary}"), body)
}

pub struct Reply {
    pub status: StatusCode,
    pub content_type: String,
    pub bytes: Vec<u8>,
}

impl Reply {
    pub fn json(&self) -> Value {
        serde_json::from_slice(&self.bytes)
            .unwrap_or_else(|e| panic!("not JSON ({e}): {}", String::from_utf8_lossy(&self.bytes)))
    }
}

pub async fn send(router: &axum::Router, req: Request<Body>) -> Reply {
    let res = router.clone().oneshot(req).await.unwrap();
    let status = res.status();
    let content_type = res
        .headers()
        .get("content-type")
        .and_then(|v| v.to_str().ok())
        .unwrap_or_default()
        .to_string();
    let bytes = res.into_body().collect().await.unwrap().to_bytes().to_vec();
    Reply {
        status,
        content_type,
        bytes,
    }
}

pub async fn get(router: &axum::Router, uri: &str) -> Reply {
    send(router, Request::get(uri).body(Body::empty()).unwrap()).await
}

pub async fn post_form(
    router: &axum::Router,
    uri: &str,
    texts: &[(&str, &str)],
    files: &[(&str, &str, &[u8])],
) -> Reply {
    let (ct, body) = multipart(texts, files);
    send(
        router,
        Request::post(uri)
            .header("content-type", ct)
            .body(Body::from(body))
            .unwrap(),
    )
    .await
}

/// Teaches `label` from `rect` on frame `frame`, as the page does: the answer, which must be OK.
pub async fn learn_on_frame(router: &axum::Router, frame: usize, label: &str, rect: Rect) -> Value {
    let (frame, rect) = (frame.to_string(), rect_text(rect));
    let texts = [("frame", frame.as_str()), ("label", label), ("rect", rect.as_str())];
    let r = post_form(router, "/api/learn", &texts, &[]).await;
    assert_eq!(r.status, StatusCode::OK, "{}", String::from_utf8_lossy(&r.bytes));
    r.json()
}

/// GETs each of `paths`, which must be 404; returns the replies.
pub async fn not_found(router: &axum::Router, paths: &[&str]) -> Vec<Reply> {
    let mut out = Vec::new();
    for path in paths {
        let r = get(router, path).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{path}");
        out.push(r);
    }
    out
}

/// Teaches the buoy as `label` from an upload of the served left image, as the page does.
pub async fn learn_upload(s: &Served, label: &str) -> Reply {
    let rect = rect_text(s.buoy);
    post_form(
        &s.router,
        "/api/learn",
        &[("label", label), ("rect", &rect)],
        &[("image", "a.png", &s.left_png)],
    )
    .await
}

pub async fn send_json(router: &axum::Router, method: &str, uri: &str, body: Value) -> Reply {
    send(
        router,
        Request::builder()
            .method(method)
            .uri(uri)
            .header("content-type", "application/json")
            .body(Body::from(body.to_string()))
            .unwrap(),
    )
    .await
}

pub fn iou(a: &Value, b: Rect) -> f64 {
    let v: Vec<usize> = serde_json::from_value(a.clone()).unwrap();
    Rect::new(v[0], v[1], v[2], v[3]).iou(&b)
}
