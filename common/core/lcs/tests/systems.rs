//! Whole-system tests through the public API: determinism, save/load
//! continuation, the numerosity bound, learning, and input errors.

use lcs::{
    BitInput, Decision, EndReason, Event, Interval, LcsError, Learner, Mode, Persist, StateError, StepLearner, Tcs,
    TcsConfig, TemporalLearner, Ternary, Xcs, XcsConfig, Xtcs, XtcsConfig, Zcs, ZcsConfig,
};

/// A corridor of 8 cells; the perception is the cell index in 3 bits, a
/// parity bit and 20 noise bits from the test's own generator (24 bits);
/// action 1 moves right, 0 left; reward 1000 at the right end.
struct Corridor {
    pos: usize,
    noise: u64,
    mask: u64,
}

impl Corridor {
    fn new(seed: u64) -> Self {
        Corridor { pos: 0, noise: seed | 1, mask: 0xfffff }
    }
    fn clean(seed: u64) -> Self {
        Corridor { mask: 0, ..Self::new(seed) }
    }
    fn perceive(&mut self) -> BitInput {
        self.noise ^= self.noise << 13;
        self.noise ^= self.noise >> 7;
        self.noise ^= self.noise << 17;
        let bits = (self.pos as u64) | (((self.pos % 2) as u64) << 3) | ((self.noise & self.mask) << 4);
        BitInput::from_u64(bits, 24)
    }
    fn step(&mut self, a: usize) -> (f64, bool) {
        if a % 2 == 1 {
            self.pos += 1;
        } else {
            self.pos = self.pos.saturating_sub(1);
        }
        if self.pos == 7 {
            (1000.0, true)
        } else {
            (0.0, false)
        }
    }
}

/// Runs `trials` trials (explore/exploit alternating) and returns the chosen
/// actions; checks the numerosity bound after every step.
fn drive<L: StepLearner<Cond = Ternary>>(
    sys: &mut L,
    env: &mut Corridor,
    trials: u32,
    n_max: u64,
    first: u32,
) -> Vec<usize> {
    let mut actions = Vec::new();
    for k in first..first + trials {
        env.pos = (k as usize * 3) % 7;
        sys.start_trial();
        let mode = if k.is_multiple_of(2) { Mode::Explore } else { Mode::Exploit };
        for t in 0..30 {
            let x = env.perceive();
            let a = sys.decide(&x, mode).unwrap();
            actions.push(a);
            let (r, done) = env.step(a);
            sys.reward(r, done || t == 29).unwrap();
            assert!(sys.stats().micro_size <= n_max, "numerosity above N");
            if done {
                break;
            }
        }
    }
    actions
}

fn xcs(seed: u64, n: usize) -> Xcs {
    Xcs::new(XcsConfig { n, ..XcsConfig::default() }, 2, 24, seed).unwrap()
}

#[test]
fn xcs_numerosity_never_exceeds_n() {
    for cfg in [
        XcsConfig { n: 40, ..Default::default() },
        XcsConfig {
            n: 40,
            as_subsumption: true,
            selection: lcs::Selection::Tournament,
            gradient: true,
            ..Default::default()
        },
    ] {
        let mut s: Xcs = Xcs::new(cfg, 2, 24, 3).unwrap();
        drive(&mut s, &mut Corridor::new(5), 300, 40, 0);
        assert_eq!(s.stats().micro_size, s.population().iter().map(|c| c.n as u64).sum::<u64>());
        assert_eq!(s.stats().micro_size, 40);
    }
}

#[test]
fn same_seed_same_run_different_seed_differs() {
    let (mut a, mut b, mut c) = (xcs(11, 200), xcs(11, 200), xcs(12, 200));
    let ra = drive(&mut a, &mut Corridor::new(1), 200, 200, 0);
    let rb = drive(&mut b, &mut Corridor::new(1), 200, 200, 0);
    let rc = drive(&mut c, &mut Corridor::new(1), 200, 200, 0);
    assert_eq!(ra, rb);
    assert_eq!(a, b);
    assert_eq!(a.dump(), b.dump());
    assert_ne!(a.dump(), c.dump());
    assert_ne!(ra, rc, "another seed chose the same actions");
    let mut za: Zcs = Zcs::new(ZcsConfig::default(), 2, 24, 4).unwrap();
    let mut zb: Zcs = Zcs::new(ZcsConfig::default(), 2, 24, 4).unwrap();
    assert_eq!(drive(&mut za, &mut Corridor::new(2), 100, 400, 0), drive(&mut zb, &mut Corridor::new(2), 100, 400, 0));
    assert_eq!(za, zb);
}

