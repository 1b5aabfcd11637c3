//! The optimum by breadth-first search over the map.
//!
//! # How it is computed
//!
//! 1. **Per goal**: a breadth-first search over (cell, key bit) from every
//!    start cell gives the fewest steps to *enter* each goal. Other goal cells
//!    end the trial, so paths cannot cross them; rocks block; the torus wraps.
//!    For key-door and carry-flag the food figure is via the key (start → K →
//!    F), since only that path pays 1000.
//! 2. **Arrival steps**: a layered search up to the step limit gives, for
//!    every start, every step count `k` at which each goal can be entered
//!    (with either key bit). Wasting steps is allowed (bumping a rock,
//!    stepping back and forth), which matters when the energy must first fall
//!    below a threshold.
//! 3. **Trial mix**: for each start (uniform) and each draw of the problem
//!    (e uniform in [0, 1] for woods1e; the four equally likely (m, e) halves
//!    for woods1em / maze5em, m entering only through its bit), the optimal
//!    policy — knowing e exactly, the best any learner can do — picks the
//!    (goal, k) that maximises [`Problem::target_payoff`] at the energy of
//!    arrival ([`Problem::energy_at_step`], so the move cost and the charge
//!    order count), then the fewest steps. (A learner sees only the energy
//!    bit; near the threshold, where the bit flips on the way, it may need a
//!    step more than this policy, so the figure is a bound it can approach.) The expectation over e is exact:
//!    the choice and the payoff are piecewise linear in e with breaks only at
//!    `c*j`, `0.5 + c*j` and `(1 + c*j)/2`, so the integral is the sum of
//!    midpoint values times interval lengths.
//! 4. **Reward**: the optimal mean reward is the actual [`Problem::payoff`]
//!    of that policy. For woods1e-type3 the policy is "the goal correct at
//!    arrival, by the shortest way" (≈ 750, as the spec says); the truly
//!    reward-maximising policy within the step limit (wander until e has
//!    burnt down, then enter E) is reported apart as [`Optimum::reward_max`]:
//!    that is the deception. For every other problem the two coincide.
//!
//! A start from which no goal can be entered within the limit counts as a
//! cut-off trial (steps = limit, reward 0) and in `cut_off_fraction`.

use serde::{Deserialize, Serialize};

use crate::map::Pos;
use crate::problem::{Goal, Problem};
use crate::world::World;

/// Fewest steps to one goal.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct GoalOptimum {
    /// The goal.
    pub goal: Goal,
    /// Mean fewest steps over the start cells that can reach it.
    pub steps_mean: f64,
    /// Start cells that can reach it.
    pub reachable: usize,
    /// Fewest steps from each start cell (`None`: unreachable), start-cell order.
    pub steps: Vec<Option<u32>>,
    /// Whether the figure is via the key (key-door, carry-flag food).
    pub via_key: bool,
}

/// The optimum from one start cell, averaged over the problem's draws.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StartOptimum {
    /// The start cell.
    pub start: Pos,
    /// Expected optimal steps.
    pub steps_mean: f64,
    /// Expected reward of the optimal policy.
    pub reward_mean: f64,
}

/// The reward-maximising policy's figures (differs from the optimum only
/// for woods1e-type3).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardBound {
    /// Expected best reward within the step limit.
    pub reward_mean: f64,
    /// Expected steps of that policy.
    pub steps_mean: f64,
}

/// The optimum of a problem (see the module docs for how it is computed).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Optimum {
    /// Mean optimal steps over the trial mix.
    pub steps_mean: f64,
    /// Mean reward of the optimal policy over the trial mix.
    pub reward_mean: f64,
    /// Fewest steps per goal.
    pub per_goal: Vec<GoalOptimum>,
    /// Per start cell (row-major start-cell order).
    pub per_start: Vec<StartOptimum>,
    /// The reward-maximising policy (the type3 deception).
    pub reward_max: RewardBound,
    /// Fraction of the trial mix that cannot reach a goal within the limit.
    pub cut_off_fraction: f64,
}

impl Optimum {
    /// The spec's combined score of measured mean reward and steps against
    /// this optimum: `((R_av / R_opt) + ((S_opt - |S_opt - S_av|) / S_opt)) / 2`.
    pub fn performance(&self, reward_av: f64, steps_av: f64) -> f64 {
        performance(reward_av, steps_av, self.reward_mean, self.steps_mean)
    }
}

/// The combined performance score of the spec.
pub fn performance(reward_av: f64, steps_av: f64, reward_opt: f64, steps_opt: f64) -> f64 {
    ((reward_av / reward_opt) + ((steps_opt - (steps_opt - steps_av).abs()) / steps_opt)) / 2.0
}

