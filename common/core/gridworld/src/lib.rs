//! Multi-objective grid worlds (Woods1 variants, Maze5, Maze5em) and their optima.
//!
//! An animat moves between the cells of a small map, senses its 8
//! neighbours plus a few internal-state bits (key, energy, maintenance), and
//! is paid on entering a goal. This crate holds the maps (as text data), the
//! problems of the spec with their reward rules and energy bookkeeping, a
//! fast step API for learners to drive, and the breadth-first-search optimum
//! that reports compare measured figures against.
//!
//! # Layout
//!
//! - [`map`]: the text map format, its parser with line/column errors, the
//!   built-in maps (`maps/*.txt`, embedded) and loading from a path.
//! - [`encoding`]: 2- and 3-bit cell codes, the packed [`Perception`].
//! - [`problem`]: [`ProblemKind`] (the ten problems), [`Problem`] (kind + map
//!   + parameters), the reward rules.
//! - [`mod@env`]: [`Environment`]: `reset` / `step`, [`StepOutcome`], [`GridTrial`].
//! - [`mod@optimum`]: [`optimum()`](optimum::optimum): optimal steps per goal and
//!   for the trial mix, optimal mean reward, the performance score.
//!
//! # Actions
//!
//! 0..7 clockwise from North: N, NE, E, SE, S, SW, W, NW ([`DIRECTIONS`]).
//! A move into a rock (or off a bounded edge) leaves the animat in place;
//! the step still counts.
//!
//! # Example
//!
//! ```
//! use gridworld::{optimum, Environment, Problem, ProblemKind};
//! use rand::{Rng, SeedableRng};
//!
//! let problem = Problem::new(ProblemKind::Woods1);
//! // 16 start cells: 5 one step from F, 11 two steps: 27/16.
//! assert_eq!(optimum(&problem).steps_mean, 27.0 / 16.0);
//!
//! let mut env = Environment::new(problem);
//! let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(7);
//! let first = env.reset(&mut rng);
//! assert_eq!(first.len(), 24); // 8 neighbours x 3 bits, no extra bits
//! loop {
//!     let out = env.step(rng.random_range(0..8)).unwrap();
//!     if out.done {
//!         let rec = env.record();
//!         assert!(rec.cut_off || rec.reward == 1000.0);
//!         break;
//!     }
//! }
//! ```

#![deny(missing_docs)]

pub mod encoding;
pub mod env;
pub mod map;
pub mod optimum;
pub mod problem;
mod world;

pub use encoding::{CellWidth, Perception};
pub use env::{EnvError, Environment, GridTrial, StepOutcome, TrialSetup, ACTIONS};
pub use map::{Map, MapError, ParseError, ParseErrorKind, Pos, Tile, Topology};
pub use optimum::{optimum, performance, GoalOptimum, Optimum, RewardBound, StartOptimum};
pub use problem::{ChargeOrder, EnergyDraw, Goal, Problem, ProblemError, ProblemKind, ProblemParams, UnknownProblem};

/// (row, column) offsets of the 8 actions, clockwise from North.
pub const DIRECTIONS: [(isize, isize); 8] = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)];

/// Names of the 8 actions, in action order.
pub const DIRECTION_NAMES: [&str; 8] = ["N", "NE", "E", "SE", "S", "SW", "W", "NW"];
