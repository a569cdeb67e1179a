//! A served synthetic stereo pair (a red buoy on the sea, with its calibration) and requests
//! through the router without a socket.

#![allow(dead_code)]

use axum::body::Body;
use axum::http::{Request, StatusCode};
use cogstereo::synthetic::{ObjectKind, Sequence, SequenceConfig};
use cogstereo::Rect;
use cogstereo_web::{App, Frames, Limits, Pair, ServeConfig};
use http_body_util::BodyExt;
use serde_json::Value;
use std::sync::Arc;
use tower::ServiceExt;

pub struct Served {
    pub dir: tempfile::TempDir,
    pub app: Arc<App>,
    pub router: axum::Router,
    /// The red buoy's box in the left image.
    pub buoy: Rect,
    pub left_png: Vec<u8>,
}

pub fn serve(limits: Limits, token: Option<&str>) -> Served {
    let dir = tempfile::tempdir().unwrap();
    let mut c = SequenceConfig::drifting_buoys();
    (c.width, c.height, c.supersampling, c.frames) = (480, 360, 1, 1);
    let seq = Sequence::new(c).unwrap();
    let f = seq.frame(0).unwrap();
    let (left, right) = (dir.path().join("left.png"), dir.path().join("right.png"));
    f.scene.left.save(&left).unwrap();
    f.scene.right.save(&right).unwrap();
    let buoy = f
        .truth
        .iter()
        .find(|t| t.kind == ObjectKind::RedBuoy)
        .and_then(|t| t.rect_left)
        .unwrap();
    let left_png = std::fs::read(&left).unwrap();
    let config = ServeConfig {
        kb: dir.path().join("kb.db"),
        frames: Frames::Pair(Pair::open(left, right, Some(f.scene.rig.clone())).unwrap()),
        preset: cogstereo::pipeline::Preset::Default,
        stream: cogstereo_stream::StreamConfig {
            pipeline: cogstereo::pipeline::Preset::Default.config(),
            ..Default::default()
        },
        limits,
        token: token.map(str::to_string),
    };
    let app = Arc::new(App::new(config).unwrap());
    let router = cogstereo_web::router(Arc::clone(&app), token.map(str::to_string));
    Served {
        dir,
        app,
        router,
        buoy,
        left_png,
    }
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
    let v: Vec<usize> = a
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_u64().unwrap() as usize)
        .collect();
    Rect::new(v[0], v[1], v[2], v[3]).iou(&b)
}
