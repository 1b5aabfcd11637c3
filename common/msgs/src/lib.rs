//! Wire types shared by every lcsbot service.
//!
//! Every payload is a fixed-size `#[repr(C)]` plain-data type: no `String`, no `Vec`, no
//! pointers, so iceoryx2 can place it in shared memory and send it without copying, and
//! every payload also encodes with serde + postcard for zenoh and for recordings.
//! Enumerations travel as `u8` codes (an out-of-range code from a peer is a decode error,
//! never undefined behaviour); use the typed accessors to read them.
//!
//! Every message starts with a [`Header`]: a per-publisher sequence number (so a receiver
//! can count loss, duplicates and reordering) and a timestamp in nanoseconds of the graph's
//! clock (simulated time in simulation, the monotonic clock on hardware).
//!
//! ```
//! use msgs::{decode, encode, Header, SensorSample};
//! let s = SensorSample { header: Header::new(7, 1_000), ldr_ohm: [1e3, 2e3, 3e3], ir: [0, 1, 0], bumper: [0, 0], _pad: [0; 3] };
//! let bytes = encode(&s).unwrap();
//! let back: SensorSample = decode(&bytes).unwrap();
//! assert_eq!(back, s);
//! // Trailing bytes are rejected: a strict decode.
//! let mut longer = bytes.clone();
//! longer.push(0);
//! assert!(decode::<SensorSample>(&longer).is_err());
//! ```
//!
//! # Layout
//! - [`sensors_to_learner`]: [`SensorSample`] (LDR, IR, bumpers).
//! - [`tile_to_learner`]: [`TileReport`] and [`Tile`].
//! - [`learner_to_motor`]: [`MotorCommand`], [`MotorState`] and [`Action`].
//! - [`learner_out`]: [`TrialEvent`], [`LearnerStats`].
//! - [`peers`]: [`PeerStatus`] (a process of another machine appearing or vanishing).
//! - [`sim`]: [`ClockTick`], [`LockstepAck`], [`RobotPose`], [`WorldState`].
//! - [`topics`]: topic names under one prefix per robot.
#![deny(missing_docs)]

#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{de::DeserializeOwned, Deserialize, Serialize};

pub mod learner_out;
pub mod learner_to_motor;
pub mod peers;
pub mod sensors_to_learner;
pub mod sim;
pub mod tile_to_learner;
pub mod topics;

pub use learner_out::{LearnerStats, TrialEvent, TrialEventKind};
pub use learner_to_motor::{Action, MotorCommand, MotorState, StopReason};
pub use peers::PeerStatus;
pub use sensors_to_learner::SensorSample;
pub use sim::{ClockTick, LockstepAck, RobotPose, WorldState};
pub use tile_to_learner::{Tile, TileReport};

/// Version of the wire protocol; bump on any change of a payload's layout or meaning.
pub const PROTOCOL_VERSION: u16 = 1;

/// First field of every message.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::Header"))]
pub struct Header {
    /// Per-publisher sequence number, starting at 0 and rising by one per message.
    pub seq: u64,
    /// Timestamp in nanoseconds of the graph's clock.
    pub stamp_ns: u64,
}

impl Header {
    /// A header with the given sequence number and timestamp.
    pub const fn new(seq: u64, stamp_ns: u64) -> Self {
        Self { seq, stamp_ns }
    }
    /// The timestamp in seconds.
    pub fn stamp_s(&self) -> f64 {
        self.stamp_ns as f64 * 1e-9
    }
}

/// A wire payload: fixed-size, plain data, with a [`Header`].
pub trait Message: Copy + Send + Sync + Serialize + DeserializeOwned + core::fmt::Debug + 'static {
    /// Stable type name, identical in every binary (iceoryx2 uses it to match services).
    const TYPE_NAME: &'static str;
    /// The message's header.
    fn header(&self) -> &Header;
    /// Mutable access to the header (publishers stamp sequence numbers).
    fn header_mut(&mut self) -> &mut Header;
    /// Checks the fields a peer could have set out of range (enum codes, NaN where not allowed).
    fn validate(&self) -> Result<(), DecodeError> {
        Ok(())
    }
}

/// Why bytes did not decode into a message.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum DecodeError {
    /// postcard could not decode the bytes (truncated, garbage).
    #[error("malformed {type_name} payload: {reason}")]
    Malformed {
        /// Type that was expected.
        type_name: &'static str,
        /// postcard's description.
        reason: String,
    },
    /// The payload decoded but bytes were left over.
    #[error("{type_name} payload has {extra} trailing byte(s)")]
    Trailing {
        /// Type that was expected.
        type_name: &'static str,
        /// How many bytes were left.
        extra: usize,
    },
    /// A field holds a value outside its range.
    #[error("{type_name}.{field}: {reason}")]
    Field {
        /// Type that was decoded.
        type_name: &'static str,
        /// Field at fault.
        field: &'static str,
        /// What is wrong.
        reason: String,
    },
}

