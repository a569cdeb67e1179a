//! Knowledge shared across a fleet: every node started with the same `--fleet NAME`
//! learns what any of them was taught.
//!
//! - A session taught to one node (`cogstereo learn --kb FILE ...` on the node's own knowledge
//!   base while it runs: the node looks at the file every [`DEFAULT_KB_POLL`]) is published on
//!   `cogstereo/kb/sessions/<fleet>` as the export JSON of that session (the format of
//!   `kb export`, with that one session).
//! - Every other node of the fleet merges it with the rules of `kb merge`: a session whose uid
//!   is known is skipped (merging twice changes nothing), and one learnt with another feature
//!   configuration is refused with the reason, counted and noted.
//! - Each node answers queries on the same key with the sessions the asker lacks (the query's
//!   payload lists the uids it has), and asks them itself when it starts, when a new peer
//!   appears, and every [`ANTI_ENTROPY`]: a node that joins late, or missed a publication,
//!   catches up.
//!
//! The pipeline follows the knowledge base: when its sessions change (taught here, or merged),
//! the node's cognizers are rebuilt and the processing thread switches to them.

use super::{bump, get, lock, Shared};
use crate::error::{Result, RosError};
use cogstereo::cognition::Cognizer;
use cogstereo_store::{KbExport, KnowledgeBase, StoreError, DEFAULT_MAX_IMPORT_BYTES};
use serde::Serialize;
use std::collections::{BTreeSet, HashSet};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender, TrySendError};
use std::time::{Duration, Instant};
use zenoh::handlers::FifoChannelHandler;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::query::{ConsolidationMode, Query, QueryTarget, Queryable};
use zenoh::Wait;

/// How often the knowledge base file is looked at for sessions taught while the node runs.
pub const DEFAULT_KB_POLL: Duration = Duration::from_millis(500);

/// How often a node asks its fleet for what it lacks, besides when a peer appears.
pub const ANTI_ENTROPY: Duration = Duration::from_secs(5);

/// How long a query for missing sessions waits for answers.
const QUERY_TIMEOUT: Duration = Duration::from_secs(5);

/// After a new peer appears, the fleet is asked again this soon.
const SETTLE: Duration = Duration::from_secs(1);

/// The watcher's tick: fleet messages are merged within it.
const TICK: Duration = Duration::from_millis(50);

/// Fleet messages waiting to be merged; more are refused and counted (a flood cannot grow
/// memory).
const BACKLOG: usize = 256;

/// The key prefix of the fleet's sessions; the fleet's name is its last chunk.
pub const SESSIONS_KEY: &str = "cogstereo/kb/sessions";

/// The key of `fleet`'s sessions.
pub fn sessions_key(fleet: &str) -> String {
    format!("{SESSIONS_KEY}/{fleet}")
}

/// Checks a fleet name: one chunk of a key expression (no `/`, no wildcard or reserved
/// character), not empty.
pub fn check_fleet_name(name: &str) -> Result<()> {
    let bad = name.is_empty()
        || name
            .chars()
            .any(|c| matches!(c, '/' | '*' | '$' | '?' | '#' | '@') || c.is_whitespace());
    if bad {
        return Err(RosError::Fleet(format!(
            "fleet name '{name}': must be one word without '/', '*', '$', '?', '#', '@' or spaces"
        )));
    }
    Ok(())
}

/// The fleet's counters.
#[derive(Debug, Default)]
pub(crate) struct FleetCounters {
    enabled: AtomicBool,
    published: AtomicU64,
    merged: AtomicU64,
    known: AtomicU64,
    refused: AtomicU64,
    answered: AtomicU64,
}

impl FleetCounters {
    pub(crate) fn stats(&self) -> FleetStats {
        FleetStats {
            enabled: self.enabled.load(Ordering::Relaxed),
            published: get(&self.published),
            merged: get(&self.merged),
            known: get(&self.known),
            refused: get(&self.refused),
            answered: get(&self.answered),
        }
    }
}

/// What the fleet part did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct FleetStats {
    /// Whether the node is in a fleet.
    pub enabled: bool,
    /// Sessions taught here and published.
    pub published: u64,
    /// Sessions of other nodes merged into this knowledge base.
    pub merged: u64,
    /// Sessions received that were known already (skipped, as `kb merge` does).
    pub known: u64,
    /// Fleet messages refused: not an export, another feature configuration, too big, or too
    /// many at once.
    pub refused: u64,
    /// Queries of other nodes answered with sessions they lacked.
    pub answered: u64,
}

