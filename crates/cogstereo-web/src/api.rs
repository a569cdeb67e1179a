//! The JSON API under `/api`, described by the OpenAPI document at `/api/openapi.json`.

use crate::dto::{
    Changed, FrameResult, Health, LearnAnswer, PlayerAction, PlayerCommand, PlayerState, RecognizeAnswer, Rename,
    SourceAnswer,
};
use crate::error::{ErrorBody, Result, WebError};
use crate::inspect::{self, Inspection};
use crate::security::Policy;
use crate::state::{App, Event, Player};
use crate::teach;
use axum::extract::{Extension, Multipart, Path, Query, State};
use axum::http::header;
use axum::response::sse::{KeepAlive, Sse};
use axum::response::{IntoResponse, Response};
use axum::Json;
use cogstereo_store::{KnowledgeBase, SessionId};
use futures_util::Stream;
use serde::{Deserialize, Serialize};
use std::convert::Infallible;
use std::sync::Arc;
use tokio_stream::wrappers::BroadcastStream;
use tokio_stream::StreamExt;
use utoipa::{IntoParams, OpenApi, ToSchema};

pub type AppState = State<Arc<App>>;

/// Runs blocking work (the pipeline, SQLite) off the async threads.
pub async fn blocking<T: Send + 'static>(f: impl FnOnce() -> Result<T> + Send + 'static) -> Result<T> {
    tokio::task::spawn_blocking(f)
        .await
        .map_err(|e| WebError::Internal(format!("a worker failed: {e}")))?
}

#[derive(OpenApi)]
#[openapi(
    info(
        title = "cogstereo web UI",
        description = "Teach entities by drawing a box, watch a stereo stream, see why each detection was decided. \
                       Every request but the page, its assets, /api/health and this document needs the server's token \
                       (printed at start, or written to --token-file): `X-Cogstereo-Token: TOKEN`, `Authorization: Bearer TOKEN` \
                       or `?token=TOKEN`; with --allow-remote every request does. A write from another origin is refused (403), \
                       as is a Host that does not name the server (421) and any OPTIONS request."
    ),
    paths(
        health,
        source,
        entities,
        entity,
        rename,
        forget_entity,
        forget_session,
        sample_image,
        export,
        undo,
        learn,
        recognize,
        frame_png,
        frame_detections,
        frame_inspect,
        player,
        control_player,
        events
    ),
    components(schemas(ErrorBody, Event, Side))
)]
pub struct ApiDoc;

pub async fn openapi() -> Json<utoipa::openapi::OpenApi> {
    Json(ApiDoc::openapi())
}

/// The server is up.
#[utoipa::path(get, path = "/api/health", responses((status = 200, body = Health)))]
pub async fn health() -> Json<Health> {
    Json(Health { status: "ok".into() })
}

/// What the server plays, and the thresholds the page explains.
#[utoipa::path(get, path = "/api/source", responses((status = 200, body = SourceAnswer)))]
pub async fn source(State(app): AppState, Extension(policy): Extension<Arc<Policy>>) -> Result<Json<SourceAnswer>> {
    let a = Arc::clone(&app);
    let (left, _) = blocking(move || a.load(0)).await?;
    Ok(Json(SourceAnswer {
        source: app.frames.info(),
        width: left.width(),
        height: left.height(),
        p_min: app.config.pipeline.recognition.p_min,
        accept: app.config.pipeline.matching.accept,
        preset: app.preset.name().into(),
        token_required: policy.everywhere(),
    }))
}

/// Entities as `cogstereo entities --json` prints them, one object each.
#[derive(Serialize)]
#[serde(transparent)]
pub struct EntityList(pub Vec<serde_json::Value>);

impl utoipa::PartialSchema for EntityList {
    fn schema() -> utoipa::openapi::RefOr<utoipa::openapi::schema::Schema> {
        utoipa::openapi::schema::ArrayBuilder::new()
            .items(utoipa::openapi::schema::ObjectBuilder::new())
            .into()
    }
}

impl ToSchema for EntityList {}

fn json<T: Serialize>(value: &T) -> Result<serde_json::Value> {
    serde_json::to_value(value).map_err(|e| WebError::Internal(format!("cannot write JSON: {e}")))
}