/// Entry steps of one (goal, key bit at arrival), sorted ascending.
struct Arrivals {
    goal: Goal,
    key: bool,
    ks: Vec<u32>,
}

/// Layered search from `start`: every step count at which a goal can be entered.
///
/// `horizon` caps the search: with a move cost c the payoffs stop changing
/// once the energy has burnt to 0 (after at most 1/c + 2 steps), and without
/// a cost only the first arrival of each kind matters, so the search also
/// stops once the reachable set repeats (period 1 or 2).
fn arrivals(world: &World, start: u32, horizon: u32, stop_when_periodic: bool) -> Vec<Arrivals> {
    let n = world.tiles.len();
    let state = |cell: u32, key: bool| cell as usize * 2 + usize::from(key);
    let mut out: Vec<Arrivals> = Vec::new();
    let mut active = vec![(start, false)];
    let mut seen = vec![false; 2 * n];
    let mut prev: Vec<(u32, bool)> = Vec::new();
    for k in 1..=horizon {
        let mut next = Vec::with_capacity(active.len());
        for &(cell, key) in &active {
            for a in 0..8 {
                let t = world.transition(cell, key, a);
                if let Some(goal) = t.goal {
                    match out.iter_mut().find(|x| x.goal == goal && x.key == t.key) {
                        Some(x) => {
                            if x.ks.last() != Some(&k) {
                                x.ks.push(k);
                            }
                        }
                        None => out.push(Arrivals { goal, key: t.key, ks: vec![k] }),
                    }
                } else if !seen[state(t.cell, t.key)] {
                    seen[state(t.cell, t.key)] = true;
                    next.push((t.cell, t.key));
                }
            }
        }
        for &(c, kb) in &next {
            seen[state(c, kb)] = false;
        }
        if next.is_empty() {
            break;
        }
        if stop_when_periodic {
            let mut sorted = next.clone();
            sorted.sort_unstable();
            let mut cur = active.clone();
            cur.sort_unstable();
            if sorted == prev || sorted == cur {
                break;
            }
            prev = cur;
        }
        active = next;
    }
    out
}

/// Fewest steps from `start` to enter `goal` (with the key when `need_key`).
fn bfs(world: &World, start: u32, goal: Goal, need_key: bool) -> Option<u32> {
    let n = world.tiles.len();
    let mut dist = vec![u32::MAX; 2 * n];
    let mut queue = std::collections::VecDeque::new();
    dist[start as usize * 2] = 0;
    queue.push_back((start, false));
    while let Some((cell, key)) = queue.pop_front() {
        let d = dist[cell as usize * 2 + usize::from(key)];
        for a in 0..8 {
            let t = world.transition(cell, key, a);
            match t.goal {
                Some(g) if g == goal && (t.key || !need_key) => return Some(d + 1),
                Some(_) => {}
                None => {
                    let s = t.cell as usize * 2 + usize::from(t.key);
                    if dist[s] == u32::MAX {
                        dist[s] = d + 1;
                        queue.push_back((t.cell, t.key));
                    }
                }
            }
        }
    }
    None
}

/// One draw of the trial mix: weight, e range, m value.
struct Draw {
    weight: f64,
    e_lo: f64,
    e_hi: f64,
    m: f64,
}

/// Outcome of the best choice: (steps, actual reward) for the target policy
/// and for the reward-maximising one; `None` when nothing is reachable.
fn best(problem: &Problem, arr: &[Arrivals], e0: f64, m: f64) -> Option<((u32, f64), (u32, f64))> {
    // (ranking payoff, steps, actual payoff)
    let mut target: Option<(f64, u32, f64)> = None;
    let mut maxed: Option<(f64, u32, f64)> = None;
    let better = |cand: (f64, u32, f64), cur: Option<(f64, u32, f64)>| match cur {
        None => true,
        Some(c) => cand.0 > c.0 || (cand.0 == c.0 && (cand.1 < c.1 || (cand.1 == c.1 && cand.2 > c.2))),
    };
    for a in arr {
        let ks = &a.ks;
        let e_at = |k: u32| problem.energy_at_step(e0, k);
        // Each payoff is monotone in k, so the best k is the first, the last,
        // or the first past a threshold (bit flip, or energy reaching 0).
        let flip = ks.partition_point(|&k| e_at(k) > 0.5);
        let zero = ks.partition_point(|&k| e_at(k) > 0.0);
        for idx in [0, ks.len() - 1, flip, zero] {
            let Some(&k) = ks.get(idx) else { continue };
            let e = e_at(k);
            let actual = problem.payoff(a.goal, a.key, e, m);
            let t = (problem.target_payoff(a.goal, a.key, e, m), k, actual);
            if better(t, target) {
                target = Some(t);
            }
            let x = (actual, k, actual);
            if better(x, maxed) {
                maxed = Some(x);
            }
        }
    }
    Some(((target?.1, target?.2), (maxed?.1, maxed?.2)))
}