#[test]
fn xcs_save_load_continue_equals_uninterrupted() {
    let mut a = xcs(21, 300);
    let mut env_a = Corridor::new(9);
    drive(&mut a, &mut env_a, 150, 300, 0);
    let mut buf = Vec::new();
    a.save(&mut buf).unwrap();
    let mut b: Xcs = Xcs::load(&mut buf.as_slice()).unwrap();
    assert_eq!(a, b);
    let mut env_b = Corridor { pos: env_a.pos, noise: env_a.noise, mask: env_a.mask };
    let ra = drive(&mut a, &mut env_a, 150, 300, 150);
    let rb = drive(&mut b, &mut env_b, 150, 300, 150);
    assert_eq!(ra, rb);
    assert_eq!(a, b);
    // Saved mid-step (decision pending) resumes too.
    let x = env_a.perceive();
    let _ = env_b.perceive();
    a.decide(&x, Mode::Explore).unwrap();
    let mut buf = Vec::new();
    a.save(&mut buf).unwrap();
    let mut c: Xcs = Xcs::load(&mut buf.as_slice()).unwrap();
    a.reward(5.0, false).unwrap();
    c.reward(5.0, false).unwrap();
    assert_eq!(a, c);
    // A ZCS state is not an XCS state; a cut file is rejected.
    let z: Zcs = Zcs::new(ZcsConfig::default(), 2, 24, 1).unwrap();
    let mut zbuf = Vec::new();
    z.save(&mut zbuf).unwrap();
    assert!(matches!(Xcs::<Ternary>::load(&mut zbuf.as_slice()), Err(StateError::Kind { .. })));
    assert!(matches!(Xcs::<Ternary>::load(&mut &buf[..buf.len() / 2]), Err(StateError::Truncated { .. })));
    let mut bad = buf.clone();
    let k = bad.len() - 10;
    bad[k] = if bad[k] == b'1' { b'2' } else { b'1' };
    assert!(matches!(Xcs::<Ternary>::load(&mut bad.as_slice()), Err(StateError::Checksum { .. })));
    // A well-formed file whose content is inconsistent (an action past the
    // number of actions) is rejected, not trusted.
    let text = String::from_utf8(buf.clone()).unwrap();
    let payload = text.splitn(6, '\n').nth(5).unwrap();
    assert!(payload.contains("\"action\":1,"));
    let evil = payload.replacen("\"action\":1,", "\"action\":99,", 1);
    let file = format!(
        "LCSBOT-LCS-STATE\nversion 1\nkind xcs-ternary\nlength {}\nfnv1a64 {:016x}\n{evil}",
        evil.len(),
        lcs::persist::fnv1a64(evil.as_bytes())
    );
    assert!(matches!(Xcs::<Ternary>::load(&mut file.as_bytes()), Err(StateError::Invalid(_))));
}

#[test]
fn zcs_save_load_continue_equals_uninterrupted() {
    let mut a: Zcs = Zcs::new(ZcsConfig { rho: 0.5, ..Default::default() }, 2, 24, 8).unwrap();
    let mut env_a = Corridor::new(3);
    drive(&mut a, &mut env_a, 100, 400, 0);
    let mut buf = Vec::new();
    a.save(&mut buf).unwrap();
    let mut b: Zcs = Zcs::load(&mut buf.as_slice()).unwrap();
    let mut env_b = Corridor { pos: env_a.pos, noise: env_a.noise, mask: env_a.mask };
    assert_eq!(drive(&mut a, &mut env_a, 100, 400, 100), drive(&mut b, &mut env_b, 100, 400, 100));
    assert_eq!(a, b);
    assert_eq!(a.stats().micro_size, 400);
}

