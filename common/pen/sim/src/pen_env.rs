//! The pen as a step environment: an outside agent chooses every action, one sensor period
//! at a time (the Gymnasium shape: `reset() → observation`, `step(action) → observation,
//! reward, terminated, truncated`).
//!
//! The whole rig runs unchanged — calibration, orientation, the trial protocol, the return
//! home, the tile monitor's latency — with an `ExternalAgent` (a private [`CycleAgent`] fed
//! by the caller) in the learner's place. The
//! protocol asks its agent for an action in the middle of a tick (the drop-decision cycle
//! is driven by the learner, not by the agent), so the rig runs on a thread of its own and
//! the agent hands each question across a channel and waits for the answer; exactly one of
//! the two threads runs at a time, so a seed fixes the run.
//!
//! Choices (the study has no step API; these are ours):
//! - A *step* is one sensor sample while the learner is in control: the observation is the
//!   learner's input (three scaled LDRs, plus the energy level mapped to [0.2, 0.8] in the
//!   two-objective task), the action (0 left, 1 forward, 2 right) drives the wheels until
//!   the next sample. Choosing the running action continues it; another action ends it
//!   and starts the chosen one on the same sample, as X-TCS's drop decision would.
//! - An *episode* is one trial. The reward is 0 on every step except the last of a trial
//!   that reaches a goal: the time-discounted reward of the study, `r e^{−σ t'}` (σ of the
//!   X-TCS preset), the same figure the trial log records. Reaching a goal (right or
//!   wrong) *terminates*; the 30 s trial timeout *truncates*.
//! - [`PenEnv::reset`] after an episode runs the pen on: the robot wanders (or is
//!   teleported) home and turns to the lamp, and the next trial begins. A reset in the
//!   middle of a trial keeps the running action until the trial ends, then does the same.
//!   A new seed means a new [`PenEnv`].
use crate::agent::{AgentError, AgentStats, CycleAgent, Offer, N_ACTIONS};
use crate::experiment::{build_plan, ExperimentError, RigExperiment};
use crate::rig::{Rig, RigError};
use msgs::{Tile, TrialEventKind};
use std::sync::mpsc::{sync_channel, Receiver, SyncSender};
use std::thread::JoinHandle;

/// Trials planned for one environment (the schedule is drawn up front; a pen that runs out
/// reports [`PenError::Finished`]).
pub const PLANNED_TRIALS: usize = 100_000;

/// Why the environment cannot go on.
#[derive(Debug, Clone, thiserror::Error, PartialEq)]
pub enum PenError {
    /// The experiment config is not runnable.
    #[error("{0}")]
    Config(String),
    /// The rig stopped with an error.
    #[error("the pen stopped: {0}")]
    Rig(String),
    /// An action outside 0..3.
    #[error("action {0} out of range 0..=2 (0 left, 1 forward, 2 right)")]
    BadAction(i64),
    /// `step` before `reset`, or after the episode ended.
    #[error("step without a running episode: call reset first")]
    NoEpisode,
    /// Every planned trial has run.
    #[error("the pen ran all {0} planned trials; make a new environment")]
    Finished(usize),
    /// [`PenEnv::send`] twice, or [`PenEnv::receive`] without a send.
    #[error("send and receive must alternate: {0}")]
    Alternation(&'static str),
}

/// What one [`PenEnv::step`] returns.
#[derive(Debug, Clone, PartialEq)]
pub struct PenStep {
    /// The learner's input at the next decision (at the end of the trial: the last one).
    pub observation: Vec<f64>,
    /// The time-discounted goal reward on the step that reaches a goal, else 0.
    pub reward: f64,
    /// A goal was reached (right or wrong).
    pub terminated: bool,
    /// The trial timed out.
    pub truncated: bool,
    /// Details of the step.
    pub info: StepInfo,
}

/// Details of a step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct StepInfo {
    /// Trial number, from 0.
    pub trial: u32,
    /// Seconds since the trial began (t').
    pub t_s: f64,
    /// A bumper ended the running action on this sample.
    pub bump: bool,
    /// The goal reached at the end of a trial.
    pub goal: Option<Tile>,
    /// The goal was the right one (always, in the one-objective task).
    pub success: bool,
    /// The trial's energy level.
    pub energy: f64,
}

/// A question from the rig thread.
enum Ask {
    /// The learner wants an action for this input.
    Decide { x: Vec<f64>, t_s: f64, bump: bool },
    /// The trial ended (goal or timeout) with this event's figures.
    Ended { info: StepInfo, reward: f64, timed_out: bool },
    /// The rig stopped: finished every planned trial, or failed.
    Stopped(PenError),
}

/// The agent in the learner's place: it asks the environment's caller.
struct ExternalAgent {
    ask: SyncSender<Ask>,
    answer: Receiver<usize>,
    /// The running action.
    running: usize,
    /// An action already chosen for this sample (an offer that ended the running action):
    /// the learner's `start_action` on the same sample takes it without asking again.
    chosen: Option<usize>,
    /// A bumper ended the running action: the next question says so.
    bumped: bool,
    sigma: f64,
}

