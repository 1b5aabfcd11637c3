//! iceoryx2 back-end: zero-copy publish/subscribe in shared memory, with an event service
//! beside every topic so a subscriber can sleep until a sample arrives.
//!
//! Each topic `t` is two iceoryx2 services: `<key_prefix>/<t>` (publish/subscribe of the
//! payload type, matched across binaries by its explicit iceoryx2 type name, which is the
//! message's `TYPE_NAME`) and `<key_prefix>/<t>/_wake` (event). A publisher writes the sample in
//! place in shared memory, sends it, then notifies; iceoryx2 only makes a system call for a
//! notification when the listener has drained the previous one, so a busy-polling subscriber
//! costs the publisher a few atomics per sample, not a syscall.
//!
//! Ports are generic over the iceoryx2 service flavour: [`crate::Shared`] ports use
//! `ipc_threadsafe::Service` so they can be moved to another thread (the cost is an
//! uncontended lock per call); [`crate::Local`] ports use `ipc::Service`, without the lock,
//! and stay on the thread that made them. The flavour is a property of this process's
//! handles only: the shared memory is the same, so ports of both flavours talk to each other,
//! in one process or across processes.

use crate::config::{BusConfig, WhenFull};
use crate::error::{BusError, Payload};
use iceoryx2::node::{NodeState, NodeView};
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::time::Duration;

/// The iceoryx2 service flavour of [`crate::Shared`] ports (and of the wakers).
pub(crate) type Svc = ipc_threadsafe::Service;

/// An iceoryx2 service flavour.
pub(crate) use iceoryx2::service::Service as Flavoured;

/// Identity of an iceoryx2 publisher (to recognise samples a bridge injected itself).
pub(crate) type OriginId = iceoryx2::identifiers::UniquePublisherId;

pub(crate) fn err(topic: &str, what: &str, e: impl std::fmt::Debug) -> BusError {
    BusError::Iceoryx2 { topic: topic.to_string(), reason: format!("{what}: {e:?}") }
}

/// An iceoryx2 configuration for a prefix (the isolation domain).
pub(crate) fn iox_config(prefix: &str) -> Result<iceoryx2::config::Config, BusError> {
    let mut config = iceoryx2::config::Config::default();
    config.global.prefix = FileName::new(prefix.as_bytes()).map_err(|e| err("-", "iceoryx2 prefix", e))?;
    Ok(config)
}

/// Creates the node a bus uses for all its iceoryx2 ports of flavour `S`.
pub(crate) fn create_node<S: Flavoured>(cfg: &BusConfig) -> Result<Node<S>, BusError> {
    let config = iox_config(&cfg.iceoryx2.prefix)?;
    let name = NodeName::new(&cfg.node_name).map_err(|e| err("-", "node name", e))?;
    NodeBuilder::new()
        .name(&name)
        .config(&config)
        // Signals belong to the application (ctrlc in the binaries), not to iceoryx2.
        .signal_handling_mode(SignalHandlingMode::Disabled)
        .create::<S>()
        .map_err(|e| err("-", "create node", e))
}

/// What [`crate::cleanup`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CleanupReport {
    /// Nodes found alive.
    pub alive: usize,
    /// Dead nodes whose resources were removed.
    pub cleaned: usize,
    /// Half-created services of dead processes removed (see [`crate::cleanup`]).
    pub orphans: usize,
    /// Dead nodes that could not be cleaned (permissions, or another process is on it).
    pub failed: usize,
}

/// Removes the iceoryx2 resources of every dead node under `prefix` (a process killed with
/// SIGKILL leaves its node, ports and shared memory behind; the next start removes them),
/// and the services such a process left half-created.
pub fn cleanup(prefix: &str) -> Result<CleanupReport, BusError> {
    let config = iox_config(prefix)?;
    let mut report = CleanupReport::default();
    let mut dead = Vec::new();
    // Dead-node detection is the same for both service flavours; `ipc` is the plain one.
    Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => report.alive += 1,
            NodeState::Dead(view) => {
                dead.push(view.id().value());
                match view.try_remove_stale_resources() {
                    Ok(()) => report.cleaned += 1,
                    Err(e) => {
                        tracing::warn!(prefix, error = ?e, "could not clean a dead iceoryx2 node");
                        report.failed += 1;
                    }
                }
            }
            NodeState::Inaccessible(id) | NodeState::Undefined(id) => {
                tracing::warn!(prefix, node = ?id, "iceoryx2 node in an unknown state");
                report.failed += 1;
            }
        }
        CallbackProgression::Continue
    })
    .map_err(|e| err("-", "list nodes", e))?;
    if report.cleaned > 0 {
        tracing::info!(prefix, cleaned = report.cleaned, "removed resources of dead iceoryx2 nodes");
    }
    report.orphans = remove_orphaned_creations(&config, &dead);
    Ok(report)
}

