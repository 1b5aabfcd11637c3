//! Bus configuration: which back-end carries each topic, and how each back-end is set up.
//!
//! Every section is `#[serde(default, deny_unknown_fields)]` so it can be embedded in a
//! graph file (TOML) and a typo is an error, not a silently ignored key.
//!
//! ```
//! let cfg: bus::BusConfig = toml::from_str(r#"
//!     default_backend = "iceoryx2"
//!     [topics]
//!     "motor/cmd" = "both"
//!     [zenoh]
//!     listen = ["tcp/127.0.0.1:7447"]
//!     lease_ms = 1000
//! "#).unwrap();
//! assert_eq!(cfg.backend_for("motor/cmd"), bus::Transport::Both);
//! assert_eq!(cfg.backend_for("sensors"), bus::Transport::Iceoryx2);
//! cfg.validate().unwrap();
//! ```
use crate::error::BusError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// Which transport carries a topic: the one enum of the bus and the graph files, defined
/// beside the topics it is for.
pub use msgs::topics::Transport;

/// What a publisher does when a subscriber's queue is full.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum WhenFull {
    /// Drop the oldest queued sample (iceoryx2 safe overflow, zenoh congestion control "drop",
    /// in-process: pop the oldest). Publishers never block; receivers see the gap.
    #[default]
    DropOldest,
    /// Block the publisher until there is room (lossless; a stalled subscriber stalls it).
    Block,
}

/// The whole bus configuration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct BusConfig {
    /// Name of this process: its iceoryx2 node name and its zenoh liveliness token
    /// (`<zenoh.key_prefix>/_alive/<node_name>`).
    pub node_name: String,
    /// Back-end of every topic not listed in `topics`.
    pub default_backend: Transport,
    /// Per-topic back-end, keyed by the topic name relative to the robot (e.g. `"sensors"`).
    pub topics: BTreeMap<String, Transport>,
    /// Queue depth of each subscriber (all back-ends).
    pub queue_depth: usize,
    /// What a publisher does when a subscriber's queue is full.
    pub when_full: WhenFull,
    /// iceoryx2 settings.
    pub iceoryx2: Iceoryx2Config,
    /// zenoh settings.
    pub zenoh: ZenohConfig,
}

impl Default for BusConfig {
    fn default() -> Self {
        Self {
            node_name: "node".into(),
            default_backend: Transport::InProcess,
            topics: BTreeMap::new(),
            queue_depth: 64,
            when_full: WhenFull::DropOldest,
            iceoryx2: Iceoryx2Config::default(),
            zenoh: ZenohConfig::default(),
        }
    }
}

impl BusConfig {
    /// A configuration carrying every topic on one back-end.
    pub fn with_backend(backend: Transport) -> Self {
        Self { default_backend: backend, ..Self::default() }
    }

    /// The back-end a topic uses.
    pub fn backend_for(&self, topic: &str) -> Transport {
        self.topics.get(topic).copied().unwrap_or(self.default_backend)
    }

    /// Checks the values serde cannot check.
    pub fn validate(&self) -> Result<(), BusError> {
        let bad = |what: String| Err(BusError::Config(what));
        if self.queue_depth == 0 {
            return bad("queue_depth must be at least 1".into());
        }
        if self.iceoryx2.prefix.is_empty()
            || !self.iceoryx2.prefix.bytes().all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-')
        {
            return bad(format!(
                "iceoryx2.prefix {:?} must be non-empty ASCII letters, digits, '_' or '-'",
                self.iceoryx2.prefix
            ));
        }
        if self.iceoryx2.max_publishers == 0 || self.iceoryx2.max_subscribers == 0 {
            return bad("iceoryx2.max_publishers and max_subscribers must be at least 1".into());
        }
        crate::error::check_key_part("zenoh.key_prefix", &self.zenoh.key_prefix)?;
        crate::error::check_key_part("node_name", &self.node_name)?;
        if self.zenoh.lease_ms < 100 {
            return bad(format!("zenoh.lease_ms {} is below 100 ms", self.zenoh.lease_ms));
        }
        if self.zenoh.keep_alive == 0 {
            return bad("zenoh.keep_alive must be at least 1".into());
        }
        let all = self.zenoh.listen.iter().chain(self.zenoh.connect.iter());
        for ep in all {
            let Some((proto, addr)) = ep.split_once('/') else {
                return bad(format!("zenoh endpoint {ep:?} is not <proto>/<address>"));
            };
            if proto != "tcp" && proto != "tls" {
                return bad(format!("zenoh endpoint {ep:?}: only tcp and tls are built in"));
            }
            if proto == "tls" && self.zenoh.tls.is_none() {
                return bad(format!("zenoh endpoint {ep:?} needs a [zenoh.tls] section"));
            }
            if !self.zenoh.allow_non_loopback && !is_loopback_endpoint(addr) {
                return bad(format!(
                    "zenoh endpoint {ep:?} is not loopback; set zenoh.allow_non_loopback = true to go off-machine"
                ));
            }
        }
        if let Some(auth) = &self.zenoh.auth {
            if auth.user.is_empty() {
                return bad("zenoh.auth.user must not be empty".into());
            }
        }
        self.validate_access()
    }

