//! One small, synchronous publish/subscribe API over three back-ends: iceoryx2 (zero-copy
//! shared memory between processes on one machine), zenoh (postcard over the network or
//! loopback) and in-process channels (several services in one process, and tests).
//!
//! A [`Bus`] is built from a [`BusConfig`] (serde, embeddable in a graph file) that says
//! which back-end carries each topic. Publishers stamp the sequence number of every message;
//! subscribers count gaps, duplicates, reordering and undecodable payloads
//! ([`ReceiverStats`]) and never panic on what a peer sends. [`Bus::liveliness`] declares
//! this process's zenoh liveliness token and watches the others'. [`bridge::Bridge`]
//! forwards chosen topics between iceoryx2 and zenoh; [`cleanup`] removes what crashed
//! processes left in shared memory. [`Bus::local`] gives a [`LocalBus`] whose ports use
//! iceoryx2's single-threaded flavour ([`Local`]: no lock per call, cannot leave the thread);
//! [`Shared`] ports, the default, can be moved between threads. Both talk to each other.
//!
//! ```
//! use bus::{Bus, BusConfig};
//! use msgs::{Header, SensorSample};
//! use std::time::Duration;
//!
//! let bus = Bus::new(BusConfig::default()).unwrap(); // in-process by default
//! // The topic carries its message type: `rx` is a `Subscriber<SensorSample>`.
//! let mut rx = bus.subscriber(msgs::topics::SENSORS).unwrap();
//! let mut tx = bus.publisher(msgs::topics::SENSORS).unwrap();
//! let s = SensorSample { header: Header::new(0, 5), ldr_ohm: [1.0, 2.0, 3.0], ..Default::default() };
//! tx.send(&s).unwrap();
//! tx.send(&s).unwrap();
//! let a = rx.recv_timeout(Duration::from_secs(1)).unwrap().unwrap();
//! let b = rx.try_recv().unwrap().unwrap();
//! assert_eq!((a.header.seq, b.header.seq), (0, 1)); // the publisher numbers them
//! assert_eq!(rx.stats().received, 2);
//! ```
//!
//! # Layout
//! - [`config`]: [`BusConfig`] and its sections, [`Transport`], [`WhenFull`].
//! - `error`: [`BusError`] and the [`Payload`] bound (re-exported here).
//! - [`stats`]: [`ReceiverStats`] and the sequence tracker.
//! - `inproc`: the in-process broker and the blocking mailbox.
//! - `iox`: the iceoryx2 back-end and [`cleanup`].
//! - `zen`: the zenoh back-end and [`Liveliness`].
//! - [`bridge`]: [`bridge::Bridge`], iceoryx2 ⇄ zenoh forwarding without echo.
//!
//! # Choices where the specification is silent
//! - Default back-end is in-process; default queue depth 64; when a subscriber's queue is
//!   full the oldest sample is dropped ([`WhenFull::DropOldest`]) unless the config asks to
//!   block the publisher (lossless, used by the process tests).
//! - Sequence numbers are stamped by the publisher from 0 (the caller's `seq` is
//!   overwritten); a bridge forwards messages with their original header.
//! - A "both" subscriber hears every sample twice when the publisher is also "both"; the
//!   second copy is dropped by sequence number and counted in `duplicates`.

#![deny(missing_docs)]

pub mod bridge;
pub mod config;
mod error;
mod inproc;
mod iox;
pub mod stats;
mod zen;

pub use config::{
    AccessConfig, AuthConfig, BusConfig, Grant, Iceoryx2Config, TlsConfig, Transport, WhenFull, ZenohConfig, ZenohMode,
};
pub use error::{BusError, Payload};
pub use iox::{cleanup, CleanupReport};
pub use stats::{ReceiverStats, SeqTracker};
pub use zen::{Liveliness, PeerEvent};

pub use msgs::topics::{AsTopic, Topic};

use error::check_key_part;
use inproc::{Broker, InProcPub, Mailbox};
use iox::{Flavoured, IoxPub, IoxSub, OriginId, Svc, Waker};
use stats::SeqVerdict;
use std::cell::RefCell;
use std::marker::PhantomData;
use std::sync::{Arc, Mutex, MutexGuard};
use std::time::{Duration, Instant};
use zen::{ZPub, ZSession, ZSub};

mod sealed {
    pub trait Sealed {}
}

