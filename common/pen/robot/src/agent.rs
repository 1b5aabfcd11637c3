//! What the trial protocol needs from a learning system: the drop-decision cycle.
//!
//! [`CycleAgent`] is the step API the [`crate::TrialProtocol`] drives once per sensor sample while
//! it is in control. An *action* (a cycle) starts with [`CycleAgent::start_action`]; every
//! later sample is offered with [`CycleAgent::offer`] until the agent says the action ends
//! (then the learner starts the next one on the same sample), a bumper fires
//! ([`CycleAgent::bump`], then a new action on the same sample), the goal is reported
//! ([`CycleAgent::reward`]) or the trial times out ([`CycleAgent::timeout`]). Times are
//! seconds since the trial's start (t' of lcs.md).
//!
//! Implementations: the classifier systems of `lcs` ([`crate::lcs_agent`]) and the tabular
//! Q-learning baseline ([`QLearner`]).
use crate::rng::StreamRng;
use rand::Rng;
use serde::{Deserialize, Serialize};

/// Number of actions: left, forward, right.
pub const N_ACTIONS: usize = 3;

/// The agent's answer to a sample offered during an action.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Offer {
    /// The action goes on.
    Continue,
    /// The action ends; the learner starts the next one on this sample.
    End,
}

/// Why an agent ended an action on an offered sample, where it can say (observability:
/// the run's action-end counts, [`crate::ActionEnds`]).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AgentEnd {
    /// A continue/drop split that the drop set won (by strength, fitness or prediction).
    DropWon,
    /// The continue set was empty: no member of \[A\] matched the sample.
    AllDropped,
    /// The action ran for the action time-out.
    ActionTimeout,
}

/// What the last [`CycleAgent::offer`] found (observability only: the protocol's decisions
/// never depend on it).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct OfferNote {
    /// The sample left the interval of at least one member of \[A\] (the drop set was not
    /// empty).
    pub left_interval: bool,
    /// Why the action ended, if it did and the agent says (`None`: it went on, or the agent
    /// ended it for a reason of its own, such as the Q-learner's change of grid cell).
    pub end: Option<AgentEnd>,
}

/// Statistics an agent reports after a trial (for [`msgs::LearnerStats`]).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct AgentStats {
    /// Macroclassifiers (or table entries visited).
    pub macro_size: u32,
    /// Summed numerosity (or table size).
    pub micro_size: u32,
    /// Covering events so far.
    pub covers: u32,
    /// GA invocations so far.
    pub ga_runs: u32,
    /// Mean prediction error (0 where it does not apply).
    pub mean_error: f32,
    /// Mean generality of the conditions in [0, 1] (0 where it does not apply).
    pub mean_generality: f32,
}

/// An error from the learning system.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("learning system: {0}")]
pub struct AgentError(pub String);

/// A learning system driven through the drop-decision cycle.
pub trait CycleAgent: Send {
    /// A new trial begins (explore or exploit policy for its whole length).
    fn begin_trial(&mut self, explore: bool) -> Result<(), AgentError>;
    /// Starts an action for input `x` at trial time `t_s`; returns the action (0..3).
    fn start_action(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError>;
    /// Offers the next input during the running action.
    fn offer(&mut self, x: &[f64], t_s: f64) -> Result<Offer, AgentError>;
    /// What the last [`CycleAgent::offer`] found (default: nothing known).
    fn last_offer(&self) -> OfferNote {
        OfferNote::default()
    }
    /// A bumper fired: the running action ends.
    fn bump(&mut self, t_s: f64) -> Result<(), AgentError>;
    /// The external reward `r` (undiscounted) arrived at trial time `t_s`; the trial ends.
    fn reward(&mut self, r: f64, t_s: f64) -> Result<(), AgentError>;
    /// The trial timed out at `t_s`; no reward.
    fn timeout(&mut self, t_s: f64) -> Result<(), AgentError>;
    /// The discount rate sigma of the external reward (for the trial record).
    fn sigma(&self) -> f64;
    /// Population or table statistics.
    fn stats(&self) -> AgentStats;
    /// The whole learning state as bytes, for a checkpoint (an error where unsupported).
    fn save_state(&self) -> Result<Vec<u8>, AgentError> {
        Err(AgentError("this learning system has no checkpoint format".into()))
    }
    /// Replaces the learning state with one written by [`CycleAgent::save_state`].
    fn restore_state(&mut self, _bytes: &[u8]) -> Result<(), AgentError> {
        Err(AgentError("this learning system has no checkpoint format".into()))
    }
}

/// Parameters of the tabular Q-learning baseline.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct QConfig {
    /// Bins per LDR input over [0.2, 0.8].
    pub k: usize,
    /// Learning rate.
    pub alpha: f64,
    /// Exploration rate of explore trials (epsilon-greedy); exploit trials are greedy.
    pub epsilon: f64,
    /// Reward discount rate over the trial's elapsed time (as sigma of TCS).
    pub sigma: f64,
    /// Discount rate over an action's duration (as eta of TCS).
    pub eta: f64,
}