/// The entities, as `cogstereo entities --json` prints them.
#[utoipa::path(get, path = "/api/entities", responses((status = 200, body = EntityList)))]
pub async fn entities(State(app): AppState) -> Result<Json<EntityList>> {
    let list = blocking(move || {
        let kb = KnowledgeBase::open_read_only(&app.kb)?;
        kb.entities()?
            .iter()
            .map(|e| json(&cogstereo_store::report::EntitySummary::of(e)))
            .collect::<Result<Vec<_>>>()
    })
    .await?;
    Ok(Json(EntityList(list)))
}

/// One entity in full, as `cogstereo kb show --json` prints it: its sessions, nodes and each
/// sample's source, crop and hash.
#[utoipa::path(get, path = "/api/entities/{label}",
    params(("label" = String, Path, description = "The entity's label")),
    responses((status = 200, body = Object), (status = 404, body = ErrorBody)))]
pub async fn entity(State(app): AppState, Path(label): Path<String>) -> Result<Json<serde_json::Value>> {
    let e = blocking(move || Ok(KnowledgeBase::open_read_only(&app.kb)?.entity(&label)?)).await?;
    Ok(Json(json(&e)?))
}

/// Renames an entity.
#[utoipa::path(post, path = "/api/entities/{label}/rename",
    params(("label" = String, Path, description = "The entity's label")),
    request_body = Rename,
    responses((status = 200, body = Changed), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn rename(State(app): AppState, Path(label): Path<String>, Json(to): Json<Rename>) -> Result<Json<Changed>> {
    write(app, move |kb| {
        kb.rename(&label, &to.to)?;
        Ok(format!("renamed '{label}' to '{}'", to.to))
    })
    .await
}

/// Forgets an entity with all its sessions.
#[utoipa::path(delete, path = "/api/entities/{label}",
    params(("label" = String, Path, description = "The entity's label")),
    responses((status = 200, body = Changed), (status = 404, body = ErrorBody)))]
pub async fn forget_entity(State(app): AppState, Path(label): Path<String>) -> Result<Json<Changed>> {
    write(app, move |kb| {
        let n = kb.forget(&label)?;
        Ok(format!("forgot '{label}' and its {n} session(s)"))
    })
    .await
}

/// Forgets one session (an entity left with none goes too).
#[utoipa::path(delete, path = "/api/sessions/{id}",
    params(("id" = i64, Path, description = "The session's id")),
    responses((status = 200, body = Changed), (status = 404, body = ErrorBody)))]
pub async fn forget_session(State(app): AppState, Path(id): Path<i64>) -> Result<Json<Changed>> {
    write(app, move |kb| {
        let f = kb.forget_session(SessionId(id))?;
        Ok(format!("forgot session {id} of '{}'", f.label))
    })
    .await
}

/// One write in the store's transaction, then the cognizers rebuilt and every page told.
async fn write(
    app: Arc<App>,
    f: impl FnOnce(&mut KnowledgeBase) -> Result<String> + Send + 'static,
) -> Result<Json<Changed>> {
    let changed = blocking(move || {
        let mut kb = KnowledgeBase::open(&app.kb)?;
        let done = f(&mut kb)?;
        Ok(Changed {
            done,
            version: app.reload()?,
        })
    })
    .await?;
    Ok(Json(changed))
}

/// Undoes the last lesson taught through this server (its session and the counter-examples
/// made with it).
#[utoipa::path(post, path = "/api/undo",
    responses((status = 200, body = Changed), (status = 409, body = ErrorBody)))]
pub async fn undo(State(app): AppState) -> Result<Json<Changed>> {
    let a = Arc::clone(&app);
    write(app, move |kb| {
        let sessions = a
            .pop_undo()?
            .ok_or_else(|| WebError::Conflict("nothing to undo: no lesson was taught through this server".into()))?;
        let mut forgotten = Vec::new();
        for id in sessions {
            match kb.forget_session(id) {
                Ok(f) => forgotten.push(format!("session {id} of '{}'", f.label)),
                // Forgotten meanwhile (another tab, the Knowledge page): nothing left to undo.
                Err(cogstereo_store::StoreError::UnknownSession { .. }) => {}
                Err(e) => return Err(e.into()),
            }
        }
        Ok(if forgotten.is_empty() {
            "the last lesson was already forgotten".into()
        } else {
            format!("undid the last lesson: forgot {}", forgotten.join(", "))
        })
    })
    .await
}