/// How a port's iceoryx2 half is built: [`Shared`] (the default) or [`Local`]. Only the
/// handles in this process differ; ports of both flavours talk to each other.
pub trait Flavour: sealed::Sealed + 'static {
    /// The iceoryx2 service flavour.
    #[doc(hidden)]
    type Svc: Flavoured;
}

/// Ports that can be moved to another thread (iceoryx2's `ipc_threadsafe` flavour: an
/// uncontended lock per call). What [`Bus`] opens.
#[derive(Debug, Clone, Copy)]
pub struct Shared;
impl sealed::Sealed for Shared {}
impl Flavour for Shared {
    type Svc = Svc;
}

/// Ports for one thread (iceoryx2's `ipc` flavour: no lock, about 0.1 µs less per send and
/// per receive). What [`LocalBus`] opens; they cannot leave the thread that made them.
#[derive(Debug, Clone, Copy)]
pub struct Local;
impl sealed::Sealed for Local {}
impl Flavour for Local {
    type Svc = iceoryx2::service::ipc::Service;
}

/// Something that hands out an iceoryx2 node of flavour `S`.
trait NodeSource<S: Flavoured> {
    fn with_node<R>(&self, f: impl FnOnce(&iceoryx2::node::Node<S>) -> Result<R, BusError>) -> Result<R, BusError>;
}

struct Inner {
    cfg: BusConfig,
    broker: Broker,
    node: Mutex<Option<iceoryx2::node::Node<Svc>>>,
    zenoh: Mutex<Option<ZSession>>,
}

/// Handle to the transports of one process. Cheap to clone; clones share the in-process
/// broker, the iceoryx2 node and the zenoh session.
#[derive(Clone)]
pub struct Bus {
    inner: Arc<Inner>,
}

