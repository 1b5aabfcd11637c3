//! One run of one treatment: a learner driven through a grid world, trial by trial.
//!
//! # Seeds
//!
//! Run `s` makes one generator, `Pcg64Mcg::seed_from_u64(s)`. Its first `u64` seeds the
//! learner (which keeps its own generator from it); the same generator then makes every
//! draw of the environment (start cells, energy and need). So a run depends only on its
//! seed and settings, never on threads or on the other runs.
//!
//! # Protocols
//!
//! - ZCS: `trials` on-line trials ([`Mode::Explore`]: roulette, GA on), then
//!   `deterministic_fraction x trials` trials in [`Mode::Deterministic`] (greedy, GA off,
//!   reinforcement on). The reported trials are the deterministic phase.
//! - XCS: explore and exploit trials alternate, explore first ([`Mode::Explore`] with the
//!   config's explore policy, then [`Mode::Exploit`]); the reported trials are the exploit ones.

use gridworld::{Environment, Perception, Pos, Problem};
use lcs::{BitInput, Learner, Mode, StepLearner, Xcs, Zcs};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

use super::settings::{GridSystem, Settings};

/// One trial of a run, as kept for the per-trial CSV and the curves.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TrialRow {
    /// Trial index within the run, from 0.
    pub trial: u32,
    /// How the learner decided.
    pub mode: Mode,
    /// Start cell.
    pub start: Pos,
    /// Goal reached: 0 none, 1 food, 2 energy, 3 maintenance.
    pub goal: u8,
    /// Steps taken.
    pub steps: u32,
    /// Reward of the trial.
    pub reward: f64,
    /// Energy at the start (NaN without energy).
    pub energy: f64,
    /// Maintenance need (NaN without need).
    pub need: f64,
    /// Cut off by the step limit.
    pub cut_off: bool,
    /// Classifiers created by covering in the trial.
    pub covers: u32,
    /// Macroclassifiers after the trial.
    pub pop_macro: u32,
    /// Microclassifiers (summed numerosity) after the trial; ZCS keeps no numerosity, so
    /// there it equals the macroclassifiers.
    pub pop_micro: u32,
}

impl TrialRow {
    /// Whether this trial is one the figures report on.
    pub fn reported(&self) -> bool {
        matches!(self.mode, Mode::Exploit | Mode::Deterministic)
    }
}

/// What one run produced.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutput {
    /// The run's seed.
    pub seed: u64,
    /// Every trial, in order.
    pub trials: Vec<TrialRow>,
    /// Environment steps over the whole run.
    pub steps: u64,
    /// Mean specificity of the classifiers matching each state of [`states`] at the end
    /// (`None` where nothing matches).
    pub specificity: Vec<Option<f64>>,
    /// Mean specificity of the macroclassifiers matching each state of [`states`] at the end,
    /// each counted once whatever its numerosity (`None` where nothing matches).
    pub specificity_macro: Vec<Option<f64>>,
    /// Numerosity-weighted mean specificity of \[M\] at every step of the final window's
    /// reported trials, averaged over those steps (each visit of a state counts once).
    pub visit_match_specificity: Option<f64>,
    /// Numerosity-weighted mean specificity of \[A\] at every step of a reported trial of the
    /// final window, averaged over the trial's steps, then over those trials.
    pub visit_action_specificity: Option<f64>,
    /// Numerosity-weighted mean specificity of the whole population at the end.
    pub pop_specificity: f64,
    /// Macroclassifiers at the end.
    pub pop_macro: usize,
}

impl RunOutput {
    /// The reported trials (ZCS deterministic phase, XCS exploit trials), in order.
    pub fn reported(&self) -> impl Iterator<Item = &TrialRow> {
        self.trials.iter().filter(|t| t.reported())
    }
}

/// The learner input for a perception: string bit `i` becomes position `i`.
#[inline]
pub fn to_input(p: Perception) -> BitInput {
    let len = p.len();
    // Perception packs the first bit most significant, BitInput least significant.
    BitInput::from_u64(p.bits().reverse_bits() >> (64 - len), len)
}

/// One state the animat can sense: a start cell and a setting of the internal-state bits.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct State {
    /// The cell.
    pub cell: Pos,
    /// The perception there with these internal bits.
    pub perception: Perception,
}

/// Every (empty cell, internal-state bits) combination of the problem, in cell order then
/// bit order: the states specificity is reported for.
pub fn states(problem: &Problem) -> Vec<State> {
    let extra = problem.kind().extra_bits();
    let env = Environment::new(problem.clone());
    let mut out = Vec::new();
    for cell in env.start_cells() {
        let mut e = env.clone();
        // The internal bits are the last `extra` bits; set them by hand (the key bit cannot
        // be set through a reset).
        let base = match e.reset_with(gridworld::TrialSetup { start: cell, energy: 0.0, need: 0.0 }) {
            Ok(p) => p,
            Err(_) => continue,
        };
        for b in 0..(1u64 << extra) {
            let bits = ((base.bits() >> extra) << extra) | b;
            out.push(State { cell, perception: Perception::new(bits, base.len()) });
        }
    }
    out
}

