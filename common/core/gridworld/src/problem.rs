//! The problems: which map, which goals, which internal-state bits, which
//! reward rules, and their parameters.
//!
//! | problem | map | goals | extra bits | move cost | step limit |
//! |---|---|---|---|---|---|
//! | `woods1` | woods1 | F | — | 0 | 100 |
//! | `maze5` | maze5 | F | — | 0 | 200 (our choice) |
//! | `key-door`, `carry-flag` | woods1-key | F (via K) | key | 0 | 100 |
//! | `woods1e-type1` | woods1e | E, F | energy | 0 | 100 |
//! | `woods1e-type2`, `-type3` | woods1e | E, F | energy | 0.01 | 100 |
//! | `woods1em-type1` | woods1em | E, M, F | energy, maintenance | 0 | 100 |
//! | `woods1em-type2` | woods1em | E, M, F | energy, maintenance | 0.01 | 100 |
//! | `maze5em-type1` | maze5em | E, M, F | energy, maintenance | 0 | 200 |
//!
//! The spec gives no step limit for Maze5; it is the Maze5em maze without
//! the two extra goals, so it gets Maze5em's 200. Every value is a
//! parameter ([`Problem::with_step_limit`] and friends).

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::encoding::CellWidth;
use crate::map::{Map, Tile};

/// The high payoff of a correct goal.
pub const REWARD_HIGH: f64 = 1000.0;
/// The low payoff of a wrong goal (and of carry-flag without the key).
pub const REWARD_LOW: f64 = 1.0;
/// Energy cost per move of the dynamic-cost problems.
pub const DEFAULT_MOVE_COST: f64 = 0.01;
/// Default step limit of the Woods worlds.
pub const WOODS_STEP_LIMIT: u32 = 100;
/// Default step limit of Maze5em, and (our choice, the spec is silent) of
/// Maze5: it is the same 9x9 maze, so it gets the same limit.
pub const MAZE_STEP_LIMIT: u32 = 200;
/// Largest step limit accepted (keeps the optimum computation bounded).
pub const MAX_STEP_LIMIT: u32 = 100_000;

/// A goal cell the animat can end a trial in.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Goal {
    /// `F`.
    Food,
    /// `E`.
    Energy,
    /// `M`.
    Maintenance,
}

impl Goal {
    /// The goal of a tile, if it is a goal tile.
    pub fn of_tile(tile: Tile) -> Option<Goal> {
        match tile {
            Tile::Food => Some(Goal::Food),
            Tile::Energy => Some(Goal::Energy),
            Tile::Maintenance => Some(Goal::Maintenance),
            _ => None,
        }
    }
    /// The tile of this goal.
    pub fn tile(self) -> Tile {
        match self {
            Goal::Food => Tile::Food,
            Goal::Energy => Tile::Energy,
            Goal::Maintenance => Tile::Maintenance,
        }
    }
    /// Lower-case name: `food`, `energy`, `maintenance`.
    pub fn name(self) -> &'static str {
        match self {
            Goal::Food => "food",
            Goal::Energy => "energy",
            Goal::Maintenance => "maintenance",
        }
    }
}

impl fmt::Display for Goal {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// When the per-move energy cost is deducted relative to assessing the reward.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ChargeOrder {
    /// The spec's order: the reward of a move is assessed with the energy the
    /// animat had (and saw) before the move, then the cost is deducted.
    #[default]
    AfterReward,
    /// Deduct first, then assess: non-Markov near e = 0.5 (the bit seen
    /// before the move no longer decides the payoff).
    BeforeReward,
}

/// How the woods1e problems (energy, no maintenance need) draw a trial's starting energy.
///
/// Section 2.7.1 (thesis.txt line 504): "At the start of the trial, the animat's energy level
/// is set randomly in the range \[0,1\], so that alternate trials start with energy levels of
/// less than, or more than, 0.5." Section 2.9.2 (line 665), for type 3: "As before this
/// internal energy level is set randomly at the start of each trial, such that approximately
/// half the trials will start with e < 0.5." The second passage ("approximately half") reads
/// as independent uniform draws, the spec's reading and the default; the first can also be
/// read as strict alternation of the two halves, kept as [`EnergyDraw::Alternate`]. Either
/// way e is uniform over \[0, 1\] in the long run, so the optimum is the same. Woods1em and
/// Maze5em keep their own shuffled blocks of four (see [`crate::env`]) whatever this says.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnergyDraw {
    /// e uniform in \[0, 1), drawn independently each trial (the spec's reading).
    #[default]
    Uniform,
    /// The halves alternate: trials 0, 2, 4, ... (counted from the first reset) draw e
    /// uniformly in \[0, 0.5\], trials 1, 3, 5, ... in (0.5, 1\] (one draw per trial either way).
    Alternate,
}

