//! The node's Zenoh session as rmw_zenoh uses one: peer mode on the endpoints the user named
//! (loopback by default, no multicast scouting unless asked), subscriptions and publishers on
//! rmw_zenoh keys, a liveliness token for the node and each of its endpoints, and the
//! attachment rmw_zenoh puts on every sample.

use super::NodeConfig;
use crate::cdr;
use crate::error::{Result, RosError};
use crate::hash::type_hash;
use crate::msg::sensor::Image;
use crate::msg::RosMessage;
use crate::rmw::{self, Attachment, EntityKind, Gid, NodeIdentity};
use std::time::{SystemTime, UNIX_EPOCH};
use zenoh::liveliness::LivelinessToken;
use zenoh::pubsub::{Publisher, Subscriber};
use zenoh::{Session, Wait};

/// Where the session listens when the user names nothing: loopback, a port the system picks.
pub const DEFAULT_LISTEN: &str = "tcp/127.0.0.1:0";

/// The depth of the QoS every endpoint announces (rmw_zenoh's default profile keeps 10).
const QOS_DEPTH: u32 = 10;

/// Which network the node joins: only what the user names.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NetworkConfig {
    /// Endpoints to connect to (`tcp/192.168.1.5:7447`): other nodes, or a zenohd router.
    pub connect: Vec<String>,
    /// Endpoints to listen on.
    pub listen: Vec<String>,
    /// Multicast scouting: find peers on the local network by themselves.
    pub scouting: bool,
}

impl Default for NetworkConfig {
    fn default() -> Self {
        Self {
            connect: Vec::new(),
            listen: vec![DEFAULT_LISTEN.into()],
            scouting: false,
        }
    }
}

fn zenoh_error(what: impl Into<String>) -> impl FnOnce(zenoh::Error) -> RosError {
    let what = what.into();
    move |e| RosError::Zenoh {
        what,
        reason: e.to_string(),
    }
}

/// The Zenoh configuration of `net`: peer mode, its endpoints, scouting as asked.
pub fn zenoh_config(net: &NetworkConfig) -> Result<zenoh::Config> {
    let mut config = zenoh::Config::default();
    let list = |v: &[String]| serde_json::to_string(v).unwrap_or_else(|_| "[]".into());
    let entries = [
        ("mode", "\"peer\"".to_string()),
        ("listen/endpoints", list(&net.listen)),
        ("connect/endpoints", list(&net.connect)),
        ("scouting/multicast/enabled", net.scouting.to_string()),
    ];
    for (key, value) in entries {
        config.insert_json5(key, &value).map_err(|e| RosError::Zenoh {
            what: format!("set the session's {key} ({value})"),
            reason: e.to_string(),
        })?;
    }
    Ok(config)
}

/// An open session and what was declared on it.
pub(crate) struct Wire {
    pub session: Session,
    pub zid: String,
    pub identity: NodeIdentity,
    next_entity: u32,
    subscribers: Vec<Subscriber<()>>,
    tokens: Vec<LivelinessToken>,
}

/// The current time in ns since the epoch (the attachment's source time).
fn now_ns() -> i64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| i64::try_from(d.as_nanos()).unwrap_or(i64::MAX))
}

impl Wire {
    /// Opens the session and declares the node's own liveliness token.
    pub fn open(config: &NodeConfig) -> Result<Self> {
        let session = zenoh::open(zenoh_config(&config.network)?)
            .wait()
            .map_err(zenoh_error(format!(
                "open a session (listen {:?}, connect {:?})",
                config.network.listen, config.network.connect
            )))?;
        let zid = session.zid().to_string();
        let identity = NodeIdentity {
            domain: config.domain,
            session_id: zid.clone(),
            node_id: 0,
            namespace: config.namespace.clone(),
            name: config.name.clone(),
        };
        let mut wire = Self {
            session,
            zid,
            identity,
            next_entity: 1,
            subscribers: Vec::new(),
            tokens: Vec::new(),
        };
        let node_token = wire.identity.node_token();
        wire.token(node_token)?;
        Ok(wire)
    }

    fn token(&mut self, key: String) -> Result<()> {
        let token = self
            .session
            .liveliness()
            .declare_token(key.clone())
            .wait()
            .map_err(zenoh_error(format!("declare the liveliness token {key}")))?;
        self.tokens.push(token);
        Ok(())
    }

    /// Declares the token of one endpoint of type `M` on `topic`; returns it.
    fn endpoint<M: RosMessage>(&mut self, kind: EntityKind, topic: &str) -> Result<String> {
        let entity = self.next_entity;
        self.next_entity += 1;
        let hash = type_hash::<M>()?;
        let token =
            self.identity
                .endpoint_token(entity, kind, topic, M::TYPE_NAME, &hash, &rmw::default_qos(QOS_DEPTH));
        self.token(token.clone())?;
        Ok(token)
    }