/// The whole knowledge base as its versioned JSON export (`cogstereo kb export`).
#[utoipa::path(get, path = "/api/export", responses((status = 200, body = Object)))]
pub async fn export(State(app): AppState) -> Result<Response> {
    let text = blocking(move || {
        let data = KnowledgeBase::open_read_only(&app.kb)?.export()?;
        data.to_json()
            .map_err(|e| WebError::Internal(format!("cannot write the export: {e}")))
    })
    .await?;
    Ok((
        [
            (header::CONTENT_TYPE, "application/json"),
            (header::CONTENT_DISPOSITION, "attachment; filename=\"knowledge.json\""),
        ],
        text,
    )
        .into_response())
}

/// A sample's thumbnail: its crop of the image it was taught from, when the server has that
/// image (a frame of its source, or an image taught through it).
#[utoipa::path(get, path = "/api/sessions/{id}/samples/{j}",
    params(("id" = i64, Path, description = "The session's id"), ("j" = usize, Path, description = "The sample, from 0")),
    responses((status = 200, description = "PNG", content_type = "image/png"), (status = 404, body = ErrorBody)))]
pub async fn sample_image(State(app): AppState, Path((id, j)): Path<(i64, usize)>) -> Result<Response> {
    let png = blocking(move || teach::sample_thumbnail(&app, SessionId(id), j)).await?;
    Ok(png_response(png))
}

/// Teaches one lesson: a box on an uploaded image or on a frame of the source. Under the
/// default preset one box makes a whole session (and counter-examples from the same image).
#[utoipa::path(post, path = "/api/learn",
    request_body(content = inline(teach::LearnForm), content_type = "multipart/form-data"),
    responses((status = 200, body = LearnAnswer), (status = 400, body = ErrorBody), (status = 404, body = ErrorBody),
        (status = 413, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn learn(State(app): AppState, multipart: Multipart) -> Result<Json<LearnAnswer>> {
    let form = teach::LearnForm::read(multipart).await?;
    Ok(Json(blocking(move || teach::learn(&app, form)).await?))
}

/// Recognises the learnt entities anywhere in an uploaded image.
#[utoipa::path(post, path = "/api/recognize",
    request_body(content = inline(teach::RecognizeForm), content_type = "multipart/form-data"),
    responses((status = 200, body = RecognizeAnswer), (status = 400, body = ErrorBody), (status = 413, body = ErrorBody)))]
pub async fn recognize(State(app): AppState, multipart: Multipart) -> Result<Json<RecognizeAnswer>> {
    let form = teach::RecognizeForm::read(multipart).await?;
    Ok(Json(blocking(move || teach::recognize(&app, form)).await?))
}

/// Which image of a frame.
#[derive(Debug, Clone, Copy, Default, Deserialize, ToSchema)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    #[default]
    Left,
    Right,
}

#[derive(Debug, Deserialize, IntoParams)]
pub struct SideQuery {
    /// left (default) or right.
    pub side: Option<Side>,
}

fn png_response(png: Vec<u8>) -> Response {
    ([(header::CONTENT_TYPE, "image/png")], png).into_response()
}

/// Frame `i`'s left or right image, as PNG.
#[utoipa::path(get, path = "/api/frames/{i}.png",
    params(("i" = usize, Path, description = "The frame, from 0"), SideQuery),
    responses((status = 200, description = "PNG", content_type = "image/png"), (status = 404, body = ErrorBody)))]
pub async fn frame_png(State(app): AppState, Path(file): Path<String>, Query(q): Query<SideQuery>) -> Result<Response> {
    let i = file
        .strip_suffix(".png")
        .and_then(|n| n.parse::<usize>().ok())
        .ok_or_else(|| WebError::NotFound(format!("no such frame image '{file}': ask for N.png")))?;
    let png = blocking(move || {
        let (left, right) = app.load(i)?;
        teach::encode_png(match q.side.unwrap_or_default() {
            Side::Left => &left,
            Side::Right => &right,
        })
    })
    .await?;
    Ok(png_response(png))
}

