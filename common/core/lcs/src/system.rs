//! What every system shares, written once: the crate-private [`Core`] trait (what the
//! strength and accuracy cores both offer a driver) and [`System`] trait (what a driver holds:
//! a config, a core and a trial book), and over them the public [`Learner`] and [`Persist`]
//! of all four systems.
//!
//! A driver implements [`System`] with [`system!`], a core implements [`Core`] with
//! [`core_parts!`] and its own statistics, dump and consistency check. The traits
//! and the types in their signatures are nominally `pub` (the compiler wants that of what a
//! public trait's blanket impl is written over) but live in private modules: no other crate
//! can name or implement them.

use std::io::{Read, Write};

use serde::de::DeserializeOwned;
use serde::Serialize;

use crate::api::{Learner, Mode, PopStats, StepRecord, TrialRecord};
use crate::book::TrialBook;
use crate::condition::Condition;
use crate::config::ConfigError;
use crate::persist::{self, Persist, StateError};
use crate::sets::Sets;

/// The input type of a core's conditions.
pub type Input<K> = <<K as Core>::Cond as Condition>::Input;

/// What a driver uses of its core (the strength core of ZCS and TCS, the accuracy core of XCS
/// and X-TCS).
pub trait Core {
    /// The condition kind.
    type Cond: Condition;
    /// The classifier type.
    type Classifier;
    /// The population.
    fn population(&self) -> &[Self::Classifier];
    /// The record of the running or last step.
    fn rec(&self) -> &StepRecord;
    /// The record of the running step, to fill in.
    fn rec_mut(&mut self) -> &mut StepRecord;
    /// The index sets.
    fn sets(&self) -> &Sets;
    /// The index sets, to change.
    fn sets_mut(&mut self) -> &mut Sets;
    /// The learning-time counter.
    fn time(&self) -> u64;
    /// The learning-time counter, to advance.
    fn time_mut(&mut self) -> &mut u64;
    /// Input positions.
    fn input_len(&self) -> usize;
    /// Population statistics.
    fn stats(&self) -> PopStats;
    /// Mean specificity of the classifiers matching `x`, counting numerosity.
    fn match_specificity(&self, x: &Input<Self>) -> Option<f64>;
    /// Mean specificity of the macroclassifiers matching `x`, each counted once.
    fn match_specificity_macro(&self, x: &Input<Self>) -> Option<f64>;
    /// Mean specificity of the classifiers at indices `set`, counting numerosity.
    fn set_specificity(&self, set: &[u32]) -> Option<f64>;
    /// One classifier a line.
    fn dump(&self) -> String;
    /// Consistency of a loaded state.
    fn is_valid(&self) -> bool;
    /// Splits \[A\] by `x`: the members still matching into the continue set (S1), the
    /// others into the drop set (S2).
    fn split(&mut self, x: &Input<Self>);

    /// Opens the record of a decision in `mode` (at `start_time`, temporal systems) and
    /// advances learning time if the mode learns. Exploit decisions, even those that learn,
    /// do not advance it, as the XCS code's exploit steps do not count time.
    fn open_step(&mut self, mode: Mode, start_time: f64) {
        *self.rec_mut() = StepRecord { mode, start_time, ..Default::default() };
        if mode.learns() {
            *self.time_mut() += 1;
        }
    }

    /// Records the chosen action `a`, the numerosity of \[M\] and the chosen action's value.
    fn record_choice(&mut self, a: usize, match_micro: u64, value: f64) {
        let (time, match_size, action_set_size) = (self.time(), self.sets().m.len(), self.sets().a.len());
        let rec = self.rec_mut();
        rec.time = time;
        rec.match_size = match_size;
        rec.match_micro = match_micro;
        rec.action = a;
        rec.action_set_size = action_set_size;
        rec.value = value;
    }
}

/// The accessors of [`Core`] over a core's fields `pop` (classifiers with a `cond`), `rec`,
/// `sets`, `time` and `input_len`, and the continue/drop split over them.
macro_rules! core_parts {
    () => {
        fn population(&self) -> &[Self::Classifier] {
            &self.pop
        }
        fn split(&mut self, x: &crate::system::Input<Self>) {
            let pop = &self.pop;
            self.sets.split_action_set(|i| pop[i as usize].cond.matches(x));
        }
        fn rec(&self) -> &crate::api::StepRecord {
            &self.rec
        }
        fn rec_mut(&mut self) -> &mut crate::api::StepRecord {
            &mut self.rec
        }
        fn sets(&self) -> &crate::sets::Sets {
            &self.sets
        }
        fn sets_mut(&mut self) -> &mut crate::sets::Sets {
            &mut self.sets
        }
        fn time(&self) -> u64 {
            self.time
        }
        fn time_mut(&mut self) -> &mut u64 {
            &mut self.time
        }
        fn input_len(&self) -> usize {
            self.input_len
        }
    };
}
pub(crate) use core_parts;

