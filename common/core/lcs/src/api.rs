//! The driving interfaces shared by the four systems: modes, records,
//! statistics, errors, and the two driver traits ([`StepLearner`] for
//! discrete multistep problems, [`TemporalLearner`] for the drop-decision
//! cycle over timestamped samples).

use serde::{Deserialize, Serialize};
use thiserror::Error;

use crate::condition::Condition;

/// ZCS's deterministic phase: after the on-line trials, this fraction of
/// further trials runs in [`Mode::Deterministic`] (Wilson 1994). The driver
/// schedules it.
pub const DETERMINISTIC_PHASE_FRACTION: f64 = 0.2;

/// How a decision is taken and whether the system learns from it.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, Default)]
pub enum Mode {
    /// The config's explore policy; reinforcement and GA on.
    #[default]
    Explore,
    /// The best action (ties at random); no reinforcement, no GA, no time
    /// advance (Wilson 1995's exploit trials). Covering still happens.
    Exploit,
    /// The best action; reinforcement on, GA off (ZCS's deterministic phase).
    Deterministic,
}

impl Mode {
    /// Whether parameters are updated in this mode.
    pub fn learns(self) -> bool {
        !matches!(self, Mode::Exploit)
    }
    /// Whether the GA may run in this mode.
    pub fn evolves(self) -> bool {
        matches!(self, Mode::Explore)
    }
}

/// Why an action ended (temporal systems).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EndReason {
    /// Every member of \[A\] stopped matching (continue set empty).
    AllDropped,
    /// A split in which the drop set won: \[A\] = drop.
    DropWon,
    /// Bumper contact: the last non-empty drop set (or nothing) is carried.
    Bumper,
    /// External reward: \[A\] rewarded, trial over.
    Reward,
    /// Trial timeout: \[A\] dropped without update, trial over.
    Timeout,
    /// Action time-out (`action_timeout_s`): the action ran that long; \[A\] is not carried
    /// into \[A\]-1 and gets no update; the trial goes on with a new \[M\] and \[A\].
    ActionTimeout,
}

/// Answer to offering a sample to the running action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Decision {
    /// The action goes on (possibly with a smaller \[A\]).
    Continue,
    /// The action ended; start the next one.
    End(EndReason),
}

/// An external event for a temporal system.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Event {
    /// External reward `r`; ends the action and the trial.
    Reward {
        /// The reward.
        r: f64,
    },
    /// Trial timeout; ends the trial without updating \[A\].
    Timeout,
    /// Bumper contact; ends the action.
    Bumper,
}

/// What happened in one step (discrete) or one action (temporal).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct StepRecord {
    /// Learning-time counter after this step.
    pub time: u64,
    /// Mode of the decision.
    pub mode: Mode,
    /// Macroclassifiers in \[M\].
    pub match_size: usize,
    /// Summed numerosity of \[M\].
    pub match_micro: u64,
    /// Chosen action.
    pub action: usize,
    /// Macroclassifiers in \[A\] when formed.
    pub action_set_size: usize,
    /// Macroclassifiers in \[A\] when the action ended (temporal: after
    /// drop-decision refinement; discrete: as formed).
    pub final_set_size: usize,
    /// Value of the chosen action: prediction-array entry (XCS, X-TCS) or
    /// summed strength (ZCS, TCS).
    pub value: f64,
    /// Classifiers created by covering.
    pub covers: u32,
    /// GA invocations.
    pub ga_runs: u32,
    /// GA children inserted (new or merged into an identical classifier).
    pub ga_children: u32,
    /// GA children absorbed by a subsuming parent.
    pub ga_subsumed: u32,
    /// Classifiers absorbed by action-set subsumption.
    pub as_subsumed: u32,
    /// Deletions (numerosity decrements or replacements).
    pub deletions: u32,
    /// External reward received for this step (0 if none).
    pub reward: f64,
    /// Temporal: samples offered to the action.
    pub offers: u32,
    /// Temporal: why the action ended.
    pub end: Option<EndReason>,
    /// Temporal: start and end time of the action.
    pub start_time: f64,
    /// Temporal: end time of the action.
    pub end_time: f64,
}