impl std::fmt::Debug for Bus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bus").field("config", &self.inner.cfg).finish_non_exhaustive()
    }
}

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl Bus {
    /// Validates the configuration and builds a bus. The iceoryx2 node and the zenoh session
    /// are opened on first use (so a purely in-process bus touches neither).
    pub fn new(cfg: BusConfig) -> Result<Self, BusError> {
        cfg.validate()?;
        Ok(Self {
            inner: Arc::new(Inner { cfg, broker: Broker::default(), node: Mutex::new(None), zenoh: Mutex::new(None) }),
        })
    }

    /// An in-process bus with default settings.
    pub fn in_process() -> Self {
        Self::new(BusConfig::default()).expect("the default config is valid")
    }

    /// The configuration.
    pub fn config(&self) -> &BusConfig {
        &self.inner.cfg
    }

    /// Runs `f` with the iceoryx2 node, creating it (after dead-node cleanup) on first use.
    fn with_node<R>(&self, f: impl FnOnce(&iceoryx2::node::Node<Svc>) -> Result<R, BusError>) -> Result<R, BusError> {
        let mut g = lock(&self.inner.node);
        if g.is_none() {
            if self.inner.cfg.iceoryx2.cleanup_at_start {
                cleanup(&self.inner.cfg.iceoryx2.prefix)?;
            }
            *g = Some(iox::create_node(&self.inner.cfg)?);
        }
        f(g.as_ref().expect("set above"))
    }

    /// A handle for opening [`Local`] ports on this thread (same config, broker and zenoh
    /// session as this bus). Single-threaded loops use it for the cheaper iceoryx2 flavour.
    pub fn local(&self) -> LocalBus {
        LocalBus { bus: self.clone(), node: RefCell::new(None) }
    }

    /// The zenoh session, opened on first use.
    fn zenoh(&self) -> Result<ZSession, BusError> {
        let mut g = lock(&self.inner.zenoh);
        if g.is_none() {
            *g = Some(ZSession::open(&self.inner.cfg)?);
        }
        Ok(g.as_ref().expect("set above").clone())
    }

    fn iox_service(&self, topic: &str) -> String {
        format!("{}/{}", self.inner.cfg.zenoh.key_prefix, topic)
    }

    fn check_topic<M: Payload>(topic: &str) -> Result<(), BusError> {
        check_key_part("topic", topic)?;
        if let Some(ty) = msgs::topics::type_of(topic) {
            if ty != M::TYPE_NAME {
                return Err(BusError::TypeMismatch { topic: topic.to_string(), existing: ty, requested: M::TYPE_NAME });
            }
        }
        Ok(())
    }

    /// Opens a publisher on `topic` (relative to the robot): a typed topic such as
    /// `msgs::topics::SENSORS`, whose type gives `M`, or a name.
    pub fn publisher<M: Payload>(&self, topic: impl AsTopic<M>) -> Result<Publisher<M>, BusError> {
        let topic = topic.topic_name();
        self.open_publisher(self, topic, self.inner.cfg.backend_for(topic))
    }

    /// Opens a publisher on an explicit back-end, whatever the config says for the topic.
    pub fn publisher_on<M: Payload>(
        &self,
        topic: impl AsTopic<M>,
        backend: Transport,
    ) -> Result<Publisher<M>, BusError> {
        self.open_publisher(self, topic.topic_name(), backend)
    }

    fn open_publisher<M: Payload, F: Flavour>(
        &self,
        nodes: &impl NodeSource<F::Svc>,
        topic: &str,
        backend: Transport,
    ) -> Result<Publisher<M, F>, BusError> {
        Self::check_topic::<M>(topic)?;
        let cfg = &self.inner.cfg;
        let mut p =
            Publisher { topic: topic.to_string(), seq: 0, inproc: None, iox: None, zenoh: None, _flavour: PhantomData };
        match backend {
            Transport::InProcess => p.inproc = Some(self.inner.broker.publisher::<M>(topic)?),
            Transport::Iceoryx2 | Transport::Both => {
                let svc = self.iox_service(topic);
                p.iox = Some(nodes.with_node(|n| IoxPub::new(n, cfg, &svc))?);
            }
            Transport::Zenoh => {}
        }
        if matches!(backend, Transport::Zenoh | Transport::Both) {
            p.zenoh = Some(ZPub::new(&self.zenoh()?, topic, cfg.when_full, false)?);
        }
        Ok(p)
    }

    /// Opens a subscriber on `topic` (as for [`Bus::publisher`]).
    pub fn subscriber<M: Payload>(&self, topic: impl AsTopic<M>) -> Result<Subscriber<M>, BusError> {
        let topic = topic.topic_name();
        self.subscriber_impl(self, topic, self.inner.cfg.backend_for(topic), false)
    }

    /// Opens a subscriber on an explicit back-end, whatever the config says for the topic.
    pub fn subscriber_on<M: Payload>(
        &self,
        topic: impl AsTopic<M>,
        backend: Transport,
    ) -> Result<Subscriber<M>, BusError> {
        self.subscriber_impl(self, topic.topic_name(), backend, false)
    }

    /// `bridge`: zenoh side ignores this session's puts (see [`bridge`]).
    fn subscriber_impl<M: Payload, F: Flavour>(
        &self,
        nodes: &impl NodeSource<F::Svc>,
        topic: &str,
        backend: Transport,
        bridge: bool,
    ) -> Result<Subscriber<M, F>, BusError> {
        Self::check_topic::<M>(topic)?;
        let cfg = &self.inner.cfg;
        let mut s = Subscriber {
            topic: topic.to_string(),
            tracker: if backend == Transport::Both { SeqTracker::for_two_transports() } else { SeqTracker::new() },
            inproc: None,
            iox: None,
            zenoh: None,
            skip_origin: None,
            last_origin: None,
            _flavour: PhantomData,
        };
        let mut waker = None;
        match backend {
            Transport::InProcess => {
                s.inproc = Some(self.inner.broker.subscriber::<M>(topic, cfg.queue_depth, cfg.when_full)?)
            }
            Transport::Iceoryx2 | Transport::Both => {
                let svc = self.iox_service(topic);
                s.iox = Some(nodes.with_node(|n| IoxSub::new(n, cfg, &svc))?);
                if backend == Transport::Both {
                    // zenoh's threads wake the subscriber: a shared-flavour notifier.
                    waker = Some(self.with_node(|n| Waker::new(n, cfg, &svc))?);
                }
            }
            Transport::Zenoh => {}
        }
        if matches!(backend, Transport::Zenoh | Transport::Both) {
            // A "both" subscriber sleeps on its iceoryx2 listener; zenoh arrivals wake it.
            let on_arrival: Option<Box<dyn Fn() + Send + Sync>> =
                waker.map(|w| Box::new(move || w.wake()) as Box<dyn Fn() + Send + Sync>);
            s.zenoh = Some(ZSub::new(&self.zenoh()?, topic, cfg.queue_depth, cfg.when_full, bridge, on_arrival)?);
        }
        Ok(s)
    }

    /// Declares this process's liveliness token (`config.node_name`) and watches the tokens
    /// of every other process under the same zenoh key prefix. Dropping the handle withdraws
    /// the token.
    pub fn liveliness(&self) -> Result<Liveliness, BusError> {
        Liveliness::new(&self.zenoh()?, &self.inner.cfg.node_name)
    }
}

