//! The learner service's logic: the trial protocol of arena.md around a [`CycleAgent`].
//!
//! [`TrialProtocol`] consumes [`SensorSample`]s and [`TileReport`]s and produces one
//! [`MotorCommand`] per sample (so the motor watchdog never starves) and [`TrialEvent`]s.
//! Its only clock is the stamps of the messages it receives.
//!
//! Message handling: [`TrialProtocol::on_tile_report`] only queues a report. [`TrialProtocol::on_sample`]
//! first handles, in sequence order, every queued report stamped at or before the sample,
//! then the sample. The learner's behaviour therefore depends only on the stamps and the
//! order of each topic, not on how the two topics interleave on arrival, provided every
//! report stamped at or before a sample has arrived before that sample is handed over.
//!
//! Protocol (arena.md "A trial"; choices where it is silent are marked *choice*):
//! 1. **Calibration** (robot placed next to the lamp, facing it): `calib_readings` samples
//!    with the wheels stopped give the bright ends; then a timed turn on the spot of π rad
//!    (*choice*: open loop at the turning rate, then 0.5 s to settle), and `calib_readings`
//!    samples facing away give the dark ends. Emits `Calibrated`, then returns home as after
//!    a trial.
//! 2. **Orient** (*choice*): turn on the spot (toward the brighter side LDR) until the centre
//!    LDR reads brighter than both side LDRs by [`ORIENT_MARGIN`] (scaled units) on two
//!    consecutive samples, holding still while confirming; at most `orient_max_s`. From the
//!    home tile this stops with the lamp within about ±15° of straight ahead.
//! 3. **Learner in control**: emits `Started`; input = the three scaled LDRs, plus the
//!    energy level mapped into [0.2, 0.8] (`0.2 + 0.6 e`, *choice*: the same band as the
//!    sensors, lcs.md) in the two-objective task. One drop-decision cycle per action: every
//!    sample is offered to the running action; a **bumper event** ends it and a new action
//!    starts on the same sample. Which sensors are "the bumpers" is [`BumperSource`]
//!    (default: the two physical bumpers) and when they end an action is [`BumperReading`]
//!    (default: every sample with the bumpers on, whatever the action, as line 1209 of the
//!    thesis words it: "the drop-decision cycle is also terminated if the bumpers are on").
//!
//! Observability: why every action of a finished trial ended, and how many offered samples
//! left an interval of \[A\], are counted per trial ([`ActionEnds`],
//! [`TrialProtocol::action_ends`]); the counts never feed back into a decision.
//! 4. **End**: a reported goal tile ends the trial at the report's stamp t' (time to goal =
//!    report stamp − start stamp), with reward `1000 e^{−σt'}` (one objective, black only)
//!    or `10000 e^{−σt'}` / `10 e^{−σt'}` at the correct / wrong goal (two objectives). The
//!    agent receives the undiscounted reward and t' and discounts it itself; the record
//!    holds the discounted value. At `timeout_s` (30 s) the trial ends without reward
//!    (`time_to_goal_s` = the timeout in the event, `None` in the record). Emits `Ended`.
//! 5. **Return home**: the Braitenberg wander ([`WanderConfig`]) until the monitor reports
//!    home, or, with `teleport_home`, wheels stopped while the simulator moves the robot
//!    (it does so on seeing `Ended` or `Calibrated`). Emits `Home` with the return time.
//!    After the last trial's `Home`, emits `RunFinished` and stops the wheels for good.
use crate::agent::{AgentEnd, AgentError, CycleAgent, Offer};
use crate::calib::{Calibration, CalibrationError};
use crate::config::Turn;
use crate::rng::StreamRng;
use crate::schedule::{Task, TrialPlan};
use msgs::{Action, Header, LearnerStats, MotorCommand, SensorSample, Tile, TileReport, TrialEvent, TrialEventKind};
use rand::Rng;
use serde::{Deserialize, Serialize};
use std::collections::VecDeque;

/// How much brighter (scaled) the centre LDR must read than both side LDRs for the robot to
/// count as facing the lamp.
pub const ORIENT_MARGIN: f64 = 0.03;

/// Parameters of the return-home wander.
///
/// A Braitenberg-style obstacle avoider (*choice* of details): forward at full speed; a
/// side IR beam veers it away (outer wheel full, inner wheel `veer_inner_mps`); the centre
/// beam or a bumper starts a spin on the spot away from the obstacle (random side when
/// symmetric) for a seeded uniform time in `spin_s`, which randomises the bounce so the
/// robot cannot lock into a periodic orbit that misses the home tile.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct WanderConfig {
    /// Inner wheel speed when veering, m/s.
    pub veer_inner_mps: f32,
    /// Shortest and longest spin, s.
    pub spin_s: [f64; 2],
}

impl Default for WanderConfig {
    fn default() -> Self {
        Self { veer_inner_mps: 0.05, spin_s: [0.4, 1.6] }
    }
}

