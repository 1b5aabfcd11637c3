//! Forwards chosen topics between iceoryx2 (this machine) and zenoh (other machines), so a
//! remote peer can join a local graph without any local process knowing.
//!
//! No echo loops, by construction:
//! - iceoryx2 → zenoh: the bridge's iceoryx2 subscriber ignores samples whose origin is the
//!   bridge's own iceoryx2 publisher (what it injected from zenoh);
//! - zenoh → iceoryx2: the bridge's zenoh subscriber only accepts samples from other
//!   sessions (`Locality::Remote`) and its zenoh publisher only delivers to other sessions,
//!   so what it put is never heard back.
//!
//! Messages keep their original header (sequence number and stamp), so receivers' gap and
//! duplicate counts describe the original publisher. Built with [`Bridge::new`], one thread
//! per topic and direction sleeps on its subscriber (iceoryx2 event / condition variable) and
//! forwards each message as it comes. Built with [`Bridge::spinning`] (a lockstep graph,
//! whose messages come in bursts every round), one thread per direction forwards every
//! topic of that direction, taking one message of each topic in turn while any has one, and
//! polls (yielding the core) for a while after the last before it sleeps: two busy threads
//! instead of one per topic, so the processes of a round are not queued behind the bridge's
//! other pollers for the core. Asleep, that thread waits on its first topic and looks at the
//! others every millisecond ([`IDLE_LOOK`]), a delay only a graph idle for the whole spin sees.
//!
//! ```no_run
//! use bus::bridge::{Bridge, BridgeTopic, Direction};
//! let bus = bus::Bus::new(bus::BusConfig::default()).unwrap();
//! let bridge = Bridge::new(&bus, &[BridgeTopic::new("sensors", Direction::Both)]).unwrap();
//! println!("{:?}", bridge.stats());
//! bridge.stop();
//! ```

use crate::error::{BusError, Payload};
use crate::{zen::ZPub, Bus, Publisher, Subscriber, Transport};
use serde::{Deserialize, Serialize};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::Duration;

/// Which way a topic is forwarded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Direction {
    /// Local iceoryx2 publishers → zenoh subscribers elsewhere.
    ToZenoh,
    /// zenoh publishers elsewhere → local iceoryx2 subscribers.
    FromZenoh,
    /// Both ways.
    Both,
}

impl std::str::FromStr for Direction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "to-zenoh" => Ok(Self::ToZenoh),
            "from-zenoh" => Ok(Self::FromZenoh),
            "both" => Ok(Self::Both),
            _ => Err(format!("direction {s:?} is not to-zenoh, from-zenoh or both")),
        }
    }
}

/// One bridged topic.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeTopic {
    /// Topic name relative to the robot (one of `msgs::topics::ALL`).
    pub topic: String,
    /// Which way.
    pub direction: Direction,
    /// Payload type name for a topic outside `msgs::topics::ALL` (e.g. a bench topic).
    #[serde(default)]
    pub type_name: Option<String>,
}

impl BridgeTopic {
    /// A bridged topic.
    pub fn new(topic: &str, direction: Direction) -> Self {
        Self { topic: topic.to_string(), direction, type_name: None }
    }

    /// A bridged topic outside `msgs::topics::ALL`, with its payload's type name.
    pub fn typed(topic: &str, direction: Direction, type_name: &str) -> Self {
        Self { type_name: Some(type_name.to_string()), ..Self::new(topic, direction) }
    }
}

/// Counts of forwarded samples.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
pub struct BridgeStats {
    /// iceoryx2 → zenoh.
    pub to_zenoh: u64,
    /// zenoh → iceoryx2.
    pub from_zenoh: u64,
    /// Forwarding failures (logged).
    pub errors: u64,
}

#[derive(Default)]
struct Counters {
    to_zenoh: AtomicU64,
    from_zenoh: AtomicU64,
    errors: AtomicU64,
}

/// A running bridge; stops (and joins its threads) on [`Bridge::stop`] or drop.
pub struct Bridge {
    stop: Arc<AtomicBool>,
    threads: Vec<JoinHandle<()>>,
    counters: Arc<Counters>,
}

