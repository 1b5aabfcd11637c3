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
//!    starts on the same sample. A bumper event is a pressed bumper on a sample where the
//!    bumpers were released on the previous sample, or where the running action is forward
//!    (*choice*: a turn begun against a wall is not ended by the contact that lingers while
//!    the wheels spin down).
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
use crate::agent::{AgentError, CycleAgent, Offer};
use crate::calib::{Calibration, CalibrationError};
use crate::rng::StreamRng;
use crate::schedule::{Task, TrialPlan};
use crate::world::Turn;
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

#[derive(Debug, Clone, Copy, PartialEq)]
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

#[derive(Debug, Clone, Copy, Default)]
struct InFlight {
    actions: u32,
    goal: Option<Tile>,
    success: bool,
    reward: f64,
    time_to_goal_s: f64,
    timed_out: bool,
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
    last_bumped: bool,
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
            last_bumped: false,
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
        self.last_bumped = s.bumped();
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
        Action::from_learner_index(a).ok_or_else(|| LearnerError::Agent(AgentError(format!("action {a} out of range"))))
    }

    fn handle_sample(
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
            Phase::ReturnHome { .. } => {
                if self.cfg.teleport_home {
                    Ok((Action::Stop, None))
                } else {
                    Ok((Action::Wheels, Some(self.wander(s))))
                }
            }
            Phase::Orient { since_ns, dir, streak } => self.orient(s, since_ns, dir, streak, events),
            Phase::Trial { start_ns } => {
                let t = now.saturating_sub(start_ns) as f64 / 1e9;
                if t >= self.cfg.timeout_s {
                    if self.cfg.timeout_as_zero_reward {
                        self.agent.reward(0.0, t)?;
                    } else {
                        self.agent.timeout(t)?;
                    }
                    self.flight.timed_out = true;
                    self.flight.time_to_goal_s = self.cfg.timeout_s;
                    self.end_trial(now, events);
                    return self.handle_sample(s, events);
                }
                self.input(s)?;
                let bump = s.bumped() && (!self.last_bumped || self.action == Action::Forward);
                if bump {
                    self.agent.bump(t)?;
                    self.action = self.start_action(t)?;
                } else if self.agent.offer(&self.x, t)? == Offer::End {
                    self.action = self.start_action(t)?;
                }
                Ok((self.action, None))
            }
            Phase::Done => Ok((Action::Stop, None)),
        }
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