/// Which problem of the spec.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ProblemKind {
    /// One goal F, reward 1000, on Woods1.
    Woods1,
    /// One goal F, reward 1000, on Maze5.
    Maze5,
    /// F pays 1000 only with the key; without it F is a rock.
    KeyDoor,
    /// F always ends the trial: 1000 with the key, 1 without.
    CarryFlag,
    /// Stepwise reward, no movement cost.
    Woods1eType1,
    /// Stepwise reward, 0.01 energy per move.
    Woods1eType2,
    /// Payoff proportional to the energy at the goal, 0.01 per move.
    Woods1eType3,
    /// Three goals, stepwise, no movement cost.
    Woods1emType1,
    /// Three goals, stepwise, 0.01 per move.
    Woods1emType2,
    /// The woods1em-type1 payoffs on Maze5em.
    Maze5emType1,
}

impl ProblemKind {
    /// Every problem, in the spec's order.
    pub const ALL: [ProblemKind; 10] = [
        ProblemKind::Woods1,
        ProblemKind::Maze5,
        ProblemKind::KeyDoor,
        ProblemKind::CarryFlag,
        ProblemKind::Woods1eType1,
        ProblemKind::Woods1eType2,
        ProblemKind::Woods1eType3,
        ProblemKind::Woods1emType1,
        ProblemKind::Woods1emType2,
        ProblemKind::Maze5emType1,
    ];

    /// The name used in experiment presets, e.g. `woods1e-type1`.
    pub fn name(self) -> &'static str {
        match self {
            ProblemKind::Woods1 => "woods1",
            ProblemKind::Maze5 => "maze5",
            ProblemKind::KeyDoor => "key-door",
            ProblemKind::CarryFlag => "carry-flag",
            ProblemKind::Woods1eType1 => "woods1e-type1",
            ProblemKind::Woods1eType2 => "woods1e-type2",
            ProblemKind::Woods1eType3 => "woods1e-type3",
            ProblemKind::Woods1emType1 => "woods1em-type1",
            ProblemKind::Woods1emType2 => "woods1em-type2",
            ProblemKind::Maze5emType1 => "maze5em-type1",
        }
    }

    /// The built-in map this problem runs on by default.
    pub fn default_map_name(self) -> &'static str {
        match self {
            ProblemKind::Woods1 => "woods1",
            ProblemKind::Maze5 => "maze5",
            ProblemKind::KeyDoor | ProblemKind::CarryFlag => "woods1-key",
            ProblemKind::Woods1eType1 | ProblemKind::Woods1eType2 | ProblemKind::Woods1eType3 => "woods1e",
            ProblemKind::Woods1emType1 | ProblemKind::Woods1emType2 => "woods1em",
            ProblemKind::Maze5emType1 => "maze5em",
        }
    }

    /// The goals of this problem, in the order `per_goal` figures list them.
    pub fn goals(self) -> &'static [Goal] {
        match self {
            ProblemKind::Woods1 | ProblemKind::Maze5 | ProblemKind::KeyDoor | ProblemKind::CarryFlag => &[Goal::Food],
            ProblemKind::Woods1eType1 | ProblemKind::Woods1eType2 | ProblemKind::Woods1eType3 => {
                &[Goal::Energy, Goal::Food]
            }
            ProblemKind::Woods1emType1 | ProblemKind::Woods1emType2 | ProblemKind::Maze5emType1 => {
                &[Goal::Energy, Goal::Maintenance, Goal::Food]
            }
        }
    }

    /// Whether the problem has the key bit (key-door, carry-flag).
    pub fn has_key(self) -> bool {
        matches!(self, ProblemKind::KeyDoor | ProblemKind::CarryFlag)
    }

    /// Whether the problem has an energy level e (and its bit).
    pub fn has_energy(self) -> bool {
        matches!(
            self,
            ProblemKind::Woods1eType1
                | ProblemKind::Woods1eType2
                | ProblemKind::Woods1eType3
                | ProblemKind::Woods1emType1
                | ProblemKind::Woods1emType2
                | ProblemKind::Maze5emType1
        )
    }

    /// Whether the problem has a maintenance need m (and its bit).
    pub fn has_need(self) -> bool {
        matches!(self, ProblemKind::Woods1emType1 | ProblemKind::Woods1emType2 | ProblemKind::Maze5emType1)
    }

    /// Number of internal-state bits after the 8 neighbours.
    pub fn extra_bits(self) -> usize {
        usize::from(self.has_key()) + usize::from(self.has_energy()) + usize::from(self.has_need())
    }

    /// The default energy cost per move: 0.01 for the dynamic-cost types, else 0.
    pub fn default_move_cost(self) -> f64 {
        match self {
            ProblemKind::Woods1eType2 | ProblemKind::Woods1eType3 | ProblemKind::Woods1emType2 => DEFAULT_MOVE_COST,
            _ => 0.0,
        }
    }

    /// The default step limit: 100 for Woods worlds, 200 for the mazes.
    pub fn default_step_limit(self) -> u32 {
        match self {
            ProblemKind::Maze5 | ProblemKind::Maze5emType1 => MAZE_STEP_LIMIT,
            _ => WOODS_STEP_LIMIT,
        }
    }

    /// The tiles a map for this problem may hold.
    pub fn allowed_tiles(self) -> &'static [Tile] {
        match self {
            ProblemKind::Woods1 | ProblemKind::Maze5 => &[Tile::Empty, Tile::Rock, Tile::Food],
            ProblemKind::KeyDoor | ProblemKind::CarryFlag => &[Tile::Empty, Tile::Rock, Tile::Food, Tile::Key],
            ProblemKind::Woods1eType1 | ProblemKind::Woods1eType2 | ProblemKind::Woods1eType3 => {
                &[Tile::Empty, Tile::Rock, Tile::Food, Tile::Energy]
            }
            ProblemKind::Woods1emType1 | ProblemKind::Woods1emType2 | ProblemKind::Maze5emType1 => {
                &[Tile::Empty, Tile::Rock, Tile::Food, Tile::Energy, Tile::Maintenance]
            }
        }
    }
}