/// What happened in one trial.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TrialRecord {
    /// Trial index, from 0.
    pub index: u64,
    /// Mode of the trial's first decision.
    pub mode: Mode,
    /// Steps (discrete) or actions (temporal).
    pub steps: u32,
    /// Summed external reward.
    pub total_reward: f64,
    /// Covers over the trial.
    pub covers: u32,
    /// GA runs over the trial.
    pub ga_runs: u32,
    /// Temporal: how the trial ended.
    pub end: Option<EndReason>,
    /// Temporal: trial duration (end time - start time).
    pub duration: f64,
}

impl TrialRecord {
    pub(crate) fn add_step(&mut self, s: &StepRecord) {
        if self.steps == 0 {
            self.mode = s.mode;
        }
        self.steps += 1;
        self.total_reward += s.reward;
        self.covers += s.covers;
        self.ga_runs += s.ga_runs;
    }
}

/// Population statistics (numerosity-weighted means over micro-classifiers).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PopStats {
    /// Macroclassifiers.
    pub macro_size: usize,
    /// Summed numerosity.
    pub micro_size: u64,
    /// Mean specificity.
    pub mean_specificity: f64,
    /// Mean prediction error (XCS, X-TCS; 0 for strength systems).
    pub mean_error: f64,
    /// Mean prediction (XCS) or strength (ZCS).
    pub mean_prediction: f64,
    /// Mean fitness of one micro-classifier, sum(F)/sum(n) (XCS) or 0.
    pub mean_fitness: f64,
    /// Mean experience (XCS) or 0.
    pub mean_experience: f64,
}

/// Errors from driving a system with bad input or out of order.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum LcsError {
    /// Input length differs from the system's.
    #[error("input has {got} positions, the system expects {expected}")]
    InputLength {
        /// Expected length.
        expected: usize,
        /// Given length.
        got: usize,
    },
    /// Input value not acceptable (e.g. a real outside [0, 1]).
    #[error("bad input: {0}")]
    BadInput(String),
    /// `reward` without a preceding `decide`.
    #[error("reward without a pending decision")]
    NoDecision,
    /// `decide` twice without `reward`.
    #[error("decide called while the previous decision awaits its reward")]
    RewardPending,
    /// Temporal call needing a running action.
    #[error("no action is running")]
    NoAction,
    /// `start_action` while one runs.
    #[error("an action is already running")]
    ActionRunning,
    /// Temporal call outside a trial.
    #[error("no trial started")]
    NoTrial,
    /// Time went backwards.
    #[error("time {t} is before the previous time {last}")]
    TimeReversed {
        /// Given time.
        t: f64,
        /// Previous time.
        last: f64,
    },
    /// Reward or time not finite.
    #[error("non-finite value {0}")]
    NotFinite(f64),
    /// Bad construction argument.
    #[error("bad argument: {0}")]
    BadArgument(String),
}

/// Common read-only view of a learner.
pub trait Learner {
    /// The condition kind.
    type Cond: Condition;
    /// The configuration type.
    type Config;
    /// The classifier type.
    type Classifier;
    /// The configuration.
    fn config(&self) -> &Self::Config;
    /// The population.
    fn population(&self) -> &[Self::Classifier];
    /// Population statistics.
    fn stats(&self) -> PopStats;
    /// Mean specificity of the classifiers matching `x` (None if none match).
    fn match_specificity(&self, x: &<Self::Cond as Condition>::Input) -> Option<f64>;
    /// Mean specificity of the macroclassifiers matching `x`, each counted once whatever its
    /// numerosity (None if none match). Systems without numerosity give
    /// [`Learner::match_specificity`].
    fn match_specificity_macro(&self, x: &<Self::Cond as Condition>::Input) -> Option<f64>;
    /// Numerosity-weighted mean specificity of the classifiers at population indices `set`
    /// (as [`Learner::match_set`] and [`Learner::action_set`] give them; None if empty).
    fn set_specificity(&self, set: &[u32]) -> Option<f64>;
    /// Readable population dump, one classifier a line.
    fn dump(&self) -> String;
    /// Learning-time counter.
    fn time(&self) -> u64;
    /// The record of the last step or action.
    fn last_step(&self) -> &StepRecord;
    /// The record of the last finished trial.
    fn last_trial(&self) -> Option<&TrialRecord>;
    /// Indices into the population of the last \[M\].
    fn match_set(&self) -> &[u32];
    /// Indices of the current (temporal: running or last) \[A\].
    fn action_set(&self) -> &[u32];
    /// Indices of \[A\]-1, the set carried into the next reinforcement.
    fn prev_action_set(&self) -> &[u32];
}

