//! The security model through the router: only embedded assets (traversal is a 404); a Host
//! that does not name the server, a write from another origin, a request without the token and
//! a preflight each refused with its reason, and the page's own requests let through; the
//! token on every request with --allow-remote; uploads limited in bytes and in pixels; and two
//! tabs teaching at once losing nothing.
#![allow(clippy::unwrap_used, clippy::expect_used)]

mod support;

use axum::body::Body;
use axum::http::{Request, StatusCode};
use cogstereo_web::Limits;
use support::{get, learn_upload, multipart, not_found, post_form, rect_text, request, send, serve};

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
    let outside = [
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
    ];
    not_found(&s.router, &outside).await;
}

#[tokio::test]
async fn with_allow_remote_every_request_needs_the_token() {
    let s = serve(Limits::default(), Some("s3cret"));
    for path in [
        "/",
        "/assets/app.js",
        "/api/health",
        "/api/openapi.json",
        "/api/entities",
        "/nowhere",
    ] {
        let bare = |uri: String| send(&s.bare, request("GET", &uri, &[], Body::empty()));
        assert_eq!(bare(path.to_string()).await.status, StatusCode::UNAUTHORIZED, "{path}");
        assert_eq!(
            bare(format!("{path}?token=wrong")).await.status,
            StatusCode::UNAUTHORIZED,
            "{path}"
        );
    }
    let bare = |uri: &str, headers: &[(&str, &str)]| send(&s.bare, request("GET", uri, headers, Body::empty()));
    assert_eq!(bare("/api/health?token=s3cret", &[]).await.status, StatusCode::OK);
    let page = bare("/?token=s3cret", &[]).await;
    assert_eq!(page.status, StatusCode::OK);
    assert!(String::from_utf8(page.bytes).unwrap().contains(r#"content="s3cret""#));
    assert_eq!(
        bare("/api/health", &[("authorization", "Bearer s3cret")]).await.status,
        StatusCode::OK
    );
    assert_eq!(
        bare("/api/health", &[("x-cogstereo-token", "s3cret")]).await.status,
        StatusCode::OK
    );
    assert_eq!(
        bare("/api/health", &[("x-cogstereo-token", "s3cre")]).await.status,
        StatusCode::UNAUTHORIZED
    );
    let rect = rect_text(s.buoy);
    let (ct, body) = multipart(&[("frame", "0"), ("label", "x"), ("rect", &rect)], &[]);
    let unauthorised = send(
        &s.bare,
        request("POST", "/api/learn", &[("content-type", &ct)], Body::from(body)),
    )
    .await;
    assert_eq!(unauthorised.status, StatusCode::UNAUTHORIZED);
    assert!(unauthorised.json()["error"].as_str().unwrap().contains("token"));
}

/// The error a refused request names, and its status.
async fn refused(s: &support::Served, req: Request<Body>) -> (StatusCode, String) {
    let r = send(&s.bare, req).await;
    let reason = r.json()["error"].as_str().unwrap().to_string();
    (r.status, reason)
}

/// What the knowledge base holds, as `cogstereo kb export` writes it.
fn export(s: &support::Served) -> String {
    cogstereo_store::KnowledgeBase::open_read_only(&s.app.kb)
        .unwrap()
        .export()
        .unwrap()
        .to_json()
        .unwrap()
}

/// Teaches the buoy as the page does; the knowledge base then holds one lesson to undo.
async fn teach_the_buoy(s: &support::Served) {
    support::learn_on_frame(&s.router, 0, "buoy", s.buoy).await;
}

#[tokio::test]
async fn a_host_that_does_not_name_the_server_is_refused() {
    let s = serve(Limits::default(), None);
    let token = s.token.clone();
    for host in [
        "evil.example:8080",
        "evil.example",
        "127.0.0.1:8081",
        "localhost.evil.example:8080",
    ] {
        for path in ["/", "/api/entities", "/api/export", "/api/health"] {
            let req = Request::get(path)
                .header("host", host)
                .header("x-cogstereo-token", &token)
                .body(Body::empty())
                .unwrap();
            let (status, reason) = refused(&s, req).await;
            assert_eq!(status, StatusCode::MISDIRECTED_REQUEST, "{host} {path}");
            assert!(
                reason.contains(host) && reason.contains("does not name this server"),
                "{reason}"
            );
        }
    }
    let (status, reason) = refused(&s, Request::get("/api/health").body(Body::empty()).unwrap()).await;
    assert_eq!(status, StatusCode::MISDIRECTED_REQUEST, "{reason}");
    for host in ["127.0.0.1:8080", "localhost:8080", "[::1]:8080"] {
        let req = Request::get("/api/health")
            .header("host", host)
            .body(Body::empty())
            .unwrap();
        assert_eq!(send(&s.bare, req).await.status, StatusCode::OK, "{host}");
    }
}

#[tokio::test]
async fn writes_from_another_origin_are_refused_and_change_nothing() {
    let s = serve(Limits::default(), None);
    teach_the_buoy(&s).await;
    let before = export(&s);
    let rect = rect_text(s.buoy);
    let token = s.token.clone();
    for from in [
        ("origin", "http://evil.example"),
        ("origin", "http://127.0.0.1:9999"),
        ("origin", "null"),
        ("referer", "http://evil.example/attack.html"),
        ("sec-fetch-site", "cross-site"),
    ] {
        // Even with the token: another site's page must not write through a user's browser.
        let (ct, body) = multipart(&[("frame", "0"), ("label", "evil"), ("rect", &rect)], &[]);
        let empty = |method, uri| request(method, uri, &[from, ("x-cogstereo-token", &token)], Body::empty());
        let writes = [
            request(
                "POST",
                "/api/learn",
                &[from, ("content-type", &ct), ("x-cogstereo-token", &token)],
                Body::from(body),
            ),
            empty("POST", "/api/undo"),
            empty("DELETE", "/api/entities/buoy"),
            request(
                "POST",
                "/api/entities/buoy/rename",
                &[
                    from,
                    ("content-type", "application/json"),
                    ("x-cogstereo-token", &token),
                ],
                Body::from(r#"{"to":"evil"}"#),
            ),
            empty("PUT", "/api/player"),
            empty("PATCH", "/api/player"),
        ];
        for req in writes {
            let what = format!("{} {}", req.method(), req.uri());
            let (status, reason) = refused(&s, req).await;
            assert_eq!(status, StatusCode::FORBIDDEN, "{what} {from:?}: {reason}");
            assert!(reason.contains("another origin"), "{reason}");
        }
    }
    assert_eq!(export(&s), before, "the knowledge base is unchanged");
}

#[tokio::test]
async fn without_the_token_nothing_private_is_read_or_written() {
    let s = serve(Limits::default(), None);
    teach_the_buoy(&s).await;
    let before = export(&s);
    let rect = rect_text(s.buoy);
    let session = get(&s.router, "/api/entities/buoy").await.json()["sessions"][0]["id"]
        .as_i64()
        .unwrap();
    let sample = format!("/api/sessions/{session}/samples/0");
    assert_eq!(
        get(&s.router, &sample).await.status,
        StatusCode::OK,
        "the page sees its samples"
    );
    // As curl sends them: no Origin, no Referer, no token (or a wrong one).
    for token in [None, Some("wrong"), Some("")] {
        let auth: Vec<(&str, &str)> = token.map(|t| ("x-cogstereo-token", t)).into_iter().collect();
        let (ct, body) = multipart(&[("frame", "0"), ("label", "evil"), ("rect", &rect)], &[]);
        let mut learn = auth.clone();
        learn.push(("content-type", &ct));
        let asks = [
            request("POST", "/api/learn", &learn, Body::from(body)),
            request("POST", "/api/undo", &auth, Body::empty()),
            request("DELETE", "/api/sessions/1", &auth, Body::empty()),
            request("GET", "/api/export", &auth, Body::empty()),
            request("GET", "/api/entities", &auth, Body::empty()),
            request("GET", "/api/entities/buoy", &auth, Body::empty()),
            request("GET", &sample, &auth, Body::empty()),
            request("GET", "/api/frames/0/detections", &auth, Body::empty()),
            request("GET", "/api/frames/0.png", &auth, Body::empty()),
            request("GET", "/api/events", &auth, Body::empty()),
        ];
        for req in asks {
            let what = format!("{} {} {token:?}", req.method(), req.uri());
            let (status, reason) = refused(&s, req).await;
            assert_eq!(status, StatusCode::UNAUTHORIZED, "{what}: {reason}");
            assert!(reason.contains("token"), "{reason}");
        }
    }
    // The cookie is sent with every request to this host, another port's page's included:
    // it counts only on a read of this page, never on a write.
    let cookie = format!("cogstereo-token-8080={}", s.token);
    let cookie_only = [("cookie", cookie.as_str()), ("sec-fetch-site", "same-origin")];
    assert_eq!(
        send(&s.bare, request("POST", "/api/undo", &cookie_only, Body::empty()))
            .await
            .status,
        StatusCode::UNAUTHORIZED
    );
    let sibling = [("cookie", cookie.as_str()), ("sec-fetch-site", "same-site")];
    for path in ["/api/export", sample.as_str()] {
        assert_eq!(
            send(&s.bare, request("GET", path, &sibling, Body::empty()))
                .await
                .status,
            StatusCode::UNAUTHORIZED,
            "{path}"
        );
        assert_eq!(
            send(&s.bare, request("GET", path, &cookie_only, Body::empty()))
                .await
                .status,
            StatusCode::OK,
            "{path}"
        );
    }
    assert_eq!(export(&s), before, "the knowledge base is unchanged");
    // What holds nothing private needs no token.
    for path in [
        "/",
        "/assets/app.js",
        "/assets/style.css",
        "/api/health",
        "/api/openapi.json",
    ] {
        assert_eq!(
            send(&s.bare, request("GET", path, &[], Body::empty())).await.status,
            StatusCode::OK,
            "{path}"
        );
    }
}

#[tokio::test]
async fn preflights_are_refused_and_no_cors_header_is_sent() {
    let s = serve(Limits::default(), None);
    for path in ["/api/learn", "/api/export", "/"] {
        let req = request(
            "OPTIONS",
            path,
            &[
                ("origin", "http://evil.example"),
                ("access-control-request-method", "POST"),
            ],
            Body::empty(),
        );
        let (status, reason) = refused(&s, req).await;
        assert_eq!(status, StatusCode::FORBIDDEN, "{path}");
        assert!(reason.contains("OPTIONS") && reason.contains("CORS"), "{reason}");
    }
    for req in [
        request("GET", "/", &[("origin", "http://evil.example")], Body::empty()),
        request(
            "GET",
            "/api/entities",
            &[("origin", "http://evil.example"), ("x-cogstereo-token", &s.token)],
            Body::empty(),
        ),
        request(
            "OPTIONS",
            "/api/entities",
            &[("origin", "http://evil.example")],
            Body::empty(),
        ),
        request("POST", "/api/undo", &[("origin", "http://evil.example")], Body::empty()),
    ] {
        let res = tower::ServiceExt::oneshot(s.bare.clone(), req).await.unwrap();
        let h = res.headers();
        assert!(!h.keys().any(|k| k.as_str().starts_with("access-control-")), "{h:?}");
        assert_eq!(h["cross-origin-resource-policy"], "same-origin");
        assert_eq!(h["x-frame-options"], "DENY");
    }
}

#[tokio::test]
async fn the_page_on_its_own_origin_works_with_the_token_it_is_given() {
    let s = serve(Limits::default(), None);
    // The page, as the browser asks for it: the token in its HTML and in a cookie of its own.
    let res = tower::ServiceExt::oneshot(
        s.bare.clone(),
        request("GET", "/", &[("sec-fetch-site", "none")], Body::empty()),
    )
    .await
    .unwrap();
    assert_eq!(res.status(), StatusCode::OK);
    let set_cookie = res.headers()["set-cookie"].to_str().unwrap().to_string();
    assert!(
        set_cookie.contains("HttpOnly") && set_cookie.contains("SameSite=Strict"),
        "{set_cookie}"
    );
    assert!(res.headers()["content-security-policy"]
        .to_str()
        .unwrap()
        .contains("frame-ancestors 'none'"));
    let html = String::from_utf8(
        http_body_util::BodyExt::collect(res.into_body())
            .await
            .unwrap()
            .to_bytes()
            .to_vec(),
    )
    .unwrap();
    let token = html
        .split(r#"name="cogstereo-token" content=""#)
        .nth(1)
        .unwrap()
        .split('"')
        .next()
        .unwrap();
    assert_eq!(token, s.token);
    let cookie = set_cookie.split(';').next().unwrap().to_string();
    // Its scripts' writes: Origin and the header, as Chromium sends them.
    let own = |extra: &[(&'static str, &str)]| {
        let mut h = vec![
            ("origin", support::ORIGIN),
            ("referer", "http://127.0.0.1:8080/"),
            ("sec-fetch-site", "same-origin"),
            ("cookie", cookie.as_str()),
            ("x-cogstereo-token", token),
        ];
        h.extend_from_slice(extra);
        h.into_iter().map(|(k, v)| (k, v.to_string())).collect::<Vec<_>>()
    };
    let rect = rect_text(s.buoy);
    let (ct, body) = multipart(&[("frame", "0"), ("label", "buoy"), ("rect", &rect)], &[]);
    let h = own(&[("content-type", &ct)]);
    let h: Vec<(&str, &str)> = h.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let learnt = send(&s.bare, request("POST", "/api/learn", &h, Body::from(body))).await;
    assert_eq!(
        learnt.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&learnt.bytes)
    );
    // Its images and its export link: the cookie only, same origin.
    let session = learnt.json()["learnt"]["session"].as_i64().unwrap();
    let img = [
        ("cookie", cookie.as_str()),
        ("sec-fetch-site", "same-origin"),
        ("referer", "http://127.0.0.1:8080/"),
    ];
    for path in [
        format!("/api/sessions/{session}/samples/0"),
        "/api/export".into(),
        "/api/frames/0.png".into(),
    ] {
        assert_eq!(
            send(&s.bare, request("GET", &path, &img, Body::empty())).await.status,
            StatusCode::OK,
            "{path}"
        );
    }
    let h = own(&[]);
    let h: Vec<(&str, &str)> = h.iter().map(|(k, v)| (*k, v.as_str())).collect();
    let undone = send(&s.bare, request("POST", "/api/undo", &h, Body::empty())).await;
    assert_eq!(
        undone.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&undone.bytes)
    );
    // A script on loopback: no Origin, no Referer, the token from --token-file.
    let script = send(
        &s.bare,
        request(
            "GET",
            "/api/entities",
            &[("authorization", &format!("Bearer {token}"))],
            Body::empty(),
        ),
    )
    .await;
    assert_eq!(script.status, StatusCode::OK);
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
    let png = s.left_png.clone();
    let r = post_form(&s.router, "/api/recognize", &[], &[("image", "a.png", &png)]).await;
    assert_eq!(r.status, StatusCode::PAYLOAD_TOO_LARGE);
    let r = learn_upload(&s, "x").await;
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
