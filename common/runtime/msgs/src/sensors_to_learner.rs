//! Sensor acquisition → learner: one sample of every robot sensor.
use crate::{check_code, check_finite, impl_message, DecodeError, Header};
#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// One reading of the three light-dependent resistors, three IR proximity sensors and two
/// physical bumpers. Sensor order everywhere: left (45 deg / 30 deg left), centre, right.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::SensorSample"))]
pub struct SensorSample {
    /// Sequence number and timestamp.
    pub header: Header,
    /// Raw LDR resistances in ohms: left, centre, right. Brighter light → lower resistance.
    pub ldr_ohm: [f32; 3],
    /// IR proximity flags (1 = a wall within range along the beam): left, centre, right.
    pub ir: [u8; 3],
    /// Physical bumper flags (1 = contact): left half, right half.
    pub bumper: [u8; 2],
    /// Padding to a fixed, explicit layout; always zero.
    pub _pad: [u8; 3],
}

impl SensorSample {
    /// True when either physical bumper is pressed.
    pub fn bumped(&self) -> bool {
        self.bumper.iter().any(|&b| b != 0)
    }
    /// True when any IR proximity sensor sees a wall.
    pub fn ir_any(&self) -> bool {
        self.ir.iter().any(|&b| b != 0)
    }
    fn check(&self) -> Result<(), DecodeError> {
        for &v in &self.ldr_ohm {
            check_finite("lcsbot::SensorSample", "ldr_ohm", v)?;
        }
        for &b in &self.ir {
            check_code("lcsbot::SensorSample", "ir", b, 2)?;
        }
        for &b in &self.bumper {
            check_code("lcsbot::SensorSample", "bumper", b, 2)?;
        }
        Ok(())
    }
}
impl_message!(SensorSample, "lcsbot::SensorSample");
