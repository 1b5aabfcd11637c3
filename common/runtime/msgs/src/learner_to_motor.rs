//! Learner → motor driver: wheel commands; motor driver → everyone: what the wheels do.
use crate::{check_code, check_finite, impl_message, DecodeError, Header};
#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// What the robot is doing, as chosen by the learner or the wander behaviour.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Action {
    /// Turn on the spot counter-clockwise.
    Left = 0,
    /// Drive forward.
    Forward = 1,
    /// Turn on the spot clockwise.
    Right = 2,
    /// Wheels stopped.
    Stop = 3,
    /// Free wheel speeds (the return-home wander); see the command's speeds.
    Wheels = 4,
}

impl Action {
    /// Number of codes.
    pub const COUNT: u8 = 5;
    /// The action for a wire code, if valid.
    pub fn from_code(c: u8) -> Option<Action> {
        match c {
            0 => Some(Action::Left),
            1 => Some(Action::Forward),
            2 => Some(Action::Right),
            3 => Some(Action::Stop),
            4 => Some(Action::Wheels),
            _ => None,
        }
    }
    /// The learner's action index (0 left, 1 forward, 2 right) for this action, if it is one.
    pub fn learner_index(self) -> Option<usize> {
        match self {
            Action::Left => Some(0),
            Action::Forward => Some(1),
            Action::Right => Some(2),
            _ => None,
        }
    }
    /// The action for a learner's action index (0 left, 1 forward, 2 right).
    pub fn from_learner_index(i: usize) -> Option<Action> {
        match i {
            0 => Some(Action::Left),
            1 => Some(Action::Forward),
            2 => Some(Action::Right),
            _ => None,
        }
    }
}

/// A command to the motor driver: target speeds of the left and right wheel in m/s.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::MotorCommand"))]
pub struct MotorCommand {
    /// Sequence number and timestamp (the watchdog measures staleness from it).
    pub header: Header,
    /// [`Action`] code, for logs and for the driver's fail-safe.
    pub action: u8,
    /// Padding; always zero.
    pub _pad: [u8; 7],
    /// Left wheel target speed, m/s (positive forward).
    pub left_mps: f32,
    /// Right wheel target speed, m/s (positive forward).
    pub right_mps: f32,
}

impl MotorCommand {
    /// A command for an action with explicit wheel speeds.
    pub fn new(header: Header, action: Action, left_mps: f32, right_mps: f32) -> Self {
        Self { header, action: action as u8, _pad: [0; 7], left_mps, right_mps }
    }
    /// The commanded action ([`Action::Stop`] for an invalid code, which `decode` never lets through).
    pub fn action(&self) -> Action {
        Action::from_code(self.action).unwrap_or(Action::Stop)
    }
    fn check(&self) -> Result<(), DecodeError> {
        check_code("lcsbot::MotorCommand", "action", self.action, Action::COUNT)?;
        check_finite("lcsbot::MotorCommand", "left_mps", self.left_mps)?;
        check_finite("lcsbot::MotorCommand", "right_mps", self.right_mps)
    }
}
impl_message!(MotorCommand, "lcsbot::MotorCommand");

/// Why the motor driver stopped the wheels.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum StopReason {
    /// Not stopped: running the last command.
    Running = 0,
    /// Commanded to stop.
    Commanded = 1,
    /// No fresh command within the watchdog time.
    Watchdog = 2,
    /// The driver is shutting down.
    Shutdown = 3,
    /// The learner's liveliness was lost.
    PeerLost = 4,
}

impl StopReason {
    /// Number of codes.
    pub const COUNT: u8 = 5;
    /// The reason for a wire code, if valid.
    pub fn from_code(c: u8) -> Option<StopReason> {
        match c {
            0 => Some(StopReason::Running),
            1 => Some(StopReason::Commanded),
            2 => Some(StopReason::Watchdog),
            3 => Some(StopReason::Shutdown),
            4 => Some(StopReason::PeerLost),
            _ => None,
        }
    }
}

/// What the motor driver is applying to the wheels.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::MotorState"))]
pub struct MotorState {
    /// Sequence number and timestamp.
    pub header: Header,
    /// [`StopReason`] code (0 = running).
    pub stop_reason: u8,
    /// [`Action`] code of the command being applied.
    pub action: u8,
    /// Padding; always zero.
    pub _pad: [u8; 6],
    /// Sequence number of the command being applied.
    pub cmd_seq: u64,
    /// Applied left wheel speed, m/s.
    pub left_mps: f32,
    /// Applied right wheel speed, m/s.
    pub right_mps: f32,
}

impl MotorState {
    /// The stop reason ([`StopReason::Running`] for an invalid code, which `decode` never lets through).
    pub fn stop_reason(&self) -> StopReason {
        StopReason::from_code(self.stop_reason).unwrap_or(StopReason::Running)
    }
    fn check(&self) -> Result<(), DecodeError> {
        check_code("lcsbot::MotorState", "stop_reason", self.stop_reason, StopReason::COUNT)?;
        check_code("lcsbot::MotorState", "action", self.action, Action::COUNT)?;
        check_finite("lcsbot::MotorState", "left_mps", self.left_mps)?;
        check_finite("lcsbot::MotorState", "right_mps", self.right_mps)
    }
}
impl_message!(MotorState, "lcsbot::MotorState");