/// One seed of the corridor: trains 3000 trials at N = 400 (nu = 5, the default), then
/// whether the greedy policy walks the corridor near-optimally, moving right next to the goal
/// is predicted near 1000, and the population is not over-specific.
fn corridor_learned(seed: u64) -> bool {
    let mut s: Xcs = Xcs::new(XcsConfig { n: 400, ..XcsConfig::default() }, 2, 24, seed).unwrap();
    let mut env = Corridor::clean(77);
    drive(&mut s, &mut env, 3000, 400, 0);
    // Exploit from the left end: 7 steps right is optimal.
    let mut steps = 0;
    for _ in 0..20u32 {
        env.pos = 0;
        s.start_trial();
        for t in 0..30 {
            let x = env.perceive();
            let a = s.decide(&x, Mode::Exploit).unwrap();
            let (r, done) = env.step(a);
            s.reward(r, done || t == 29).unwrap();
            steps += 1;
            if done {
                break;
            }
        }
    }
    env.pos = 6;
    s.start_trial();
    let x = env.perceive();
    s.decide(&x, Mode::Exploit).unwrap();
    let right = s.prediction_array()[1];
    s.reward(0.0, true).unwrap();
    let st = s.stats();
    assert!(s.match_specificity(&x).is_some());
    steps <= 20 * 8 && right > 800.0 && st.mean_specificity > 0.0 && st.mean_specificity < 0.5
}

#[test]
fn xcs_learns_the_corridor() {
    // At N = 400 a run now and then collapses into classifiers that are general in the four
    // relevant bits and specific in the constant ones: every member of an action set is then
    // equally inaccurate, fitness exerts no pressure, and no specific classifier re-emerges
    // (seen on about one seed in five, with the old defaults as with the new). So the test
    // asks for four of five seeds.
    let learned: Vec<u64> = (1..=5).filter(|&seed| corridor_learned(seed)).collect();
    assert!(learned.len() >= 4, "learned on seeds {learned:?} only");
}

#[test]
fn records_and_dump() {
    let mut s = xcs(1, 100);
    s.start_trial();
    let x = BitInput::from_u64(0b1011, 24);
    let a = s.decide(&x, Mode::Explore).unwrap();
    let rec = *s.last_step();
    assert_eq!((rec.covers, rec.match_size, rec.action, rec.time), (2, 2, a, 1));
    assert_eq!(rec.action_set_size, 1);
    let out = s.reward(1000.0, true).unwrap();
    assert_eq!(out.step.reward, 1000.0);
    let tr = out.trial.unwrap();
    assert_eq!((tr.index, tr.steps, tr.covers, tr.total_reward), (0, 1, 2, 1000.0));
    assert_eq!(s.last_trial(), Some(&tr));
    let dump = s.dump();
    assert!(dump.lines().count() == 3 && dump.contains("p=1000.000"), "{dump}");
    assert!(dump.lines().nth(1).unwrap().chars().take(24).all(|c| "01#".contains(c)));
}

#[test]
fn driver_errors_are_typed() {
    let mut s = xcs(1, 100);
    assert!(matches!(
        s.decide(&BitInput::zeros(23), Mode::Explore),
        Err(LcsError::InputLength { expected: 24, got: 23 })
    ));
    assert!(matches!(s.reward(1.0, true), Err(LcsError::NoDecision)));
    s.decide(&BitInput::zeros(24), Mode::Explore).unwrap();
    assert!(matches!(s.decide(&BitInput::zeros(24), Mode::Explore), Err(LcsError::RewardPending)));
    assert!(matches!(s.reward(f64::NAN, true), Err(LcsError::NotFinite(_))));
    let mut t: Tcs = Tcs::new(TcsConfig::default(), 2, 2, 1).unwrap();
    assert!(matches!(t.start_action(&[0.5, 0.5], 0.0, Mode::Explore), Err(LcsError::NoTrial)));
    t.start_trial(0.0);
    assert!(matches!(t.start_action(&[0.5, 1.5], 0.0, Mode::Explore), Err(LcsError::BadInput(_))));
    assert!(matches!(t.offer(&[0.5, 0.5], 0.0), Err(LcsError::NoAction)));
    t.start_action(&[0.5, 0.5], 1.0, Mode::Explore).unwrap();
    assert!(matches!(t.offer(&[0.5, 0.5], 0.5), Err(LcsError::TimeReversed { .. })));
    assert!(matches!(t.start_action(&[0.5, 0.5], 2.0, Mode::Explore), Err(LcsError::ActionRunning)));
    assert!(Xcs::<Ternary>::new(XcsConfig { theta_mna: 3, ..Default::default() }, 2, 24, 1).is_err());
    assert!(Xcs::<Ternary>::new(XcsConfig { beta: 0.0, ..Default::default() }, 2, 24, 1).is_err());
    assert!(Xcs::<Ternary>::new(XcsConfig::default(), 0, 24, 1).is_err());
}

