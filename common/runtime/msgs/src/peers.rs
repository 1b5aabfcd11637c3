//! Graph presence: a process of another machine appearing or vanishing.
//!
//! zenoh liveliness tokens say which processes of a graph are up on the other side of a
//! link; a machine's bridge, which holds that link, republishes each change on this
//! machine's bus as a [`PeerStatus`] so local services (the motor driver) can act on it.
use crate::{check_code, impl_message, DecodeError, Header};
#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// A process of the graph became reachable (`alive = 1`) or was lost (`alive = 0`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::PeerStatus"))]
pub struct PeerStatus {
    /// Sequence number and timestamp (of the publisher's clock).
    pub header: Header,
    /// The process's index in the graph's process list (as in lockstep acknowledgements).
    pub participant: u32,
    /// 1 when the process is reachable, 0 when it was lost.
    pub alive: u8,
    /// Padding; always zero.
    pub _pad: [u8; 3],
}

impl PeerStatus {
    /// Whether the process is reachable.
    pub fn is_alive(&self) -> bool {
        self.alive == 1
    }
    fn check(&self) -> Result<(), DecodeError> {
        check_code("lcsbot::PeerStatus", "alive", self.alive, 2)
    }
}
impl_message!(PeerStatus, "lcsbot::PeerStatus");

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trips_and_rejects_a_bad_flag() {
        let p = PeerStatus { header: Header::new(1, 2), participant: 4, alive: 1, _pad: [0; 3] };
        assert_eq!(crate::decode::<PeerStatus>(&crate::encode(&p).unwrap()).unwrap(), p);
        assert!(p.is_alive());
        let bad = PeerStatus { alive: 2, ..p };
        let e = crate::decode::<PeerStatus>(&crate::encode(&bad).unwrap()).unwrap_err();
        assert!(e.to_string().contains("alive"), "{e}");
    }
}
