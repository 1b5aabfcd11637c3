//! Simulation only: the arena's clock, lockstep acknowledgements and the robot's true pose.
use crate::{check_finite, impl_message, DecodeError, Header};
#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// The arena's simulated time, published once per physics tick that produced a sensor sample.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::ClockTick"))]
pub struct ClockTick {
    /// Sequence number; `stamp_ns` is the simulated time.
    pub header: Header,
    /// Tick number since the start of the run.
    pub tick: u64,
    /// Lockstep rounds the arena has stepped so far without every answer it waits for (a
    /// participant silent past `lockstep_timeout_ms`): 0 in a run that equals the in-process
    /// one. The learner reports it as `lockstep_skips` in `summary.json`.
    pub skips: u64,
}

impl ClockTick {
    fn check(&self) -> Result<(), DecodeError> {
        Ok(())
    }
}
impl_message!(ClockTick, "lcsbot::ClockTick");

/// Lockstep: a participant's answer to a tick ("I have handled everything up to this tick").
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::LockstepAck"))]
pub struct LockstepAck {
    /// Sequence number and timestamp.
    pub header: Header,
    /// Participant id, as given by the graph.
    pub participant: u32,
    /// Padding; always zero.
    pub _pad: u32,
    /// The tick answered.
    pub tick: u64,
    /// What the acknowledgement vouches for on the sender's data topic: that topic's next
    /// sequence number when the ack was sent (tile monitor: its tile reports; learner: its
    /// trial events; 0 for a participant without one). The waiting side waits until it has
    /// seen every message below it, so an ack that overtakes the data it covers on another
    /// topic (a bridge forwards each topic on its own) holds the round until that data is in.
    pub covers: u64,
}

impl LockstepAck {
    /// `participant`'s answer to `tick`, stamped `stamp_ns`, vouching for the messages below
    /// `covers` on its data topic (the padding zero).
    pub const fn new(participant: u32, tick: u64, stamp_ns: u64, covers: u64) -> Self {
        Self { header: Header::new(0, stamp_ns), participant, _pad: 0, tick, covers }
    }

    fn check(&self) -> Result<(), DecodeError> {
        Ok(())
    }
}
impl_message!(LockstepAck, "lcsbot::LockstepAck");

/// The robot's true pose in the simulated pen (for plots and recordings, never for the learner).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::RobotPose"))]
pub struct RobotPose {
    /// Sequence number and timestamp.
    pub header: Header,
    /// x in metres from the south-west corner, east positive.
    pub x_m: f32,
    /// y in metres from the south-west corner, north positive.
    pub y_m: f32,
    /// Heading in radians, 0 = east, counter-clockwise positive.
    pub heading_rad: f32,
    /// Padding; always zero.
    pub _pad: u32,
}

impl RobotPose {
    fn check(&self) -> Result<(), DecodeError> {
        check_finite("lcsbot::RobotPose", "x_m", self.x_m)?;
        check_finite("lcsbot::RobotPose", "y_m", self.y_m)?;
        check_finite("lcsbot::RobotPose", "heading_rad", self.heading_rad)
    }
}
impl_message!(RobotPose, "lcsbot::RobotPose");

/// Arena → simulated sensors: the noiseless sensor-relevant state of the world at a tick.
///
/// The `sim` back-end of the sensors service adds its own seeded noise to these values, exactly
/// as the in-process rig does, so a multi-process run reproduces the in-process one. LDR
/// resistances travel as `f64` for that reason: rounding them to `f32` before the noise is
/// applied would change the samples.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::WorldState"))]
pub struct WorldState {
    /// Sequence number; `stamp_ns` is the simulated time of the state.
    pub header: Header,
    /// Noiseless LDR resistances, ohms: left, centre, right.
    pub ldr_ohm: [f64; 3],
    /// IR proximity flags: left, centre, right.
    pub ir: [u8; 3],
    /// Bumper contact flags: left, right.
    pub bumper: [u8; 2],
    /// Padding; always zero.
    pub _pad: [u8; 3],
}

impl WorldState {
    fn check(&self) -> Result<(), DecodeError> {
        for &v in &self.ldr_ohm {
            if !v.is_finite() {
                return Err(DecodeError::Field {
                    type_name: "lcsbot::WorldState",
                    field: "ldr_ohm",
                    reason: format!("{v} is not finite"),
                });
            }
        }
        for &b in self.ir.iter().chain(self.bumper.iter()) {
            crate::check_code("lcsbot::WorldState", "ir/bumper", b, 2)?;
        }
        Ok(())
    }
}
impl_message!(WorldState, "lcsbot::WorldState");