impl ExternalAgent {
    fn decide(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError> {
        let bump = std::mem::take(&mut self.bumped);
        self.ask.send(Ask::Decide { x: x.to_vec(), t_s, bump }).map_err(|_| AgentError("environment closed".into()))?;
        self.answer.recv().map_err(|_| AgentError("environment closed".into()))
    }
}

impl CycleAgent for ExternalAgent {
    fn begin_trial(&mut self, _explore: bool) -> Result<(), AgentError> {
        self.chosen = None;
        self.bumped = false;
        Ok(())
    }
    fn start_action(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError> {
        self.running = match self.chosen.take() {
            Some(a) => a,
            None => self.decide(x, t_s)?,
        };
        Ok(self.running)
    }
    fn offer(&mut self, x: &[f64], t_s: f64) -> Result<Offer, AgentError> {
        let a = self.decide(x, t_s)?;
        if a == self.running {
            Ok(Offer::Continue)
        } else {
            self.chosen = Some(a);
            Ok(Offer::End)
        }
    }
    fn bump(&mut self, _t_s: f64) -> Result<(), AgentError> {
        self.chosen = None;
        self.bumped = true;
        Ok(())
    }
    fn reward(&mut self, _r: f64, _t_s: f64) -> Result<(), AgentError> {
        Ok(())
    }
    fn timeout(&mut self, _t_s: f64) -> Result<(), AgentError> {
        Ok(())
    }
    fn sigma(&self) -> f64 {
        self.sigma
    }
    fn stats(&self) -> AgentStats {
        AgentStats::default()
    }
}

/// Runs the rig, reporting every trial end, until it finishes, fails or the caller leaves.
fn run_rig(mut rig: Rig, ask: SyncSender<Ask>, stall_limit_s: f64) {
    let mut seen = 0;
    let mut last_progress_s = 0.0;
    let stopped = loop {
        if rig.learner().finished() {
            break PenError::Finished(PLANNED_TRIALS);
        }
        match rig.tick() {
            Ok(()) => {}
            // The agent fails only when the caller has gone away: stop quietly.
            Err(RigError::TrialProtocol(crate::learner::LearnerError::Agent(_))) => return,
            Err(e) => break PenError::Rig(e.to_string()),
        }
        let events = rig.events();
        if seen < events.len() {
            last_progress_s = rig.sim_time_s();
        } else if rig.sim_time_s() - last_progress_s > stall_limit_s {
            break PenError::Rig(format!("no trial event for {stall_limit_s} s of simulated time"));
        }
        while seen < events.len() {
            let e = events[seen];
            seen += 1;
            if e.kind() != TrialEventKind::Ended {
                continue;
            }
            let goal = Tile::from_code(e.goal).filter(|t| *t != Tile::None);
            let info = StepInfo {
                trial: e.trial,
                t_s: f64::from(e.time_to_goal_s),
                bump: false,
                goal,
                success: e.success != 0,
                energy: f64::from(e.energy),
            };
            let ended = Ask::Ended { info, reward: f64::from(e.reward), timed_out: goal.is_none() };
            if ask.send(ended).is_err() {
                return;
            }
        }
    };
    let _ = ask.send(Ask::Stopped(stopped));
}

/// The pen as a step environment (see the module docs).
pub struct PenEnv {
    asks: Receiver<Ask>,
    answers: SyncSender<usize>,
    thread: Option<JoinHandle<()>>,
    in_episode: bool,
    last: Vec<f64>,
    running: usize,
    trial: u32,
    energy: f64,
    stopped: Option<PenError>,
    dims: usize,
    /// An action was sent and its step not yet received.
    awaiting: bool,
}

impl std::fmt::Debug for PenEnv {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("PenEnv").field("trial", &self.trial).field("in_episode", &self.in_episode).finish()
    }
}

impl PenEnv {
    /// The pen of `cfg` (its task, protocol and simulation; its learning system is replaced
    /// by the caller) with every stream from `seed`. `cfg.xtcs.sigma` discounts the reward.
    pub fn new(cfg: &RigExperiment, seed: u64) -> Result<Self, PenError> {
        let mut cfg = cfg.clone();
        cfg.trials = PLANNED_TRIALS;
        cfg.capture.clear();
        let (ask_tx, asks) = sync_channel(1);
        let (answers, answer_rx) = sync_channel(1);
        let agent = ExternalAgent {
            ask: ask_tx.clone(),
            answer: answer_rx,
            running: 1,
            chosen: None,
            bumped: false,
            sigma: cfg.xtcs.sigma,
        };
        let plan = build_plan(&cfg, seed);
        let protocol =
            crate::learner::ProtocolConfig { task: cfg.task, teleport_home: cfg.teleport_home, ..cfg.protocol.clone() };
        let rig = Rig::new(cfg.sim.clone(), protocol, Box::new(agent), plan, seed)
            .map_err(|e| PenError::Config(ExperimentError::Rig(e).to_string()))?;
        let stall_limit_s = cfg.protocol.timeout_s + 3600.0;
        let thread = std::thread::Builder::new()
            .name("lcsbot-pen".into())
            .spawn(move || run_rig(rig, ask_tx, stall_limit_s))
            .map_err(|e| PenError::Rig(format!("cannot start the pen's thread: {e}")))?;
        let dims = match cfg.task {
            crate::schedule::Task::One => 3,
            crate::schedule::Task::Two => 4,
        };
        Ok(Self {
            asks,
            answers,
            thread: Some(thread),
            in_episode: false,
            last: Vec::new(),
            running: 1,
            trial: 0,
            energy: 0.5,
            stopped: None,
            dims,
            awaiting: false,
        })
    }

