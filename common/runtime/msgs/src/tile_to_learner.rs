//! Power-supply tile monitor → learner: which monitored tile the robot is on.
use crate::{check_code, check_finite, impl_message, DecodeError, Header};
#[cfg(feature = "zero-copy")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

/// A monitored floor tile, as reported by the power-supply monitor.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u8)]
pub enum Tile {
    /// Not on any monitored tile.
    None = 0,
    /// The grey home tile (south middle).
    Home = 1,
    /// The black goal tile (north-west of the lamp).
    Black = 2,
    /// The white goal tile (north-east of the lamp).
    White = 3,
}

impl Tile {
    /// Number of codes.
    pub const COUNT: u8 = 4;
    /// The tile for a wire code, if valid.
    pub fn from_code(c: u8) -> Option<Tile> {
        match c {
            0 => Some(Tile::None),
            1 => Some(Tile::Home),
            2 => Some(Tile::Black),
            3 => Some(Tile::White),
            _ => None,
        }
    }
    /// Lower-case name, for logs and CSV files.
    pub fn name(self) -> &'static str {
        match self {
            Tile::None => "none",
            Tile::Home => "home",
            Tile::Black => "black",
            Tile::White => "white",
        }
    }
}

/// One report of the tile monitor: the tile it believes the robot is on, with the currents
/// it last read from the three supplies (home, black, white) and which of them failed to
/// answer their last query (`stale`; the simulated monitor's supplies always answer).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[cfg_attr(feature = "zero-copy", derive(ZeroCopySend), type_name("lcsbot::TileReport"))]
pub struct TileReport {
    /// Sequence number and timestamp (the time of the report, not of the robot's arrival).
    pub header: Header,
    /// [`Tile`] code.
    pub tile: u8,
    /// Bit `i` set: supply `i` (0 home, 1 black, 2 white) did not answer its last query (it
    /// stalled, answered garbage, or its port vanished), so `current_a[i]` is its last good
    /// reading and the belief ignores it until it answers again.
    pub stale: u8,
    /// Padding; always zero.
    pub _pad: [u8; 2],
    /// Last measured current of each supply in amperes: home, black, white.
    pub current_a: [f32; 3],
}

impl TileReport {
    /// The reported tile ([`Tile::None`] for an invalid code, which `decode` never lets through).
    pub fn tile(&self) -> Tile {
        Tile::from_code(self.tile).unwrap_or(Tile::None)
    }
    /// Whether supply `i` (0 home, 1 black, 2 white) is stale.
    pub fn is_stale(&self, i: usize) -> bool {
        i < 3 && self.stale & (1 << i) != 0
    }
    fn check(&self) -> Result<(), DecodeError> {
        check_code("lcsbot::TileReport", "tile", self.tile, Tile::COUNT)?;
        check_code("lcsbot::TileReport", "stale", self.stale, 8)?;
        for &c in &self.current_a {
            check_finite("lcsbot::TileReport", "current_a", c)?;
        }
        Ok(())
    }
}
impl_message!(TileReport, "lcsbot::TileReport");