impl std::fmt::Debug for Bridge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Bridge").field("threads", &self.threads.len()).field("stats", &self.stats()).finish()
    }
}

/// How often a forwarding thread looks at the stop flag while idle.
const STOP_POLL: Duration = Duration::from_millis(50);

impl Bridge {
    /// Opens the ports of every topic and starts forwarding. The bus's config supplies the
    /// iceoryx2 prefix and the zenoh session (endpoints, key prefix); the per-topic back-end
    /// setting is ignored for bridged topics.
    pub fn new(bus: &Bus, topics: &[BridgeTopic]) -> Result<Self, BusError> {
        Self::spinning(bus, topics, Duration::ZERO)
    }

    /// As [`Bridge::new`], for a lockstep graph: one thread per direction, polling for
    /// `spin` after each message before it sleeps (see the module's documentation; a
    /// sleeping thread pays a wake-up per message, see `service::recv`). `spin` zero is
    /// [`Bridge::new`].
    pub fn spinning(bus: &Bus, topics: &[BridgeTopic], spin: Duration) -> Result<Self, BusError> {
        let mut legs = Legs::default();
        for t in topics {
            let known = msgs::topics::type_of(&t.topic);
            let Some(ty) = t.type_name.as_deref().or(known) else {
                return Err(BusError::Topic {
                    topic: t.topic.clone(),
                    reason: "not a known topic (msgs::topics::ALL) and no type_name given".into(),
                });
            };
            msgs::with_type!(ty, M => legs.open::<M>(bus, t)?, else {
                return Err(BusError::Topic {
                    topic: t.topic.clone(),
                    reason: format!("the bridge does not know type {ty}"),
                });
            });
        }
        let mut b = Self {
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::new(),
            counters: Arc::new(Counters::default()),
        };
        for (dir, group) in [("to-zenoh", legs.to_zenoh), ("from-zenoh", legs.from_zenoh)] {
            if spin.is_zero() {
                for leg in group {
                    let name = format!("bridge {dir} {}", leg.topic());
                    b.start(name, vec![leg], spin)?;
                }
            } else if !group.is_empty() {
                b.start(format!("bridge {dir}"), group, spin)?;
            }
        }
        Ok(b)
    }

    fn start(&mut self, name: String, legs: Vec<Box<dyn Leg>>, spin: Duration) -> Result<(), BusError> {
        let (stop, c) = (self.stop.clone(), self.counters.clone());
        let h = std::thread::Builder::new()
            .name(name)
            .spawn(move || forward(legs, &stop, spin, &c))
            .map_err(|e| BusError::Config(format!("cannot start a bridge thread: {e}")))?;
        self.threads.push(h);
        Ok(())
    }

    /// Counts so far.
    pub fn stats(&self) -> BridgeStats {
        BridgeStats {
            to_zenoh: self.counters.to_zenoh.load(Ordering::Relaxed),
            from_zenoh: self.counters.from_zenoh.load(Ordering::Relaxed),
            errors: self.counters.errors.load(Ordering::Relaxed),
        }
    }

    /// Stops forwarding and waits for the threads.
    pub fn stop(mut self) {
        self.shutdown();
    }

    fn shutdown(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        for h in self.threads.drain(..) {
            let _ = h.join();
        }
    }
}

impl Drop for Bridge {
    fn drop(&mut self) {
        self.shutdown();
    }
}

/// The legs of the bridged topics, by direction.
#[derive(Default)]
struct Legs {
    to_zenoh: Vec<Box<dyn Leg>>,
    from_zenoh: Vec<Box<dyn Leg>>,
}

