//! The environment: trials, steps, perception, energy and need bookkeeping,
//! and the per-trial record.
//!
//! # Choices where the spec is silent
//!
//! - Every step costs the move cost, a move into a rock too (the step counts,
//!   the animat spent the effort). The optimal policy never bumps, so the
//!   optimum is unaffected.
//! - Energy is kept as `max(0, e0 - c * n)` after `n` charges rather than by
//!   repeated subtraction, so thresholds are met exactly where
//!   [`Problem::energy_at_step`] says (no drift from summing 0.01s).
//! - Woods1em / Maze5em draw (high/low m) x (high/low e) in shuffled blocks
//!   of four: every block of four consecutive trials (counted from the first
//!   [`Environment::reset`]) holds each combination once, in an order drawn
//!   from the RNG. A fixed cycle would alias with the XCS explore/exploit
//!   alternation (exploit trials would only ever see two of the four
//!   combinations). Within a half the value is uniform: low e in [0, 0.5],
//!   high e in (0.5, 1], low m in [0, 0.5), high m in [0.5, 1) (e's bit is
//!   `e > 0.5`, m's bit is `m >= 0.5`).
//! - Woods1e draws e uniformly in [0, 1) by default; with [`EnergyDraw::Alternate`] the
//!   trials alternate between e in [0, 0.5] (even trials) and (0.5, 1] (odd trials).
//! - RNG use per reset: the start cell first, then (woods1em) the block
//!   shuffle when a block begins, then e, then m. Steps use no randomness.

use rand::seq::SliceRandom;
use rand::Rng;
use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::encoding::Perception;
use crate::map::Pos;
use crate::problem::{ChargeOrder, EnergyDraw, Goal, Problem};
use crate::world::World;

/// Number of actions: 0..7 = N, NE, E, SE, S, SW, W, NW.
pub const ACTIONS: usize = 8;

/// What one step did.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepOutcome {
    /// The perception after the step.
    pub perception: Perception,
    /// The reward of the step (0 except on entering a goal).
    pub reward: f64,
    /// Whether the trial is over (goal entered or cut off).
    pub done: bool,
    /// The goal entered, if any.
    pub goal: Option<Goal>,
    /// Whether the trial ended by the step limit.
    pub cut_off: bool,
    /// Whether the animat changed cell (false when blocked).
    pub moved: bool,
    /// Steps taken so far in this trial.
    pub steps: u32,
}

/// The record of one trial (the current one while it runs).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct GridTrial {
    /// 0-based index of the trial since the environment was made.
    pub trial: u64,
    /// Start cell.
    pub start: Pos,
    /// The goal reached, if any (carry-flag without key counts: F reached, paid 1).
    pub goal: Option<Goal>,
    /// Steps taken.
    pub steps: u32,
    /// Total reward of the trial.
    pub reward: f64,
    /// Energy at the start (problems with energy).
    pub energy_start: Option<f64>,
    /// Energy with which the goal's payoff was assessed (problems with energy, goal reached).
    pub energy_at_goal: Option<f64>,
    /// Energy after the last step (problems with energy).
    pub energy_end: Option<f64>,
    /// Maintenance need m (woods1em, maze5em).
    pub need: Option<f64>,
    /// Key bit at the end (key-door, carry-flag).
    pub key: Option<bool>,
    /// Whether the step limit ended the trial.
    pub cut_off: bool,
    /// Whether the trial is over.
    pub done: bool,
}

/// A trial's initial conditions, for [`Environment::reset_with`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TrialSetup {
    /// Start cell (must be empty).
    pub start: Pos,
    /// Initial energy in [0, 1] (ignored without energy).
    pub energy: f64,
    /// Maintenance need in [0, 1] (ignored without need).
    pub need: f64,
}