impl fmt::Display for ProblemKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// An unknown problem name; the message lists the valid ones.
#[derive(Clone, Debug, PartialEq, Eq, Error)]
#[error("unknown problem {name:?}; valid problems: {}", valid_names())]
pub struct UnknownProblem {
    /// The name given.
    pub name: String,
}

fn valid_names() -> String {
    ProblemKind::ALL.iter().map(|k| k.name()).collect::<Vec<_>>().join(", ")
}

impl FromStr for ProblemKind {
    type Err = UnknownProblem;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        ProblemKind::ALL.into_iter().find(|k| k.name() == s).ok_or_else(|| UnknownProblem { name: s.to_string() })
    }
}

/// A problem that cannot be set up as asked.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum ProblemError {
    /// The map holds a tile the problem has no rule for.
    #[error("map {map:?} holds {tile:?} ('{}'), which problem {problem} does not use", tile.to_char())]
    UnexpectedTile {
        /// The problem.
        problem: ProblemKind,
        /// The map's name.
        map: String,
        /// The tile.
        tile: Tile,
    },
    /// The map lacks a tile the problem needs (a goal, or the key).
    #[error("map {map:?} has no {tile:?} ('{}'), which problem {problem} needs", tile.to_char())]
    MissingTile {
        /// The problem.
        problem: ProblemKind,
        /// The map's name.
        map: String,
        /// The tile.
        tile: Tile,
    },
    /// The map has no empty cell to start a trial on.
    #[error("map {0:?} has no empty cell to start on")]
    NoStartCell(String),
    /// 2-bit cells cannot encode this map (it holds M, or both E and K).
    #[error("2-bit cells cannot encode map {0:?} (M present, or E and K both present); use 3 bits")]
    CellWidthTooNarrow(String),
    /// Step limit out of range.
    #[error("step limit {0} out of range 1..={MAX_STEP_LIMIT}")]
    BadStepLimit(u32),
    /// Move cost out of range.
    #[error("move cost {0} out of range 0..=1")]
    BadMoveCost(f64),
}

/// The parameters of a [`Problem`] as plain data, for reports (`params` in
/// a run's summary).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ProblemParams {
    /// Problem name, e.g. `woods1e-type2`.
    pub problem: ProblemKind,
    /// Map name.
    pub map: String,
    /// Map topology.
    pub topology: crate::map::Topology,
    /// Bits per neighbour cell (2 or 3).
    pub cell_bits: usize,
    /// Perception length in bits.
    pub perception_bits: usize,
    /// Step limit.
    pub step_limit: u32,
    /// Energy cost per move (0 without energy).
    pub move_cost: f64,
    /// When the cost is charged.
    pub charge_order: ChargeOrder,
    /// How woods1e draws the starting energy (absent in files written before it existed).
    #[serde(default)]
    pub energy_draw: EnergyDraw,
}