/// Which sensors are "the bumpers" whose state ends a drop-decision cycle.
///
/// The study, section 3.3.3 (thesis.txt line 1209): "the drop-decision cycle is also
/// terminated if the bumpers are on. In this case the *last* drop-set is returned as the set
/// which will receive reinforcement to discourage the robot from walking into obstacles."
/// Section 3.3.1 (line 1154) equips the robot with both kinds and calls both bumpers: "three
/// IR proximity detectors, or 'IR bumpers', one facing forward, one forward and slightly to
/// the left, and the third slightly to the right. Two physical bumpers are mounted at the
/// front of the robot"; and section 3.2.5 (line 1079), on Hurst's robot whose only sensors
/// were "three IR collision detectors" (line 1064), speaks of "the desired state of having
/// the bumpers clear". Which of the five are meant the text does not say.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum BumperSource {
    /// The two physical bumpers (on at contact). lcsbot's reading so far.
    #[default]
    Physical,
    /// The three IR proximity "bumpers" (on when a wall is within range along the beam).
    Ir,
    /// Any of the five.
    Any,
}

impl BumperSource {
    /// Whether the bumpers of this source are on in `s`.
    pub fn on(self, s: &SensorSample) -> bool {
        match self {
            BumperSource::Physical => s.bumped(),
            BumperSource::Ir => s.ir_any(),
            BumperSource::Any => s.bumped() || s.ir_any(),
        }
    }
}

/// When the bumpers ([`BumperSource`]) end the running action.
///
/// Section 3.3.3 (thesis.txt line 1209): "In addition to the conditions of the drop
/// decision described by Hurst et al. and detailed here in Section 3.2.6, the drop-decision
/// cycle is also terminated if the bumpers are on." That is a condition on the bumpers'
/// state, checked as the cycle presents each sample, and it exempts no action: the default
/// is therefore [`BumperReading::Level`] (results version 3 of the pen; the reading before,
/// [`BumperReading::PressOrForward`], stays as a named option). The text says nothing of
/// what happens while the bumpers stay on: the learner cannot see a wall (its input is the
/// LDRs and the energy level, line 1195), and nothing in the text takes the robot off a
/// wall during a trial (docs/reproduction-notes/investigation-action-length.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum BumperReading {
    /// A press (the bumpers on after a sample with them off), or the bumpers on while the
    /// running action is forward (lcsbot's default before results version 3: a forward
    /// action pushing into a wall ends on every sample; a turn begun in contact runs until
    /// the contact lifts, an exemption the text does not make).
    PressOrForward,
    /// A press only: the bumpers on after a sample with them off. A contact that lasts
    /// ends nothing further, whatever the action.
    Press,
    /// The bumpers' level: every sample with the bumpers on ends the running action,
    /// whatever the action (the words "if the bumpers are on" taken as a state checked on
    /// every presentation). The default (line 1209, above).
    #[default]
    Level,
}

/// Why the actions of a trial (or a run) ended, and what the offered samples did to \[A\].
///
/// Every action ends for exactly one reason, so `drop_won + all_dropped + action_timeout +
/// agent_other + bumper_press + bumper_contact_forward + bumper_contact_turn + goal +
/// trial_timeout` is the number of actions. Counts only: no decision reads them.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(default)]
pub struct ActionEnds {
    /// Trial index (per-trial records; 0 in sums).
    pub trial: u32,
    /// Actions started.
    pub actions: u32,
    /// Ended by the drop decision: a continue/drop split that drop won.
    pub drop_won: u32,
    /// Ended because the continue set was empty (no member of \[A\] still matched).
    pub all_dropped: u32,
    /// Ended by the action time-out.
    pub action_timeout: u32,
    /// Ended by the agent for a reason of its own (the Q-learner's change of grid cell).
    pub agent_other: u32,
    /// Ended by a bumper press (on after a sample with the bumpers off).
    pub bumper_press: u32,
    /// Ended by a bumper contact that lasted from the previous sample, the action forward.
    pub bumper_contact_forward: u32,
    /// Ended by a bumper contact that lasted from the previous sample, the action a turn
    /// (only under [`BumperReading::Level`]).
    pub bumper_contact_turn: u32,
    /// Ended by the goal's report (the trial's last action, rewarded).
    pub goal: u32,
    /// Ended by the trial time-out (the trial's last action).
    pub trial_timeout: u32,
    /// Samples offered to a running action (the drop decision).
    pub samples_offered: u32,
    /// Offered samples that left the interval of at least one member of \[A\] (a non-empty
    /// drop set).
    pub samples_left_interval: u32,
    /// Samples handled while the learner was in control (after the one it started on).
    pub samples: u32,
    /// Of those, samples with a physical bumper on (whatever `bumper_source` says).
    pub samples_bumped: u32,
    /// Of those, samples with an IR beam on.
    pub samples_ir: u32,
    /// Times a physical bumper came on after a sample with both off: the robot meeting a
    /// wall.
    pub wall_meetings: u32,
}

