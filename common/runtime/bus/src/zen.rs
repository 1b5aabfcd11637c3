//! zenoh back-end: postcard-encoded payloads, a session per bus, liveliness tokens.
//!
//! Only zenoh's synchronous API (`.wait()`) is used; zenoh runs its own runtime threads, so
//! no tokio runtime leaks into the rest of the crate. Incoming samples arrive on zenoh's
//! threads through a callback that moves the payload (no copy) into the subscriber's
//! [`Mailbox`]; the subscriber decodes on its own thread.

use crate::config::{AccessConfig, BusConfig, WhenFull, ZenohMode};
use crate::error::BusError;
use crate::inproc::Mailbox;
use serde_json::json;
use std::collections::BTreeSet;
use std::sync::{Arc, Mutex};
use zenoh::bytes::ZBytes;
use zenoh::qos::CongestionControl;
use zenoh::sample::{Locality, SampleKind};
use zenoh::Wait;

pub(crate) fn err(topic: &str, what: &str, e: impl std::fmt::Display) -> BusError {
    BusError::Zenoh { topic: topic.to_string(), reason: format!("{what}: {e}") }
}

/// Builds zenoh's configuration from ours (every key we set is listed in docs/transports.md).
pub(crate) fn zenoh_config(cfg: &BusConfig) -> Result<zenoh::Config, BusError> {
    let z = &cfg.zenoh;
    let mut c = zenoh::Config::default();
    let mut set = |key: &str, value: serde_json::Value| {
        c.insert_json5(key, &value.to_string()).map_err(|e| err("-", &format!("zenoh config {key}"), e))
    };
    set(
        "mode",
        json!(match z.mode {
            ZenohMode::Peer => "peer",
            ZenohMode::Client => "client",
        }),
    )?;
    set("listen/endpoints", json!(z.listen))?;
    set("connect/endpoints", json!(z.connect))?;
    set("scouting/multicast/enabled", json!(z.multicast_scouting))?;
    // Gossip would have peers connect to endpoints they hear about; our graphs name every
    // link explicitly (and it measurably slowed the loopback bench).
    set("scouting/gossip/enabled", json!(false))?;
    set("transport/link/tx/lease", json!(z.lease_ms))?;
    set("transport/link/tx/keep_alive", json!(z.keep_alive))?;
    if z.low_latency {
        // zenoh refuses the low-latency transport with QoS on.
        set("transport/unicast/lowlatency", json!(true))?;
        set("transport/unicast/qos/enabled", json!(false))?;
    }
    if let Some(tls) = &z.tls {
        // Empty means "not set" (zenoh would try to open a file named "").
        if !tls.root_ca_certificate.is_empty() {
            set("transport/link/tls/root_ca_certificate", json!(tls.root_ca_certificate))?;
        }
        if let Some(v) = &tls.listen_private_key {
            set("transport/link/tls/listen_private_key", json!(v))?;
        }
        if let Some(v) = &tls.listen_certificate {
            set("transport/link/tls/listen_certificate", json!(v))?;
        }
        set("transport/link/tls/enable_mtls", json!(tls.enable_mtls))?;
        if let Some(v) = &tls.connect_private_key {
            set("transport/link/tls/connect_private_key", json!(v))?;
        }
        if let Some(v) = &tls.connect_certificate {
            set("transport/link/tls/connect_certificate", json!(v))?;
        }
        set("transport/link/tls/verify_name_on_connect", json!(tls.verify_name_on_connect))?;
    }
    if let Some(auth) = &cfg.zenoh.auth {
        set("transport/auth/usrpwd/user", json!(auth.user))?;
        set("transport/auth/usrpwd/password", json!(auth.password))?;
        if let Some(f) = &auth.dictionary_file {
            set("transport/auth/usrpwd/dictionary_file", json!(f))?;
        }
    }
    if let Some(access) = &cfg.zenoh.access {
        set("access_control", access_control(access, &z.key_prefix))?;
    }
    Ok(c)
}