/// Why a run stopped.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    /// The learner could not be built.
    #[error("learner: {0}")]
    Config(#[from] lcs::ConfigError),
    /// The learner refused a call.
    #[error("learner: {0}")]
    Lcs(#[from] lcs::LcsError),
    /// The environment refused a call.
    #[error("environment: {0}")]
    Env(#[from] gridworld::EnvError),
}

/// Runs one seed of a treatment.
pub fn run(settings: &Settings, problem: &Problem, seed: u64) -> Result<RunOutput, EngineError> {
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let learner_seed: u64 = rng.random();
    let len = problem.perception_len();
    let n_actions = gridworld::ACTIONS;
    match settings.system {
        GridSystem::Zcs => {
            let mut l: Zcs = Zcs::new(settings.zcs.clone(), n_actions, len, learner_seed)?;
            let online = settings.scaled_trials();
            let schedule = |t: usize| if t < online { Mode::Explore } else { Mode::Deterministic };
            let size = |l: &Zcs| (l.population().len(), l.population().len());
            let window = settings.final_window();
            drive(&mut l, problem, settings.total_trials(), window, schedule, &mut rng, seed, size)
        }
        GridSystem::Xcs => {
            let mut l: Xcs = Xcs::new(settings.xcs.clone(), n_actions, len, learner_seed)?;
            let schedule = |t: usize| if t.is_multiple_of(2) { Mode::Explore } else { Mode::Exploit };
            let size = |l: &Xcs| (l.population().len(), l.population().iter().map(|c| c.n as usize).sum());
            let window = settings.final_window();
            drive(&mut l, problem, settings.total_trials(), window, schedule, &mut rng, seed, size)
        }
    }
}

fn goal_code(g: Option<gridworld::Goal>) -> u8 {
    match g {
        None => 0,
        Some(gridworld::Goal::Food) => 1,
        Some(gridworld::Goal::Energy) => 2,
        Some(gridworld::Goal::Maintenance) => 3,
    }
}

/// The mean of the values summed in `sum` over `n` of them (`None` when there are none).
fn mean_of(sum: f64, n: usize) -> Option<f64> {
    (n > 0).then(|| sum / n as f64)
}

/// The specificity of the sets formed over the final window: \[M\] summed per step; \[A\]
/// summed per step, then per trial.
#[derive(Default)]
struct Visits {
    m_sum: f64,
    m_n: usize,
    a_sum: f64,
    a_n: usize,
}

/// Runs one trial in `mode`, adding the specificity of its sets to `visits` when given:
/// (the cover events the learner reports for it, environment steps).
fn run_trial<L: StepLearner<Cond = lcs::Ternary>>(
    learner: &mut L,
    env: &mut Environment,
    rng: &mut Pcg64Mcg,
    mode: Mode,
    mut visits: Option<&mut Visits>,
) -> Result<(u32, u64), EngineError> {
    learner.start_trial();
    let mut p = env.reset(rng);
    let (mut covers, mut steps) = (0, 0u64);
    let (mut trial_a_sum, mut trial_a_n) = (0.0, 0usize);
    loop {
        let a = learner.decide(&to_input(p), mode)?;
        if let Some(v) = visits.as_deref_mut() {
            // After the decision, [M] (covers included) and [A] are this step's sets.
            if let Some(x) = learner.set_specificity(learner.match_set()) {
                v.m_sum += x;
                v.m_n += 1;
            }
            if let Some(x) = learner.set_specificity(learner.action_set()) {
                trial_a_sum += x;
                trial_a_n += 1;
            }
        }
        let out = env.step(a)?;
        let o = if out.done && out.cut_off {
            learner.cut_off(out.reward)?
        } else {
            learner.reward(out.reward, out.done)?
        };
        steps += 1;
        if let Some(tr) = o.trial {
            covers = tr.covers;
        }
        if out.done {
            break;
        }
        p = out.perception;
    }
    if let (Some(v), Some(x)) = (visits, mean_of(trial_a_sum, trial_a_n)) {
        v.a_sum += x;
        v.a_n += 1;
    }
    Ok((covers, steps))
}

/// Runs `trials` trials; the specificity of the sets formed is gathered over the reported
/// trials among the last `window` of them (the final figures' window).
#[allow(clippy::too_many_arguments)]
fn drive<L, S, P>(
    learner: &mut L,
    problem: &Problem,
    trials: usize,
    window: usize,
    schedule: S,
    rng: &mut Pcg64Mcg,
    seed: u64,
    pop_size: P,
) -> Result<RunOutput, EngineError>
where
    L: StepLearner<Cond = lcs::Ternary>,
    S: Fn(usize) -> Mode,
    P: Fn(&L) -> (usize, usize),
{
    let mut env = Environment::new(problem.clone());
    let mut rows = Vec::with_capacity(trials);
    let mut total_steps = 0u64;
    // The first trial of the final window: the `window`-th reported trial from the end.
    let reported: Vec<usize> =
        (0..trials).filter(|&t| matches!(schedule(t), Mode::Exploit | Mode::Deterministic)).collect();
    let window_start = reported.len().checked_sub(window).map_or(0, |k| reported[k]);
    let mut visits = Visits::default();
    for t in 0..trials {
        let mode = schedule(t);
        let gather = t >= window_start && matches!(mode, Mode::Exploit | Mode::Deterministic);
        let (covers, steps) = run_trial(learner, &mut env, rng, mode, gather.then_some(&mut visits))?;
        total_steps += steps;
        let r = env.record();
        let (pop_macro, pop_micro) = pop_size(learner);
        rows.push(TrialRow {
            trial: t as u32,
            mode,
            start: r.start,
            goal: goal_code(r.goal),
            steps: r.steps,
            reward: r.reward,
            energy: r.energy_start.unwrap_or(f64::NAN),
            need: r.need.unwrap_or(f64::NAN),
            cut_off: r.cut_off,
            covers,
            pop_macro: pop_macro as u32,
            pop_micro: pop_micro as u32,
        });
    }
    let states = states(problem);
    let specificity = states.iter().map(|s| learner.match_specificity(&to_input(s.perception))).collect();
    let specificity_macro = states.iter().map(|s| learner.match_specificity_macro(&to_input(s.perception))).collect();
    let st = learner.stats();
    Ok(RunOutput {
        seed,
        trials: rows,
        steps: total_steps,
        specificity,
        specificity_macro,
        visit_match_specificity: mean_of(visits.m_sum, visits.m_n),
        visit_action_specificity: mean_of(visits.a_sum, visits.a_n),
        pop_specificity: st.mean_specificity,
        pop_macro: st.macro_size,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use gridworld::ProblemKind;

    #[test]
    fn input_keeps_string_order() {
        let p = Perception::new(0b1100_0000_0000_0000_0000_0001, 24);
        let x = to_input(p);
        assert_eq!(x.to_string(), p.to_string());
        assert_eq!(x.len(), 24);
    }

    #[test]
    fn states_cover_every_cell_and_bit_setting() {
        let woods1 = Problem::new(ProblemKind::Woods1);
        assert_eq!(states(&woods1).len(), 16);
        // Woods1e: 16 cells x the energy bit; maze5em: 4 combinations of (energy, need) bits.
        let w1e = states(&Problem::new(ProblemKind::Woods1eType1));
        assert_eq!(w1e.len(), 32);
        assert_eq!(w1e[0].perception.bit(24), Some(false));
        assert_eq!(w1e[1].perception.bit(24), Some(true));
        let kd = states(&Problem::new(ProblemKind::KeyDoor));
        assert_eq!(kd.len(), 2 * 16);
    }

    #[test]
    fn same_seed_same_run() {
        let mut s = Settings::xcs(ProblemKind::Woods1);
        s.trials = 30;
        let p = s.check().unwrap();
        let a = run(&s, &p, 3).unwrap();
        let b = run(&s, &p, 3).unwrap();
        // NaN fields (no energy in woods1) defeat ==; the Debug text is exact.
        assert!(format!("{a:?}") == format!("{b:?}"), "same seed, different runs");
        assert_eq!(a.trials.len(), 60);
        assert_eq!(a.reported().count(), 30);
        assert!(a.trials[0].mode == Mode::Explore && a.trials[1].mode == Mode::Exploit);
        assert_eq!(a.steps, a.trials.iter().map(|t| u64::from(t.steps)).sum::<u64>());
        let c = run(&s, &p, 4).unwrap();
        assert!(format!("{:?}", a.trials) != format!("{:?}", c.trials));
    }

    #[test]
    fn every_specificity_reading_is_defined_where_the_classifiers_are() {
        let mut s = Settings::xcs(ProblemKind::Woods1);
        s.trials = 40;
        s.window = 10;
        let p = s.check().unwrap();
        let r = run(&s, &p, 1).unwrap();
        assert_eq!(r.specificity_macro.len(), r.specificity.len());
        for (micro, mac) in r.specificity.iter().zip(&r.specificity_macro) {
            assert_eq!(micro.is_some(), mac.is_some(), "both readings see the same matching classifiers");
        }
        for x in [r.visit_match_specificity, r.visit_action_specificity] {
            assert!(x.is_some_and(|x| (0.0..=1.0).contains(&x)), "{x:?}");
        }
        // ZCS has no numerosity: per state, both readings are the same figure.
        let mut z = Settings::zcs(ProblemKind::Woods1);
        z.trials = 20;
        let zp = z.check().unwrap();
        let zr = run(&z, &zp, 1).unwrap();
        assert_eq!(zr.specificity, zr.specificity_macro);
        assert!(zr.visit_match_specificity.is_some());
    }
}
