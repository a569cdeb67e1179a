//! The security model through the router: only embedded assets (traversal is a 404), the token
//! on every request when one is set, uploads limited in bytes and in pixels, and two tabs
//! teaching at once losing nothing.

mod support;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use cogstereo_web::Limits;
use support::{get, post_form, rect_text, send, serve};

#[tokio::test]
async fn only_the_embedded_assets_are_served() {
    let s = serve(Limits::default(), None);
    let page = get(&s.router, "/").await;
    assert_eq!(page.status, StatusCode::OK);
    let html = String::from_utf8(page.bytes).unwrap();
    assert!(html.contains("/assets/app.js") && !html.contains("http://") && !html.contains("https://"));
    for asset in ["/assets/app.js", "/assets/style.css"] {
        let r = get(&s.router, asset).await;
        assert_eq!(r.status, StatusCode::OK, "{asset}");
        let text = String::from_utf8(r.bytes).unwrap();
        assert!(
            !text.contains("https://") && !text.contains("http://"),
            "{asset} loads nothing from elsewhere"
        );
    }
    for path in [
        "/assets/../Cargo.toml",
        "/assets/..%2f..%2fCargo.toml",
        "/assets/%2e%2e%2fsrc%2flib.rs",
        "/assets/%2e%2e/%2e%2e/Cargo.toml",
        "/../../etc/passwd",
        "/%2e%2e/%2e%2e/etc/passwd",
        "/assets/app.js%00.png",
        "/api/frames/..%2f..%2fetc%2fpasswd",
        "/etc/passwd",
        "/src/lib.rs",
    ] {
        let r = get(&s.router, path).await;
        assert_eq!(r.status, StatusCode::NOT_FOUND, "{path}");
    }
}

#[tokio::test]
async fn with_a_token_every_request_needs_it() {
    let s = serve(Limits::default(), Some("s3cret"));
    for path in [
        "/",
        "/assets/app.js",
        "/api/health",
        "/api/openapi.json",
        "/api/entities",
        "/nowhere",
    ] {
        assert_eq!(get(&s.router, path).await.status, StatusCode::UNAUTHORIZED, "{path}");
        assert_eq!(
            get(&s.router, &format!("{path}?token=wrong")).await.status,
            StatusCode::UNAUTHORIZED,
            "{path}"
        );
    }
    assert_eq!(get(&s.router, "/api/health?token=s3cret").await.status, StatusCode::OK);
    assert_eq!(get(&s.router, "/?token=s3cret").await.status, StatusCode::OK);
    let bearer = Request::get("/api/health")
        .header("authorization", "Bearer s3cret")
        .body(Body::empty())
        .unwrap();
    assert_eq!(send(&s.router, bearer).await.status, StatusCode::OK);
    let rect = rect_text(s.buoy);
    let unauthorised = post_form(
        &s.router,
        "/api/learn",
        &[("frame", "0"), ("label", "x"), ("rect", &rect)],
        &[],
    )
    .await;
    assert_eq!(unauthorised.status, StatusCode::UNAUTHORIZED);
    assert!(unauthorised.json()["error"].as_str().unwrap().contains("token"));
}

#[tokio::test]
async fn uploads_are_limited_in_bytes_and_pixels() {
    let small = Limits {
        max_upload_bytes: 10_000,
        ..Limits::default()
    };
    let s = serve(small, None);
    assert!(
        s.left_png.len() > 10_000 + 64 * 1024,
        "the test image must exceed the limit and its slack"
    );
    let rect = rect_text(s.buoy);
    let png = s.left_png.clone();
    let r = post_form(&s.router, "/api/recognize", &[], &[("image", "a.png", &png)]).await;
    assert_eq!(r.status, StatusCode::PAYLOAD_TOO_LARGE);
    let r = post_form(
        &s.router,
        "/api/learn",
        &[("label", "x"), ("rect", &rect)],
        &[("image", "a.png", &png)],
    )
    .await;
    assert_eq!(r.status, StatusCode::PAYLOAD_TOO_LARGE);

    let few_pixels = Limits {
        max_pixels: 100_000,
        ..Limits::default()
    };
    let s = serve(few_pixels, None);
    let r = post_form(&s.router, "/api/recognize", &[], &[("image", "a.png", &png)]).await;
    assert_eq!(r.status, StatusCode::PAYLOAD_TOO_LARGE);
    let msg = r.json()["error"].as_str().unwrap().to_string();
    assert!(msg.contains("480 x 360") && msg.contains("100000"), "{msg}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 4)]
async fn two_tabs_teaching_at_once_lose_nothing() {
    let s = serve(Limits::default(), None);
    let rect = rect_text(s.buoy);
    let teach = |label: &'static str| {
        let router = s.router.clone();
        let rect = rect.clone();
        tokio::spawn(async move {
            post_form(
                &router,
                "/api/learn",
                &[("frame", "0"), ("label", label), ("rect", &rect)],
                &[],
            )
            .await
        })
    };
    let (a, b, c) = (teach("buoy"), teach("buoy"), teach("float"));
    for r in [a.await.unwrap(), b.await.unwrap(), c.await.unwrap()] {
        assert_eq!(r.status, StatusCode::OK, "{}", String::from_utf8_lossy(&r.bytes));
    }
    let entities = get(&s.router, "/api/entities").await.json();
    let buoy = get(&s.router, "/api/entities/buoy").await.json();
    let positive = buoy["sessions"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|s| s["negative"] == false)
        .count();
    assert_eq!(positive, 2, "both lessons of 'buoy' are kept");
    assert_eq!(entities.as_array().unwrap().len(), 2, "{entities}");
}
