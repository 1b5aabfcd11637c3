//! End-to-end check of the simulated task with a hand-written controller: the task is
//! solvable through the learner protocol and nothing reaches a goal faster than the
//! computed optimal band allows.
use arena::agent::{AgentError, AgentStats, CycleAgent, Offer};
use arena::rig::Rig;
use arena::rng::stream;
use arena::{optimal_band, plan, Alternation, ProtocolConfig, SimConfig, Task};

/// Phototaxis to the lamp; at the wall, a quarter turn toward the goal for the energy
/// level (left to black below 0.5, right to white above), then straight on.
struct Oracle {
    phase: u8,
    turn_until: f64,
    current: usize,
}

impl Oracle {
    fn decide(&mut self, x: &[f64], t: f64) -> usize {
        let to_black = x.get(3).is_none_or(|&e| e < 0.5);
        match self.phase {
            // Forward unless a side LDR is clearly brighter (hysteresis against the noise).
            0 => {
                if x[0] > x[1] + 0.02 && x[0] >= x[2] {
                    0
                } else if x[2] > x[1] + 0.02 {
                    2
                } else {
                    1
                }
            }
            _ if t < self.turn_until => {
                if to_black {
                    0
                } else {
                    2
                }
            }
            _ => 1,
        }
    }
}

impl CycleAgent for Oracle {
    fn begin_trial(&mut self, _explore: bool) -> Result<(), AgentError> {
        self.phase = 0;
        Ok(())
    }
    fn start_action(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError> {
        self.current = self.decide(x, t_s);
        Ok(self.current)
    }
    fn offer(&mut self, x: &[f64], t_s: f64) -> Result<Offer, AgentError> {
        Ok(if self.decide(x, t_s) == self.current { Offer::Continue } else { Offer::End })
    }
    fn bump(&mut self, t_s: f64) -> Result<(), AgentError> {
        if self.phase == 0 {
            self.phase = 1;
            // About a quarter turn at 1.5 rad/s.
            self.turn_until = t_s + 1.05;
        }
        Ok(())
    }
    fn reward(&mut self, _r: f64, _t_s: f64) -> Result<(), AgentError> {
        Ok(())
    }
    fn timeout(&mut self, _t_s: f64) -> Result<(), AgentError> {
        Ok(())
    }
    fn sigma(&self) -> f64 {
        0.05
    }
    fn stats(&self) -> AgentStats {
        AgentStats::default()
    }
}

fn run(task: Task, n: usize, seed: u64) -> Vec<arena::ArenaTrial> {
    let agent = Oracle { phase: 0, turn_until: 0.0, current: 1 };
    let proto = ProtocolConfig { task, teleport_home: true, ..ProtocolConfig::default() };
    let trials = plan(task, Alternation::Alternate, n, &mut stream(seed, "schedule"));
    let mut rig = Rig::new(SimConfig::default(), proto, Box::new(agent), trials, seed).unwrap();
    rig.run_trials(n).unwrap()
}

#[test]
fn a_hand_written_controller_solves_both_tasks_no_faster_than_the_optimum() {
    let (lo, hi) = optimal_band(&SimConfig::default());
    for task in [Task::One, Task::Two] {
        let recs = run(task, 24, 3);
        let ok = recs.iter().filter(|r| r.success).count();
        for r in recs.iter().filter(|r| !r.success) {
            eprintln!("  miss: {r:?}");
        }
        let times: Vec<f64> = recs.iter().filter(|r| r.success).filter_map(|r| r.time_to_goal_s).collect();
        let min = times.iter().cloned().fold(f64::INFINITY, f64::min);
        eprintln!("{task:?}: {ok}/24 successes, time to goal {min:.2} s at best, band [{lo:.2}, {hi:.2}]");
        assert!(ok >= 21, "{task:?}: only {ok}/24 successes");
        for t in &times {
            assert!(*t >= lo, "{task:?}: reached the goal in {t} s, below the optimal {lo} s");
        }
        // The detour via the lamp costs a few seconds over the straight line.
        assert!(min < hi + 6.0, "{task:?}: best time {min} s");
    }
}