/// A problem with its parameters and map, validated.
///
/// Defaults: 3-bit cells (the XCS presets; use
/// [`Problem::with_narrowest_cell_width`] for the ZCS convention), step limit
/// [`ProblemKind::default_step_limit`], move cost
/// [`ProblemKind::default_move_cost`], [`ChargeOrder::AfterReward`].
#[derive(Clone, Debug, PartialEq)]
pub struct Problem {
    kind: ProblemKind,
    map: Map,
    cell_width: CellWidth,
    step_limit: u32,
    move_cost: f64,
    charge: ChargeOrder,
    energy_draw: EnergyDraw,
}

impl Problem {
    /// The problem on its built-in map, with default parameters.
    pub fn new(kind: ProblemKind) -> Problem {
        // Invariant: the built-in maps parse and fit their problems (tested).
        let map = Map::builtin(kind.default_map_name()).expect("built-in map parses");
        Problem::with_map(kind, map).expect("built-in map fits its problem")
    }

    /// The problem on a given map (e.g. loaded from a file), with default
    /// parameters; checks that the map fits the problem.
    pub fn with_map(kind: ProblemKind, map: Map) -> Result<Problem, ProblemError> {
        let allowed = kind.allowed_tiles();
        if let Some(tile) = map.kinds().into_iter().find(|t| !allowed.contains(t)) {
            return Err(ProblemError::UnexpectedTile { problem: kind, map: map.name().into(), tile });
        }
        let mut needed: Vec<Tile> = kind.goals().iter().map(|g| g.tile()).collect();
        if kind.has_key() {
            needed.push(Tile::Key);
        }
        if let Some(tile) = needed.into_iter().find(|t| !map.contains(*t)) {
            return Err(ProblemError::MissingTile { problem: kind, map: map.name().into(), tile });
        }
        if !map.contains(Tile::Empty) {
            return Err(ProblemError::NoStartCell(map.name().into()));
        }
        Ok(Problem {
            kind,
            map,
            cell_width: CellWidth::Three,
            step_limit: kind.default_step_limit(),
            move_cost: kind.default_move_cost(),
            charge: ChargeOrder::AfterReward,
            energy_draw: EnergyDraw::Uniform,
        })
    }

    /// Sets the cell width; 2 bits only where the map allows it.
    pub fn with_cell_width(mut self, width: CellWidth) -> Result<Problem, ProblemError> {
        if !width.can_encode(&self.map) {
            return Err(ProblemError::CellWidthTooNarrow(self.map.name().into()));
        }
        self.cell_width = width;
        Ok(self)
    }

    /// Sets the narrowest cell width the map allows (2 bits where a map has at
    /// most four kinds of cell, else 3): the ZCS presets' convention.
    pub fn with_narrowest_cell_width(mut self) -> Problem {
        self.cell_width = CellWidth::narrowest_for(&self.map);
        self
    }

    /// Sets the step limit (1..=[`MAX_STEP_LIMIT`]).
    pub fn with_step_limit(mut self, limit: u32) -> Result<Problem, ProblemError> {
        if limit == 0 || limit > MAX_STEP_LIMIT {
            return Err(ProblemError::BadStepLimit(limit));
        }
        self.step_limit = limit;
        Ok(self)
    }

    /// Sets the energy cost per move (0..=1). Ignored by problems without energy.
    pub fn with_move_cost(mut self, cost: f64) -> Result<Problem, ProblemError> {
        if !(0.0..=1.0).contains(&cost) {
            return Err(ProblemError::BadMoveCost(cost));
        }
        self.move_cost = cost;
        Ok(self)
    }

    /// Sets when the move cost is charged relative to the reward.
    pub fn with_charge_order(mut self, charge: ChargeOrder) -> Problem {
        self.charge = charge;
        self
    }

    /// Sets how woods1e draws the starting energy ([`EnergyDraw`]).
    pub fn with_energy_draw(mut self, draw: EnergyDraw) -> Problem {
        self.energy_draw = draw;
        self
    }

    /// How woods1e draws the starting energy.
    pub fn energy_draw(&self) -> EnergyDraw {
        self.energy_draw
    }