/// Misuse of the environment.
#[derive(Clone, Debug, PartialEq, Error)]
pub enum EnvError {
    /// An action outside 0..7.
    #[error("action {0} out of range 0..=7")]
    BadAction(usize),
    /// `step` before the first `reset`.
    #[error("step before reset")]
    NotStarted,
    /// `step` after the trial ended.
    #[error("trial is over; call reset")]
    TrialOver,
    /// A setup whose start is not an empty cell.
    #[error("start {0} is not an empty cell")]
    BadStart(Pos),
    /// A setup value outside [0, 1].
    #[error("{name} = {value} out of range 0..=1")]
    BadLevel {
        /// `energy` or `need`.
        name: &'static str,
        /// The value given.
        value: f64,
    },
}

/// A grid world running one problem.
#[derive(Clone, Debug)]
pub struct Environment {
    problem: Problem,
    world: World,
    cost: f64,
    len: usize,
    cell: u32,
    key: bool,
    e0: f64,
    e: f64,
    m: f64,
    charges: u32,
    steps: u32,
    started: bool,
    trials: u64,
    block: [u8; 4],
    block_next: usize,
    record: GridTrial,
}

impl Environment {
    /// An environment for `problem`; call [`Environment::reset`] to start a trial.
    pub fn new(problem: Problem) -> Environment {
        let world = World::new(&problem);
        let start = world.pos(world.starts[0]);
        Environment {
            cost: problem.move_cost(),
            len: problem.perception_len(),
            world,
            problem,
            cell: 0,
            key: false,
            e0: 0.0,
            e: 0.0,
            m: 0.0,
            charges: 0,
            steps: 0,
            started: false,
            trials: 0,
            block: [0, 1, 2, 3],
            block_next: 4,
            record: GridTrial {
                trial: 0,
                start,
                goal: None,
                steps: 0,
                reward: 0.0,
                energy_start: None,
                energy_at_goal: None,
                energy_end: None,
                need: None,
                key: None,
                cut_off: false,
                done: false,
            },
        }
    }

    /// The problem.
    pub fn problem(&self) -> &Problem {
        &self.problem
    }

    /// The cells a trial may start on (the empty cells, row-major).
    pub fn start_cells(&self) -> Vec<Pos> {
        self.world.starts.iter().map(|&c| self.world.pos(c)).collect()
    }

    /// Starts a trial: an empty cell uniformly at random, and the problem's
    /// energy / need draws (see the module docs).
    pub fn reset<R: Rng + ?Sized>(&mut self, rng: &mut R) -> Perception {
        let cell = self.world.starts[rng.random_range(0..self.world.starts.len())];
        let kind = self.problem.kind();
        let (mut e, mut m) = (0.0, 0.0);
        if kind.has_need() {
            if self.block_next >= self.block.len() {
                self.block.shuffle(rng);
                self.block_next = 0;
            }
            let combo = self.block[self.block_next];
            self.block_next += 1;
            let (high_e, high_m) = (combo & 1 == 1, combo & 2 == 2);
            let ue: f64 = rng.random();
            let um: f64 = rng.random();
            e = if high_e { 1.0 - 0.5 * ue } else { 0.5 * ue };
            m = if high_m { 0.5 + 0.5 * um } else { 0.5 * um };
        } else if kind.has_energy() {
            let u: f64 = rng.random();
            e = match self.problem.energy_draw() {
                EnergyDraw::Uniform => u,
                EnergyDraw::Alternate if self.trials.is_multiple_of(2) => 0.5 * u,
                EnergyDraw::Alternate => 1.0 - 0.5 * u,
            };
        }
        self.begin(cell, e, m)
    }

    /// Starts a trial from given conditions (tests, replays, fixed evaluations).
    pub fn reset_with(&mut self, setup: TrialSetup) -> Result<Perception, EnvError> {
        let cell = self
            .world
            .index(setup.start)
            .filter(|c| self.world.starts.binary_search(c).is_ok())
            .ok_or(EnvError::BadStart(setup.start))?;
        for (name, value) in [("energy", setup.energy), ("need", setup.need)] {
            if !(0.0..=1.0).contains(&value) {
                return Err(EnvError::BadLevel { name, value });
            }
        }
        Ok(self.begin(cell, setup.energy, setup.need))
    }