impl ActionEnds {
    /// Adds `o`'s counts to these (the trial index is kept).
    pub fn add(&mut self, o: &ActionEnds) {
        self.actions += o.actions;
        self.drop_won += o.drop_won;
        self.all_dropped += o.all_dropped;
        self.action_timeout += o.action_timeout;
        self.agent_other += o.agent_other;
        self.bumper_press += o.bumper_press;
        self.bumper_contact_forward += o.bumper_contact_forward;
        self.bumper_contact_turn += o.bumper_contact_turn;
        self.goal += o.goal;
        self.trial_timeout += o.trial_timeout;
        self.samples_offered += o.samples_offered;
        self.samples_left_interval += o.samples_left_interval;
        self.samples += o.samples;
        self.samples_bumped += o.samples_bumped;
        self.samples_ir += o.samples_ir;
        self.wall_meetings += o.wall_meetings;
    }

    /// The actions' ends summed: equal to `actions` in a finished trial.
    pub fn ended(&self) -> u32 {
        self.drop_won
            + self.all_dropped
            + self.action_timeout
            + self.agent_other
            + self.bumper_press
            + self.bumper_contact_forward
            + self.bumper_contact_turn
            + self.goal
            + self.trial_timeout
    }

    /// The counts by name, in declaration order (without `trial`).
    pub fn named(&self) -> [(&'static str, u32); 16] {
        [
            ("actions", self.actions),
            ("drop_won", self.drop_won),
            ("all_dropped", self.all_dropped),
            ("action_timeout", self.action_timeout),
            ("agent_other", self.agent_other),
            ("bumper_press", self.bumper_press),
            ("bumper_contact_forward", self.bumper_contact_forward),
            ("bumper_contact_turn", self.bumper_contact_turn),
            ("goal", self.goal),
            ("trial_timeout", self.trial_timeout),
            ("samples_offered", self.samples_offered),
            ("samples_left_interval", self.samples_left_interval),
            ("samples", self.samples),
            ("samples_bumped", self.samples_bumped),
            ("samples_ir", self.samples_ir),
            ("wall_meetings", self.wall_meetings),
        ]
    }
}

/// Parameters of the trial protocol.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ProtocolConfig {
    /// One or two objectives.
    pub task: Task,
    /// Trial timeout, s.
    pub timeout_s: f64,
    /// Readings per calibration end.
    pub calib_readings: usize,
    /// Stop and wait for the simulator to move the robot home instead of wandering.
    pub teleport_home: bool,
    /// Longest orientation turn, s.
    pub orient_max_s: f64,
    /// Goal reward of the one-objective task.
    pub one_reward: f64,
    /// Correct-goal reward of the two-objective task.
    pub correct_reward: f64,
    /// Wrong-goal reward of the two-objective task.
    pub wrong_reward: f64,
    /// Forward wheel speed, m/s.
    pub forward_mps: f32,
    /// Wheel speed of a turn on the spot, m/s (calibration turn, orientation, wander spins,
    /// and the learner's turns when `turn` is [`Turn::Spin`]).
    pub turn_wheel_mps: f32,
    /// Turning rate on the spot, rad/s (times the calibration turn).
    pub turn_radps: f64,
    /// The learner's left/right actions: arcs (default) or turns on the spot.
    pub turn: Turn,
    /// Outer wheel speed of an arc turn, m/s.
    pub turn_outer_mps: f32,
    /// Inner wheel speed of an arc turn, m/s.
    pub turn_inner_mps: f32,
    /// Return-home wander.
    pub wander: WanderConfig,
    /// Off (default, lcs.md): a timeout ends the trial with no update of \[A\]. On: the
    /// timeout is delivered as an external reward of 0, so the running action set is
    /// updated toward 0 (an option for studying the spin-until-timeout trap: an action whose
    /// members never stop matching, e.g. a turn on the spot, is otherwise never punished).
    pub timeout_as_zero_reward: bool,
    /// Which sensors are the bumpers that end an action ([`BumperSource`]).
    pub bumper_source: BumperSource,
    /// When they end it ([`BumperReading`]).
    pub bumper_reading: BumperReading,
}

impl Default for ProtocolConfig {
    fn default() -> Self {
        Self {
            task: Task::Two,
            timeout_s: 30.0,
            calib_readings: 100,
            teleport_home: false,
            orient_max_s: 10.0,
            one_reward: 1000.0,
            correct_reward: 10000.0,
            wrong_reward: 10.0,
            forward_mps: 0.30,
            turn_wheel_mps: 0.195,
            turn_radps: 1.5,
            turn: Turn::Arc,
            turn_outer_mps: 0.30,
            turn_inner_mps: 0.10,
            wander: WanderConfig::default(),
            timeout_as_zero_reward: false,
            bumper_source: BumperSource::Physical,
            bumper_reading: BumperReading::Level,
        }
    }
}