/// The node's knowledge base, and the sessions it had when last looked at.
pub(crate) struct KbWatch {
    kb: KnowledgeBase,
    known: HashSet<String>,
}

impl KbWatch {
    /// Opens (or creates) the knowledge base for reading and writing.
    pub fn open(path: &Path) -> Result<Self> {
        let kb = KnowledgeBase::open(path)?;
        let known = uids(&kb)?;
        Ok(Self { kb, known })
    }

    /// The cognizers of the knowledge base; none for an empty one (a node may start empty and
    /// learn from its fleet).
    pub fn cognizers(&self) -> Result<Vec<Cognizer>> {
        match self.kb.cognizers() {
            Ok(c) => Ok(c),
            Err(StoreError::NoEntities { .. }) => Ok(Vec::new()),
            Err(e) => Err(e.into()),
        }
    }
}

/// The uids of every session of `kb`.
fn uids(kb: &KnowledgeBase) -> Result<HashSet<String>> {
    Ok(kb
        .entities()?
        .into_iter()
        .flat_map(|e| e.sessions.into_iter().map(|s| s.uid))
        .collect())
}

/// The export of the sessions of `kb` that `keep` accepts (entities left without one are left
/// out).
fn export_where(kb: &KnowledgeBase, keep: impl Fn(&str) -> bool) -> Result<KbExport> {
    let mut data = kb.export()?;
    for e in &mut data.entities {
        e.sessions.retain(|s| keep(&s.uid));
    }
    data.entities.retain(|e| !e.sessions.is_empty());
    Ok(data)
}

/// Where a fleet message came from.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Via {
    Publication,
    Reply,
}

/// A fleet message received on Zenoh's threads, waiting for the watcher.
struct Incoming {
    payload: Vec<u8>,
    /// The sender's Zenoh id (the attachment), when it gave one.
    from: String,
    via: Via,
}

/// The fleet's declarations on the node's session.
pub(crate) struct Fleet {
    name: String,
    key: String,
    zid: String,
    session: zenoh::Session,
    publisher: Publisher<'static>,
    queryable: Queryable<FifoChannelHandler<Query>>,
    _subscriber: Subscriber<()>,
    sender: SyncSender<Incoming>,
    incoming: Receiver<Incoming>,
}

/// Puts a message in the backlog; a full backlog refuses it.
fn enqueue(sender: &SyncSender<Incoming>, refused: &AtomicU64, m: Incoming) {
    if let Err(TrySendError::Full(_)) = sender.try_send(m) {
        bump(refused);
    }
}

impl Fleet {
    /// Declares the fleet's publisher, subscriber and queryable; `None` without a fleet.
    pub fn declare(
        wire: &super::wire::Wire,
        name: Option<&str>,
        shared: &std::sync::Arc<Shared>,
    ) -> Result<Option<Self>> {
        let Some(name) = name else { return Ok(None) };
        check_fleet_name(name)?;
        shared.counters.fleet.enabled.store(true, Ordering::Relaxed);
        let key = sessions_key(name);
        let zerr = |what: &str| {
            let what = format!("{what} {key}");
            move |e: zenoh::Error| RosError::Zenoh {
                what,
                reason: e.to_string(),
            }
        };
        let session = wire.session.clone();
        let publisher = session
            .declare_publisher(key.clone())
            .wait()
            .map_err(zerr("declare the fleet publisher"))?;
        let queryable = session
            .declare_queryable(key.clone())
            .wait()
            .map_err(zerr("declare the fleet queryable"))?;
        let (sender, incoming) = sync_channel(BACKLOG);
        let subscriber = {
            let sender = sender.clone();
            let s = std::sync::Arc::clone(shared);
            session
                .declare_subscriber(key.clone())
                .callback(move |sample| {
                    let m = Incoming {
                        payload: sample.payload().to_bytes().into_owned(),
                        from: sender_of(sample.attachment()),
                        via: Via::Publication,
                    };
                    enqueue(&sender, &s.counters.fleet.refused, m);
                })
                .wait()
                .map_err(zerr("subscribe to"))?
        };
        Ok(Some(Self {
            name: name.to_string(),
            key,
            zid: wire.zid.clone(),
            session,
            publisher,
            queryable,
            _subscriber: subscriber,
            sender,
            incoming,
        }))
    }