    /// Subscribes to the images of `topic`, of either image type and any hash; `on_sample` gets
    /// each sample's key and payload, on Zenoh's threads.
    pub fn subscribe_images(
        &mut self,
        topic: &str,
        on_sample: impl Fn(&str, &[u8]) + Send + Sync + 'static,
    ) -> Result<()> {
        let key = rmw::any_type_key(self.identity.domain, topic);
        // The subscriber before its token: a peer that sees the token can publish to it.
        self.declare_subscriber(key, on_sample)?;
        self.endpoint::<Image>(EntityKind::Subscription, topic).map(drop)
    }

    /// Subscribes to `topic` of type `M`, any hash.
    pub fn subscribe<M: RosMessage>(
        &mut self,
        topic: &str,
        on_sample: impl Fn(&str, &[u8]) + Send + Sync + 'static,
    ) -> Result<()> {
        let key = rmw::subscription_key(self.identity.domain, topic, M::TYPE_NAME);
        self.declare_subscriber(key, on_sample)?;
        self.endpoint::<M>(EntityKind::Subscription, topic).map(drop)
    }

    fn declare_subscriber(
        &mut self,
        key: String,
        on_sample: impl Fn(&str, &[u8]) + Send + Sync + 'static,
    ) -> Result<()> {
        let subscriber = self
            .session
            .declare_subscriber(key.clone())
            .callback(move |sample| {
                let payload = sample.payload().to_bytes();
                on_sample(sample.key_expr().as_str(), &payload);
            })
            .wait()
            .map_err(zenoh_error(format!("subscribe to {key}")))?;
        self.subscribers.push(subscriber);
        Ok(())
    }

    /// A publisher of `M` on `topic`, with the real type hash in its key and its token.
    pub fn publisher<M: RosMessage>(&mut self, topic: &str) -> Result<RosPublisher> {
        let key = rmw::topic_key(self.identity.domain, topic, M::TYPE_NAME, &type_hash::<M>()?);
        let publisher = self
            .session
            .declare_publisher(key.clone())
            .wait()
            .map_err(zenoh_error(format!("declare the publisher {key}")))?;
        let token = self.endpoint::<M>(EntityKind::Publisher, topic)?;
        Ok(RosPublisher {
            publisher,
            key,
            gid: rmw::gid_of(&token),
            sequence: 0,
        })
    }

    /// The endpoints the session listens on (the system's ports filled in).
    pub fn locators(&self) -> Vec<String> {
        self.session
            .info()
            .locators()
            .wait()
            .into_iter()
            .map(|l| l.to_string())
            .collect()
    }

    /// Undeclares everything and closes the session.
    pub fn close(self) {
        drop(self.subscribers);
        drop(self.tokens);
        // Closing fails only on a session closed already.
        let _ = self.session.close().wait();
    }
}

/// A publisher as rmw_zenoh's: CDR payloads, each with its attachment.
pub(crate) struct RosPublisher {
    publisher: Publisher<'static>,
    key: String,
    gid: Gid,
    sequence: i64,
}

impl RosPublisher {
    /// Publishes one message.
    pub fn publish<M: RosMessage>(&mut self, message: &M) -> Result<()> {
        let payload = cdr::encode(message, M::TYPE_NAME)?;
        self.sequence += 1;
        let attachment = Attachment {
            sequence: self.sequence,
            source_timestamp_ns: now_ns(),
            gid: self.gid,
        };
        self.publisher
            .put(payload)
            .attachment(attachment.encode().to_vec())
            .wait()
            .map_err(zenoh_error(format!("publish on {}", self.key)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_default_network_is_loopback_without_scouting() {
        let net = NetworkConfig::default();
        assert_eq!(
            (net.listen.as_slice(), net.connect.len(), net.scouting),
            (&[DEFAULT_LISTEN.to_string()][..], 0, false)
        );
        let c = zenoh_config(&net).unwrap();
        let get = |k: &str| c.get_json(k).unwrap();
        assert_eq!(get("mode"), "\"peer\"");
        assert_eq!(get("scouting/multicast/enabled"), "false");
        assert!(
            get("listen/endpoints").contains("tcp/127.0.0.1:0"),
            "{}",
            get("listen/endpoints")
        );
        // An endpoint zenoh cannot parse is an error naming it, not a panic.
        let bad = NetworkConfig {
            connect: vec!["nonsense".into()],
            ..NetworkConfig::default()
        };
        let e = zenoh_config(&bad).unwrap_err().to_string();
        assert!(e.contains("connect/endpoints") && e.contains("nonsense"), "{e}");
    }
}