/// Why a message could not be encoded.
#[derive(Debug, thiserror::Error)]
#[error("cannot encode {type_name}: {reason}")]
pub struct EncodeError {
    /// Type being encoded.
    pub type_name: &'static str,
    /// postcard's description.
    pub reason: String,
}

/// Encodes a message with postcard.
pub fn encode<M: Message>(m: &M) -> Result<Vec<u8>, EncodeError> {
    postcard::to_stdvec(m).map_err(|e| EncodeError { type_name: M::TYPE_NAME, reason: e.to_string() })
}

/// Strictly decodes a message: rejects malformed input, trailing bytes and out-of-range fields.
pub fn decode<M: Message>(bytes: &[u8]) -> Result<M, DecodeError> {
    let (m, rest): (M, &[u8]) = postcard::take_from_bytes(bytes)
        .map_err(|e| DecodeError::Malformed { type_name: M::TYPE_NAME, reason: e.to_string() })?;
    if !rest.is_empty() {
        return Err(DecodeError::Trailing { type_name: M::TYPE_NAME, extra: rest.len() });
    }
    m.validate()?;
    Ok(m)
}

/// Checks that a `u8` code is below `n`, naming the field otherwise.
pub(crate) fn check_code(type_name: &'static str, field: &'static str, code: u8, n: u8) -> Result<(), DecodeError> {
    if code < n {
        Ok(())
    } else {
        Err(DecodeError::Field { type_name, field, reason: format!("code {code} out of range 0..{n}") })
    }
}

/// Checks that a float is finite, naming the field otherwise.
pub(crate) fn check_finite(type_name: &'static str, field: &'static str, v: f32) -> Result<(), DecodeError> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(DecodeError::Field { type_name, field, reason: format!("{v} is not finite") })
    }
}

macro_rules! impl_message {
    ($t:ty, $name:literal) => {
        impl $crate::Message for $t {
            const TYPE_NAME: &'static str = $name;
            fn header(&self) -> &$crate::Header {
                &self.header
            }
            fn header_mut(&mut self) -> &mut $crate::Header {
                &mut self.header
            }
            fn validate(&self) -> Result<(), $crate::DecodeError> {
                self.check()
            }
        }
    };
}
pub(crate) use impl_message;

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> SensorSample {
        SensorSample {
            header: Header::new(3, 42),
            ldr_ohm: [1.0, 2.0, 3.0],
            ir: [1, 0, 1],
            bumper: [0, 1],
            _pad: [0; 3],
        }
    }

    #[test]
    fn round_trip_every_type() {
        let s = sample();
        assert_eq!(decode::<SensorSample>(&encode(&s).unwrap()).unwrap(), s);
        let t =
            TileReport { header: Header::new(1, 2), tile: Tile::Black as u8, _pad: [0; 3], current_a: [0.1, 0.9, 0.1] };
        assert_eq!(decode::<TileReport>(&encode(&t).unwrap()).unwrap(), t);
        let m = MotorCommand::new(Header::new(5, 6), Action::Forward, 0.3, 0.3);
        assert_eq!(decode::<MotorCommand>(&encode(&m).unwrap()).unwrap(), m);
    }

    #[test]
    fn truncated_and_trailing_are_errors() {
        let bytes = encode(&sample()).unwrap();
        for cut in 0..bytes.len() {
            assert!(decode::<SensorSample>(&bytes[..cut]).is_err(), "cut at {cut} decoded");
        }
        let mut more = bytes.clone();
        more.extend_from_slice(&[1, 2]);
        assert_eq!(
            decode::<SensorSample>(&more),
            Err(DecodeError::Trailing { type_name: "lcsbot::SensorSample", extra: 2 })
        );
    }

    #[test]
    fn out_of_range_code_is_a_field_error() {
        let t = TileReport { header: Header::default(), tile: 9, _pad: [0; 3], current_a: [0.0; 3] };
        let err = decode::<TileReport>(&encode(&t).unwrap()).unwrap_err();
        assert!(matches!(err, DecodeError::Field { field: "tile", .. }), "{err}");
        let mut s = sample();
        s.ldr_ohm[1] = f32::NAN;
        assert!(matches!(
            decode::<SensorSample>(&encode(&s).unwrap()),
            Err(DecodeError::Field { field: "ldr_ohm", .. })
        ));
    }

    #[test]
    fn payloads_are_fixed_size_plain_data() {
        // Sizes are part of the wire contract between separately built binaries.
        assert_eq!(core::mem::size_of::<SensorSample>(), 40);
        assert_eq!(core::mem::size_of::<TileReport>(), 32);
        assert_eq!(core::mem::size_of::<MotorCommand>(), 32);
    }
}
