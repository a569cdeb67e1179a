//! The server's state: the frames (fixed at start), the knowledge base's path, the cognizers
//! rebuilt after every write, the tracked runner of the frames played, the undo stack and the
//! channel of live events.

use crate::dto::{FrameResult, PlayerState};
use crate::error::{Result, WebError};
use crate::frames::Frames;
use cogstereo::cognition::Cognizer;
use cogstereo::pipeline::Preset;
use cogstereo::ColorImage;
use cogstereo_store::{KnowledgeBase, SessionId};
use cogstereo_stream::{Runner, StreamConfig};
use serde::Serialize;
use std::collections::{BTreeMap, HashMap, VecDeque};
use std::path::PathBuf;
use std::sync::{Mutex, MutexGuard};
use std::time::Instant;
use tokio::sync::{broadcast, Notify};

/// Largest upload (bytes) unless `--max-upload-mb` says otherwise: 20 MB.
pub const DEFAULT_MAX_UPLOAD_BYTES: usize = 20 * 1024 * 1024;
/// Largest image (pixels) an upload may decode to: 40 megapixels.
pub const DEFAULT_MAX_PIXELS: u64 = 40_000_000;
/// Frame results kept per knowledge-base version (seeking back shows them at once).
const KEPT_RESULTS: usize = 1024;
/// Images kept in memory for the thumbnails of the samples taught through this server.
const KEPT_IMAGES: usize = 64;
/// Decoded frames kept: the page asks for a frame's images after its detections, and a video
/// decodes again from a restart to seek back.
const KEPT_FRAMES: usize = 16;
/// Live events queued per listener before a slow one misses some.
const EVENT_QUEUE: usize = 64;

/// What a client may send.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Limits {
    pub max_upload_bytes: usize,
    pub max_pixels: u64,
}

impl Default for Limits {
    fn default() -> Self {
        Self {
            max_upload_bytes: DEFAULT_MAX_UPLOAD_BYTES,
            max_pixels: DEFAULT_MAX_PIXELS,
        }
    }
}

/// Everything the server is started with.
pub struct ServeConfig {
    pub kb: PathBuf,
    pub frames: Frames,
    /// The preset lessons are taught with.
    pub preset: Preset,
    pub stream: StreamConfig,
    pub limits: Limits,
}

/// One live event, sent to every open page (server-sent events).
#[derive(Debug, Clone, Serialize, utoipa::ToSchema)]
#[serde(tag = "kind", rename_all = "lowercase")]
pub enum Event {
    /// A frame was processed.
    Frame(FrameResult),
    /// The knowledge base changed (a lesson, a rename, a forget): its new version.
    Knowledge { version: u64 },
    /// The player started, paused or moved.
    Player(PlayerState),
}

/// The part that changes, behind one lock.
struct Live {
    cognizers: Vec<Cognizer>,
    version: u64,
    /// The runner and the last frame it processed: the next frame keeps its tracks.
    runner: Option<(Runner<'static>, usize)>,
    results: BTreeMap<usize, FrameResult>,
    /// The lessons taught through this server, last on top; each is its sessions.
    undo: Vec<Vec<SessionId>>,
}

/// The player: the frame shown and whether it plays.
#[derive(Debug, Clone, Copy, Default)]
pub struct Player {
    pub playing: bool,
    pub frame: usize,
}

/// Images taught from, by content hash, for the Knowledge page's thumbnails.
#[derive(Default)]
struct ImageCache {
    order: VecDeque<String>,
    images: HashMap<String, ColorImage>,
}

pub struct App {
    pub kb: PathBuf,
    pub frames: Frames,
    pub preset: Preset,
    pub config: StreamConfig,
    pub limits: Limits,
    live: Mutex<Live>,
    images: Mutex<ImageCache>,
    decoded: Mutex<VecDeque<(usize, ColorImage, ColorImage)>>,
    player: Mutex<Player>,
    /// Wakes the player task.
    pub wake: Notify,
    pub events: broadcast::Sender<Event>,
}

/// A poisoned lock means a worker panicked: an internal error, not a crash of the server.
fn lock<T>(m: &Mutex<T>) -> Result<MutexGuard<'_, T>> {
    m.lock()
        .map_err(|_| WebError::Internal("a worker failed while holding the server's state".into()))
}

/// The cognizers of the knowledge base; none while it holds no entity.
fn load_cognizers(kb: &std::path::Path) -> Result<Vec<Cognizer>> {
    match KnowledgeBase::open_read_only(kb)?.cognizers() {
        Ok(c) => Ok(c),
        Err(cogstereo_store::StoreError::NoEntities { .. }) => Ok(Vec::new()),
        Err(e) => Err(e.into()),
    }
}

impl App {
    /// Opens (creating) the knowledge base and loads its cognizers.
    pub fn new(config: ServeConfig) -> Result<Self> {
        KnowledgeBase::open(&config.kb).map_err(|e| WebError::Start(e.to_string()))?;
        if config.frames.is_empty() {
            return Err(WebError::Start("the source has no frame".into()));
        }
        let cognizers = load_cognizers(&config.kb).map_err(|e| WebError::Start(e.to_string()))?;
        let (events, _) = broadcast::channel(EVENT_QUEUE);
        Ok(Self {
            kb: config.kb,
            frames: config.frames,
            preset: config.preset,
            config: config.stream,
            limits: config.limits,
            live: Mutex::new(Live {
                cognizers,
                version: 0,
                runner: None,
                results: BTreeMap::new(),
                undo: Vec::new(),
            }),
            images: Mutex::new(ImageCache::default()),
            decoded: Mutex::new(VecDeque::new()),
            player: Mutex::new(Player::default()),
            wake: Notify::new(),
            events,
        })
    }