impl NodeSource<Svc> for Bus {
    fn with_node<R>(&self, f: impl FnOnce(&iceoryx2::node::Node<Svc>) -> Result<R, BusError>) -> Result<R, BusError> {
        Bus::with_node(self, f)
    }
}

/// A bus handle for one thread, from [`Bus::local`]: it opens [`Local`] ports (iceoryx2's
/// single-threaded flavour, on a node of its own; in-process and zenoh halves as the bus's).
/// It cannot be sent to another thread, nor can its ports.
pub struct LocalBus {
    bus: Bus,
    node: RefCell<Option<iceoryx2::node::Node<<Local as Flavour>::Svc>>>,
}

impl std::fmt::Debug for LocalBus {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("LocalBus").field("bus", &self.bus).finish_non_exhaustive()
    }
}

impl NodeSource<<Local as Flavour>::Svc> for LocalBus {
    fn with_node<R>(
        &self,
        f: impl FnOnce(&iceoryx2::node::Node<<Local as Flavour>::Svc>) -> Result<R, BusError>,
    ) -> Result<R, BusError> {
        let mut g = self.node.borrow_mut();
        if g.is_none() {
            let cfg = &self.bus.inner.cfg;
            if cfg.iceoryx2.cleanup_at_start {
                cleanup(&cfg.iceoryx2.prefix)?;
            }
            *g = Some(iox::create_node(cfg)?);
        }
        f(g.as_ref().expect("set above"))
    }
}

impl LocalBus {
    /// The bus this handle was made from.
    pub fn bus(&self) -> &Bus {
        &self.bus
    }

    /// As [`Bus::publisher`], with a [`Local`] port.
    pub fn publisher<M: Payload>(&self, topic: impl AsTopic<M>) -> Result<Publisher<M, Local>, BusError> {
        let topic = topic.topic_name();
        self.bus.open_publisher(self, topic, self.bus.inner.cfg.backend_for(topic))
    }

    /// As [`Bus::publisher_on`], with a [`Local`] port.
    pub fn publisher_on<M: Payload>(
        &self,
        topic: impl AsTopic<M>,
        backend: Transport,
    ) -> Result<Publisher<M, Local>, BusError> {
        self.bus.open_publisher(self, topic.topic_name(), backend)
    }

    /// As [`Bus::subscriber`], with a [`Local`] port.
    pub fn subscriber<M: Payload>(&self, topic: impl AsTopic<M>) -> Result<Subscriber<M, Local>, BusError> {
        let topic = topic.topic_name();
        self.bus.subscriber_impl(self, topic, self.bus.inner.cfg.backend_for(topic), false)
    }

    /// As [`Bus::subscriber_on`], with a [`Local`] port.
    pub fn subscriber_on<M: Payload>(
        &self,
        topic: impl AsTopic<M>,
        backend: Transport,
    ) -> Result<Subscriber<M, Local>, BusError> {
        self.bus.subscriber_impl(self, topic.topic_name(), backend, false)
    }
}

/// How long [`Publisher::wait_for_subscribers`] lets iceoryx2 subscribers attach.
const IOX_ATTACH_GRACE: Duration = Duration::from_millis(20);

/// Sends messages of type `M` on one topic; `F`: the iceoryx2 flavour ([`Shared`] unless made
/// by a [`LocalBus`]).
pub struct Publisher<M: Payload, F: Flavour = Shared> {
    topic: String,
    seq: u64,
    inproc: Option<InProcPub<M>>,
    iox: Option<IoxPub<M, F::Svc>>,
    zenoh: Option<ZPub>,
    _flavour: PhantomData<F>,
}

impl<M: Payload, F: Flavour> std::fmt::Debug for Publisher<M, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Publisher")
            .field("topic", &self.topic)
            .field("type", &M::TYPE_NAME)
            .field("seq", &self.seq)
            .finish()
    }
}

impl<M: Payload, F: Flavour> Publisher<M, F> {
    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// The sequence number the next message will carry.
    pub fn next_seq(&self) -> u64 {
        self.seq
    }

    /// Sends a copy of `m`, stamped with the next sequence number (the timestamp is the
    /// caller's).
    pub fn send(&mut self, m: &M) -> Result<(), BusError> {
        let mut m = *m;
        m.header_mut().seq = self.seq;
        self.seq += 1;
        self.send_as_is(&m)
    }

