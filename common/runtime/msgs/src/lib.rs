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
/// 2: `TileReport::stale` (a padding byte became the supplies' stale bits), `ClockTick::skips`,
/// `LockstepAck::covers`.
pub const PROTOCOL_VERSION: u16 = 2;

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

/// Runs `$body` with the type alias `$m` set to the wire type whose `TYPE_NAME` is `$name`
/// (a `&str`), or evaluates `$none` when no wire type has that name: how code that learns a
/// topic's type at run time (the bridge, the recorder) opens a typed port. The one list of
/// the wire types outside their own files.
///
/// ```
/// let n = msgs::with_type!("lcsbot::TileReport", M => std::mem::size_of::<M>(), else 0);
/// assert_eq!(n, std::mem::size_of::<msgs::TileReport>());
/// assert_eq!(msgs::with_type!("lcsbot::Nope", M => std::mem::size_of::<M>(), else 0), 0);
/// ```
#[macro_export]
macro_rules! with_type {
    (@each $name:expr, $m:ident, $body:expr, $none:expr; $($t:ident)*) => {
        match $name {
            $(n if n == <$crate::$t as $crate::Message>::TYPE_NAME => {
                type $m = $crate::$t;
                $body
            })*
            _ => $none,
        }
    };
    ($name:expr, $m:ident => $body:expr, else $none:expr) => {
        $crate::with_type!(@each $name, $m, $body, $none;
            SensorSample TileReport MotorCommand MotorState TrialEvent LearnerStats ClockTick
            LockstepAck RobotPose WorldState PeerStatus)
    };
}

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

    /// Decodes bytes as one wire type and checks the value against the one encoded.
    type Check = Box<dyn Fn(&[u8]) -> Result<(), DecodeError>>;

    /// One value of every wire type, every field but the padding away from its default, so a
    /// field the codec dropped or swapped would show.
    fn one_of_each() -> Vec<(&'static str, Vec<u8>, Check)> {
        fn case<M: Message + PartialEq>(m: M) -> (&'static str, Vec<u8>, Check) {
            let bytes = encode(&m).unwrap();
            let check = move |b: &[u8]| {
                let back = decode::<M>(b)?;
                assert_eq!(back, m, "{} did not round-trip", M::TYPE_NAME);
                Ok(())
            };
            (M::TYPE_NAME, bytes, Box::new(check))
        }
        let h = |seq| Header::new(seq, 1_000_000_007 * seq);
        vec![
            case(sample()),
            case(TileReport {
                header: h(2),
                tile: Tile::Black as u8,
                stale: 0b101,
                _pad: [0; 2],
                current_a: [0.1, 0.9, 0.2],
            }),
            case(MotorCommand::new(h(3), Action::Wheels, 0.25, -0.125)),
            case(MotorState {
                header: h(4),
                stop_reason: StopReason::Watchdog as u8,
                action: Action::Right as u8,
                _pad: [0; 6],
                cmd_seq: 77,
                left_mps: 0.1,
                right_mps: -0.3,
            }),
            case(TrialEvent {
                header: h(5),
                trial: 12,
                kind: TrialEventKind::Ended as u8,
                explore: 1,
                goal: Tile::White as u8,
                success: 1,
                actions: 9,
                energy: 0.7,
                time_to_goal_s: 4.5,
                reward: 7788.0,
                return_home_s: 12.25,
            }),
            case(LearnerStats {
                header: h(6),
                trial: 3,
                macro_size: 410,
                micro_size: 2000,
                covers: 55,
                ga_runs: 81,
                _pad: 0,
                mean_error: 12.5,
                mean_generality: 0.375,
            }),
            case(PeerStatus { header: h(7), participant: 4, alive: 1, _pad: [0; 3] }),
            case(ClockTick { header: h(8), tick: 123_456, skips: 2 }),
            case(LockstepAck { header: h(9), participant: 2, _pad: 0, tick: 654_321, covers: 77 }),
            case(RobotPose { header: h(10), x_m: 1.35, y_m: 0.27, heading_rad: -1.5, _pad: 0 }),
            case(WorldState {
                header: h(11),
                ldr_ohm: [1_234.567_890_123, 2e3, 3.5e4],
                ir: [0, 1, 1],
                bumper: [1, 0],
                _pad: [0; 3],
            }),
        ]
    }

    #[test]
    fn with_type_knows_every_carried_type() {
        for (_, ty) in topics::ALL {
            let name = with_type!(*ty, M => <M as Message>::TYPE_NAME, else "none");
            assert_eq!(name, *ty);
        }
        assert_eq!(with_type!("lcsbot::Nope", M => <M as Message>::TYPE_NAME, else "none"), "none");
    }

    #[test]
    fn round_trip_every_type() {
        let cases = one_of_each();
        // Every type a topic carries is covered here (a new type must be added above).
        let mut covered: Vec<&str> = cases.iter().map(|(name, ..)| *name).collect();
        let mut carried: Vec<&str> = topics::ALL.iter().map(|(_, ty)| *ty).collect();
        covered.sort_unstable();
        carried.sort_unstable();
        assert_eq!(covered, carried);
        assert_eq!(covered.len(), 11);
        for (name, bytes, check) in &cases {
            check(bytes).unwrap_or_else(|e| panic!("{name}: {e}"));
        }
    }

    #[test]
    fn truncated_and_trailing_are_errors() {
        for (name, bytes, check) in one_of_each() {
            for cut in 0..bytes.len() {
                match check(&bytes[..cut]) {
                    Err(DecodeError::Malformed { type_name, .. }) => assert_eq!(type_name, name),
                    other => panic!("{name} cut at {cut} of {}: {other:?}", bytes.len()),
                }
            }
            for extra in [vec![0u8], vec![1, 2]] {
                let mut more = bytes.clone();
                more.extend_from_slice(&extra);
                assert_eq!(check(&more), Err(DecodeError::Trailing { type_name: name, extra: extra.len() }), "{name}");
            }
        }
        let e = decode::<SensorSample>(&[encode(&sample()).unwrap(), vec![9]].concat()).unwrap_err();
        assert_eq!(e.to_string(), "lcsbot::SensorSample payload has 1 trailing byte(s)");
    }

    #[test]
    fn out_of_range_code_is_a_field_error() {
        let t = TileReport { header: Header::default(), tile: 9, stale: 0, _pad: [0; 2], current_a: [0.0; 3] };
        let err = decode::<TileReport>(&encode(&t).unwrap()).unwrap_err();
        assert!(matches!(err, DecodeError::Field { field: "tile", .. }), "{err}");
        let t = TileReport { tile: 1, stale: 8, ..t };
        let err = decode::<TileReport>(&encode(&t).unwrap()).unwrap_err();
        assert!(matches!(err, DecodeError::Field { field: "stale", .. }), "{err}");
        assert!(TileReport { stale: 0b100, ..t }.is_stale(2) && !TileReport { stale: 0b100, ..t }.is_stale(0));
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
        // header 16 + codes 2 + pad 6 + cmd_seq 8 + speeds 8.
        assert_eq!(core::mem::size_of::<MotorState>(), 40);
        // header 16 + trial 4 + codes 4 + actions 4 + four f32 16 = 44, aligned to 8.
        assert_eq!(core::mem::size_of::<TrialEvent>(), 48);
        // header 16 + six u32 24 + two f32 8.
        assert_eq!(core::mem::size_of::<LearnerStats>(), 48);
        assert_eq!(core::mem::size_of::<PeerStatus>(), 24);
        assert_eq!(core::mem::size_of::<ClockTick>(), 32);
        // header 16 + participant 4 + pad 4 + tick 8 + covers 8.
        assert_eq!(core::mem::size_of::<LockstepAck>(), 40);
        assert_eq!(core::mem::size_of::<RobotPose>(), 32);
        // header 16 + three f64 24 + flags 5 + pad 3.
        assert_eq!(core::mem::size_of::<WorldState>(), 48);
    }
}