impl Default for QConfig {
    fn default() -> Self {
        Self { k: 5, alpha: 0.2, epsilon: 0.1, sigma: 0.05, eta: 0.1 }
    }
}

/// Tabular Q-learning over a fixed grid: `k` bins per scaled LDR input, plus one bit for
/// the energy level (≥ 0.5) when the input has a fourth component.
///
/// Choices (experiments.md only says "tabular Q-learning on a fixed discretisation"):
/// - A decision (one "action" in the records) is taken when the discretised state changes
///   or a bumper fires, so the grid defines the events where X-TCS's drop decision would.
/// - Continuous-time discounting, the same as X-TCS's so only the representation differs:
///   on the next decision `Q(s,a) += α (exp(-η t_i) max_b Q(s',b) - Q(s,a))`, `t_i` the
///   action's duration; at the goal `Q(s,a) += α (exp(-σ t') r - Q(s,a))`; a timed-out
///   action gets no update (as TCS's \[A\] on timeout).
/// - Q starts at 0; ties are broken uniformly at random; explore trials are ε-greedy,
///   exploit trials greedy.
#[derive(Debug, Clone)]
pub struct QLearner {
    cfg: QConfig,
    q: Vec<[f64; N_ACTIONS]>,
    visited: Vec<bool>,
    explore: bool,
    current: Option<(usize, usize, f64)>,
    rng: StreamRng,
}

impl QLearner {
    /// A table for inputs of `dims` components (3 LDRs, or 3 LDRs + energy).
    pub fn new(cfg: QConfig, dims: usize, rng: StreamRng) -> Result<Self, AgentError> {
        if !(2..=64).contains(&cfg.k) {
            return Err(AgentError(format!("q-learning k = {} must be in 2..=64", cfg.k)));
        }
        if !(3..=4).contains(&dims) {
            return Err(AgentError(format!("q-learning needs 3 or 4 inputs, got {dims}")));
        }
        let states = cfg.k.pow(3) * if dims == 4 { 2 } else { 1 };
        Ok(Self {
            q: vec![[0.0; N_ACTIONS]; states],
            visited: vec![false; states],
            cfg,
            explore: true,
            current: None,
            rng,
        })
    }

    /// The state index of an input.
    pub fn state(&self, x: &[f64]) -> usize {
        let k = self.cfg.k;
        let mut s = 0;
        for &v in &x[..3] {
            let f = ((v - 0.2) / 0.6).clamp(0.0, 1.0);
            let b = ((f * k as f64) as usize).min(k - 1);
            s = s * k + b;
        }
        if x.len() > 3 {
            // Energy arrives scaled into [0.2, 0.8]: 0.5 is its midpoint.
            s = s * 2 + usize::from(x[3] >= 0.5);
        }
        s
    }

    /// The table row of a state.
    pub fn q_row(&self, s: usize) -> [f64; N_ACTIONS] {
        self.q[s]
    }

    fn greedy(&mut self, s: usize) -> usize {
        let row = self.q[s];
        let best = row.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        let ties: Vec<usize> = (0..N_ACTIONS).filter(|&a| row[a] == best).collect();
        ties[self.rng.random_range(0..ties.len())]
    }
}