    /// Builds the message in place: on iceoryx2 `fill` writes straight into the loaned
    /// shared-memory sample (which starts as `M::default()`), no copy. The sequence number is
    /// stamped after `fill`.
    pub fn send_with(&mut self, fill: impl FnOnce(&mut M)) -> Result<(), BusError> {
        let seq = self.seq;
        self.seq += 1;
        if let Some(iox) = &self.iox {
            let mut copy = None;
            let others = self.inproc.is_some() || self.zenoh.is_some();
            iox.send_with(|slot| {
                fill(slot);
                slot.header_mut().seq = seq;
                if others {
                    copy = Some(*slot);
                }
            })?;
            if let Some(m) = copy {
                self.send_others(&m)?;
            }
            return Ok(());
        }
        let mut m = M::default();
        fill(&mut m);
        m.header_mut().seq = seq;
        self.send_others(&m)
    }

    /// Sends `m` with its header untouched (the bridge forwards other publishers' numbers).
    pub(crate) fn send_as_is(&self, m: &M) -> Result<(), BusError> {
        if let Some(iox) = &self.iox {
            iox.send_with(|slot| *slot = *m)?;
        }
        self.send_others(m)
    }

    fn send_others(&self, m: &M) -> Result<(), BusError> {
        if let Some(p) = &self.inproc {
            p.send(*m);
        }
        if let Some(z) = &self.zenoh {
            z.put(msgs::encode(m)?)?;
        }
        Ok(())
    }

    /// True when at least one subscriber is connected (zenoh: a matching subscriber is known).
    pub fn has_subscribers(&self) -> bool {
        self.inproc.as_ref().is_some_and(|p| p.subscriber_count() > 0)
            || self.iox.as_ref().is_some_and(|p| p.subscriber_count() > 0)
            || self.zenoh.as_ref().is_some_and(|z| z.has_subscribers())
    }

    /// Waits (checking every millisecond; meant for start-up) until a subscriber is
    /// connected. Returns whether one is.
    pub fn wait_for_subscribers(&self, timeout: Duration) -> bool {
        let deadline = Instant::now() + timeout;
        loop {
            if self.has_subscribers() {
                if self.iox.is_some() {
                    // iceoryx2 subscribers attach on their next receive (woken by this
                    // publisher's creation event): give them a moment before sending.
                    std::thread::sleep(IOX_ATTACH_GRACE);
                }
                return true;
            }
            if Instant::now() >= deadline {
                return false;
            }
            std::thread::sleep(Duration::from_millis(1));
        }
    }

    pub(crate) fn iox_origin(&self) -> Option<OriginId> {
        self.iox.as_ref().map(|p| p.id())
    }
}

/// Receives messages of type `M` from one topic; `F`: the iceoryx2 flavour ([`Shared`] unless
/// made by a [`LocalBus`]).
pub struct Subscriber<M: Payload, F: Flavour = Shared> {
    topic: String,
    tracker: SeqTracker,
    inproc: Option<Arc<Mailbox<M>>>,
    iox: Option<IoxSub<M, F::Svc>>,
    zenoh: Option<ZSub>,
    /// iceoryx2 samples from this publisher are ignored (a bridge's own injections).
    skip_origin: Option<OriginId>,
    /// Publisher of the last iceoryx2 sample (a new one restarts the sequence check).
    last_origin: Option<OriginId>,
    _flavour: PhantomData<F>,
}

impl<M: Payload, F: Flavour> std::fmt::Debug for Subscriber<M, F> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Subscriber")
            .field("topic", &self.topic)
            .field("type", &M::TYPE_NAME)
            .field("stats", &self.tracker.stats())
            .finish()
    }
}

impl<M: Payload, F: Flavour> Subscriber<M, F> {
    /// The topic.
    pub fn topic(&self) -> &str {
        &self.topic
    }

    /// What this subscriber has seen so far.
    pub fn stats(&self) -> ReceiverStats {
        self.tracker.stats()
    }

    fn decode_failed(&mut self, why: &dyn std::fmt::Display) {
        self.tracker.decode_error();
        let n = self.tracker.stats().decode_errors;
        // Log the first few, then every thousandth, so a hostile peer cannot flood the log.
        if n <= 10 || n.is_multiple_of(1000) {
            tracing::warn!(topic = %self.topic, decode_errors = n, "dropped undecodable payload: {why}");
        }
    }