/// zenoh's `access_control` section for our grants: deny by default; per role, what its
/// peers may publish comes in (`put`, `delete`) and our interest in it goes out
/// (`declare_subscriber`), what they may subscribe to goes out (`put`, `delete`) once their
/// interest has come in; liveliness under `<key_prefix>/_alive` both ways for every role.
fn access_control(access: &AccessConfig, key_prefix: &str) -> serde_json::Value {
    let keys = |topics: &[String]| topics.iter().map(|t| format!("{key_prefix}/{t}")).collect::<Vec<_>>();
    let alive = vec![format!("{key_prefix}/_alive/**")];
    let liveliness = ["liveliness_token", "declare_liveliness_subscriber", "liveliness_query", "query", "reply"];
    let (mut rules, mut subjects, mut policies) = (Vec::new(), Vec::new(), Vec::new());
    for (i, g) in access.grants.iter().enumerate() {
        let id = |what: &str| format!("{}#{i} {what}", g.role);
        let (publish, subscribe) = (keys(&g.publish), keys(&g.subscribe));
        let wanted = [
            ("publishes", "ingress", &["put", "delete"][..], publish.clone()),
            ("is heard", "egress", &["declare_subscriber"][..], publish),
            ("subscribes", "ingress", &["declare_subscriber"][..], subscribe.clone()),
            ("is sent", "egress", &["put", "delete"][..], subscribe),
            ("liveliness in", "ingress", &liveliness[..], alive.clone()),
            ("liveliness out", "egress", &liveliness[..], alive.clone()),
        ];
        let mut mine = Vec::new();
        // zenoh refuses a rule without key expressions: a role that publishes nothing has no
        // "publishes" rule (and so may publish nothing).
        for (what, flow, messages, key_exprs) in wanted.into_iter().filter(|w| !w.3.is_empty()) {
            mine.push(id(what));
            rules.push(json!({ "id": id(what), "permission": "allow", "flows": [flow], "messages": messages, "key_exprs": key_exprs }));
        }
        let mut subject = json!({ "id": id("peers") });
        if !g.users.is_empty() {
            subject["usernames"] = json!(g.users);
        }
        if !g.cert_common_names.is_empty() {
            subject["cert_common_names"] = json!(g.cert_common_names);
        }
        subjects.push(subject);
        policies.push(json!({ "id": id("policy"), "rules": mine, "subjects": [id("peers")] }));
    }
    json!({ "enabled": true, "default_permission": "deny", "rules": rules, "subjects": subjects, "policies": policies })
}

/// A bus's zenoh session.
#[derive(Clone)]
pub(crate) struct ZSession {
    pub(crate) session: zenoh::Session,
    pub(crate) key_prefix: String,
}

impl ZSession {
    pub(crate) fn open(cfg: &BusConfig) -> Result<Self, BusError> {
        let session = zenoh::open(zenoh_config(cfg)?).wait().map_err(|e| err("-", "open session", e))?;
        tracing::debug!(zid = %session.zid(), listen = ?cfg.zenoh.listen, connect = ?cfg.zenoh.connect, "zenoh session open");
        Ok(Self { session, key_prefix: cfg.zenoh.key_prefix.clone() })
    }

    pub(crate) fn key(&self, topic: &str) -> String {
        format!("{}/{}", self.key_prefix, topic)
    }
}

/// Publisher half of a zenoh topic.
pub(crate) struct ZPub {
    topic: String,
    publisher: zenoh::pubsub::Publisher<'static>,
}

impl ZPub {
    /// `remote_only`: never deliver to subscribers of this same session (the bridge).
    pub(crate) fn new(s: &ZSession, topic: &str, when_full: WhenFull, remote_only: bool) -> Result<Self, BusError> {
        let key = s.key(topic);
        let mut b = s
            .session
            .declare_publisher(key.clone())
            .congestion_control(match when_full {
                WhenFull::DropOldest => CongestionControl::Drop,
                WhenFull::Block => CongestionControl::Block,
            })
            .express(true);
        if remote_only {
            b = b.allowed_destination(Locality::Remote);
        }
        let publisher = b.wait().map_err(|e| err(&key, "declare publisher", e))?;
        Ok(Self { topic: key, publisher })
    }

    pub(crate) fn put(&self, bytes: Vec<u8>) -> Result<(), BusError> {
        self.publisher.put(bytes).wait().map_err(|e| err(&self.topic, "put", e))
    }

    pub(crate) fn has_subscribers(&self) -> bool {
        self.publisher.matching_status().wait().map(|m| m.matching()).unwrap_or(false)
    }
}

/// Subscriber half of a zenoh topic: payloads queue in a mailbox.
pub(crate) struct ZSub {
    _subscriber: zenoh::pubsub::Subscriber<()>,
    pub(crate) mailbox: Arc<Mailbox<ZBytes>>,
}