/// Why the learner cannot go on.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum LearnerError {
    /// Calibration failed (no contrast between the ends).
    #[error("calibration: {0}")]
    Calibration(#[from] CalibrationError),
    /// The learning system refused a call.
    #[error(transparent)]
    Agent(#[from] AgentError),
    /// A configuration value is unusable.
    #[error("protocol config: {0}")]
    Config(String),
}

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
enum Phase {
    CalBright,
    TurnAway { until_ns: u64 },
    Settle { until_ns: u64 },
    CalDark,
    ReturnHome { since_ns: u64, after_trial: bool },
    Orient { since_ns: Option<u64>, dir: Option<Action>, streak: u32 },
    Trial { start_ns: u64 },
    Done,
}

#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
struct InFlight {
    actions: u32,
    goal: Option<Tile>,
    success: bool,
    reward: f64,
    time_to_goal_s: f64,
    timed_out: bool,
    ends: ActionEnds,
}

/// A [`TrialProtocol`]'s whole state ([`TrialProtocol::save_state`]); the configuration,
/// the trial plan and the learning system's parameters are not in it (they are rebuilt from
/// the run's configuration).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ProtocolState {
    agent: Vec<u8>,
    phase: Phase,
    bright: Vec<[f32; 3]>,
    dark: Vec<[f32; 3]>,
    calib: Option<Calibration>,
    pending: Vec<TileReport>,
    trial: usize,
    action: Action,
    flight: InFlight,
    ends: Vec<ActionEnds>,
    last_bumped: bool,
    last_physical: bool,
    spin_until_ns: u64,
    spin_dir: Action,
    wander_rng: StreamRng,
    x: Vec<f64>,
    /// The sequence numbers of the next command, trial event and statistics message.
    seqs: [u64; 3],
    last_sample_ns: u64,
}

/// The learner's trial protocol around a learning system.
pub struct TrialProtocol {
    cfg: ProtocolConfig,
    agent: Box<dyn CycleAgent>,
    plan: Vec<TrialPlan>,
    phase: Phase,
    bright: Vec<[f32; 3]>,
    dark: Vec<[f32; 3]>,
    calib: Option<Calibration>,
    pending: VecDeque<TileReport>,
    trial: usize,
    action: Action,
    flight: InFlight,
    /// Action ends of every finished trial, in order.
    ends: Vec<ActionEnds>,
    last_bumped: bool,
    last_physical: bool,
    spin_until_ns: u64,
    spin_dir: Action,
    wander_rng: StreamRng,
    x: Vec<f64>,
    cmd_seq: u64,
    /// Stamp of the newest sample handled.
    last_sample_ns: u64,
    ev_seq: u64,
    stats_seq: u64,
    span: tracing::Span,
}

impl std::fmt::Debug for TrialProtocol {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TrialProtocol")
            .field("phase", &self.phase)
            .field("trial", &self.trial)
            .field("trials", &self.plan.len())
            .finish()
    }
}

impl TrialProtocol {
    /// A learner that will run the trials of `plan` with `agent`, wandering with
    /// `wander_rng`. It starts calibrating on the first sample.
    pub fn new(
        cfg: ProtocolConfig,
        agent: Box<dyn CycleAgent>,
        plan: Vec<TrialPlan>,
        wander_rng: StreamRng,
    ) -> Result<Self, LearnerError> {
        if cfg.calib_readings == 0 {
            return Err(LearnerError::Config("calib_readings must be >= 1".into()));
        }
        if !(cfg.timeout_s > 0.0 && cfg.turn_radps > 0.0 && cfg.orient_max_s >= 0.0) {
            return Err(LearnerError::Config("timeout_s and turn_radps must be > 0".into()));
        }
        let [a, b] = cfg.wander.spin_s;
        if !(a >= 0.0 && b >= a) {
            return Err(LearnerError::Config("wander.spin_s must be [lo, hi] with 0 <= lo <= hi".into()));
        }
        Ok(Self {
            cfg,
            agent,
            plan,
            phase: Phase::CalBright,
            bright: Vec::new(),
            dark: Vec::new(),
            calib: None,
            pending: VecDeque::new(),
            trial: 0,
            action: Action::Stop,
            flight: InFlight::default(),
            ends: Vec::new(),
            last_bumped: false,
            last_physical: false,
            spin_until_ns: 0,
            spin_dir: Action::Left,
            wander_rng,
            x: Vec::with_capacity(4),
            cmd_seq: 0,
            last_sample_ns: 0,
            ev_seq: 0,
            stats_seq: 0,
            span: tracing::Span::none(),
        })
    }

    /// The calibration, once done.
    pub fn calibration(&self) -> Option<&Calibration> {
        self.calib.as_ref()
    }
    /// True once the last trial's robot is home.
    pub fn finished(&self) -> bool {
        self.phase == Phase::Done
    }
    /// True while the learner (not calibration, orientation or the wander) is in control.
    pub fn in_trial(&self) -> bool {
        matches!(self.phase, Phase::Trial { .. })
    }
    /// Index of the trial in flight (or next).
    pub fn trial_index(&self) -> usize {
        self.trial
    }
    /// Why the actions of every finished trial ended, one record per trial in order (a
    /// learner restarted from a checkpoint starts a new list; an abandoned trial has none).
    pub fn action_ends(&self) -> &[ActionEnds] {
        &self.ends
    }
    /// The learning system.
    pub fn agent(&self) -> &dyn CycleAgent {
        self.agent.as_ref()
    }

    /// The learning system's whole state, for a checkpoint.
    pub fn save_agent(&self) -> Result<Vec<u8>, LearnerError> {
        Ok(self.agent.save_state()?)
    }

