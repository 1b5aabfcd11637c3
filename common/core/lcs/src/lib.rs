//! Learning classifier systems: ZCS, XCS, TCS and X-TCS, pure logic.
//!
//! Four systems behind two driver traits:
//!
//! - [`Zcs`] and [`Xcs`] implement [`StepLearner`]: a discrete multistep
//!   problem calls `decide(&input, mode)` → action, then `reward(r, done)`.
//! - [`Tcs`] and [`Xtcs`] implement [`TemporalLearner`]: a continuous-time
//!   controller calls `start_action(&sample, t, mode)`, offers every later
//!   sample with `offer(&sample, t)` (the drop decision: the action goes on
//!   or ends, and why), and reports `event(Reward | Timeout | Bumper, t)`.
//!
//! Every system is generic over a [`Condition`]: [`Ternary`] strings over
//! packed bit masks matched against a [`BitInput`], or unordered-bound
//! [`Interval`]s matched against `[f64]` samples in [0, 1]. All randomness
//! comes from one seeded [`Rng`] inside the learner, so a seed and the inputs
//! fix the run; `save`/`load` resume it bit-identically. The crate does no
//! I/O beyond `std::io::{Read, Write}` for states.
//!
//! ```
//! use lcs::{BitInput, Learner, Mode, StepLearner, Xcs, XcsConfig};
//!
//! // A one-step problem: reward 1000 when the action equals input bit 0.
//! let mut xcs: Xcs = Xcs::new(XcsConfig { n: 200, ..Default::default() }, 2, 3, 7)?;
//! for trial in 0..3000u64 {
//!     let x = BitInput::from_u64(trial.wrapping_mul(0x9e37_79b9) >> 7, 3);
//!     xcs.start_trial();
//!     let a = xcs.decide(&x, Mode::Explore)?;
//!     let r = if a == x.get(0) as usize { 1000.0 } else { 0.0 };
//!     xcs.reward(r, true)?;
//! }
//! let x = BitInput::parse("101")?;
//! assert_eq!(xcs.decide(&x, Mode::Exploit)?, 1);
//! xcs.reward(1000.0, true)?;
//! assert!(xcs.stats().micro_size <= 200);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
//!
//! See `docs/lcs.md` in the repository for how each system maps to the code
//! and the choices made where the specification is silent.
//!
//! # Layout
//!
//! - [`condition`]: the [`Condition`] trait, [`Ternary`] over [`BitInput`], [`Interval`] over `[f64]`.
//! - [`config`]: one config struct per system, TOML loading, `key=value` overrides, validation.
//! - [`settings`]: the one `KEY=VALUE` engine: assignments, "named set first", one parser per
//!   value type, settings tables ([`settings::Key`]) and [`settings::KeyError`].
//! - [`api`]: modes, events, records, statistics, errors and the driver traits.
//! - [`persist`]: exact save/load with a versioned, checksummed format.
//! - `system`, `discrete`, `temporal` (private): what every system shares, written once: the
//!   `Core` and `System` traits with [`Learner`] and [`Persist`] over them, the one
//!   [`StepLearner`] driver and the one [`TemporalLearner`] driver; `docs/lcs.md` lists what a
//!   new system's file supplies to them.
//! - `xcs_core` / `zcs_core` (private): the accuracy- and strength-based machinery; `xcs`,
//!   `xtcs`, `zcs`, `tcs`: what each system does in the drivers' places.
//! - `book`, `timeline`, `checks`, `select`, `sets` (private): the trial book, the temporal
//!   timeline, argument and input checks, roulette/argmax/explore policies, index sets kept
//!   valid across removals.
#![deny(missing_docs)]

pub mod api;
mod book;
mod checks;
pub mod condition;
pub mod config;
mod deletion;
mod discrete;
#[cfg(test)]
mod mechanism_tests;
mod memo;
pub mod persist;
mod select;
mod sets;
pub mod settings;
mod system;
mod tcs;
mod temporal;
mod timeline;
mod xcs;
mod xcs_core;
mod xtcs;
mod zcs;
mod zcs_core;

pub use api::{
    Decision, EndReason, Event, LcsError, Learner, Mode, PopStats, StepLearner, StepOutcome, StepRecord,
    TemporalLearner, TrialRecord,
};
pub use condition::{BitInput, Condition, CrossoverKind, Interval, OperatorParams, Rng, Ternary};
pub use config::{
    ConfigError, CutOff, DropChoice, DropDecision, Explore, GaSet, Greedy, Mutation, OffspringInit, Selection,
    SystemConfig, TcsConfig, XcsConfig, XtcsConfig, ZcsConfig,
};
pub use persist::{Persist, StateError};
pub use tcs::Tcs;
pub use xcs::Xcs;
pub use xcs_core::XClassifier;
pub use xtcs::Xtcs;
pub use zcs::Zcs;
pub use zcs_core::ZClassifier;