    /// Grants name a role and well-formed topics; a grant by user needs the dictionary the
    /// users are checked against.
    fn validate_access(&self) -> Result<(), BusError> {
        let Some(access) = &self.zenoh.access else { return Ok(()) };
        let bad = |what: String| Err(BusError::Config(format!("zenoh.access: {what}")));
        let dictionary = self.zenoh.auth.as_ref().and_then(|a| a.dictionary_file.as_ref());
        for g in &access.grants {
            if g.role.is_empty() {
                return bad("a grant without a role name".into());
            }
            for t in g.publish.iter().chain(&g.subscribe) {
                if t.is_empty() || t.starts_with('/') || t.ends_with('/') || t.contains(char::is_whitespace) {
                    return bad(format!("role {}: {t:?} is not a topic", g.role));
                }
            }
            if !g.users.is_empty() && dictionary.is_none() {
                return bad(format!(
                    "role {} is known by its user, but zenoh.auth.dictionary_file (the users to check) is not set",
                    g.role
                ));
            }
        }
        Ok(())
    }
}

/// True for `127.x.y.z:port`, `localhost:port` and `[::1]:port` (the part after `proto/`).
fn is_loopback_endpoint(addr: &str) -> bool {
    // Drop zenoh's `#key=value` endpoint config and `?` metadata.
    let addr = addr.split(['#', '?']).next().unwrap_or(addr);
    let host = match addr.rsplit_once(':') {
        Some((h, _port)) => h,
        None => addr,
    };
    let host = host.trim_start_matches('[').trim_end_matches(']');
    host == "localhost"
        || host == "::1"
        || host.parse::<std::net::Ipv4Addr>().map(|ip| ip.is_loopback()).unwrap_or(false)
}

/// iceoryx2 settings.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Iceoryx2Config {
    /// Prefix of every iceoryx2 file and shared-memory segment: the isolation domain. Two
    /// graphs (or two tests) with different prefixes never see each other.
    pub prefix: String,
    /// Maximum publishers per topic service.
    pub max_publishers: usize,
    /// Maximum subscribers per topic service.
    pub max_subscribers: usize,
    /// Maximum nodes (processes) per topic service.
    pub max_nodes: usize,
    /// Remove the resources of dead iceoryx2 nodes when the bus starts.
    pub cleanup_at_start: bool,
}

impl Default for Iceoryx2Config {
    fn default() -> Self {
        Self { prefix: "lcsbot_".into(), max_publishers: 4, max_subscribers: 16, max_nodes: 20, cleanup_at_start: true }
    }
}

