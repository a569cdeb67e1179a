//! The formats rmw_zenoh (ROS 2's Zenoh middleware) uses on the wire, after its design document
//! (`rmw_zenoh/docs/design.md`): the key expression of a topic, the liveliness tokens that make a
//! node and its publishers visible to `ros2 topic list`, the QoS part of a token, and the
//! attachment every sample carries. A node speaking these is matched by ROS 2 nodes running
//! rmw_zenoh; these functions hold no network state.

use crate::hash::RIHS01_PREFIX;
use std::fmt::Write;

/// The prefix of every liveliness token.
pub const LIVELINESS_PREFIX: &str = "@ros2_lv";

/// What a liveliness token announces.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum EntityKind {
    Node,
    Publisher,
    Subscription,
}

impl EntityKind {
    fn code(self) -> &'static str {
        match self {
            EntityKind::Node => "NN",
            EntityKind::Publisher => "MP",
            EntityKind::Subscription => "MS",
        }
    }
}

/// A message type as rmw_zenoh names it in keys: `pkg::msg::dds_::Type_` for `pkg/msg/Type`.
pub fn dds_type_name(type_name: &str) -> String {
    match type_name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, kind, t] => format!("{pkg}::{kind}::dds_::{t}_"),
        _ => type_name.replace('/', "::"),
    }
}

/// A name with its slashes as `%` (rmw_zenoh's mangling); an empty name is `%`.
pub fn mangle(name: &str) -> String {
    if name.is_empty() {
        "%".into()
    } else {
        name.replace('/', "%")
    }
}

/// The key expression of a topic's samples: `<domain>/<topic>/<dds type>/<type hash>`, the topic
/// without its leading slash. `type_hash` `*` gives the subscription's wildcard.
pub fn topic_key(domain: u32, topic: &str, type_name: &str, type_hash: &str) -> String {
    format!(
        "{domain}/{}/{}/{type_hash}",
        topic.trim_start_matches('/'),
        dds_type_name(type_name)
    )
}

/// The key of a subscription to `topic`: any type hash (a publisher of another distribution,
/// or a hash we compute differently, still arrives; its payload is checked when decoded).
pub fn subscription_key(domain: u32, topic: &str, type_name: &str) -> String {
    topic_key(domain, topic, type_name, "*")
}

/// The key of a subscription to `topic` of any type and any hash (`<domain>/<topic>/*/*`): an
/// image topic may carry `Image` or `CompressedImage`; the sample's key tells which.
pub fn any_type_key(domain: u32, topic: &str) -> String {
    format!("{domain}/{}/*/*", topic.trim_start_matches('/'))
}

/// The ROS type name (`pkg/msg/Type`) in a sample's key: the inverse of [`dds_type_name`] on its
/// second last chunk; `None` when the key does not end in `<pkg>::msg::dds_::<Type>_/<hash>`.
pub fn type_name_in_key(key: &str) -> Option<String> {
    let mut chunks = key.rsplit('/');
    let _hash = chunks.next()?;
    let dds = chunks.next()?;
    let (pkg, rest) = dds.split_once("::")?;
    let (kind, t) = rest.split_once("::dds_::")?;
    let t = t.strip_suffix('_')?;
    (!pkg.is_empty() && !kind.is_empty() && !t.is_empty()).then(|| format!("{pkg}/{kind}/{t}"))
}

/// The QoS part of a token for the default profile (reliable, volatile, keep last `depth`):
/// rmw_zenoh leaves each default field empty.
pub fn default_qos(depth: u32) -> String {
    format!("::,{depth}:,:,:,,")
}

/// Who owns a token: the session's Zenoh id (hex), the node's id within it, its namespace and
/// name.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct NodeIdentity {
    pub domain: u32,
    pub session_id: String,
    pub node_id: u32,
    /// `/` or `/robot1`.
    pub namespace: String,
    pub name: String,
}

impl NodeIdentity {
    /// `@ros2_lv/<domain>/<session>/<node id>/<entity id>/<kind>/<enclave>/<namespace>/<node>`.
    fn token_head(&self, entity_id: u32, kind: EntityKind) -> String {
        // The namespace `/` mangles to `%`, as rmw_zenoh writes the root namespace.
        let ns = self.namespace.trim_end_matches('/');
        format!(
            "{LIVELINESS_PREFIX}/{}/{}/{}/{entity_id}/{}/%/{}/{}",
            self.domain,
            self.session_id,
            self.node_id,
            kind.code(),
            mangle(ns),
            self.name
        )
    }

    /// The node's own token (its entity id is its node id).
    pub fn node_token(&self) -> String {
        self.token_head(self.node_id, EntityKind::Node)
    }

    /// A publisher's or a subscription's token: `.../<mangled topic>/<dds type>/<hash>/<qos>`.
    pub fn endpoint_token(
        &self,
        entity_id: u32,
        kind: EntityKind,
        topic: &str,
        type_name: &str,
        type_hash: &str,
        qos: &str,
    ) -> String {
        format!(
            "{}/{}/{}/{type_hash}/{qos}",
            self.token_head(entity_id, kind),
            mangle(topic),
            dds_type_name(type_name)
        )
    }
}

/// The publisher's global id: 16 bytes.
pub type Gid = [u8; 16];

/// The attachment of every sample rmw_zenoh publishes: its sequence number, its source time in
/// ns, and the publisher's gid, in Zenoh's serialization (little-endian `i64`s, then the gid as
/// a sequence: its length in LEB128, then its bytes).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Attachment {
    pub sequence: i64,
    pub source_timestamp_ns: i64,
    pub gid: Gid,
}

