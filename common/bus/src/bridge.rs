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
//! duplicate counts describe the original publisher. One thread per topic and direction
//! sleeps on its subscriber (iceoryx2 event / condition variable) and forwards; built with
//! [`Bridge::spinning`] it polls for a while after each message before it sleeps again.
//!
//! ```no_run
//! use bus::bridge::{Bridge, BridgeTopic, Direction};
//! let bus = bus::Bus::new(bus::BusConfig::default()).unwrap();
//! let bridge = Bridge::new(&bus, &[BridgeTopic::new("sensors", Direction::Both)]).unwrap();
//! println!("{:?}", bridge.stats());
//! bridge.stop();
//! ```

use crate::{zen::ZPub, Backend, Bus, BusError, Payload, Publisher, Subscriber};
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
    /// How long a forwarding thread keeps polling after its last message before it sleeps.
    spin: Duration,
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

    /// As [`Bridge::new`], with each forwarding thread polling (yielding the core between
    /// polls) for `spin` after each message before it sleeps again: for a lockstep graph,
    /// whose messages come in bursts every round, so the thread is awake when the next one
    /// comes (a sleeping thread pays a wake-up per message; see `service::recv`).
    pub fn spinning(bus: &Bus, topics: &[BridgeTopic], spin: Duration) -> Result<Self, BusError> {
        let mut b = Self {
            stop: Arc::new(AtomicBool::new(false)),
            threads: Vec::new(),
            counters: Arc::new(Counters::default()),
            spin,
        };
        for t in topics {
            let known = msgs::topics::type_of(&t.topic);
            let Some(ty) = t.type_name.as_deref().or(known) else {
                return Err(BusError::Topic {
                    topic: t.topic.clone(),
                    reason: "not a known topic (msgs::topics::ALL) and no type_name given".into(),
                });
            };
            match ty {
                "lcsbot::SensorSample" => b.start::<msgs::SensorSample>(bus, t)?,
                "lcsbot::TileReport" => b.start::<msgs::TileReport>(bus, t)?,
                "lcsbot::MotorCommand" => b.start::<msgs::MotorCommand>(bus, t)?,
                "lcsbot::MotorState" => b.start::<msgs::MotorState>(bus, t)?,
                "lcsbot::TrialEvent" => b.start::<msgs::TrialEvent>(bus, t)?,
                "lcsbot::LearnerStats" => b.start::<msgs::LearnerStats>(bus, t)?,
                "lcsbot::ClockTick" => b.start::<msgs::ClockTick>(bus, t)?,
                "lcsbot::LockstepAck" => b.start::<msgs::LockstepAck>(bus, t)?,
                "lcsbot::RobotPose" => b.start::<msgs::RobotPose>(bus, t)?,
                "lcsbot::WorldState" => b.start::<msgs::WorldState>(bus, t)?,
                "lcsbot::PeerStatus" => b.start::<msgs::PeerStatus>(bus, t)?,
                other => {
                    return Err(BusError::Topic {
                        topic: t.topic.clone(),
                        reason: format!("the bridge does not know type {other}"),
                    })
                }
            }
        }
        Ok(b)
    }

    fn start<M: Payload>(&mut self, bus: &Bus, t: &BridgeTopic) -> Result<(), BusError> {
        let topic = t.topic.as_str();
        let to_z = matches!(t.direction, Direction::ToZenoh | Direction::Both);
        let from_z = matches!(t.direction, Direction::FromZenoh | Direction::Both);
        let iox_pub = if from_z { Some(bus.publisher_on::<M>(topic, Backend::Iceoryx2)?) } else { None };
        if to_z {
            let mut sub = bus.subscriber_on::<M>(topic, Backend::Iceoryx2)?;
            sub.skip_origin = iox_pub.as_ref().and_then(|p| p.iox_origin());
            let zpub = Publisher::<M> {
                topic: topic.to_string(),
                seq: 0,
                inproc: None,
                iox: None,
                zenoh: Some(ZPub::new(&bus.zenoh()?, topic, bus.config().when_full, true)?),
                _flavour: std::marker::PhantomData,
            };
            let (stop, c, spin) = (self.stop.clone(), self.counters.clone(), self.spin);
            self.threads
                .push(spawn(topic, "to-zenoh", move || forward(sub, zpub, &stop, spin, &c.to_zenoh, &c.errors))?);
        }
        if let Some(iox_pub) = iox_pub {
            let sub = bus.subscriber_impl::<M, crate::Shared>(bus, topic, Backend::Zenoh, true)?;
            let (stop, c, spin) = (self.stop.clone(), self.counters.clone(), self.spin);
            self.threads.push(spawn(topic, "from-zenoh", move || {
                forward(sub, iox_pub, &stop, spin, &c.from_zenoh, &c.errors)
            })?);
        }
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

fn spawn(topic: &str, dir: &str, f: impl FnOnce() + Send + 'static) -> Result<JoinHandle<()>, BusError> {
    std::thread::Builder::new()
        .name(format!("bridge {dir} {topic}"))
        .spawn(f)
        .map_err(|e| BusError::Config(format!("cannot start a bridge thread: {e}")))
}

fn forward<M: Payload>(
    mut sub: Subscriber<M>,
    publ: Publisher<M>,
    stop: &AtomicBool,
    spin: Duration,
    forwarded: &AtomicU64,
    errors: &AtomicU64,
) {
    let mut idle_since = std::time::Instant::now();
    while !stop.load(Ordering::Relaxed) {
        let got = match sub.try_recv() {
            Ok(None) if idle_since.elapsed() < spin => {
                std::thread::yield_now();
                continue;
            }
            Ok(None) => sub.recv_timeout(STOP_POLL),
            r => r,
        };
        if matches!(got, Ok(Some(_))) {
            idle_since = std::time::Instant::now();
        }
        match got {
            Ok(Some(m)) => match publ.send_as_is(&m) {
                Ok(()) => {
                    forwarded.fetch_add(1, Ordering::Relaxed);
                }
                Err(e) => {
                    errors.fetch_add(1, Ordering::Relaxed);
                    tracing::warn!(topic = %publ.topic, error = %e, "bridge could not forward");
                }
            },
            Ok(None) => {}
            Err(e) => {
                errors.fetch_add(1, Ordering::Relaxed);
                tracing::warn!(topic = %sub.topic, error = %e, "bridge receive failed");
                std::thread::sleep(STOP_POLL);
            }
        }
    }
    tracing::debug!(topic = %sub.topic, stats = ?sub.stats(), "bridge direction stopped");
}