    /// Publishes one export (of one session).
    fn publish(&self, data: &KbExport) -> Result<()> {
        let json = data.to_json().map_err(|e| RosError::Fleet(e.to_string()))?;
        self.publisher
            .put(json)
            .attachment(self.zid.clone())
            .wait()
            .map_err(|e| RosError::Zenoh {
                what: format!("publish on {}", self.key),
                reason: e.to_string(),
            })
    }

    /// Asks the fleet for the sessions not in `known`; the answers arrive with the messages.
    fn ask(&self, known: &HashSet<String>, shared: &std::sync::Arc<Shared>) -> Result<()> {
        let have: BTreeSet<&str> = known.iter().map(String::as_str).collect();
        let payload = serde_json::to_string(&have).map_err(|e| RosError::Fleet(e.to_string()))?;
        let sender = self.sender.clone();
        let s = std::sync::Arc::clone(shared);
        self.session
            .get(self.key.clone())
            .payload(payload)
            // Every node answers on the same key: keep every answer.
            .consolidation(ConsolidationMode::None)
            .target(QueryTarget::All)
            .timeout(QUERY_TIMEOUT)
            .callback(move |reply| {
                if let Ok(sample) = reply.result() {
                    let m = Incoming {
                        payload: sample.payload().to_bytes().into_owned(),
                        from: sender_of(sample.attachment()),
                        via: Via::Reply,
                    };
                    enqueue(&sender, &s.counters.fleet.refused, m);
                }
            })
            .wait()
            .map_err(|e| RosError::Zenoh {
                what: format!("query {}", self.key),
                reason: e.to_string(),
            })
    }

    /// The peers the session is connected to now.
    fn peers(&self) -> BTreeSet<String> {
        self.session.info().peers_zid().wait().map(|z| z.to_string()).collect()
    }
}

/// The sender named by a fleet message's attachment.
fn sender_of(attachment: Option<&zenoh::bytes::ZBytes>) -> String {
    attachment
        .map(|a| String::from_utf8_lossy(&a.to_bytes()).into_owned())
        .unwrap_or_default()
}

/// The watcher's state between ticks.
struct Watcher<'a> {
    shared: &'a std::sync::Arc<Shared>,
    kb: KbWatch,
    fleet: Option<Fleet>,
    /// The knowledge base changed since the cognizers were last rebuilt.
    dirty: bool,
}