    /// Continues a run from a checkpoint: the learning state `agent`, the `calibration`, and
    /// `next_trial` as the next trial to run. The learner starts by wandering home (the robot
    /// is wherever the previous learner left it; the trial that was in flight is not run
    /// again); without a calibration it calibrates first.
    pub fn restore(
        &mut self,
        next_trial: usize,
        calibration: Option<Calibration>,
        agent: &[u8],
    ) -> Result<(), LearnerError> {
        self.agent.restore_state(agent)?;
        self.trial = next_trial.min(self.plan.len());
        self.calib = calibration;
        self.flight = InFlight::default();
        self.pending.clear();
        self.phase =
            if self.calib.is_some() { Phase::ReturnHome { since_ns: 0, after_trial: false } } else { Phase::CalBright };
        Ok(())
    }

    /// The protocol's whole state between two samples, for a group checkpoint: the learning
    /// system's (its own format, RNG included) and every field of the protocol (phase,
    /// calibration readings, queued tile reports, the wander's stream, sequence numbers).
    /// [`Self::restore_state`] on a protocol built from the same configuration continues
    /// exactly as this one would.
    pub fn save_state(&self) -> Result<ProtocolState, LearnerError> {
        Ok(ProtocolState {
            agent: self.save_agent()?,
            phase: self.phase,
            bright: self.bright.clone(),
            dark: self.dark.clone(),
            calib: self.calib,
            pending: self.pending.iter().copied().collect(),
            trial: self.trial,
            action: self.action,
            flight: self.flight,
            ends: self.ends.clone(),
            last_bumped: self.last_bumped,
            last_physical: self.last_physical,
            spin_until_ns: self.spin_until_ns,
            spin_dir: self.spin_dir,
            wander_rng: self.wander_rng.clone(),
            x: self.x.clone(),
            seqs: [self.cmd_seq, self.ev_seq, self.stats_seq],
            last_sample_ns: self.last_sample_ns,
        })
    }

    /// Puts back a state [`Self::save_state`] took (of a protocol of the same configuration).
    pub fn restore_state(&mut self, s: ProtocolState) -> Result<(), LearnerError> {
        if s.trial > self.plan.len() {
            return Err(LearnerError::Config(format!("a state at trial {} of a run of {}", s.trial, self.plan.len())));
        }
        self.agent.restore_state(&s.agent)?;
        (self.phase, self.bright, self.dark, self.calib) = (s.phase, s.bright, s.dark, s.calib);
        (self.pending, self.trial, self.action, self.flight) = (s.pending.into(), s.trial, s.action, s.flight);
        (self.ends, self.last_bumped, self.last_physical) = (s.ends, s.last_bumped, s.last_physical);
        (self.spin_until_ns, self.spin_dir, self.wander_rng, self.x) = (s.spin_until_ns, s.spin_dir, s.wander_rng, s.x);
        [self.cmd_seq, self.ev_seq, self.stats_seq] = s.seqs;
        self.last_sample_ns = s.last_sample_ns;
        Ok(())
    }

    /// Abandons the trial in flight, if there is one, at `stamp_ns`: the learning system goes
    /// back to `agent_at_start` (its state when the trial began, as [`Self::save_agent`] gave
    /// it; `None` for a system without a state format, which keeps what it learned in the
    /// trial), nothing of the trial is counted, an `Abandoned` event is appended to `events`
    /// and the robot returns home; the same trial index runs next. For a learner that lost
    /// its input mid-trial (a link down): the wheels were stopped behind its back, so the
    /// trial no longer measures it. Returns whether a trial was abandoned.
    pub fn abandon_trial(
        &mut self,
        stamp_ns: u64,
        agent_at_start: Option<&[u8]>,
        events: &mut Vec<TrialEvent>,
    ) -> Result<bool, LearnerError> {
        if !self.in_trial() {
            return Ok(false);
        }
        if let Some(state) = agent_at_start {
            self.agent.restore_state(state)?;
        }
        self.flight = InFlight::default();
        self.action = Action::Stop;
        let ev = self.event(TrialEventKind::Abandoned, stamp_ns, 0.0);
        events.push(ev);
        self.phase = Phase::ReturnHome { since_ns: stamp_ns, after_trial: false };
        self.spin_until_ns = 0;
        Ok(true)
    }

    /// Statistics of the learning system, stamped `stamp_ns`.
    pub fn stats_msg(&mut self, stamp_ns: u64) -> LearnerStats {
        let s = self.agent.stats();
        let m = LearnerStats {
            header: Header::new(self.stats_seq, stamp_ns),
            trial: self.trial as u32,
            macro_size: s.macro_size,
            micro_size: s.micro_size,
            covers: s.covers,
            ga_runs: s.ga_runs,
            _pad: 0,
            mean_error: s.mean_error,
            mean_generality: s.mean_generality,
        };
        self.stats_seq += 1;
        m
    }

    /// Queues a tile report (handled by the next [`TrialProtocol::on_sample`] stamped at or after it).
    pub fn on_tile_report(&mut self, report: &TileReport) {
        self.pending.push_back(*report);
    }