impl ZSub {
    /// `on_arrival` runs on zenoh's thread after each queued payload (a "both" subscriber
    /// uses it to wake its iceoryx2 listener). `remote_only`: ignore this session's own puts.
    pub(crate) fn new(
        s: &ZSession,
        topic: &str,
        depth: usize,
        when_full: WhenFull,
        remote_only: bool,
        on_arrival: Option<Box<dyn Fn() + Send + Sync>>,
    ) -> Result<Self, BusError> {
        let key = s.key(topic);
        let mailbox = Arc::new(Mailbox::new(depth, when_full));
        let mb = mailbox.clone();
        let mut b = s.session.declare_subscriber(key.clone()).callback(move |sample| {
            if sample.kind() == SampleKind::Put {
                mb.push(sample.payload().clone());
                if let Some(f) = &on_arrival {
                    f();
                }
            }
        });
        if remote_only {
            b = b.allowed_origin(Locality::Remote);
        }
        let subscriber = b.wait().map_err(|e| err(&key, "declare subscriber", e))?;
        Ok(Self { _subscriber: subscriber, mailbox })
    }
}

impl Drop for ZSub {
    fn drop(&mut self) {
        // Releases a zenoh thread blocked on a full mailbox (WhenFull::Block).
        self.mailbox.close();
    }
}

/// A change in the set of live peers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PeerEvent {
    /// A peer's liveliness token appeared.
    Appeared(String),
    /// A peer's liveliness token vanished (it closed, or its lease expired).
    Vanished(String),
}

/// This process's liveliness token, and the tokens of the others under the same key prefix.
pub struct Liveliness {
    _token: zenoh::liveliness::LivelinessToken,
    _watch: zenoh::pubsub::Subscriber<()>,
    alive: Arc<Mutex<BTreeSet<String>>>,
    events: Arc<Mailbox<PeerEvent>>,
    own: String,
}

impl std::fmt::Debug for Liveliness {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Liveliness").field("own", &self.own).field("alive", &self.peers()).finish()
    }
}

impl Liveliness {
    pub(crate) fn new(s: &ZSession, node_name: &str) -> Result<Self, BusError> {
        let base = format!("{}/_alive", s.key_prefix);
        let own_key = format!("{base}/{node_name}");
        let token = s
            .session
            .liveliness()
            .declare_token(own_key.clone())
            .wait()
            .map_err(|e| err(&own_key, "declare liveliness token", e))?;
        let alive = Arc::new(Mutex::new(BTreeSet::new()));
        let events = Arc::new(Mailbox::new(1024, WhenFull::DropOldest));
        let (a, ev, strip) = (alive.clone(), events.clone(), format!("{base}/"));
        let watch = s
            .session
            .liveliness()
            .declare_subscriber(format!("{base}/*"))
            .history(true)
            .callback(move |sample| {
                let Some(name) = sample.key_expr().as_str().strip_prefix(&strip) else {
                    return;
                };
                let name = name.to_string();
                let mut set = a.lock().unwrap_or_else(|e| e.into_inner());
                match sample.kind() {
                    SampleKind::Put => {
                        if set.insert(name.clone()) {
                            ev.push(PeerEvent::Appeared(name));
                        }
                    }
                    SampleKind::Delete => {
                        if set.remove(&name) {
                            ev.push(PeerEvent::Vanished(name));
                        }
                    }
                }
            })
            .wait()
            .map_err(|e| err(&base, "declare liveliness subscriber", e))?;
        Ok(Self { _token: token, _watch: watch, alive, events, own: node_name.to_string() })
    }

    /// True while `name`'s token is alive (this process's own name included).
    pub fn peer_alive(&self, name: &str) -> bool {
        self.alive.lock().unwrap_or_else(|e| e.into_inner()).contains(name)
    }

    /// Names of every live token, sorted.
    pub fn peers(&self) -> Vec<String> {
        self.alive.lock().unwrap_or_else(|e| e.into_inner()).iter().cloned().collect()
    }

    /// The next appearance/disappearance, if one is queued.
    pub fn try_event(&self) -> Option<PeerEvent> {
        self.events.try_pop()
    }

    /// Waits for the next appearance/disappearance for at most `timeout`.
    pub fn event_timeout(&self, timeout: std::time::Duration) -> Option<PeerEvent> {
        crate::inproc::pop_timeout(&self.events, timeout)
    }
}