/// A 1-D robot: position in [0.2, 0.8]; action 0 moves +0.01 per tick, 1
/// moves -0.01, 2 waits. Reward 1000 on reaching 0.75; bumper below 0.21;
/// timeout after 300 ticks. Sample = [position, constant 0.5].
fn drive_temporal<L: TemporalLearner<Cond = Interval>>(
    sys: &mut L,
    trials: u32,
    first: u32,
    n_max: u64,
) -> Vec<(usize, Option<EndReason>)> {
    let mut log = Vec::new();
    let mut t = 0.0f64;
    for k in first..first + trials {
        let mode = if k.is_multiple_of(2) { Mode::Explore } else { Mode::Deterministic };
        let mut pos = 0.3 + 0.01 * (k % 20) as f64;
        sys.start_trial(t);
        let mut a = sys.start_action(&[pos, 0.5], t, mode).unwrap();
        log.push((a, None));
        for tick in 0..300 {
            t += 0.1;
            pos = (pos + [0.01, -0.01, 0.0][a]).clamp(0.2, 0.8);
            let x = [pos, 0.5];
            let ev = if pos >= 0.75 {
                Some(Event::Reward { r: 1000.0 })
            } else if tick == 299 {
                Some(Event::Timeout)
            } else if pos <= 0.21 {
                Some(Event::Bumper)
            } else {
                None
            };
            if let Some(ev) = ev {
                let end = sys.event(ev, t).unwrap();
                log.push((a, Some(end)));
                if matches!(end, EndReason::Reward | EndReason::Timeout) {
                    break;
                }
                if end == EndReason::Bumper {
                    pos = 0.3;
                }
                a = sys.start_action(&[pos, 0.5], t, mode).unwrap();
                log.push((a, None));
                continue;
            }
            if let Decision::End(r) = sys.offer(&x, t).unwrap() {
                log.push((a, Some(r)));
                a = sys.start_action(&x, t, mode).unwrap();
                log.push((a, None));
            }
            assert!(sys.stats().micro_size <= n_max);
        }
    }
    log
}

#[test]
fn tcs_and_xtcs_determinism_and_save_load() {
    let cfg = TcsConfig { n: 100, ..Default::default() };
    let mut a: Tcs = Tcs::new(cfg.clone(), 3, 2, 5).unwrap();
    let mut b: Tcs = Tcs::new(cfg, 3, 2, 5).unwrap();
    assert_eq!(drive_temporal(&mut a, 20, 0, 100), drive_temporal(&mut b, 20, 0, 100));
    assert_eq!(a, b);
    let mut buf = Vec::new();
    a.save(&mut buf).unwrap();
    let mut c: Tcs = Tcs::load(&mut buf.as_slice()).unwrap();
    assert_eq!(drive_temporal(&mut a, 20, 20, 100), drive_temporal(&mut c, 20, 20, 100));
    assert_eq!(a, c);

    let cfg = XtcsConfig { n: 150, ..Default::default() };
    let mut a: Xtcs = Xtcs::new(cfg.clone(), 3, 2, 6).unwrap();
    let mut b: Xtcs = Xtcs::new(cfg, 3, 2, 6).unwrap();
    let la = drive_temporal(&mut a, 30, 0, 150);
    assert_eq!(la, drive_temporal(&mut b, 30, 0, 150));
    assert!(la.iter().any(|(_, e)| e.is_some()));
    let mut buf = Vec::new();
    a.save(&mut buf).unwrap();
    let mut c: Xtcs = Xtcs::load(&mut buf.as_slice()).unwrap();
    assert_eq!(drive_temporal(&mut a, 30, 30, 150), drive_temporal(&mut c, 30, 30, 150));
    assert_eq!(a, c);
    assert!(a.stats().micro_size <= 150);
    assert!(a.dump().contains('['));
}