impl Legs {
    /// Opens the ports of one topic: a leg for each direction it is forwarded.
    fn open<M: Payload>(&mut self, bus: &Bus, t: &BridgeTopic) -> Result<(), BusError> {
        let topic = t.topic.as_str();
        let to_z = matches!(t.direction, Direction::ToZenoh | Direction::Both);
        let from_z = matches!(t.direction, Direction::FromZenoh | Direction::Both);
        let iox_pub = if from_z { Some(bus.publisher_on::<M>(topic, Transport::Iceoryx2)?) } else { None };
        if to_z {
            let mut sub = bus.subscriber_on::<M>(topic, Transport::Iceoryx2)?;
            sub.skip_origin = iox_pub.as_ref().and_then(|p| p.iox_origin());
            let zpub = Publisher::<M> {
                topic: topic.to_string(),
                seq: 0,
                inproc: None,
                iox: None,
                zenoh: Some(ZPub::new(&bus.zenoh()?, topic, bus.config().when_full, true)?),
                _flavour: std::marker::PhantomData,
            };
            self.to_zenoh.push(Box::new(Way { sub, publ: zpub, to_zenoh: true }));
        }
        if let Some(publ) = iox_pub {
            let sub = bus.subscriber_impl::<M, crate::Shared>(bus, topic, Transport::Zenoh, true)?;
            self.from_zenoh.push(Box::new(Way { sub, publ, to_zenoh: false }));
        }
        Ok(())
    }
}

/// One topic forwarded one way, its message type erased so that one thread can carry
/// several topics.
trait Leg: Send {
    /// The topic's name.
    fn topic(&self) -> &str;
    /// Forwards one message if one comes within `wait` (zero: only one already there);
    /// whether one came. Failures are counted and logged, never returned.
    fn forward_one(&mut self, wait: Duration, c: &Counters) -> bool;
    /// Logs the subscriber's counts (at the end).
    fn log_stats(&self);
}

struct Way<M: Payload> {
    sub: Subscriber<M>,
    publ: Publisher<M>,
    to_zenoh: bool,
}

impl<M: Payload> Leg for Way<M> {
    fn topic(&self) -> &str {
        &self.sub.topic
    }

    fn forward_one(&mut self, wait: Duration, c: &Counters) -> bool {
        let got = if wait.is_zero() { self.sub.try_recv() } else { self.sub.recv_timeout(wait) };
        match got {
            Ok(Some(m)) => {
                match self.publ.send_as_is(&m) {
                    Ok(()) => {
                        let n = if self.to_zenoh { &c.to_zenoh } else { &c.from_zenoh };
                        n.fetch_add(1, Ordering::Relaxed);
                    }
                    Err(e) => {
                        c.errors.fetch_add(1, Ordering::Relaxed);
                        tracing::warn!(topic = %self.publ.topic, error = %e, "bridge could not forward");
                    }
                }
                true
            }
            Ok(None) => false,
            Err(e) => {
                c.errors.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(topic = %self.sub.topic, error = %e, "bridge receive failed");
                // Not a busy loop on a port that keeps failing.
                std::thread::sleep(STOP_POLL);
                false
            }
        }
    }

    fn log_stats(&self) {
        tracing::debug!(topic = %self.sub.topic, stats = ?self.sub.stats(), "bridge direction stopped");
    }
}

/// How often a thread carrying several topics looks at the others while it sleeps on its
/// first (a thread with one topic sleeps on it, looking at the stop flag every 50 ms).
pub const IDLE_LOOK: Duration = Duration::from_millis(1);

/// A forwarding thread: one message of each leg in turn while any has one, then polling
/// for `spin`, then asleep on the first leg.
fn forward(mut legs: Vec<Box<dyn Leg>>, stop: &AtomicBool, spin: Duration, c: &Counters) {
    let sleep = if legs.len() == 1 { STOP_POLL } else { IDLE_LOOK };
    let mut idle_since = std::time::Instant::now();
    while !stop.load(Ordering::Relaxed) {
        let mut moved = false;
        for leg in &mut legs {
            moved |= leg.forward_one(Duration::ZERO, c);
        }
        if moved {
            idle_since = std::time::Instant::now();
        } else if idle_since.elapsed() < spin {
            std::thread::yield_now();
        } else if legs[0].forward_one(sleep, c) {
            idle_since = std::time::Instant::now();
        }
    }
    for leg in &legs {
        leg.log_stats();
    }
}