impl Watcher<'_> {
    fn note(&self, line: String) {
        self.shared.note(line);
    }

    /// Merges one fleet message with `kb merge`'s rules.
    fn merge(&mut self, m: Incoming) {
        let counters = &self.shared.counters.fleet;
        let Some(fleet) = &self.fleet else { return };
        if m.from == fleet.zid {
            return;
        }
        let from = if m.from.is_empty() {
            "a peer".to_string()
        } else {
            m.from.clone()
        };
        let source = PathBuf::from(format!("fleet {} from {from}", fleet.name));
        let refuse = |w: &Self, reason: String| {
            bump(&counters.refused);
            w.note(format!("{}: refused: {reason}", source.display()));
        };
        if m.payload.len() as u64 > DEFAULT_MAX_IMPORT_BYTES {
            return refuse(
                self,
                format!(
                    "{} bytes, over the {DEFAULT_MAX_IMPORT_BYTES} of an import",
                    m.payload.len()
                ),
            );
        }
        let text = match std::str::from_utf8(&m.payload) {
            Ok(t) => t,
            Err(e) => return refuse(self, format!("not UTF-8 text: {e}")),
        };
        let data = match KbExport::from_json(text, &source) {
            Ok(d) => d,
            Err(e) => return refuse(self, e.to_string()),
        };
        match self.kb.kb.import(&data, &source) {
            Ok(report) => {
                counters
                    .merged
                    .fetch_add(report.sessions_added as u64, Ordering::Relaxed);
                counters
                    .known
                    .fetch_add(report.sessions_skipped as u64, Ordering::Relaxed);
                // Merged sessions are not news to publish.
                for e in &data.entities {
                    self.kb.known.extend(e.sessions.iter().map(|s| s.uid.clone()));
                }
                if report.sessions_added > 0 {
                    self.dirty = true;
                    let via = if m.via == Via::Reply { " (asked)" } else { "" };
                    self.note(format!(
                        "{}{via}: merged {} session(s), {} known already",
                        source.display(),
                        report.sessions_added,
                        report.sessions_skipped
                    ));
                }
            }
            Err(e) => refuse(self, e.to_string()),
        }
    }

    /// Answers the queries of other nodes with what they lack.
    fn answer(&self, fleet: &Fleet) {
        while let Ok(Some(query)) = fleet.queryable.try_recv() {
            let have: HashSet<String> = query
                .payload()
                .and_then(|p| serde_json::from_slice(&p.to_bytes()).ok())
                .unwrap_or_default();
            let missing = match export_where(&self.kb.kb, |uid| !have.contains(uid)) {
                Ok(d) if !d.entities.is_empty() => d,
                Ok(_) => continue,
                Err(e) => {
                    self.note(format!("cannot answer a fleet query: {e}"));
                    continue;
                }
            };
            let Ok(json) = missing.to_json() else { continue };
            match query
                .reply(fleet.key.clone(), json)
                .attachment(fleet.zid.clone())
                .wait()
            {
                Ok(()) => bump(&self.shared.counters.fleet.answered),
                Err(e) => self.note(format!("cannot answer a fleet query: {e}")),
            }
        }
    }

    /// Looks at the knowledge base: sessions taught here since are published; any change
    /// rebuilds the cognizers.
    fn poll(&mut self) {
        let now = match uids(&self.kb.kb) {
            Ok(u) => u,
            Err(e) => return self.note(format!("cannot read the knowledge base: {e}")),
        };
        let new: Vec<String> = now.difference(&self.kb.known).cloned().collect();
        if now != self.kb.known {
            self.dirty = true;
        }
        if let (Some(fleet), false) = (&self.fleet, new.is_empty()) {
            for uid in &new {
                let sent = export_where(&self.kb.kb, |u| u == uid).and_then(|d| fleet.publish(&d));
                match sent {
                    Ok(()) => bump(&self.shared.counters.fleet.published),
                    Err(e) => self.note(format!("cannot publish session {uid}: {e}")),
                }
            }
        }
        self.kb.known = now;
        if self.dirty {
            match self.kb.cognizers() {
                Ok(c) => {
                    *lock(&self.shared.labels) = c.iter().map(|c| c.label.clone()).collect();
                    *lock(&self.shared.cognizers) = Some(c);
                    self.dirty = false;
                }
                Err(e) => self.note(format!("cannot rebuild the cognizers: {e}")),
            }
        }
    }
}

/// The knowledge base's thread: fleet messages merged, queries answered, the fleet asked for
/// what this node lacks, the file looked at every `poll`; until the node stops.
pub(crate) fn watch(shared: &std::sync::Arc<Shared>, kb: KbWatch, fleet: Option<Fleet>, poll: Duration) {
    let mut w = Watcher {
        shared,
        kb,
        fleet,
        dirty: false,
    };
    let mut peers = BTreeSet::new();
    let mut asked: Option<Instant> = None;
    let mut polled = Instant::now();
    while !shared.stop.load(Ordering::Relaxed) {
        let mut messages = Vec::new();
        if let Some(fleet) = &w.fleet {
            while let Ok(m) = fleet.incoming.try_recv() {
                messages.push(m);
            }
        }
        for m in messages {
            w.merge(m);
        }
        if let Some(fleet) = &w.fleet {
            w.answer(fleet);
            let now_peers = fleet.peers();
            let due = !matches!(asked, Some(t) if t.elapsed() < ANTI_ENTROPY);
            if due || now_peers != peers {
                if let Err(e) = fleet.ask(&w.kb.known, shared) {
                    w.note(e.to_string());
                }
                // A new peer's declarations may still be on their way: ask again soon.
                let changed = now_peers != peers;
                asked = Some(Instant::now());
                if changed && !due {
                    asked = Instant::now().checked_sub(ANTI_ENTROPY - SETTLE);
                }
                peers = now_peers;
            }
        }
        if polled.elapsed() >= poll || w.dirty {
            w.poll();
            polled = Instant::now();
        }
        std::thread::sleep(TICK);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_fleet_name_is_one_chunk_of_a_key() {
        assert_eq!(sessions_key("harbour"), "cogstereo/kb/sessions/harbour");
        assert!(check_fleet_name("harbour-2").is_ok());
        for bad in ["", "a/b", "a*", "**", "$x", "a b", "@ros"] {
            let e = check_fleet_name(bad).unwrap_err().to_string();
            assert!(e.contains(&format!("'{bad}'")), "{e}");
        }
    }
}
