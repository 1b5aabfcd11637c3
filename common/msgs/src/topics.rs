//! Topic names: every topic lives under `lcsbot/<robot>/`.
//!
//! ```
//! assert_eq!(msgs::topics::key("r1", msgs::topics::SENSORS), "lcsbot/r1/sensors");
//! ```

/// Root of every key.
pub const ROOT: &str = "lcsbot";
/// [`crate::SensorSample`]s.
pub const SENSORS: &str = "sensors";
/// [`crate::TileReport`]s.
pub const TILE: &str = "tile";
/// [`crate::MotorCommand`]s.
pub const MOTOR_CMD: &str = "motor/cmd";
/// [`crate::MotorState`]s.
pub const MOTOR_STATE: &str = "motor/state";
/// [`crate::TrialEvent`]s.
pub const TRIAL: &str = "trial";
/// [`crate::LearnerStats`].
pub const LEARNER_STATS: &str = "learner/stats";
/// [`crate::ClockTick`]s.
pub const CLOCK: &str = "clock";
/// [`crate::LockstepAck`]s: each participant acknowledges on its own sub-topic,
/// [`ack`]`(name)` = `clock/ack/<name>`, so every acknowledgement stream has one publisher.
pub const LOCKSTEP_ACK: &str = "clock/ack";
/// [`crate::RobotPose`]s.
pub const POSE: &str = "world/pose";

/// [`crate::WorldState`]s (simulation: arena → simulated sensors).
pub const WORLD_STATE: &str = "world/state";
/// Processes of other machines appearing and vanishing ([`crate::PeerStatus`]), published by
/// a machine's bridge from zenoh liveliness.
pub const PEERS: &str = "peers";

/// Every topic with its payload's type name, for graph validation.
pub const ALL: &[(&str, &str)] = &[
    (SENSORS, "lcsbot::SensorSample"),
    (TILE, "lcsbot::TileReport"),
    (MOTOR_CMD, "lcsbot::MotorCommand"),
    (MOTOR_STATE, "lcsbot::MotorState"),
    (TRIAL, "lcsbot::TrialEvent"),
    (LEARNER_STATS, "lcsbot::LearnerStats"),
    (CLOCK, "lcsbot::ClockTick"),
    (LOCKSTEP_ACK, "lcsbot::LockstepAck"),
    (POSE, "lcsbot::RobotPose"),
    (WORLD_STATE, "lcsbot::WorldState"),
    (PEERS, "lcsbot::PeerStatus"),
];

/// The full key of a topic for a robot: `lcsbot/<robot>/<topic>`.
pub fn key(robot: &str, topic: &str) -> String {
    format!("{ROOT}/{robot}/{topic}")
}

/// The payload type name a topic carries, if the topic is known.
pub fn type_of(topic: &str) -> Option<&'static str> {
    if topic.strip_prefix(LOCKSTEP_ACK).is_some_and(|rest| rest.starts_with('/')) {
        return Some("lcsbot::LockstepAck");
    }
    ALL.iter().find(|(t, _)| *t == topic).map(|(_, ty)| *ty)
}

/// The lockstep acknowledgement topic of the participant `name`.
///
/// ```
/// assert_eq!(msgs::topics::ack("learner"), "clock/ack/learner");
/// assert_eq!(msgs::topics::type_of("clock/ack/learner"), Some("lcsbot::LockstepAck"));
/// ```
pub fn ack(name: &str) -> String {
    format!("{LOCKSTEP_ACK}/{name}")
}