/// Points in (lo, hi) where the optimal choice or its payoff can change.
fn breakpoints(lo: f64, hi: f64, cost: f64, limit: u32) -> Vec<f64> {
    let mut pts = vec![lo, hi, 0.5];
    if cost > 0.0 {
        // Beyond c*j > 1 every break falls outside [0, 1].
        let j_max = (2 * (u64::from(limit) + 1)).min((1.0 / cost).ceil() as u64 + 1);
        for j in 0..=j_max {
            let cj = cost * j as f64;
            pts.extend([cj, 0.5 + cj, (1.0 + cj) / 2.0]);
        }
    }
    pts.retain(|p| *p >= lo && *p <= hi);
    pts.sort_by(f64::total_cmp);
    pts.dedup_by(|a, b| (*a - *b).abs() < 1e-12);
    pts
}

/// The optimum of `problem`: see the module docs.
pub fn optimum(problem: &Problem) -> Optimum {
    let world = World::new(problem);
    let kind = problem.kind();
    let limit = problem.step_limit();

    let per_goal = kind
        .goals()
        .iter()
        .map(|&goal| {
            let via_key = kind.has_key() && goal == crate::problem::Goal::Food;
            let steps: Vec<Option<u32>> = world.starts.iter().map(|&s| bfs(&world, s, goal, via_key)).collect();
            let reached: Vec<u32> = steps.iter().flatten().copied().collect();
            let steps_mean = if reached.is_empty() {
                f64::NAN
            } else {
                reached.iter().map(|&d| f64::from(d)).sum::<f64>() / reached.len() as f64
            };
            GoalOptimum { goal, steps_mean, reachable: reached.len(), steps, via_key }
        })
        .collect();

    let draws: Vec<Draw> = if kind.has_need() {
        // m enters the payoffs only through its bit, so one value per half is exact.
        [(0.25, 0.0, 0.5), (0.25, 0.5, 1.0), (0.75, 0.0, 0.5), (0.75, 0.5, 1.0)]
            .into_iter()
            .map(|(m, e_lo, e_hi)| Draw { weight: 0.25, e_lo, e_hi, m })
            .collect()
    } else if kind.has_energy() {
        vec![Draw { weight: 1.0, e_lo: 0.0, e_hi: 1.0, m: 0.0 }]
    } else {
        // No energy: a single degenerate draw; e is never looked at.
        vec![Draw { weight: 1.0, e_lo: 0.0, e_hi: 0.0, m: 0.0 }]
    };

    let cost = problem.move_cost();
    let horizon =
        if cost > 0.0 { limit.min((1.0 / cost).ceil().min(f64::from(u32::MAX - 2)) as u32 + 2) } else { limit };
    let mut per_start = Vec::with_capacity(world.starts.len());
    let (mut bound_r, mut bound_s, mut cut) = (0.0, 0.0, 0.0);
    for &s in &world.starts {
        let arr = arrivals(&world, s, horizon, cost == 0.0);
        let (mut steps, mut reward) = (0.0, 0.0);
        for d in &draws {
            let mut pieces: Vec<(f64, f64)> = Vec::new(); // (e, weight)
            if d.e_hi > d.e_lo {
                let pts = breakpoints(d.e_lo, d.e_hi, cost, limit);
                let span = d.e_hi - d.e_lo;
                pieces.extend(pts.windows(2).map(|w| ((w[0] + w[1]) / 2.0, (w[1] - w[0]) / span)));
            } else {
                pieces.push((d.e_lo, 1.0));
            }
            for (e, w) in pieces {
                let w = w * d.weight;
                match best(problem, &arr, e, d.m) {
                    Some(((k, r), (kb, rb))) => {
                        steps += w * f64::from(k);
                        reward += w * r;
                        bound_s += w * f64::from(kb);
                        bound_r += w * rb;
                    }
                    None => {
                        steps += w * f64::from(limit);
                        bound_s += w * f64::from(limit);
                        cut += w;
                    }
                }
            }
        }
        per_start.push(StartOptimum { start: world.pos(s), steps_mean: steps, reward_mean: reward });
    }
    let n = world.starts.len() as f64;
    Optimum {
        steps_mean: per_start.iter().map(|p| p.steps_mean).sum::<f64>() / n,
        reward_mean: per_start.iter().map(|p| p.reward_mean).sum::<f64>() / n,
        per_goal,
        per_start,
        reward_max: RewardBound { reward_mean: bound_r / n, steps_mean: bound_s / n },
        cut_off_fraction: cut / n,
    }
}
