//! Topics: every topic lives under `lcsbot/<robot>/`, and each constant here carries, in its
//! type, the message it carries ([`Topic`]`<SensorSample>`), so a port opened on it gets the
//! payload type from the topic and a port of the wrong type does not compile. The list of
//! every topic with its type name ([`ALL`], for graph validation and the recorder) is made
//! from the same declarations, the type names from the messages themselves.
//!
//! ```
//! use msgs::topics::{self, AsTopic};
//! assert_eq!(topics::key("r1", topics::SENSORS.name()), "lcsbot/r1/sensors");
//! assert_eq!(topics::SENSORS.type_name(), "lcsbot::SensorSample");
//! // A topic named at run time (a bench topic, a name from a config file) is checked by
//! // name when a port opens on it (`bus` refuses "sensors" with a type other than the one above).
//! let custom: &str = "bench/ping";
//! assert_eq!(AsTopic::<msgs::SensorSample>::topic_name(&custom), "bench/ping");
//! ```

use crate::Message;
use std::borrow::Cow;
use std::marker::PhantomData;

/// Root of every key.
pub const ROOT: &str = "lcsbot";

/// Which transport carries a topic: the one enum the bus (`bus::BusConfig`, its per-topic
/// table) and the graph files (`[topics]`, a machine's overlay) both name, so a transport
/// means the same thing in either. Written kebab-case: `iceoryx2`, `zenoh`, `both`,
/// `in-process`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, serde::Serialize, serde::Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Transport {
    /// Zero-copy shared memory between processes on one machine (iceoryx2).
    Iceoryx2,
    /// Postcard-encoded payloads over the network or loopback (zenoh).
    Zenoh,
    /// Both: a publisher sends on both, a subscriber listens on both; in a graph, local
    /// subscribers read iceoryx2 and remote ones zenoh (do not combine with a bridge on the
    /// same topic, which would deliver twice).
    Both,
    /// Channels inside one process (and its clones of the bus): tests and golden runs. A graph
    /// file, whose topics cross processes, refuses it.
    InProcess,
}

impl Transport {
    /// The name as written in a file.
    pub fn name(self) -> &'static str {
        match self {
            Transport::Iceoryx2 => "iceoryx2",
            Transport::Zenoh => "zenoh",
            Transport::Both => "both",
            Transport::InProcess => "in-process",
        }
    }
}

impl std::fmt::Display for Transport {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

/// A topic: its name relative to the robot, and in `M` the message it carries.
pub struct Topic<M> {
    name: Cow<'static, str>,
    carries: PhantomData<fn() -> M>,
}

impl<M> Topic<M> {
    /// A topic with a fixed name (the constants of this module).
    pub const fn new(name: &'static str) -> Self {
        Self { name: Cow::Borrowed(name), carries: PhantomData }
    }

    /// A topic whose name is made at run time (a bench topic, an acknowledgement stream).
    pub fn custom(name: impl Into<String>) -> Self {
        Self { name: Cow::Owned(name.into()), carries: PhantomData }
    }

    /// The name relative to the robot, e.g. `sensors`.
    pub fn name(&self) -> &str {
        &self.name
    }
}

impl<M: Message> Topic<M> {
    /// The type name of the message the topic carries.
    pub fn type_name(&self) -> &'static str {
        M::TYPE_NAME
    }
}

impl<M> Clone for Topic<M> {
    fn clone(&self) -> Self {
        Self { name: self.name.clone(), carries: PhantomData }
    }
}

impl<M> PartialEq for Topic<M> {
    fn eq(&self, other: &Self) -> bool {
        self.name == other.name
    }
}

impl<M> Eq for Topic<M> {}

impl<M> std::fmt::Debug for Topic<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "Topic({:?})", self.name)
    }
}

impl<M> std::fmt::Display for Topic<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.name)
    }
}

/// What a port can be opened on for messages `M`: a [`Topic`]`<M>` (the type comes with it),
/// or a bare name (the caller names `M`; a port opening on a known topic checks the name
/// against [`ALL`] at run time).
pub trait AsTopic<M> {
    /// The topic's name relative to the robot.
    fn topic_name(&self) -> &str;
}

impl<M> AsTopic<M> for Topic<M> {
    fn topic_name(&self) -> &str {
        self.name()
    }
}

impl<M> AsTopic<M> for &Topic<M> {
    fn topic_name(&self) -> &str {
        self.name()
    }
}