/// The attachment's length on the wire.
pub const ATTACHMENT_LEN: usize = 8 + 8 + 1 + 16;

impl Attachment {
    pub fn encode(&self) -> [u8; ATTACHMENT_LEN] {
        let mut out = [0u8; ATTACHMENT_LEN];
        out[..8].copy_from_slice(&self.sequence.to_le_bytes());
        out[8..16].copy_from_slice(&self.source_timestamp_ns.to_le_bytes());
        // 16 < 128: the LEB128 length is one byte.
        out[16] = self.gid.len() as u8;
        out[17..].copy_from_slice(&self.gid);
        out
    }

    /// Reads an attachment; `None` unless it is exactly the layout above.
    pub fn decode(bytes: &[u8]) -> Option<Self> {
        if bytes.len() != ATTACHMENT_LEN || bytes[16] as usize != std::mem::size_of::<Gid>() {
            return None;
        }
        let i64_at = |at: usize| bytes[at..at + 8].try_into().ok().map(i64::from_le_bytes);
        Some(Self {
            sequence: i64_at(0)?,
            source_timestamp_ns: i64_at(8)?,
            gid: bytes[17..].try_into().ok()?,
        })
    }
}

/// A gid for an entity: the first 16 bytes of the SHA-256 of its liveliness token (unique per
/// session, node and entity, and stable while they live).
pub fn gid_of(token: &str) -> Gid {
    use sha2::{Digest, Sha256};
    let d = Sha256::digest(token.as_bytes());
    let mut g = [0u8; 16];
    g.copy_from_slice(&d[..16]);
    g
}

/// Whether `hash` looks like a RIHS01 hash (the prefix and 64 hex digits).
pub fn is_rihs01(hash: &str) -> bool {
    hash.strip_prefix(RIHS01_PREFIX)
        .is_some_and(|h| h.len() == 64 && h.bytes().all(|b| b.is_ascii_hexdigit()))
}

/// A byte string as lowercase hex (a Zenoh id as rmw_zenoh writes it).
pub fn hex(bytes: &[u8]) -> String {
    bytes.iter().fold(String::new(), |mut s, b| {
        let _ = write!(s, "{b:02x}");
        s
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    const STRING_HASH: &str = "RIHS01_df668c740482bbd48fb39d76a70dfd4bd59db1288021743503259e948f6b1a18";

    /// rmw_zenoh's design document: `ros2 topic pub /chatter std_msgs/msg/String` on domain 0.
    #[test]
    fn the_key_of_a_topic_as_the_design_document_gives_it() {
        assert_eq!(
            topic_key(0, "/chatter", "std_msgs/msg/String", STRING_HASH),
            format!("0/chatter/std_msgs::msg::dds_::String_/{STRING_HASH}")
        );
        assert_eq!(
            subscription_key(2, "/cam0/image_raw", "sensor_msgs/msg/Image"),
            "2/cam0/image_raw/sensor_msgs::msg::dds_::Image_/*"
        );
        assert!(is_rihs01(STRING_HASH) && !is_rihs01("RIHS01_xyz"));
    }

    #[test]
    fn a_samples_key_names_its_type() {
        let key = topic_key(0, "/cam0/image_raw", "sensor_msgs/msg/CompressedImage", STRING_HASH);
        assert_eq!(
            type_name_in_key(&key).as_deref(),
            Some("sensor_msgs/msg/CompressedImage")
        );
        assert_eq!(any_type_key(3, "/cam0/image_raw"), "3/cam0/image_raw/*/*");
        assert_eq!(type_name_in_key("0/cam0/image_raw"), None);
        assert_eq!(type_name_in_key("0/x/std_msgs::msg::String/h"), None);
    }

    /// Tokens as the design document writes them for a node `talker` in the root namespace and
    /// its publisher on `/chatter` with the default QoS.
    #[test]
    fn liveliness_tokens_in_rmw_zenohs_layout() {
        let node = NodeIdentity {
            domain: 0,
            session_id: "aac3178e146ba6f1fc6e6a4085e77f21".into(),
            node_id: 0,
            namespace: "/".into(),
            name: "talker".into(),
        };
        assert_eq!(
            node.node_token(),
            "@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/0/NN/%/%/talker"
        );
        assert_eq!(
            node.endpoint_token(10, EntityKind::Publisher, "/chatter", "std_msgs/msg/String", STRING_HASH, &default_qos(7)),
            format!("@ros2_lv/0/aac3178e146ba6f1fc6e6a4085e77f21/0/10/MP/%/%/talker/%chatter/std_msgs::msg::dds_::String_/{STRING_HASH}/::,7:,:,:,,")
        );
        let robot = NodeIdentity {
            namespace: "/robot1".into(),
            ..node
        };
        assert!(
            robot.node_token().ends_with("/NN/%/%robot1/talker"),
            "{}",
            robot.node_token()
        );
    }

    #[test]
    fn the_attachment_round_trips_in_33_bytes() {
        let a = Attachment {
            sequence: 5,
            source_timestamp_ns: 1_403_715_273_262_142_976,
            gid: gid_of("@ros2_lv/0/x/0/1/MP"),
        };
        let bytes = a.encode();
        assert_eq!(bytes.len(), 33);
        assert_eq!(&bytes[..8], &5i64.to_le_bytes());
        assert_eq!(bytes[16], 16);
        assert_eq!(Attachment::decode(&bytes), Some(a));
        assert_eq!(Attachment::decode(&bytes[..32]), None);
        assert_ne!(gid_of("a"), gid_of("b"));
    }
}