    /// Handles one sensor sample; appends any trial events to `events` and returns the motor
    /// command to send.
    pub fn on_sample(&mut self, s: &SensorSample, events: &mut Vec<TrialEvent>) -> Result<MotorCommand, LearnerError> {
        let now = s.header.stamp_ns;
        while let Some(r) = self.pending.front() {
            if r.header.stamp_ns > now {
                break;
            }
            let r = self.pending.pop_front().unwrap_or_default();
            self.handle_tile(&r, events)?;
        }
        let (action, wheels) = self.handle_sample(s, events)?;
        self.last_sample_ns = self.last_sample_ns.max(now);
        let learner_turn = matches!(self.phase, Phase::Trial { .. });
        let (l, r) = match (action, wheels) {
            (Action::Wheels, Some(w)) => w,
            (a, _) => self.wheels_for(a, !learner_turn),
        };
        self.last_bumped = self.cfg.bumper_source.on(s);
        self.last_physical = s.bumped();
        let cmd = MotorCommand::new(Header::new(self.cmd_seq, now), action, l, r);
        self.cmd_seq += 1;
        Ok(cmd)
    }

    /// Wheel targets (left, right) of a named action. Left and right are the learner's
    /// turns, arcs or spins by `turn`; the calibration and the orientation use them too but
    /// always spin (`spin` true).
    fn wheels_for(&self, a: Action, spin: bool) -> (f32, f32) {
        let (f, t) = (self.cfg.forward_mps, self.cfg.turn_wheel_mps);
        let (o, i) = (self.cfg.turn_outer_mps, self.cfg.turn_inner_mps);
        match (a, spin || self.cfg.turn == Turn::Spin) {
            (Action::Left, true) => (-t, t),
            (Action::Right, true) => (t, -t),
            (Action::Left, false) => (i, o),
            (Action::Right, false) => (o, i),
            (Action::Forward, _) => (f, f),
            (Action::Stop | Action::Wheels, _) => (0.0, 0.0),
        }
    }

    fn event(&mut self, kind: TrialEventKind, stamp_ns: u64, return_home_s: f32) -> TrialEvent {
        let plan = self.plan.get(self.trial).copied().unwrap_or(TrialPlan { explore: false, energy: 0.5 });
        let f = &self.flight;
        let e = TrialEvent {
            header: Header::new(self.ev_seq, stamp_ns),
            trial: self.trial as u32,
            kind: kind as u8,
            explore: u8::from(plan.explore),
            goal: f.goal.unwrap_or(Tile::None) as u8,
            success: u8::from(f.success),
            actions: f.actions,
            energy: plan.energy as f32,
            time_to_goal_s: f.time_to_goal_s as f32,
            reward: f.reward as f32,
            return_home_s,
        };
        self.ev_seq += 1;
        e
    }

    fn handle_tile(&mut self, r: &TileReport, events: &mut Vec<TrialEvent>) -> Result<(), LearnerError> {
        let tile = r.tile();
        // A report that arrives after a later sample was handled (possible when reports and
        // samples reach the learner over different network paths) counts from the time it is
        // handled: time never runs backwards for the learning system. In-process and in
        // lockstep on one machine every report arrives in time and this changes nothing.
        let now = r.header.stamp_ns.max(self.last_sample_ns);
        match self.phase {
            Phase::Trial { start_ns } => {
                let goal =
                    matches!((self.cfg.task, tile), (Task::One, Tile::Black) | (Task::Two, Tile::Black | Tile::White));
                if goal {
                    let t = now.saturating_sub(start_ns) as f64 / 1e9;
                    let energy = self.plan[self.trial].energy;
                    let (r0, success) = match self.cfg.task {
                        Task::One => (self.cfg.one_reward, true),
                        Task::Two => {
                            let correct = if energy < 0.5 { Tile::Black } else { Tile::White };
                            if tile == correct {
                                (self.cfg.correct_reward, true)
                            } else {
                                (self.cfg.wrong_reward, false)
                            }
                        }
                    };
                    self.agent.reward(r0, t)?;
                    self.flight.goal = Some(tile);
                    self.flight.success = success;
                    self.flight.reward = r0 * (-self.agent.sigma() * t).exp();
                    self.flight.time_to_goal_s = t;
                    self.flight.ends.goal += 1;
                    self.end_trial(now, events);
                }
            }
            Phase::ReturnHome { since_ns, after_trial } if tile == Tile::Home => {
                if after_trial {
                    let ret = now.saturating_sub(since_ns) as f64 / 1e9;
                    let ev = self.event(TrialEventKind::Home, now, ret as f32);
                    events.push(ev);
                    self.trial += 1;
                    self.flight = InFlight::default();
                }
                if self.trial >= self.plan.len() {
                    self.phase = Phase::Done;
                    let ev = self.event(TrialEventKind::RunFinished, now, 0.0);
                    events.push(ev);
                    return Ok(());
                }
                self.phase = Phase::Orient { since_ns: None, dir: None, streak: 0 };
            }
            _ => {}
        }
        Ok(())
    }