/// Removes the static configuration of every service under the config's prefix that a dead
/// process left half-created. iceoryx2 (0.10) writes a new service's file owner-read-write,
/// fills it in, then makes it read-only; a creator killed in between leaves a file that makes
/// every later open of the service fail with `HangsInCreation` (seen once in twenty SIGKILLs
/// of the learner: its restarts could no longer open `learner/stats`), and the dead node's
/// own clean-up does not remove it. A creator holds a service tag for the service in its
/// node's folder from before the file exists, so a half-created file that no node tags but
/// the `dead` ones is an orphan. (Not "no live node": a node created after the list was taken
/// — another service starting at the same moment — is in no list, and its creations must
/// stay.)
fn remove_orphaned_creations(config: &iceoryx2::config::Config, dead: &[u128]) -> usize {
    use std::os::unix::fs::PermissionsExt;
    let text = |b: &[u8]| String::from_utf8_lossy(b).into_owned();
    let g = &config.global;
    let services = std::path::PathBuf::from(text(g.service_dir().as_bytes()));
    let nodes = std::path::PathBuf::from(text(g.node_dir().as_bytes()));
    let prefix = text(g.prefix.as_bytes());
    let suffix = text(g.service.static_config_storage_suffix.as_bytes());
    let tag_suffix = text(g.node.service_tag_suffix.as_bytes());
    let node_dirs: Vec<std::path::PathBuf> = match std::fs::read_dir(&nodes) {
        Ok(d) => d
            .flatten()
            .filter(|e| !dead.iter().any(|id| e.file_name().to_string_lossy() == id.to_string()))
            .map(|e| e.path())
            .collect(),
        Err(_) => return 0,
    };
    let Ok(entries) = std::fs::read_dir(&services) else { return 0 };
    let mut removed = 0;
    for e in entries.flatten() {
        let name = e.file_name().to_string_lossy().into_owned();
        let Some(stem) = name.strip_prefix(&prefix).and_then(|n| n.strip_suffix(&suffix)) else { continue };
        // Owner read-write: not yet finalised (a finished one is read-only).
        let unfinished = e.metadata().is_ok_and(|m| m.is_file() && m.permissions().mode() & 0o777 == 0o600);
        let tag = format!("{prefix}{stem}{tag_suffix}");
        // Looked at after the file was seen: a creator's tag exists by then.
        if !unfinished || node_dirs.iter().any(|d| d.join(&tag).exists()) {
            continue;
        }
        match std::fs::remove_file(e.path()) {
            Ok(()) => {
                tracing::warn!(file = %e.path().display(), "removed an iceoryx2 service a dead process left half-created");
                removed += 1;
            }
            Err(error) => tracing::warn!(file = %e.path().display(), %error, "could not remove a half-created service"),
        }
    }
    removed
}

/// Event id a wake service sends when a notifier (a new publisher) appears.
const NOTIFIER_CREATED: usize = 1;

/// The two services of one topic.
struct TopicServices<M: Payload, S: Flavoured> {
    data: PubSubFactory<S, M, ()>,
    wake: iceoryx2::service::port_factory::event::PortFactory<S>,
}

fn open_services<M: Payload, S: Flavoured>(
    node: &Node<S>,
    cfg: &BusConfig,
    service: &str,
) -> Result<TopicServices<M, S>, BusError> {
    let ic = &cfg.iceoryx2;
    let name = ServiceName::new(service).map_err(|e| err(service, "service name", e))?;
    let data = node
        .service_builder(&name)
        .publish_subscribe::<M>()
        .max_publishers(ic.max_publishers)
        .max_subscribers(ic.max_subscribers)
        .max_nodes(ic.max_nodes)
        .subscriber_max_buffer_size(cfg.queue_depth)
        .history_size(0)
        .enable_safe_overflow(cfg.when_full == WhenFull::DropOldest)
        .open_or_create()
        .map_err(|e| err(service, "open publish-subscribe service", e))?;
    let wake_name = ServiceName::new(&format!("{service}/_wake")).map_err(|e| err(service, "service name", e))?;
    let wake = node
        .service_builder(&wake_name)
        .event()
        .max_notifiers(ic.max_publishers + 1)
        .max_listeners(ic.max_subscribers)
        .max_nodes(ic.max_nodes)
        // A new publisher's notifier wakes sleeping subscribers so they connect to it at
        // once: an iceoryx2 subscriber attaches to a publisher only when it next receives,
        // and a publisher that overflows a not-yet-attached queue leaves it unreadable until
        // the publisher goes away (seen with iceoryx2 0.10).
        .notifier_created_event(EventId::new(NOTIFIER_CREATED))
        .open_or_create()
        .map_err(|e| err(service, "open event service", e))?;
    Ok(TopicServices { data, wake })
}