impl CycleAgent for QLearner {
    fn begin_trial(&mut self, explore: bool) -> Result<(), AgentError> {
        self.explore = explore;
        self.current = None;
        Ok(())
    }
    fn start_action(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError> {
        let s = self.state(x);
        if let Some((ps, pa, t0)) = self.current {
            let next = self.q[s].iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let target = (-self.cfg.eta * (t_s - t0)).exp() * next;
            self.q[ps][pa] += self.cfg.alpha * (target - self.q[ps][pa]);
        }
        let a = if self.explore && self.rng.random::<f64>() < self.cfg.epsilon {
            self.rng.random_range(0..N_ACTIONS)
        } else {
            self.greedy(s)
        };
        self.visited[s] = true;
        self.current = Some((s, a, t_s));
        Ok(a)
    }
    fn offer(&mut self, x: &[f64], _t_s: f64) -> Result<Offer, AgentError> {
        match self.current {
            Some((s, _, _)) if s == self.state(x) => Ok(Offer::Continue),
            _ => Ok(Offer::End),
        }
    }
    fn bump(&mut self, _t_s: f64) -> Result<(), AgentError> {
        Ok(())
    }
    fn reward(&mut self, r: f64, t_s: f64) -> Result<(), AgentError> {
        if let Some((s, a, _)) = self.current.take() {
            let target = (-self.cfg.sigma * t_s).exp() * r;
            self.q[s][a] += self.cfg.alpha * (target - self.q[s][a]);
        }
        Ok(())
    }
    fn timeout(&mut self, _t_s: f64) -> Result<(), AgentError> {
        self.current = None;
        Ok(())
    }
    fn sigma(&self) -> f64 {
        self.cfg.sigma
    }
    fn stats(&self) -> AgentStats {
        AgentStats {
            macro_size: self.visited.iter().filter(|&&v| v).count() as u32,
            micro_size: self.q.len() as u32,
            ..AgentStats::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::stream;

    #[test]
    fn bins_and_energy_bit() {
        let q = QLearner::new(QConfig { k: 3, ..QConfig::default() }, 4, stream(1, "q")).unwrap();
        assert_eq!(q.state(&[0.2, 0.2, 0.2, 0.3]), 0);
        assert_eq!(q.state(&[0.2, 0.2, 0.2, 0.7]), 1);
        // 0.8 falls in the top bin; 0.5 in the middle one (bins of 0.2 each).
        assert_eq!(q.state(&[0.8, 0.5, 0.2, 0.3]), (2 * 3 + 1) * 3 * 2);
    }

    #[test]
    fn continuous_time_updates_by_hand() {
        let cfg = QConfig { k: 3, alpha: 0.5, epsilon: 0.0, sigma: 0.1, eta: 0.7 };
        let mut q = QLearner::new(cfg, 3, stream(2, "q")).unwrap();
        q.begin_trial(false).unwrap();
        let x = [0.3, 0.3, 0.3];
        let a = q.start_action(&x, 0.0).unwrap();
        assert_eq!(q.offer(&x, 0.5).unwrap(), Offer::Continue);
        assert_eq!(q.offer(&[0.7, 0.3, 0.3], 0.5).unwrap(), Offer::End);
        q.reward(1000.0, 2.0).unwrap();
        let s = q.state(&x);
        // 0.5 · 1000 · e^{-0.2} = 409.365...
        assert!((q.q_row(s)[a] - 0.5 * 1000.0 * (-0.2f64).exp()).abs() < 1e-9);
        // A predecessor 1 s before gets 0.5 · e^{-0.7} · max Q(s').
        q.begin_trial(false).unwrap();
        let y = [0.7, 0.7, 0.7];
        let b = q.start_action(&y, 0.0).unwrap();
        let _ = q.start_action(&x, 1.0).unwrap();
        let expect = 0.5 * (-0.7f64).exp() * 0.5 * 1000.0 * (-0.2f64).exp();
        assert!((q.q_row(q.state(&y))[b] - expect).abs() < 1e-9);
        // Timeout: no update.
        q.timeout(30.0).unwrap();
        assert!((q.q_row(q.state(&y))[b] - expect).abs() < 1e-9);
    }
}
