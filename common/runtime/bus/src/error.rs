//! What the back-ends and the front share: the error type and the payload bound.
//!
//! Apart from `lib.rs` so the back-ends (`inproc`, `iox`, `zen`, `config`, `bridge`) import
//! them from here rather than from the module that dispatches to them.

/// A message the bus can carry: a wire type from `msgs` (all of them qualify).
pub trait Payload: msgs::Message + iceoryx2::prelude::ZeroCopySend + Default {}
impl<T: msgs::Message + iceoryx2::prelude::ZeroCopySend + Default> Payload for T {}

/// Everything that can go wrong opening or using a port.
#[derive(Debug, thiserror::Error)]
pub enum BusError {
    /// The configuration is invalid.
    #[error("bus config: {0}")]
    Config(String),
    /// A topic name is not usable.
    #[error("bad topic name {topic:?}: {reason}")]
    Topic {
        /// The name.
        topic: String,
        /// What is wrong.
        reason: String,
    },
    /// A topic is already used (or known) with another payload type.
    #[error("topic {topic:?} carries {existing}, not {requested}")]
    TypeMismatch {
        /// The topic.
        topic: String,
        /// Its type.
        existing: &'static str,
        /// The type asked for.
        requested: &'static str,
    },
    /// iceoryx2 failed.
    #[error("iceoryx2 on {topic}: {reason}")]
    Iceoryx2 {
        /// Service (or "-").
        topic: String,
        /// iceoryx2's error.
        reason: String,
    },
    /// zenoh failed.
    #[error("zenoh on {topic}: {reason}")]
    Zenoh {
        /// Key (or "-").
        topic: String,
        /// zenoh's error.
        reason: String,
    },
    /// A message could not be encoded.
    #[error(transparent)]
    Encode(#[from] msgs::EncodeError),
}

/// Checks one part of a key: non-empty `/`-separated chunks without zenoh wildcards or
/// reserved characters.
pub(crate) fn check_key_part(what: &str, s: &str) -> Result<(), BusError> {
    let bad = |reason: &str| Err(BusError::Topic { topic: format!("{what}={s}"), reason: reason.to_string() });
    if s.is_empty() {
        return bad("empty");
    }
    if s.split('/').any(|c| c.is_empty()) {
        return bad("empty chunk (leading, trailing or doubled '/')");
    }
    if s.contains(['*', '$', '?', '#', '@', ' ']) {
        return bad("contains one of * $ ? # @ or a space");
    }
    Ok(())
}