    fn begin(&mut self, cell: u32, e: f64, m: f64) -> Perception {
        let kind = self.problem.kind();
        self.cell = cell;
        self.key = false;
        self.e0 = e;
        self.e = e;
        self.m = m;
        self.charges = 0;
        self.steps = 0;
        self.started = true;
        self.record = GridTrial {
            trial: self.trials,
            start: self.world.pos(cell),
            goal: None,
            steps: 0,
            reward: 0.0,
            energy_start: kind.has_energy().then_some(e),
            energy_at_goal: None,
            energy_end: kind.has_energy().then_some(e),
            need: kind.has_need().then_some(m),
            key: kind.has_key().then_some(false),
            cut_off: false,
            done: false,
        };
        self.trials += 1;
        self.perception()
    }

    fn charge(&mut self) {
        self.charges += 1;
        self.e = (self.e0 - self.cost * f64::from(self.charges)).max(0.0);
    }

    /// Performs action `action` (0..7 clockwise from North).
    pub fn step(&mut self, action: usize) -> Result<StepOutcome, EnvError> {
        if action >= ACTIONS {
            return Err(EnvError::BadAction(action));
        }
        if !self.started {
            return Err(EnvError::NotStarted);
        }
        if self.record.done {
            return Err(EnvError::TrialOver);
        }
        let t = self.world.transition(self.cell, self.key, action);
        self.cell = t.cell;
        self.key = t.key;
        self.steps += 1;
        let before = self.problem.charge_order() == ChargeOrder::BeforeReward;
        if before {
            self.charge();
        }
        let mut reward = 0.0;
        if let Some(goal) = t.goal {
            reward = self.problem.payoff(goal, self.key, self.e, self.m);
            self.record.goal = Some(goal);
            self.record.energy_at_goal = self.problem.kind().has_energy().then_some(self.e);
        }
        if !before {
            self.charge();
        }
        let cut_off = t.goal.is_none() && self.steps >= self.problem.step_limit();
        let done = t.goal.is_some() || cut_off;
        let r = &mut self.record;
        r.steps = self.steps;
        r.reward += reward;
        r.cut_off = cut_off;
        r.done = done;
        if r.energy_end.is_some() {
            r.energy_end = Some(self.e);
        }
        if r.key.is_some() {
            r.key = Some(self.key);
        }
        Ok(StepOutcome {
            perception: self.perception(),
            reward,
            done,
            goal: t.goal,
            cut_off,
            moved: t.moved,
            steps: self.steps,
        })
    }

    /// The current perception: 8 neighbours then the internal-state bits
    /// (key; energy; energy then maintenance).
    #[inline]
    pub fn perception(&self) -> Perception {
        let kind = self.problem.kind();
        let mut bits = self.world.sense[self.cell as usize];
        if kind.has_key() {
            bits = (bits << 1) | u64::from(self.key);
        }
        if kind.has_energy() {
            bits = (bits << 1) | u64::from(self.e > 0.5);
        }
        if kind.has_need() {
            bits = (bits << 1) | u64::from(self.m >= 0.5);
        }
        Perception::new(bits, self.len)
    }

    /// The record of the current (or last) trial.
    pub fn record(&self) -> GridTrial {
        self.record
    }

    /// The animat's cell.
    pub fn position(&self) -> Pos {
        self.world.pos(self.cell)
    }
    /// Current energy (0 without energy).
    pub fn energy(&self) -> f64 {
        self.e
    }
    /// Maintenance need of this trial (0 without need).
    pub fn need(&self) -> f64 {
        self.m
    }
    /// Key bit.
    pub fn key(&self) -> bool {
        self.key
    }
    /// Steps taken in this trial.
    pub fn steps(&self) -> u32 {
        self.steps
    }
    /// Whether the current trial is over (true before the first reset too).
    pub fn is_done(&self) -> bool {
        !self.started || self.record.done
    }
    /// Trials started so far.
    pub fn trials(&self) -> u64 {
        self.trials
    }
}