    /// Which problem.
    pub fn kind(&self) -> ProblemKind {
        self.kind
    }
    /// The map.
    pub fn map(&self) -> &Map {
        &self.map
    }
    /// Bits per neighbour cell.
    pub fn cell_width(&self) -> CellWidth {
        self.cell_width
    }
    /// Steps after which a trial is cut off.
    pub fn step_limit(&self) -> u32 {
        self.step_limit
    }
    /// Energy cost per move (0 without energy).
    pub fn move_cost(&self) -> f64 {
        if self.kind.has_energy() {
            self.move_cost
        } else {
            0.0
        }
    }
    /// When the move cost is charged.
    pub fn charge_order(&self) -> ChargeOrder {
        self.charge
    }
    /// The parameters as plain data.
    pub fn params(&self) -> ProblemParams {
        ProblemParams {
            problem: self.kind,
            map: self.map.name().to_string(),
            topology: self.map.topology(),
            cell_bits: self.cell_width.bits(),
            perception_bits: self.perception_len(),
            step_limit: self.step_limit,
            move_cost: self.move_cost(),
            charge_order: self.charge,
            energy_draw: self.energy_draw,
        }
    }

    /// Length of the perception: 8 cells x width + internal-state bits.
    pub fn perception_len(&self) -> usize {
        8 * self.cell_width.bits() + self.kind.extra_bits()
    }

    /// Whether entering `goal` with key bit `key` ends the trial (key-door:
    /// F without the key is a rock instead).
    pub fn enters(&self, goal: Goal, key: bool) -> bool {
        !(self.kind == ProblemKind::KeyDoor && goal == Goal::Food && !key)
    }

    /// The payoff of entering `goal` with key bit `key`, energy `e` (as
    /// assessed, see [`ChargeOrder`]) and need `m`. The one place the reward
    /// rules of the spec live; the environment and the optimum both use it.
    pub fn payoff(&self, goal: Goal, key: bool, e: f64, m: f64) -> f64 {
        let hi_lo = |c: bool| if c { REWARD_HIGH } else { REWARD_LOW };
        match self.kind {
            ProblemKind::Woods1 | ProblemKind::Maze5 | ProblemKind::KeyDoor => REWARD_HIGH,
            ProblemKind::CarryFlag => hi_lo(key),
            ProblemKind::Woods1eType1 | ProblemKind::Woods1eType2 => match goal {
                Goal::Energy => hi_lo(e <= 0.5),
                _ => hi_lo(e > 0.5),
            },
            ProblemKind::Woods1eType3 => match goal {
                Goal::Energy => REWARD_HIGH * (1.0 - e),
                _ => REWARD_HIGH * e,
            },
            ProblemKind::Woods1emType1 | ProblemKind::Woods1emType2 | ProblemKind::Maze5emType1 => {
                let high_need = m >= 0.5;
                match goal {
                    Goal::Maintenance => hi_lo(high_need),
                    Goal::Food => hi_lo(!high_need && e > 0.5),
                    Goal::Energy => hi_lo(!high_need && e <= 0.5),
                }
            }
        }
    }

    /// The payoff the optimum's policy maximises: [`Problem::payoff`], except
    /// for woods1e-type3, where it is the type2 rule (enter the goal that is
    /// correct for the energy at arrival), so the optimum is "the correct
    /// goal by the shortest way" and not the deceptive burn-energy-first policy.
    pub fn target_payoff(&self, goal: Goal, key: bool, e: f64, m: f64) -> f64 {
        if self.kind == ProblemKind::Woods1eType3 {
            match goal {
                Goal::Energy => {
                    if e <= 0.5 {
                        REWARD_HIGH
                    } else {
                        REWARD_LOW
                    }
                }
                _ => {
                    if e > 0.5 {
                        REWARD_HIGH
                    } else {
                        REWARD_LOW
                    }
                }
            }
        } else {
            self.payoff(goal, key, e, m)
        }
    }

    /// The energy assessed on entering a goal at step `k` (1-based) of a trial
    /// that started with energy `e0`: `max(0, e0 - c(k-1))` charging after the
    /// reward, `max(0, e0 - ck)` charging before.
    pub fn energy_at_step(&self, e0: f64, k: u32) -> f64 {
        let charges = match self.charge {
            ChargeOrder::AfterReward => k.saturating_sub(1),
            ChargeOrder::BeforeReward => k,
        };
        (e0 - self.move_cost() * f64::from(charges)).max(0.0)
    }
}