/// Frame `i` through the pipeline: detections, matches, 3D points, tracks.
#[utoipa::path(get, path = "/api/frames/{i}/detections",
    params(("i" = usize, Path, description = "The frame, from 0")),
    responses((status = 200, body = FrameResult), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn frame_detections(State(app): AppState, Path(i): Path<usize>) -> Result<Json<FrameResult>> {
    Ok(Json(blocking(move || app.process(i)).await?))
}

#[derive(Debug, Deserialize, IntoParams)]
pub struct InspectQuery {
    /// Which detection of the frame, from 0 (default 0).
    pub detection: Option<usize>,
}

/// Why detection `detection` of frame `i` was decided: the heat map, the epipolar scan, the
/// votes, the numbers.
#[utoipa::path(get, path = "/api/frames/{i}/inspect",
    params(("i" = usize, Path, description = "The frame, from 0"), InspectQuery),
    responses((status = 200, body = Inspection), (status = 404, body = ErrorBody), (status = 422, body = ErrorBody)))]
pub async fn frame_inspect(
    State(app): AppState,
    Path(i): Path<usize>,
    Query(q): Query<InspectQuery>,
) -> Result<Json<Inspection>> {
    Ok(Json(
        blocking(move || inspect::inspect(&app, i, q.detection.unwrap_or(0))).await?,
    ))
}

/// The player.
#[utoipa::path(get, path = "/api/player", responses((status = 200, body = PlayerState)))]
pub async fn player(State(app): AppState) -> Result<Json<PlayerState>> {
    Ok(Json(PlayerState::of(app.player()?, app.frames.len())))
}

/// Play, pause, step to the next frame, or seek to one; step and seek pause and process the
/// frame.
#[utoipa::path(post, path = "/api/player", request_body = PlayerCommand,
    responses((status = 200, body = PlayerState), (status = 404, body = ErrorBody)))]
pub async fn control_player(State(app): AppState, Json(cmd): Json<PlayerCommand>) -> Result<Json<PlayerState>> {
    let now = app.player()?;
    let frames = app.frames.len();
    let target = match cmd.action {
        PlayerAction::Play => {
            // At the end, play starts again from the first frame.
            let frame = if now.frame + 1 >= frames { 0 } else { now.frame };
            app.set_player(Player { playing: true, frame })?;
            return Ok(Json(PlayerState::of(app.player()?, frames)));
        }
        PlayerAction::Pause => {
            app.set_player(Player { playing: false, ..now })?;
            return Ok(Json(PlayerState::of(app.player()?, frames)));
        }
        PlayerAction::Step => (now.frame + 1).min(frames - 1),
        PlayerAction::Seek => cmd
            .frame
            .ok_or_else(|| WebError::BadRequest("seek needs a frame".into()))?,
    };
    if target >= frames {
        return Err(WebError::NotFound(format!(
            "frame {target}: the source has {frames} frame(s)"
        )));
    }
    app.set_player(Player {
        playing: false,
        frame: target,
    })?;
    let a = Arc::clone(&app);
    blocking(move || a.process(target)).await?;
    Ok(Json(PlayerState::of(app.player()?, frames)))
}

/// Live events, as server-sent events: each processed frame, each change of the knowledge
/// base, each move of the player (JSON, with `kind` frame, knowledge or player).
#[utoipa::path(get, path = "/api/events",
    responses((status = 200, description = "text/event-stream of Event", content_type = "text/event-stream")))]
pub async fn events(
    State(app): AppState,
) -> Sse<impl Stream<Item = std::result::Result<axum::response::sse::Event, Infallible>>> {
    let stream = BroadcastStream::new(app.events.subscribe()).filter_map(|e| {
        // A listener that fell behind misses events; the page asks again for what it shows.
        let e = e.ok()?;
        let data = serde_json::to_string(&e).ok()?;
        Some(Ok(axum::response::sse::Event::default().data(data)))
    });
    Sse::new(stream).keep_alive(KeepAlive::default())
}

/// Plays the frames while the player says so, each processed and sent to every page.
pub async fn play(app: Arc<App>) {
    loop {
        let waiting = app.wake.notified();
        let now = match app.player() {
            Ok(p) => p,
            Err(_) => return,
        };
        if !now.playing {
            waiting.await;
            continue;
        }
        let next = now.frame + 1;
        if next >= app.frames.len() {
            let _ = app.set_player(Player { playing: false, ..now });
            continue;
        }
        let a = Arc::clone(&app);
        // A frame that fails is skipped; the page hears nothing for it.
        let _ = blocking(move || a.process(next)).await;
        if let Ok(p) = app.player() {
            if p.playing && p.frame == now.frame {
                let _ = app.set_player(Player {
                    playing: true,
                    frame: next,
                });
            }
        }
        tokio::task::yield_now().await;
    }
}