/// Publisher half of an iceoryx2 topic.
pub(crate) struct IoxPub<M: Payload, S: Flavoured> {
    topic: String,
    publisher: Publisher<S, M, ()>,
    notifier: Notifier<S>,
    services: TopicServices<M, S>,
}

impl<M: Payload, S: Flavoured> IoxPub<M, S> {
    pub(crate) fn new(node: &Node<S>, cfg: &BusConfig, service: &str) -> Result<Self, BusError> {
        let services = open_services::<M, S>(node, cfg, service)?;
        let strategy = match cfg.when_full {
            WhenFull::DropOldest => BackpressureStrategy::DiscardData,
            WhenFull::Block => BackpressureStrategy::RetryUntilDelivered,
        };
        let publisher = services
            .data
            .publisher_builder()
            .backpressure_strategy(strategy)
            .create()
            .map_err(|e| err(service, "create publisher", e))?;
        let notifier = services.wake.notifier_builder().create().map_err(|e| err(service, "create notifier", e))?;
        Ok(Self { topic: service.to_string(), publisher, notifier, services })
    }

    /// Loans a sample in shared memory, lets `fill` write it in place, sends, notifies.
    pub(crate) fn send_with(&self, fill: impl FnOnce(&mut M)) -> Result<(), BusError> {
        let mut sample = self.publisher.loan().map_err(|e| err(&self.topic, "loan", e))?;
        fill(sample.payload_mut());
        sample.send().map_err(|e| err(&self.topic, "send", e))?;
        self.notify();
        Ok(())
    }

    fn notify(&self) {
        // A failed wake-up only delays a sleeping subscriber until its timeout; the sample
        // itself is delivered.
        if let Err(e) = self.notifier.notify() {
            tracing::debug!(topic = %self.topic, error = ?e, "iceoryx2 notify failed");
        }
    }

    pub(crate) fn subscriber_count(&self) -> usize {
        self.services.data.dynamic_config().number_of_subscribers()
    }

    pub(crate) fn id(&self) -> OriginId {
        self.publisher.id()
    }
}

/// Subscriber half of an iceoryx2 topic.
pub(crate) struct IoxSub<M: Payload, S: Flavoured> {
    topic: String,
    subscriber: Subscriber<S, M, ()>,
    listener: Listener<S>,
    _services: TopicServices<M, S>,
}

impl<M: Payload, S: Flavoured> IoxSub<M, S> {
    pub(crate) fn new(node: &Node<S>, cfg: &BusConfig, service: &str) -> Result<Self, BusError> {
        let services = open_services::<M, S>(node, cfg, service)?;
        let subscriber = services
            .data
            .subscriber_builder()
            .buffer_size(cfg.queue_depth)
            .create()
            .map_err(|e| err(service, "create subscriber", e))?;
        let listener = services.wake.listener_builder().create().map_err(|e| err(service, "create listener", e))?;
        Ok(Self { topic: service.to_string(), subscriber, listener, _services: services })
    }

    /// Takes one sample, if any, copying it out of shared memory (payloads are a few dozen
    /// bytes), with the id of the publisher that sent it.
    pub(crate) fn try_recv(&self) -> Result<Option<(M, OriginId)>, BusError> {
        match self.subscriber.receive() {
            Ok(Some(sample)) => Ok(Some((*sample.payload(), sample.origin()))),
            Ok(None) => Ok(None),
            Err(e) => Err(err(&self.topic, "receive", e)),
        }
    }