/// zenoh settings. Defaults: peer mode, no endpoints (set `listen` and/or `connect`),
/// multicast scouting off, a 1 s lease.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ZenohConfig {
    /// Key prefix of every topic, e.g. `lcsbot/r1` (the robot). Topic `sensors` becomes
    /// `<key_prefix>/sensors`.
    pub key_prefix: String,
    /// zenoh mode: `peer` (default) or `client` (to a router).
    pub mode: ZenohMode,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447`.
    pub listen: Vec<String>,
    /// Endpoints to connect to, e.g. `tcp/127.0.0.1:7447`.
    pub connect: Vec<String>,
    /// Allow endpoints that are not loopback (going off-machine is an explicit choice).
    pub allow_non_loopback: bool,
    /// Multicast scouting (off by default: zenoh 1.9+ peers do not relay, endpoints are explicit).
    pub multicast_scouting: bool,
    /// Link lease in milliseconds: a dead or hung peer is noticed after at most this long.
    pub lease_ms: u64,
    /// Keep-alive messages per lease.
    pub keep_alive: u32,
    /// zenoh's low-latency transport: a put writes to the link on the caller's thread
    /// instead of handing the message to zenoh's transmit thread (no batching, no QoS
    /// priorities). Both ends of a link must set it. Off by default (zenoh's default).
    pub low_latency: bool,
    /// TLS for `tls/...` endpoints.
    pub tls: Option<TlsConfig>,
    /// User/password authentication.
    pub auth: Option<AuthConfig>,
    /// Access control: what each kind of peer may publish into this process and subscribe
    /// to from it (zenoh's `access_control`; everything not granted is refused). Graphs
    /// generate it from their `[access]` section (`service::bus_config_on`).
    pub access: Option<AccessConfig>,
}

impl Default for ZenohConfig {
    fn default() -> Self {
        Self {
            key_prefix: "lcsbot/robot".into(),
            mode: ZenohMode::Peer,
            listen: Vec::new(),
            connect: Vec::new(),
            allow_non_loopback: false,
            multicast_scouting: false,
            lease_ms: 1000,
            keep_alive: 4,
            low_latency: false,
            tls: None,
            auth: None,
            access: None,
        }
    }
}

/// zenoh session mode.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ZenohMode {
    /// Peer to peer (every peer connects directly to a listener).
    #[default]
    Peer,
    /// Client of a zenoh router.
    Client,
}

/// TLS files (PEM) for zenoh's `tls/` endpoints.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TlsConfig {
    /// CA certificate used to verify the other side (empty: not set).
    pub root_ca_certificate: String,
    /// Private key of a listener.
    pub listen_private_key: Option<String>,
    /// Certificate of a listener.
    pub listen_certificate: Option<String>,
    /// Require client certificates (mutual TLS).
    pub enable_mtls: bool,
    /// Private key presented when connecting (mutual TLS).
    pub connect_private_key: Option<String>,
    /// Certificate presented when connecting (mutual TLS).
    pub connect_certificate: Option<String>,
    /// Check the server's name against its certificate when connecting.
    pub verify_name_on_connect: bool,
}

/// zenoh user/password authentication.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AuthConfig {
    /// User this process presents.
    pub user: String,
    /// Its password.
    pub password: String,
    /// File of `user:password` lines this process accepts from others.
    pub dictionary_file: Option<String>,
}

/// Access control over a process's zenoh links: a list of grants, each for one kind of
/// peer (a *role*). A message a grant does not allow is dropped by zenoh at the link, in
/// either direction: a peer's publication on a topic its role does not own never reaches
/// this process's subscribers, and this process's samples go only to peers whose role may
/// subscribe to them. Liveliness (who is there) is open to every granted peer.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AccessConfig {
    /// The roles, in order (zenoh takes the union of what matching grants allow).
    pub grants: Vec<Grant>,
}

/// What the peers of one role may do over a link.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Grant {
    /// The role's name (names zenoh's rules and subjects, for its logs).
    pub role: String,
    /// The role's peers by the user name they authenticate with (`auth`; only a listener
    /// learns the user of a peer that connects to it).
    pub users: Vec<String>,
    /// The role's peers by the common name of their TLS certificate (mutual TLS).
    pub cert_common_names: Vec<String>,
    /// Topics (relative to `key_prefix`; zenoh's `*` and `**` allowed) its peers may publish.
    pub publish: Vec<String>,
    /// Topics its peers may subscribe to.
    pub subscribe: Vec<String>,
}

impl Grant {
    /// Whether the grant names its peers; one that names none applies to every peer (how a
    /// process that only connects, and so cannot learn its peers' users, states what it
    /// accepts from the machines it connects to).
    pub fn any_peer(&self) -> bool {
        self.users.is_empty() && self.cert_common_names.is_empty()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_round_trips_through_toml_and_validates() {
        let c = BusConfig::default();
        c.validate().unwrap();
        let text = toml::to_string(&c).unwrap();
        let back: BusConfig = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn unknown_keys_are_rejected() {
        assert!(toml::from_str::<BusConfig>("defualt_backend = \"zenoh\"").is_err());
        assert!(toml::from_str::<BusConfig>("[zenoh]\nleese_ms = 3").is_err());
    }

    #[test]
    fn non_loopback_endpoint_needs_opt_in() {
        let mut c = BusConfig::default();
        c.zenoh.connect = vec!["tcp/192.0.2.7:7447".into()];
        assert!(c.validate().is_err());
        c.zenoh.allow_non_loopback = true;
        c.validate().unwrap();
        c.zenoh.connect = vec!["tcp/[::1]:7447".into(), "tcp/localhost:1".into()];
        c.zenoh.allow_non_loopback = false;
        c.validate().unwrap();
        c.zenoh.connect = vec!["udp/127.0.0.1:7447".into()];
        assert!(c.validate().is_err());
        c.zenoh.connect = vec!["tls/127.0.0.1:7447".into()];
        assert!(c.validate().is_err(), "tls endpoint without a tls section");
    }

    #[test]
    fn bad_prefix_and_lease_are_rejected() {
        let mut c = BusConfig::default();
        c.iceoryx2.prefix = "a/b".into();
        assert!(c.validate().is_err());
        let mut c = BusConfig::default();
        c.zenoh.lease_ms = 5;
        assert!(c.validate().is_err());
        let mut c = BusConfig::default();
        c.zenoh.key_prefix = "lcsbot/*".into();
        assert!(c.validate().is_err());
    }
}