/// A system's driver: its config, its core and its trial book. The whole struct is its saved
/// state.
pub trait System: Serialize + DeserializeOwned {
    /// The core the driver runs.
    type Core: Core;
    /// The system's configuration.
    type Config;
    /// The system's name in saved-state kinds (`xcs`, `zcs`, `tcs`, `xtcs`).
    const NAME: &'static str;
    /// The configuration.
    fn config(&self) -> &Self::Config;
    /// The core.
    fn core(&self) -> &Self::Core;
    /// The core, to drive.
    fn core_mut(&mut self) -> &mut Self::Core;
    /// The trial book.
    fn book(&self) -> &TrialBook;
    /// The trial book, to write.
    fn book_mut(&mut self) -> &mut TrialBook;
    /// Validates the config (a loaded state's comes from outside).
    fn check_config(&self) -> Result<(), ConfigError>;

    /// Adds the running step's record to the running trial.
    fn add_step(&mut self) {
        let rec = *self.core().rec();
        self.book_mut().add_step(&rec);
    }
}

/// `impl System` for a driver struct `$ty<C>` with fields `cfg: $cfg`, `core: $core<C>` and
/// `book`, named `$name` in saved-state kinds.
macro_rules! system {
    ($ty:ident, $core:ident, $cfg:ty, $name:literal) => {
        impl<C: Condition> crate::system::System for $ty<C> {
            type Core = $core<C>;
            type Config = $cfg;
            const NAME: &'static str = $name;
            fn config(&self) -> &$cfg {
                &self.cfg
            }
            fn core(&self) -> &$core<C> {
                &self.core
            }
            fn core_mut(&mut self) -> &mut $core<C> {
                &mut self.core
            }
            fn book(&self) -> &crate::book::TrialBook {
                &self.book
            }
            fn book_mut(&mut self) -> &mut crate::book::TrialBook {
                &mut self.book
            }
            fn check_config(&self) -> Result<(), crate::config::ConfigError> {
                self.cfg.validate()
            }
        }
    };
}
pub(crate) use system;

fn kind<S: System>() -> String {
    format!("{}-{}", S::NAME, <<S::Core as Core>::Cond as Condition>::KIND)
}

impl<S: System> Learner for S {
    type Cond = <S::Core as Core>::Cond;
    type Config = S::Config;
    type Classifier = <S::Core as Core>::Classifier;
    fn config(&self) -> &S::Config {
        System::config(self)
    }
    fn population(&self) -> &[Self::Classifier] {
        self.core().population()
    }
    fn stats(&self) -> PopStats {
        self.core().stats()
    }
    fn match_specificity(&self, x: &<Self::Cond as Condition>::Input) -> Option<f64> {
        self.core().match_specificity(x)
    }
    fn match_specificity_macro(&self, x: &<Self::Cond as Condition>::Input) -> Option<f64> {
        self.core().match_specificity_macro(x)
    }
    fn set_specificity(&self, set: &[u32]) -> Option<f64> {
        self.core().set_specificity(set)
    }
    fn dump(&self) -> String {
        self.core().dump()
    }
    fn time(&self) -> u64 {
        self.core().time()
    }
    fn last_step(&self) -> &StepRecord {
        self.core().rec()
    }
    fn last_trial(&self) -> Option<&TrialRecord> {
        self.book().last_trial.as_ref()
    }
    fn match_set(&self) -> &[u32] {
        &self.core().sets().m
    }
    fn action_set(&self) -> &[u32] {
        &self.core().sets().a
    }
    fn prev_action_set(&self) -> &[u32] {
        &self.core().sets().prev
    }
}

impl<S: System> Persist for S {
    fn save<W: Write>(&self, w: &mut W) -> Result<(), StateError> {
        persist::save(self, &kind::<S>(), w)
    }
    fn load<R: Read>(r: &mut R) -> Result<Self, StateError> {
        let s: Self = persist::load(&kind::<S>(), r)?;
        s.check_config().map_err(|e| StateError::Invalid(e.to_string()))?;
        if !s.core().is_valid() {
            return Err(StateError::Invalid(
                "classifier action, numerosity or condition out of range, or a set index past the population".into(),
            ));
        }
        Ok(s)
    }
}
