//! Cell codes and the packed perception.
//!
//! # Bit order
//!
//! A perception is a string of `len` bits: the 8 neighbours, North first then
//! clockwise, each as its cell code (most significant code bit first), then
//! the problem's internal-state bits. [`Perception::bits`] holds that string
//! in its low `len` bits with the *first* bit most significant, so
//! `format!("{:0len$b}", p.bits())` equals `p.to_string()`.

use std::fmt;

use serde::{Deserialize, Serialize};

use crate::map::{Map, Tile};

/// Bits per neighbour cell.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CellWidth {
    /// 2 bits: empty 00, rock 10, food 11, energy or key 01 (the original
    /// ZCS runs; only for maps with at most four kinds of cell and no M).
    Two,
    /// 3 bits: empty 000, rock 010, F 011, E 001, M 101, K 110.
    Three,
}

impl CellWidth {
    /// Number of bits per cell.
    pub fn bits(self) -> usize {
        match self {
            CellWidth::Two => 2,
            CellWidth::Three => 3,
        }
    }

    /// The code of `tile`, or `None` if this width cannot encode it (M in 2 bits).
    pub fn code(self, tile: Tile) -> Option<u64> {
        match self {
            CellWidth::Three => Some(match tile {
                Tile::Empty => 0b000,
                Tile::Rock => 0b010,
                Tile::Food => 0b011,
                Tile::Energy => 0b001,
                Tile::Maintenance => 0b101,
                Tile::Key => 0b110,
            }),
            CellWidth::Two => match tile {
                Tile::Empty => Some(0b00),
                Tile::Rock => Some(0b10),
                Tile::Food => Some(0b11),
                Tile::Energy | Tile::Key => Some(0b01),
                Tile::Maintenance => None,
            },
        }
    }

    /// Whether every tile of `map` has a code of this width and no two
    /// present tiles share one (E and K share `01` in 2 bits).
    pub fn can_encode(self, map: &Map) -> bool {
        let kinds = map.kinds();
        let codes: Option<Vec<u64>> = kinds.iter().map(|t| self.code(*t)).collect();
        match codes {
            None => false,
            Some(mut c) => {
                let n = c.len();
                c.sort_unstable();
                c.dedup();
                c.len() == n
            }
        }
    }

    /// The narrowest width that encodes `map` (the ZCS convention).
    pub fn narrowest_for(map: &Map) -> CellWidth {
        if CellWidth::Two.can_encode(map) {
            CellWidth::Two
        } else {
            CellWidth::Three
        }
    }
}

/// What the animat senses: up to 64 bits, packed (see the module docs for the order).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
pub struct Perception {
    bits: u64,
    len: u8,
}

impl Perception {
    /// Builds a perception from its packed bits (first bit most significant)
    /// and length; bits above `len` are cleared. `len` is capped at 64.
    pub fn new(bits: u64, len: usize) -> Perception {
        let len = len.min(64);
        let mask = if len == 64 { u64::MAX } else { (1u64 << len) - 1 };
        Perception { bits: bits & mask, len: len as u8 }
    }

    /// The packed bits: bit `len - 1 - i` of the value is bit `i` of the string.
    pub fn bits(self) -> u64 {
        self.bits
    }

    /// Number of bits.
    pub fn len(self) -> usize {
        self.len as usize
    }

    /// True for a zero-length perception.
    pub fn is_empty(self) -> bool {
        self.len == 0
    }

    /// Bit `i` of the string (0 = first North bit), `None` past the end.
    pub fn bit(self, i: usize) -> Option<bool> {
        (i < self.len()).then(|| (self.bits >> (self.len() - 1 - i)) & 1 == 1)
    }

    /// The bits in string order.
    pub fn iter(self) -> impl Iterator<Item = bool> {
        (0..self.len()).map(move |i| (self.bits >> (self.len() - 1 - i)) & 1 == 1)
    }

    /// The bits in string order, as a vector.
    pub fn to_bools(self) -> Vec<bool> {
        self.iter().collect()
    }
}

impl fmt::Display for Perception {
    /// The bit string, e.g. `000000000011010010000000`.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        for b in self.iter() {
            f.write_str(if b { "1" } else { "0" })?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bits_read_first_bit_most_significant() {
        let p = Perception::new(0b1011_0000_0000_0000_0000_0001, 24);
        assert_eq!(p.bit(0), Some(true));
        assert_eq!(p.bit(1), Some(false));
        assert_eq!(p.bit(23), Some(true));
        assert_eq!(p.bit(24), None);
        assert_eq!(p.to_string(), "101100000000000000000001");
        assert_eq!(p.to_bools().len(), 24);
        // Bits above the length are dropped.
        assert_eq!(Perception::new(0b111, 2).bits(), 0b11);
        assert_eq!(Perception::new(u64::MAX, 64).len(), 64);
    }

    #[test]
    fn cell_codes() {
        assert_eq!(CellWidth::Three.code(Tile::Maintenance), Some(0b101));
        assert_eq!(CellWidth::Three.code(Tile::Key), Some(0b110));
        assert_eq!(CellWidth::Two.code(Tile::Key), CellWidth::Two.code(Tile::Energy));
        assert_eq!(CellWidth::Two.code(Tile::Maintenance), None);
        let ek = Map::parse("topology = bounded\n.EK\n").unwrap();
        assert!(!CellWidth::Two.can_encode(&ek));
        assert_eq!(CellWidth::narrowest_for(&ek), CellWidth::Three);
    }
}