    /// Runs the sequence check; `Some` when the message is to be delivered.
    fn admit(&mut self, m: M) -> Option<M> {
        match self.tracker.observe(m.header().seq) {
            SeqVerdict::Deliver => Some(m),
            SeqVerdict::Duplicate => None,
        }
    }

    fn admit_bytes(&mut self, bytes: &zenoh::bytes::ZBytes) -> Option<M> {
        match msgs::decode::<M>(&bytes.to_bytes()) {
            Ok(m) => self.admit(m),
            Err(e) => {
                self.decode_failed(&e);
                None
            }
        }
    }

    /// One message from any source, before the sequence check.
    fn poll(&mut self) -> Result<Option<M>, BusError> {
        loop {
            if let Some(m) = self.inproc.as_ref().and_then(|mb| mb.try_pop()) {
                if let Some(m) = self.admit(m) {
                    return Ok(Some(m));
                }
                continue;
            }
            if let Some(iox) = &self.iox {
                if let Some((m, origin)) = iox.try_recv()? {
                    if Some(origin) == self.skip_origin {
                        continue;
                    }
                    if self.last_origin.is_some_and(|o| o != origin) {
                        self.tracker.restart();
                    }
                    self.last_origin = Some(origin);
                    // Shared memory from another process is input from outside: check it.
                    if let Err(e) = msgs::Message::validate(&m) {
                        self.decode_failed(&e);
                        continue;
                    }
                    if let Some(m) = self.admit(m) {
                        return Ok(Some(m));
                    }
                    continue;
                }
            }
            if let Some(bytes) = self.zenoh.as_ref().and_then(|z| z.mailbox.try_pop()) {
                if let Some(m) = self.admit_bytes(&bytes) {
                    return Ok(Some(m));
                }
                continue;
            }
            return Ok(None);
        }
    }

    /// The next message, if one is waiting. Duplicates and undecodable payloads are counted
    /// and skipped.
    pub fn try_recv(&mut self) -> Result<Option<M>, BusError> {
        self.poll()
    }

    /// Waits at most `timeout` for the next message, sleeping (iceoryx2 event, or a condition
    /// variable for zenoh and in-process), never spinning.
    pub fn recv_timeout(&mut self, timeout: Duration) -> Result<Option<M>, BusError> {
        let start = Instant::now();
        let deadline = start.checked_add(timeout);
        loop {
            if let Some(m) = self.poll()? {
                return Ok(Some(m));
            }
            let now = Instant::now();
            let remaining = match deadline {
                Some(d) if now >= d => return Ok(None),
                Some(d) => d - now,
                None => Duration::from_secs(3600),
            };
            if let Some(iox) = &self.iox {
                iox.wait(remaining)?;
            } else if let Some(z) = &self.zenoh {
                let d = now + remaining;
                if let Some(bytes) = z.mailbox.pop_until(d) {
                    if let Some(m) = self.admit_bytes(&bytes) {
                        return Ok(Some(m));
                    }
                }
            } else if let Some(mb) = &self.inproc {
                if let Some(m) = mb.pop_until(now + remaining) {
                    if let Some(m) = self.admit(m) {
                        return Ok(Some(m));
                    }
                }
            } else {
                return Ok(None);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use iceoryx2::prelude::ZeroCopySend;

    #[test]
    fn iceoryx2_type_names_are_the_message_type_names() {
        for (_, ty) in msgs::topics::ALL {
            // SAFETY: `type_name` only returns the string given to the derive.
            let derived = msgs::with_type!(*ty, M => unsafe { <M as ZeroCopySend>::type_name() }, else "none");
            assert_eq!(derived, *ty);
        }
    }

    #[test]
    fn topic_names_are_checked() {
        let bus = Bus::in_process();
        for bad in ["", "/x", "x/", "a//b", "a/*", "a b", "@x"] {
            assert!(bus.publisher::<msgs::ClockTick>(bad).is_err(), "{bad:?} accepted");
        }
        let e = bus.publisher::<msgs::ClockTick>(msgs::topics::SENSORS.name()).unwrap_err();
        assert!(matches!(e, BusError::TypeMismatch { .. }), "{e}");
    }

    #[test]
    fn in_process_type_clash_on_an_unlisted_topic() {
        let bus = Bus::in_process();
        let _p = bus.publisher::<msgs::ClockTick>("custom/x").unwrap();
        assert!(matches!(bus.subscriber::<msgs::LockstepAck>("custom/x"), Err(BusError::TypeMismatch { .. })));
    }
}