/// Outcome of [`StepLearner::reward`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// The finished step.
    pub step: StepRecord,
    /// The finished trial, when `end_of_trial` was set.
    pub trial: Option<TrialRecord>,
}

/// A discrete multistep learner (ZCS, XCS). Driver loop:
///
/// ```text
/// sys.start_trial();
/// loop {
///     let a = sys.decide(&perception, mode)?;
///     let (r, done) = env.step(a);
///     sys.reward(r, done)?;
///     if done { break }
/// }
/// ```
pub trait StepLearner: Learner {
    /// Begins a trial: forgets \[A\]-1 and any pending decision.
    fn start_trial(&mut self);
    /// Forms \[M\] (covering as needed), chooses an action, forms \[A\], and
    /// reinforces \[A\]-1 from this step's \[M\].
    fn decide(&mut self, x: &<Self::Cond as Condition>::Input, mode: Mode) -> Result<usize, LcsError>;
    /// Gives the reward for the last decision; `end_of_trial` closes the trial.
    fn reward(&mut self, r: f64, end_of_trial: bool) -> Result<StepOutcome, LcsError>;
    /// Gives the reward for the last decision and closes a trial cut off at the step limit
    /// (no goal reached). By default a cut-off is an end of trial like any other
    /// (`reward(r, true)`); XCS can instead leave the last \[A\] un-updated
    /// ([`crate::config::CutOff`]).
    fn cut_off(&mut self, r: f64) -> Result<StepOutcome, LcsError> {
        self.reward(r, true)
    }
}

/// A continuous-time learner driven by timestamped samples (TCS, X-TCS).
///
/// All times are supplied by the caller (seconds, say, of one monotonic
/// clock). `t'` = time of the reward - time given to `start_trial`; `t_i` =
/// duration of the action whose set is being reinforced by pass-back = the
/// time of the call that ended it - the time given to its `start_action`.
///
/// ```text
/// sys.start_trial(t0);
/// let mut a = sys.start_action(&x0, t0, mode)?;
/// loop {
///     let (x, t, event) = robot.next_sample(a);
///     if let Some(ev) = event {
///         match sys.event(ev, t)? {
///             EndReason::Reward | EndReason::Timeout => break,
///             _ => { a = sys.start_action(&x, t, mode)?; continue }
///         }
///     }
///     if let Decision::End(_) = sys.offer(&x, t)? {
///         a = sys.start_action(&x, t, mode)?;
///     }
/// }
/// ```
pub trait TemporalLearner: Learner {
    /// Begins a trial at time `t`; forgets \[A\]-1.
    fn start_trial(&mut self, t: f64);
    /// Forms \[M\] (covering), reinforces the carried \[A\]-1 where the system
    /// does so at this point, chooses an action and forms \[A\].
    fn start_action(&mut self, x: &<Self::Cond as Condition>::Input, t: f64, mode: Mode) -> Result<usize, LcsError>;
    /// Offers the next sample to the running \[A\] (the drop decision).
    fn offer(&mut self, x: &<Self::Cond as Condition>::Input, t: f64) -> Result<Decision, LcsError>;
    /// Delivers an external event. Reward and timeout end the trial; bumper
    /// ends the action.
    fn event(&mut self, ev: Event, t: f64) -> Result<EndReason, LcsError>;
    /// Whether an action is running.
    fn action_running(&self) -> bool;
    /// Indices of the last non-empty drop set of the running action.
    fn last_drop_set(&self) -> &[u32];
    /// t_i: duration of the action whose set is \[A\]-1.
    fn prev_duration(&self) -> f64;
}