    /// Frame `i`'s left and right images, from the frames decoded last when it is one of them.
    pub fn load(&self, i: usize) -> Result<(ColorImage, ColorImage)> {
        if let Some((_, l, r)) = lock(&self.decoded)?.iter().find(|(j, _, _)| *j == i) {
            return Ok((l.clone(), r.clone()));
        }
        let (l, r) = self.frames.load(i)?;
        let mut decoded = lock(&self.decoded)?;
        if decoded.len() >= KEPT_FRAMES {
            decoded.pop_front();
        }
        decoded.push_back((i, l.clone(), r.clone()));
        Ok((l, r))
    }

    fn send(&self, event: Event) {
        // No page open: nobody to tell.
        let _ = self.events.send(event);
    }

    pub fn version(&self) -> Result<u64> {
        Ok(lock(&self.live)?.version)
    }

    pub fn cognizers(&self) -> Result<Vec<Cognizer>> {
        Ok(lock(&self.live)?.cognizers.clone())
    }

    /// Frame `i` through the pipeline, with the tracks of frame `i - 1` (or of frame `i`, looked
    /// at again after the knowledge changed) when that was the last one processed; a frame
    /// already processed with this knowledge gives its result again.
    pub fn process(&self, i: usize) -> Result<FrameResult> {
        let mut live = lock(&self.live)?;
        if let Some(r) = live.results.get(&i).cloned() {
            drop(live);
            // Played again (after a seek back): the pages show it as they did the first time.
            self.send(Event::Frame(r.clone()));
            return Ok(r);
        }
        let start = Instant::now();
        let (left, right) = self.load(i)?;
        let report = if live.cognizers.is_empty() {
            cogstereo_stream::FrameReport::default()
        } else {
            let continues = matches!(live.runner, Some((_, last)) if last + 1 == i || last == i);
            if !continues {
                let runner = Runner::owned(live.cognizers.clone(), self.frames.rig().cloned(), self.config);
                live.runner = Some((runner, i));
            }
            let (runner, last) = live
                .runner
                .as_mut()
                .ok_or_else(|| WebError::Internal("the runner was not made".into()))?;
            *last = i;
            runner
                .process(&left, &right)
                .map_err(|e| WebError::Unprocessable(format!("frame {i}: {e}")))?
        };
        let result = FrameResult::new(i, self.frame_time(i), start.elapsed().as_secs_f64() * 1e3, report);
        if live.results.len() >= KEPT_RESULTS {
            live.results.pop_first();
        }
        live.results.insert(i, result.clone());
        drop(live);
        self.send(Event::Frame(result.clone()));
        Ok(result)
    }

    fn frame_time(&self, i: usize) -> Option<f64> {
        match &self.frames {
            Frames::Stream(s) => s.frames.get(i).and_then(|f| f.time),
            Frames::Pair(_) => None,
        }
    }

    /// After a write: the cognizers rebuilt and handed to the runner, whose tracks go on (a
    /// track of a label forgotten ends); the results dropped (the next frames are looked at with
    /// what was learnt); every page told.
    pub fn reload(&self) -> Result<u64> {
        let cognizers = load_cognizers(&self.kb)?;
        let mut live = lock(&self.live)?;
        if let Some((runner, _)) = live.runner.as_mut() {
            runner.update(cognizers.clone());
        }
        live.cognizers = cognizers;
        live.version += 1;
        live.results.clear();
        let version = live.version;
        drop(live);
        self.send(Event::Knowledge { version });
        Ok(version)
    }

    /// Remembers a lesson's sessions for undo.
    pub fn push_undo(&self, sessions: Vec<SessionId>) -> Result<()> {
        lock(&self.live)?.undo.push(sessions);
        Ok(())
    }

    /// The last lesson's sessions, taken off the stack.
    pub fn pop_undo(&self) -> Result<Option<Vec<SessionId>>> {
        Ok(lock(&self.live)?.undo.pop())
    }

    /// Keeps an image taught from, for its samples' thumbnails.
    pub fn keep_image(&self, hash: &str, img: &ColorImage) -> Result<()> {
        let mut cache = lock(&self.images)?;
        if cache.images.contains_key(hash) {
            return Ok(());
        }
        if cache.order.len() >= KEPT_IMAGES {
            if let Some(old) = cache.order.pop_front() {
                cache.images.remove(&old);
            }
        }
        cache.order.push_back(hash.to_string());
        cache.images.insert(hash.to_string(), img.clone());
        Ok(())
    }

    pub fn kept_image(&self, hash: &str) -> Result<Option<ColorImage>> {
        Ok(lock(&self.images)?.images.get(hash).cloned())
    }

    pub fn player(&self) -> Result<Player> {
        Ok(*lock(&self.player)?)
    }

    /// Sets the player and tells every page.
    pub fn set_player(&self, p: Player) -> Result<()> {
        *lock(&self.player)? = p;
        self.send(Event::Player(PlayerState::of(p, self.frames.len())));
        self.wake.notify_one();
        Ok(())
    }
}