    fn end_trial(&mut self, now: u64, events: &mut Vec<TrialEvent>) {
        self.flight.ends.trial = self.trial as u32;
        self.ends.push(self.flight.ends);
        let f = self.flight;
        self.span.in_scope(|| {
            tracing::info!(
                goal = f.goal.unwrap_or(Tile::None).name(),
                success = f.success,
                actions = f.actions,
                time_to_goal_s = f.time_to_goal_s,
                reward = f.reward,
                "trial ended"
            )
        });
        let ev = self.event(TrialEventKind::Ended, now, 0.0);
        events.push(ev);
        self.phase = Phase::ReturnHome { since_ns: now, after_trial: true };
        self.spin_until_ns = 0;
    }

    fn input(&mut self, s: &SensorSample) -> Result<(), LearnerError> {
        let c = self.calib.ok_or_else(|| LearnerError::Config("no calibration".into()))?;
        self.x.clear();
        self.x.extend_from_slice(&c.scale_all(&s.ldr_ohm));
        if self.cfg.task == Task::Two {
            self.x.push(0.2 + 0.6 * self.plan[self.trial].energy);
        }
        Ok(())
    }

    fn start_action(&mut self, t: f64) -> Result<Action, LearnerError> {
        let a = self.agent.start_action(&self.x, t)?;
        self.flight.actions += 1;
        self.flight.ends.actions += 1;
        Action::from_learner_index(a).ok_or_else(|| LearnerError::Agent(AgentError(format!("action {a} out of range"))))
    }

    fn handle_sample(
        &mut self,
        s: &SensorSample,
        events: &mut Vec<TrialEvent>,
    ) -> Result<(Action, Option<(f32, f32)>), LearnerError> {
        match self.phase {
            Phase::CalBright | Phase::TurnAway { .. } | Phase::Settle { .. } | Phase::CalDark => {
                self.calibration_sample(s, events)
            }
            Phase::ReturnHome { .. } => {
                if self.cfg.teleport_home {
                    Ok((Action::Stop, None))
                } else {
                    Ok((Action::Wheels, Some(self.wander(s))))
                }
            }
            Phase::Orient { since_ns, dir, streak } => self.orient(s, since_ns, dir, streak, events),
            Phase::Trial { start_ns } => self.trial_sample(s, start_ns, events),
            Phase::Done => Ok((Action::Stop, None)),
        }
    }

    /// A sample during the calibration: readings facing the lamp, the half turn away, the
    /// settling, readings facing away; then the calibration and the way home.
    fn calibration_sample(
        &mut self,
        s: &SensorSample,
        events: &mut Vec<TrialEvent>,
    ) -> Result<(Action, Option<(f32, f32)>), LearnerError> {
        let now = s.header.stamp_ns;
        let n = self.cfg.calib_readings;
        match self.phase {
            Phase::CalBright => {
                self.bright.push(s.ldr_ohm);
                if self.bright.len() >= n {
                    let turn_ns = (std::f64::consts::PI / self.cfg.turn_radps * 1e9).round() as u64;
                    self.phase = Phase::TurnAway { until_ns: now + turn_ns };
                }
                Ok((Action::Stop, None))
            }
            Phase::TurnAway { until_ns } => {
                if now < until_ns {
                    return Ok((Action::Left, None));
                }
                self.phase = Phase::Settle { until_ns: now + 500_000_000 };
                Ok((Action::Stop, None))
            }
            Phase::Settle { until_ns } => {
                if now >= until_ns {
                    self.phase = Phase::CalDark;
                }
                Ok((Action::Stop, None))
            }
            Phase::CalDark => {
                self.dark.push(s.ldr_ohm);
                if self.dark.len() >= n {
                    self.calib = Some(Calibration::from_readings(&self.bright, &self.dark)?);
                    self.bright = Vec::new();
                    self.dark = Vec::new();
                    let ev = self.event(TrialEventKind::Calibrated, now, 0.0);
                    events.push(ev);
                    self.phase = Phase::ReturnHome { since_ns: now, after_trial: false };
                    self.spin_until_ns = 0;
                }
                Ok((Action::Stop, None))
            }
            // Not a calibration phase ([`Self::handle_sample`] passes none).
            _ => Ok((Action::Stop, None)),
        }
    }