/// Success rate and mean ticks to the goal of the deterministic trials, per
/// block of 200 trials, on the 1-D robot of `drive_temporal`.
fn learning_curve<L: TemporalLearner<Cond = Interval>>(sys: &mut L, trials: u32) -> Vec<f64> {
    let mut t = 0.0f64;
    let mut out = Vec::new();
    let mut succ = 0.0f64;
    let mut ticks_sum = 0.0f64;
    for k in 0..trials {
        let mode = if k.is_multiple_of(2) { Mode::Explore } else { Mode::Deterministic };
        let mut pos = 0.3 + 0.01 * (k % 20) as f64;
        sys.start_trial(t);
        let mut a = sys.start_action(&[pos, 0.5], t, mode).unwrap();
        for tick in 0..300 {
            t += 0.1;
            pos = (pos + [0.01, -0.01, 0.0][a]).clamp(0.2, 0.8);
            let x = [pos, 0.5];
            let ev = if pos >= 0.75 {
                Some(Event::Reward { r: 1000.0 })
            } else if tick == 299 {
                Some(Event::Timeout)
            } else if pos <= 0.21 {
                Some(Event::Bumper)
            } else {
                None
            };
            if let Some(ev) = ev {
                let end = sys.event(ev, t).unwrap();
                if end == EndReason::Reward {
                    if mode == Mode::Deterministic {
                        succ += 1.0;
                        ticks_sum += tick as f64;
                    }
                    break;
                }
                if end == EndReason::Timeout {
                    break;
                }
                pos = 0.3;
                a = sys.start_action(&[pos, 0.5], t, mode).unwrap();
                continue;
            }
            if let Decision::End(_) = sys.offer(&x, t).unwrap() {
                a = sys.start_action(&x, t, mode).unwrap();
            }
        }
        if (k + 1).is_multiple_of(200) {
            out.push(succ / 100.0);
            out.push(ticks_sum / succ.max(1.0));
            succ = 0.0;
            ticks_sum = 0.0;
        }
    }
    out
}
#[test]
fn temporal_systems_learn_the_1d_robot() {
    let mut a: Tcs = Tcs::new(TcsConfig::default(), 3, 2, 5).unwrap();
    let ca = learning_curve(&mut a, 1000);
    let mut b: Xtcs = Xtcs::new(XtcsConfig::default(), 3, 2, 5).unwrap();
    let cb = learning_curve(&mut b, 1000);
    // Last block: every deterministic trial reaches the goal, near the
    // optimum (the mean start is 0.395, 36 ticks from 0.75).
    for c in [&ca, &cb] {
        let n = c.len();
        assert!(c[n - 2] >= 0.9 && c[n - 1] <= 40.0, "{c:?}");
    }
}

#[test]
fn match_specificity_counts_numerosity_or_not_and_set_specificity_reads_a_set() {
    // 0### (specificity 1/4) with n = 3 and 01## (1/2) with n = 1 both match 0100; 1### does not.
    let cfg = XcsConfig { n: 100, theta_mna: 1, ..Default::default() };
    let mut s: Xcs = Xcs::new(cfg, 2, 4, 1).unwrap();
    let cl = |c: &str, n: u32| lcs::XClassifier {
        cond: Ternary::parse(c).unwrap(),
        action: 0,
        p: 10.0,
        eps: 0.0,
        f: 0.1,
        exp: 0,
        ts: 0,
        as_size: 1.0,
        n,
    };
    s.insert_classifier(cl("0###", 3));
    s.insert_classifier(cl("01##", 1));
    s.insert_classifier(cl("1###", 5));
    let x = BitInput::parse("0100").unwrap();
    let micro = s.match_specificity(&x).unwrap();
    let macro_ = s.match_specificity_macro(&x).unwrap();
    assert!((micro - (3.0 * 0.25 + 0.5) / 4.0).abs() < 1e-12, "{micro}");
    assert!((macro_ - (0.25 + 0.5) / 2.0).abs() < 1e-12, "{macro_}");
    assert!(s.match_specificity_macro(&BitInput::parse("1000").unwrap()).is_some());
    // set_specificity over indices: the first and the third, then none.
    let both = s.set_specificity(&[0, 2]).unwrap();
    assert!((both - (3.0 * 0.25 + 5.0 * 0.25) / 8.0).abs() < 1e-12, "{both}");
    assert_eq!(s.set_specificity(&[]), None);
    // After a decision, [M] and [A] are that step's sets.
    s.start_trial();
    s.decide(&x, Mode::Exploit).unwrap();
    assert!((s.set_specificity(s.match_set()).unwrap() - micro).abs() < 1e-12);
    // ZCS has no numerosity: both readings agree.
    let mut z: Zcs = Zcs::new(ZcsConfig::default(), 2, 4, 3).unwrap();
    z.start_trial();
    z.decide(&x, Mode::Explore).unwrap();
    assert_eq!(z.match_specificity(&x), z.match_specificity_macro(&x));
}
