//! The classifier systems of `lcs` (TCS, X-TCS over interval conditions) as [`CycleAgent`]s.
//!
//! Times given to `lcs` are seconds since the trial's start (the trial starts at 0), so
//! t' of lcs.md is the time given with the reward. Explore trials run in
//! [`lcs::Mode::Explore`] (roulette, learning, GA); exploit trials in [`lcs::Mode::Exploit`]
//! (deterministic, no learning, as Wilson 1995's exploit trials).
use crate::agent::{AgentEnd, AgentError, AgentStats, CycleAgent, Offer, OfferNote};
use lcs::{Decision, EndReason, Event, Interval, Mode, Persist, TemporalLearner};

/// A temporal classifier system driven through the drop-decision cycle.
#[derive(Debug, Clone)]
pub struct LcsAgent<L> {
    sys: L,
    mode: Mode,
    sigma: f64,
    covers: u32,
    ga_runs: u32,
    note: OfferNote,
}

impl<L> LcsAgent<L>
where
    L: TemporalLearner<Cond = Interval>,
{
    /// Wraps `sys`, whose reward discount rate is `sigma`.
    pub fn new(sys: L, sigma: f64) -> Self {
        Self { sys, mode: Mode::Explore, sigma, covers: 0, ga_runs: 0, note: OfferNote::default() }
    }
    /// The wrapped system.
    pub fn system(&self) -> &L {
        &self.sys
    }
    fn tally(&mut self) {
        if let Some(t) = self.sys.last_trial() {
            self.covers = self.covers.saturating_add(t.covers);
            self.ga_runs = self.ga_runs.saturating_add(t.ga_runs);
        }
    }
}

fn err(e: lcs::LcsError) -> AgentError {
    AgentError(e.to_string())
}

impl<L> CycleAgent for LcsAgent<L>
where
    L: TemporalLearner<Cond = Interval> + Send + Persist,
{
    /// The wrapper's tallies on a first line, then the system's own state (the lcs state
    /// format: versioned, checksummed).
    fn save_state(&self) -> Result<Vec<u8>, AgentError> {
        let mut v = format!("lcs-agent covers {} ga_runs {}\n", self.covers, self.ga_runs).into_bytes();
        self.sys.save(&mut v).map_err(|e| AgentError(e.to_string()))?;
        Ok(v)
    }
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), AgentError> {
        let bad = || AgentError("checkpoint: malformed lcs-agent header".into());
        let nl = bytes.iter().position(|&b| b == b'\n').ok_or_else(bad)?;
        let head = std::str::from_utf8(&bytes[..nl]).map_err(|_| bad())?;
        let f: Vec<&str> = head.split_whitespace().collect();
        if f.len() != 5 || f[0] != "lcs-agent" || f[1] != "covers" || f[3] != "ga_runs" {
            return Err(bad());
        }
        let covers = f[2].parse().map_err(|_| bad())?;
        let ga_runs = f[4].parse().map_err(|_| bad())?;
        self.sys = L::load(&mut &bytes[nl + 1..]).map_err(|e| AgentError(e.to_string()))?;
        self.covers = covers;
        self.ga_runs = ga_runs;
        Ok(())
    }
    fn begin_trial(&mut self, explore: bool) -> Result<(), AgentError> {
        self.mode = if explore { Mode::Explore } else { Mode::Exploit };
        self.sys.start_trial(0.0);
        Ok(())
    }
    fn start_action(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError> {
        self.sys.start_action(x, t_s, self.mode).map_err(err)
    }
    fn offer(&mut self, x: &[f64], t_s: f64) -> Result<Offer, AgentError> {
        let before = self.sys.action_set().len();
        let d = self.sys.offer(x, t_s).map_err(err)?;
        // A split that continue won leaves [A] = continue, smaller than before.
        let (left_interval, end) = match d {
            Decision::Continue => (self.sys.action_set().len() < before, None),
            Decision::End(EndReason::DropWon) => (true, Some(AgentEnd::DropWon)),
            Decision::End(EndReason::AllDropped) => (true, Some(AgentEnd::AllDropped)),
            Decision::End(EndReason::ActionTimeout) => (false, Some(AgentEnd::ActionTimeout)),
            Decision::End(_) => (false, None),
        };
        self.note = OfferNote { left_interval, end };
        Ok(match d {
            Decision::Continue => Offer::Continue,
            Decision::End(_) => Offer::End,
        })
    }
    fn last_offer(&self) -> OfferNote {
        self.note
    }
    fn bump(&mut self, t_s: f64) -> Result<(), AgentError> {
        self.sys.event(Event::Bumper, t_s).map_err(err).map(|_| ())
    }
    fn reward(&mut self, r: f64, t_s: f64) -> Result<(), AgentError> {
        self.sys.event(Event::Reward { r }, t_s).map_err(err)?;
        self.tally();
        Ok(())
    }
    fn timeout(&mut self, t_s: f64) -> Result<(), AgentError> {
        self.sys.event(Event::Timeout, t_s).map_err(err)?;
        self.tally();
        Ok(())
    }
    fn sigma(&self) -> f64 {
        self.sigma
    }
    fn stats(&self) -> AgentStats {
        let s = self.sys.stats();
        AgentStats {
            macro_size: s.macro_size as u32,
            micro_size: s.micro_size as u32,
            covers: self.covers,
            ga_runs: self.ga_runs,
            mean_error: s.mean_error as f32,
            mean_generality: (1.0 - s.mean_specificity) as f32,
        }
    }
}
