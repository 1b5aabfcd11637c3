//! Precomputed geometry shared by the environment and the optimum, so both
//! move by exactly the same rules.

use crate::map::{Map, Pos, Tile};
use crate::problem::{Goal, Problem};

/// Marks a neighbour beyond the edge of a bounded map.
pub(crate) const OFF: u32 = u32::MAX;

/// Where one action leads.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Transition {
    /// Cell index after the move (unchanged when blocked).
    pub cell: u32,
    /// Key bit after the move.
    pub key: bool,
    /// Whether the animat changed cell.
    pub moved: bool,
    /// The goal entered, which ends the trial.
    pub goal: Option<Goal>,
}

#[derive(Clone, Debug)]
pub(crate) struct World {
    pub cols: usize,
    pub tiles: Vec<Tile>,
    pub neighbours: Vec<[u32; 8]>,
    /// Empty cells: where trials start.
    pub starts: Vec<u32>,
    /// The 8 neighbour codes of each cell, packed (first bit most significant).
    pub sense: Vec<u64>,
    /// Whether F needs the key to be entered.
    food_needs_key: bool,
}

impl World {
    pub fn new(problem: &Problem) -> World {
        let map: &Map = problem.map();
        let cols = map.cols();
        let n = map.rows() * cols;
        let tiles = map.tiles().to_vec();
        let width = problem.cell_width();
        let mut neighbours = Vec::with_capacity(n);
        let mut sense = Vec::with_capacity(n);
        for i in 0..n {
            let pos = Pos::new(i / cols, i % cols);
            let mut nb = [OFF; 8];
            let mut bits = 0u64;
            for (d, slot) in nb.iter_mut().enumerate() {
                let tile = match map.neighbour(pos, d) {
                    Some(p) => {
                        *slot = (p.row * cols + p.col) as u32;
                        tiles[p.row * cols + p.col]
                    }
                    // Beyond a bounded edge: sensed as rock.
                    None => Tile::Rock,
                };
                // Problem validation guarantees the width encodes every tile.
                let code = width.code(tile).unwrap_or(0);
                bits = (bits << width.bits()) | code;
            }
            neighbours.push(nb);
            sense.push(bits);
        }
        let starts = (0..n as u32).filter(|&i| tiles[i as usize] == Tile::Empty).collect();
        World { cols, tiles, neighbours, starts, sense, food_needs_key: !problem.enters(Goal::Food, false) }
    }

    pub fn pos(&self, cell: u32) -> Pos {
        Pos::new(cell as usize / self.cols, cell as usize % self.cols)
    }

    pub fn index(&self, pos: Pos) -> Option<u32> {
        (pos.col < self.cols && pos.row * self.cols + pos.col < self.tiles.len())
            .then_some((pos.row * self.cols + pos.col) as u32)
    }

    /// The outcome of `action` (0..7) from `cell` with key bit `key`.
    #[inline]
    pub fn transition(&self, cell: u32, key: bool, action: usize) -> Transition {
        let stay = Transition { cell, key, moved: false, goal: None };
        let target = self.neighbours[cell as usize][action];
        if target == OFF {
            return stay;
        }
        let go = |key: bool, goal: Option<Goal>| Transition { cell: target, key, moved: true, goal };
        match self.tiles[target as usize] {
            Tile::Rock => stay,
            Tile::Empty => go(key, None),
            Tile::Key => go(true, None),
            Tile::Food if self.food_needs_key && !key => stay,
            Tile::Food => go(key, Some(Goal::Food)),
            Tile::Energy => go(key, Some(Goal::Energy)),
            Tile::Maintenance => go(key, Some(Goal::Maintenance)),
        }
    }
}
