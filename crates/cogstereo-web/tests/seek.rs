//! Seeking anywhere in a video served by the web UI: a 24-frame side-by-side video (ffmpeg's
//! test pattern, a frame counter on it) is played in order, then the player seeks back past
//! the 16 frames the server keeps decoded, and frame 2 is the same image as when it was first
//! played, and the pages hear of each frame sought. Without ffmpeg the test says so and passes, unless `COGSTEREO_REQUIRE_DATA=1` (set
//! by `.ci/run`) makes it a failure.

mod support;

use axum::http::StatusCode;
use cogstereo_stream::{Layout, Source, VideoInput};
use cogstereo_web::state::Event;
use cogstereo_web::{App, Frames, Limits, ServeConfig};
use serde_json::json;
use std::process::Command;
use std::sync::Arc;
use support::{get, send_json};

const FRAMES: usize = 24;

/// Seeks the player to frame `i`; it must answer with that frame.
async fn seek(router: &axum::Router, i: usize) {
    let r = send_json(router, "POST", "/api/player", json!({"action": "seek", "frame": i})).await;
    assert_eq!(
        r.status,
        StatusCode::OK,
        "seek to {i}: {}",
        String::from_utf8_lossy(&r.bytes)
    );
    assert_eq!(r.json()["frame"], i);
}

#[tokio::test]
async fn the_player_seeks_back_anywhere_in_a_video() {
    if !cogstereo_testdata::program("ffmpeg", "apt-get install ffmpeg") {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let video = dir.path().join("stereo.avi");
    let status = Command::new("ffmpeg")
        .args(["-y", "-v", "error", "-f", "lavfi", "-i", "testsrc=size=128x48:rate=10"])
        .args(["-frames:v", &FRAMES.to_string(), "-c:v", "mjpeg", "-q:v", "2"])
        .arg(&video)
        .status()
        .unwrap();
    assert!(status.success(), "ffmpeg could not encode the video");
    let input = VideoInput::Stacked {
        path: video,
        layout: Layout::SideBySide,
    };
    let app = Arc::new(
        App::new(ServeConfig {
            kb: dir.path().join("kb.db"),
            frames: Frames::Stream(Source::open_video(&input, None).unwrap()),
            preset: cogstereo::pipeline::Preset::Default,
            stream: Default::default(),
            limits: Limits::default(),
        })
        .unwrap(),
    );
    let router = support::as_the_page(
        cogstereo_web::router(Arc::clone(&app), support::policy(support::LOOPBACK_TOKEN, false)),
        support::LOOPBACK_TOKEN,
    );

    // Played in order, as the player does; frame 2's image as it was then.
    let mut first = Vec::new();
    for i in 0..FRAMES {
        seek(&router, i).await;
        if i == 2 {
            first = get(&router, "/api/frames/2.png").await.bytes;
        }
    }
    let last = get(&router, "/api/frames/23.png").await;
    assert_eq!(last.status, StatusCode::OK);
    assert_ne!(last.bytes, first, "the frames differ");

    // Back 21 frames, forward, back to the start: each is answered, with its own image, and
    // every page hears of it, though its result was kept from the first time.
    let mut events = app.events.subscribe();
    for i in [2, 20, 0, 2] {
        seek(&router, i).await;
        let png = get(&router, &format!("/api/frames/{i}.png")).await;
        assert_eq!(png.status, StatusCode::OK, "frame {i}");
        assert_eq!(png.bytes == first, i == 2, "frame {i}'s image");
        let mut heard = Vec::new();
        while let Ok(e) = events.try_recv() {
            if let Event::Frame(r) = e {
                heard.push(r.frame);
            }
        }
        assert_eq!(heard, vec![i], "the frame events of the seek to {i}");
    }
}