    /// Length of an observation: 3 (one objective) or 4 (two).
    pub fn observation_len(&self) -> usize {
        self.dims
    }

    fn next(&mut self) -> Result<Ask, PenError> {
        if let Some(e) = &self.stopped {
            return Err(e.clone());
        }
        match self.asks.recv() {
            Ok(Ask::Stopped(e)) => {
                self.stopped = Some(e.clone());
                Err(e)
            }
            Ok(other) => Ok(other),
            Err(_) => {
                let e = PenError::Rig("the pen's thread is gone".into());
                self.stopped = Some(e.clone());
                Err(e)
            }
        }
    }

    fn answer(&mut self, a: usize) -> Result<(), PenError> {
        self.answers.send(a).map_err(|_| PenError::Rig("the pen's thread is gone".into()))
    }

    /// Runs the pen to the first decision of the next trial and returns its observation
    /// (with the trial's number and energy in the info).
    pub fn reset(&mut self) -> Result<(Vec<f64>, StepInfo), PenError> {
        if self.awaiting {
            self.receive()?;
        }
        // A trial in flight runs out on its running action: the question pending since the
        // last step gets it, and so does every later one until the trial ends.
        if self.in_episode {
            let a = self.running;
            self.answer(a)?;
        }
        while self.in_episode {
            match self.next()? {
                Ask::Decide { .. } => {
                    let a = self.running;
                    self.answer(a)?;
                }
                Ask::Ended { info, .. } => {
                    self.in_episode = false;
                    self.trial = info.trial + 1;
                }
                Ask::Stopped(e) => return Err(e),
            }
        }
        loop {
            match self.next()? {
                Ask::Decide { x, t_s, bump } => {
                    self.in_episode = true;
                    self.last = x.clone();
                    let energy = if self.dims == 4 { (x[3] - 0.2) / 0.6 } else { 0.5 };
                    self.energy = energy;
                    let info = StepInfo { trial: self.trial, t_s, bump, energy, ..StepInfo::default() };
                    return Ok((x, info));
                }
                Ask::Ended { info, .. } => self.trial = info.trial + 1,
                Ask::Stopped(e) => return Err(e),
            }
        }
    }

    /// Drives the wheels with `action` until the next decision or the end of the trial:
    /// [`PenEnv::send`] then [`PenEnv::receive`].
    pub fn step(&mut self, action: i64) -> Result<PenStep, PenError> {
        self.send(action)?;
        self.receive()
    }

    /// The first half of [`PenEnv::step`]: hands `action` to the pen, whose thread then runs
    /// on to the next decision while the caller does something else — a batch of pens sends
    /// to every pen before it receives from any, so the pens run side by side. Each pen still
    /// runs alone against its own agent, so its stream is the same as with `step`.
    pub fn send(&mut self, action: i64) -> Result<(), PenError> {
        if !(0..N_ACTIONS as i64).contains(&action) {
            return Err(PenError::BadAction(action));
        }
        if !self.in_episode {
            return Err(PenError::NoEpisode);
        }
        if self.awaiting {
            return Err(PenError::Alternation("an action is on its way; receive its step first"));
        }
        self.running = action as usize;
        self.answer(action as usize)?;
        self.awaiting = true;
        Ok(())
    }

    /// The second half of [`PenEnv::step`]: waits for the pen to reach its next decision or
    /// the end of the trial. Call once after each [`PenEnv::send`].
    pub fn receive(&mut self) -> Result<PenStep, PenError> {
        if !std::mem::take(&mut self.awaiting) {
            return Err(PenError::Alternation("nothing sent; send an action first"));
        }
        match self.next()? {
            Ask::Decide { x, t_s, bump } => {
                self.last = x.clone();
                let info = StepInfo { trial: self.trial, t_s, bump, energy: self.energy, ..StepInfo::default() };
                Ok(PenStep { observation: x, reward: 0.0, terminated: false, truncated: false, info })
            }
            Ask::Ended { info, reward, timed_out } => {
                self.in_episode = false;
                self.trial = info.trial + 1;
                let observation = self.last.clone();
                Ok(PenStep { observation, reward, terminated: !timed_out, truncated: timed_out, info })
            }
            Ask::Stopped(e) => Err(e),
        }
    }
}

impl Drop for PenEnv {
    fn drop(&mut self) {
        // Closing both ends makes the agent's waiting question or answer fail, which stops
        // the rig thread.
        let (dead_tx, _) = sync_channel(0);
        self.answers = dead_tx;
        let (_, dead_rx) = sync_channel(0);
        self.asks = dead_rx;
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}