    /// Sleeps until a publisher notifies or `timeout` passes.
    ///
    /// A wait cut short by a signal (EINTR: SIGTERM, a debugger attaching, ...) is a plain
    /// early wake-up: the caller polls again and checks its own stop flag, so a signal never
    /// turns into an error of the service.
    ///
    /// iceoryx2 0.10 turns the timeout into a socket receive timeout of whole microseconds, and
    /// a receive timeout of zero means *no* timeout: a wait of less than a microsecond would
    /// sleep until the next notification, however late. So a sub-microsecond wait is a
    /// non-blocking check, and any other is rounded up to whole microseconds.
    pub(crate) fn wait(&self, timeout: Duration) -> Result<(), BusError> {
        let r = if timeout < Duration::from_micros(1) {
            self.listener.try_wait(|_| {})
        } else {
            self.listener.timed_wait(|_| {}, round_up_to_micros(timeout))
        };
        match r {
            Ok(n) => {
                tracing::trace!(topic = %self.topic, notifications = n, "iceoryx2 listener woke");
                Ok(())
            }
            Err(iceoryx2::port::listener::ListenerWaitError::InterruptSignal) => Ok(()),
            Err(e) => Err(err(&self.topic, "wait", e)),
        }
    }
}

/// `d` rounded up to a whole number of microseconds.
fn round_up_to_micros(d: Duration) -> Duration {
    let us = d.as_nanos().div_ceil(1000);
    Duration::from_micros(u64::try_from(us).unwrap_or(u64::MAX))
}

/// A notifier on a topic's wake service, for waking a subscriber from another source (a
/// "both" subscriber's zenoh side).
pub(crate) struct Waker {
    notifier: Notifier<Svc>,
    _wake: iceoryx2::service::port_factory::event::PortFactory<Svc>,
}

impl Waker {
    pub(crate) fn new(node: &Node<Svc>, cfg: &BusConfig, service: &str) -> Result<Self, BusError> {
        let ic = &cfg.iceoryx2;
        let wake_name = ServiceName::new(&format!("{service}/_wake")).map_err(|e| err(service, "service name", e))?;
        let wake = node
            .service_builder(&wake_name)
            .event()
            .max_notifiers(ic.max_publishers + 1)
            .max_listeners(ic.max_subscribers)
            .max_nodes(ic.max_nodes)
            .notifier_created_event(EventId::new(NOTIFIER_CREATED))
            .open_or_create()
            .map_err(|e| err(service, "open event service", e))?;
        let notifier = wake.notifier_builder().create().map_err(|e| err(service, "create notifier", e))?;
        Ok(Self { notifier, _wake: wake })
    }

    pub(crate) fn wake(&self) {
        let _ = self.notifier.notify();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn waits_round_up_to_whole_microseconds() {
        assert_eq!(round_up_to_micros(Duration::from_nanos(1)), Duration::from_micros(1));
        assert_eq!(round_up_to_micros(Duration::from_nanos(1000)), Duration::from_micros(1));
        assert_eq!(round_up_to_micros(Duration::from_nanos(1001)), Duration::from_micros(2));
        assert_eq!(round_up_to_micros(Duration::from_millis(3)), Duration::from_millis(3));
    }

    /// Removes every file of `prefix` that iceoryx2 keeps in its two places.
    fn purge(prefix: &str) {
        fn walk(dir: &std::path::Path, prefix: &str) {
            let Ok(entries) = std::fs::read_dir(dir) else { return };
            for e in entries.flatten() {
                let p = e.path();
                if p.is_dir() {
                    walk(&p, prefix);
                } else if e.file_name().to_string_lossy().starts_with(prefix) {
                    let _ = std::fs::remove_file(&p);
                }
            }
        }
        walk(std::path::Path::new("/dev/shm"), prefix);
        walk(std::path::Path::new("/tmp/iceoryx2"), prefix);
    }

    #[test]
    fn a_sub_microsecond_wait_on_the_listener_returns() {
        let mut cfg = BusConfig::default();
        cfg.iceoryx2.prefix = format!("iowait{}_", std::process::id());
        cfg.node_name = "tiny".into();
        let (tx, rx) = std::sync::mpsc::channel();
        let c = cfg.clone();
        // The wait runs on its own thread so a regression (a wait that never returns) fails
        // the test instead of hanging it.
        std::thread::spawn(move || {
            {
                let node = create_node::<Svc>(&c).unwrap();
                let sub = IoxSub::<msgs::SensorSample, Svc>::new(&node, &c, "lcsbot/t/tiny").unwrap();
                for ns in [1, 500, 999] {
                    sub.wait(Duration::from_nanos(ns)).unwrap();
                }
            }
            // Ports and node are gone before the files are purged.
            let _ = tx.send(());
        });
        let r = rx.recv_timeout(Duration::from_secs(10));
        purge(&cfg.iceoryx2.prefix);
        assert!(r.is_ok(), "a sub-microsecond wait on the iceoryx2 listener did not return");
    }
}