    /// A sample while the learner is in control of the trial that began at `start_ns`: the
    /// trial's timeout, else the input offered to the running action or a bump.
    fn trial_sample(
        &mut self,
        s: &SensorSample,
        start_ns: u64,
        events: &mut Vec<TrialEvent>,
    ) -> Result<(Action, Option<(f32, f32)>), LearnerError> {
        let now = s.header.stamp_ns;
        let t = now.saturating_sub(start_ns) as f64 / 1e9;
        if t >= self.cfg.timeout_s {
            if self.cfg.timeout_as_zero_reward {
                self.agent.reward(0.0, t)?;
            } else {
                self.agent.timeout(t)?;
            }
            self.flight.timed_out = true;
            self.flight.ends.trial_timeout += 1;
            self.flight.time_to_goal_s = self.cfg.timeout_s;
            self.end_trial(now, events);
            return self.handle_sample(s, events);
        }
        self.input(s)?;
        let e = &mut self.flight.ends;
        e.samples += 1;
        e.samples_bumped += u32::from(s.bumped());
        e.samples_ir += u32::from(s.ir_any());
        e.wall_meetings += u32::from(s.bumped() && !self.last_physical);
        let on = self.cfg.bumper_source.on(s);
        let press = on && !self.last_bumped;
        let forward = self.action == Action::Forward;
        let bump = match self.cfg.bumper_reading {
            BumperReading::PressOrForward => press || (on && forward),
            BumperReading::Press => press,
            BumperReading::Level => on,
        };
        if bump {
            let e = &mut self.flight.ends;
            match (press, forward) {
                (true, _) => e.bumper_press += 1,
                (false, true) => e.bumper_contact_forward += 1,
                (false, false) => e.bumper_contact_turn += 1,
            }
            self.agent.bump(t)?;
            self.action = self.start_action(t)?;
        } else if self.offer(t)? == Offer::End {
            self.action = self.start_action(t)?;
        }
        Ok((self.action, None))
    }

    /// Offers the current input to the running action and counts what the agent found.
    fn offer(&mut self, t: f64) -> Result<Offer, LearnerError> {
        let o = self.agent.offer(&self.x, t)?;
        let note = self.agent.last_offer();
        let e = &mut self.flight.ends;
        e.samples_offered += 1;
        e.samples_left_interval += u32::from(note.left_interval);
        if o == Offer::End {
            match note.end {
                Some(AgentEnd::DropWon) => e.drop_won += 1,
                Some(AgentEnd::AllDropped) => e.all_dropped += 1,
                Some(AgentEnd::ActionTimeout) => e.action_timeout += 1,
                None => e.agent_other += 1,
            }
        }
        Ok(o)
    }

    fn orient(
        &mut self,
        s: &SensorSample,
        since_ns: Option<u64>,
        dir: Option<Action>,
        streak: u32,
        events: &mut Vec<TrialEvent>,
    ) -> Result<(Action, Option<(f32, f32)>), LearnerError> {
        let now = s.header.stamp_ns;
        let c = self.calib.ok_or_else(|| LearnerError::Config("no calibration".into()))?;
        let x = c.scale_all(&s.ldr_ohm);
        let since = since_ns.unwrap_or(now);
        let dir = dir.unwrap_or(if x[2] > x[0] { Action::Right } else { Action::Left });
        // Differences between the LDRs do not depend on the ambient level; facing away they
        // are noise only (σ ≈ 0.01 at home), facing the lamp from home about 0.09.
        let facing = x[1] >= x[0].max(x[2]) + ORIENT_MARGIN;
        let streak = if facing { streak + 1 } else { 0 };
        let waited = now.saturating_sub(since) as f64 / 1e9;
        if streak >= 2 || waited >= self.cfg.orient_max_s {
            let plan = self.plan[self.trial];
            self.agent.begin_trial(plan.explore)?;
            self.flight = InFlight::default();
            self.phase = Phase::Trial { start_ns: now };
            let ev = self.event(TrialEventKind::Started, now, 0.0);
            events.push(ev);
            self.span = tracing::info_span!("trial", trial = self.trial, explore = plan.explore, energy = plan.energy);
            self.span.in_scope(|| tracing::debug!(t_s = now as f64 / 1e9, "learner in control"));
            self.input(s)?;
            self.action = self.start_action(0.0)?;
            return Ok((self.action, None));
        }
        self.phase = Phase::Orient { since_ns: Some(since), dir: Some(dir), streak };
        Ok((if facing { Action::Stop } else { dir }, None))
    }

    fn wander(&mut self, s: &SensorSample) -> (f32, f32) {
        let now = s.header.stamp_ns;
        let (f, t) = (self.cfg.forward_mps, self.cfg.turn_wheel_mps);
        let spin = |d: Action| if d == Action::Left { (-t, t) } else { (t, -t) };
        if now < self.spin_until_ns {
            return spin(self.spin_dir);
        }
        let [il, ic, ir] = [s.ir[0] != 0, s.ir[1] != 0, s.ir[2] != 0];
        let [bl, br] = [s.bumper[0] != 0, s.bumper[1] != 0];
        if ic || bl || br {
            let left_side = il || bl;
            let right_side = ir || br;
            self.spin_dir = match (left_side, right_side) {
                (true, false) => Action::Right,
                (false, true) => Action::Left,
                _ => {
                    if self.wander_rng.random::<bool>() {
                        Action::Left
                    } else {
                        Action::Right
                    }
                }
            };
            let [a, b] = self.cfg.wander.spin_s;
            let d = a + (b - a) * self.wander_rng.random::<f64>();
            self.spin_until_ns = now + (d * 1e9).round() as u64;
            return spin(self.spin_dir);
        }
        let v = self.cfg.wander.veer_inner_mps;
        match (il, ir) {
            (true, false) => (f, v),
            (false, true) => (v, f),
            _ => (f, f),
        }
    }
}