impl<M> AsTopic<M> for &str {
    fn topic_name(&self) -> &str {
        self
    }
}

impl<M> AsTopic<M> for &String {
    fn topic_name(&self) -> &str {
        self
    }
}

impl<M> AsTopic<M> for String {
    fn topic_name(&self) -> &str {
        self
    }
}

/// Declares each topic once: its constant, its name and the message it carries; [`ALL`] is
/// made from the same lines.
macro_rules! topics {
    ($($(#[$doc:meta])* $konst:ident: $ty:ident = $name:literal;)*) => {
        $($(#[$doc])* pub const $konst: Topic<crate::$ty> = Topic::new($name);)*

        /// Every topic with its payload's type name, for graph validation.
        pub const ALL: &[(&str, &str)] = &[$(($name, <crate::$ty as Message>::TYPE_NAME)),*];
    };
}

topics! {
    /// [`crate::SensorSample`]s.
    SENSORS: SensorSample = "sensors";
    /// [`crate::TileReport`]s.
    TILE: TileReport = "tile";
    /// [`crate::MotorCommand`]s.
    MOTOR_CMD: MotorCommand = "motor/cmd";
    /// [`crate::MotorState`]s.
    MOTOR_STATE: MotorState = "motor/state";
    /// [`crate::TrialEvent`]s.
    TRIAL: TrialEvent = "trial";
    /// [`crate::LearnerStats`].
    LEARNER_STATS: LearnerStats = "learner/stats";
    /// [`crate::ClockTick`]s.
    CLOCK: ClockTick = "clock";
    /// [`crate::LockstepAck`]s: each participant acknowledges on its own sub-topic,
    /// [`ack`]`(name)` = `clock/ack/<name>`, so every acknowledgement stream has one
    /// publisher; this is the family's name (a graph's per-topic settings for all of them).
    LOCKSTEP_ACK: LockstepAck = "clock/ack";
    /// [`crate::RobotPose`]s.
    POSE: RobotPose = "world/pose";
    /// [`crate::WorldState`]s (simulation: arena → simulated sensors).
    WORLD_STATE: WorldState = "world/state";
    /// Processes of other machines appearing and vanishing ([`crate::PeerStatus`]),
    /// published by a machine's bridge from zenoh liveliness.
    PEERS: PeerStatus = "peers";
}

/// The full key of a topic for a robot: `lcsbot/<robot>/<topic>`.
pub fn key(robot: &str, topic: &str) -> String {
    format!("{ROOT}/{robot}/{topic}")
}

/// The payload type name a topic carries, if the topic is known.
pub fn type_of(topic: &str) -> Option<&'static str> {
    if topic.strip_prefix(LOCKSTEP_ACK.name()).is_some_and(|rest| rest.starts_with('/')) {
        return Some(LOCKSTEP_ACK.type_name());
    }
    ALL.iter().find(|(t, _)| *t == topic).map(|(_, ty)| *ty)
}

/// The lockstep acknowledgement topic of the participant `name`.
///
/// ```
/// assert_eq!(msgs::topics::ack("learner").name(), "clock/ack/learner");
/// assert_eq!(msgs::topics::type_of("clock/ack/learner"), Some("lcsbot::LockstepAck"));
/// ```
pub fn ack(name: &str) -> Topic<crate::LockstepAck> {
    Topic::custom(format!("{}/{name}", LOCKSTEP_ACK.name()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_topic_once_with_its_messages_type_name() {
        let mut names: Vec<&str> = ALL.iter().map(|(t, _)| *t).collect();
        names.sort_unstable();
        names.dedup();
        assert_eq!(names.len(), ALL.len(), "a topic name is declared twice");
        assert!(ALL.contains(&(SENSORS.name(), SENSORS.type_name())));
        assert!(ALL.contains(&("clock/ack", "lcsbot::LockstepAck")));
        assert_eq!(type_of(TILE.name()), Some("lcsbot::TileReport"));
        assert_eq!(type_of("clock/ack/motor"), Some("lcsbot::LockstepAck"));
        assert_eq!(type_of("clock/acknowledged"), None);
        assert_eq!(type_of("nope"), None);
    }

    #[test]
    fn a_custom_topic_and_a_fixed_one_of_the_same_name_are_equal() {
        assert_eq!(Topic::<crate::SensorSample>::custom("sensors"), SENSORS);
        assert_eq!(ack("learner").to_string(), "clock/ack/learner");
        assert_eq!(format!("{:?}", TILE), "Topic(\"tile\")");
    }
}
