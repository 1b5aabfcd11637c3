//! The pen as a step environment: deterministic per seed, episodes that end as the trial
//! protocol says, rewards as the trial log computes them, misuse refused.
use arena::{preset, PenEnv, PenError};

fn env(name: &str, seed: u64) -> PenEnv {
    let mut cfg = preset(name).unwrap();
    cfg.teleport_home = true;
    PenEnv::new(&cfg, seed).unwrap()
}

/// A fixed policy of the observation, so runs can be compared: forward while the centre LDR
/// is the brightest, else turn toward the brighter side.
fn policy(x: &[f64]) -> i64 {
    if x[1] >= x[0] && x[1] >= x[2] {
        1
    } else if x[0] > x[2] {
        0
    } else {
        2
    }
}

/// One episode: (steps, reward, terminated, truncated, first obs).
type Episode = (usize, f64, bool, bool, Vec<f64>);

/// Runs `episodes` episodes.
fn episodes(e: &mut PenEnv, n: usize) -> Vec<Episode> {
    let mut out = Vec::new();
    for _ in 0..n {
        let (mut x, _) = e.reset().unwrap();
        let first = x.clone();
        let mut steps = 0;
        loop {
            let s = e.step(policy(&x)).unwrap();
            steps += 1;
            assert_eq!(s.observation.len(), e.observation_len());
            if s.terminated || s.truncated {
                out.push((steps, s.reward, s.terminated, s.truncated, first));
                break;
            }
            assert_eq!(s.reward, 0.0);
            x = s.observation;
        }
    }
    out
}

#[test]
fn same_seed_same_episodes_and_rewards_as_the_protocol_computes() {
    let a = episodes(&mut env("xtcs-two", 3), 4);
    let b = episodes(&mut env("xtcs-two", 3), 4);
    assert_eq!(a, b);
    let c = episodes(&mut env("xtcs-two", 4), 4);
    assert_ne!(a, c, "another seed gives another pen");
    for (steps, reward, terminated, truncated, first) in &a {
        assert!(*steps >= 1);
        assert_eq!(first.len(), 4);
        assert!(first.iter().all(|v| (0.2..=0.8).contains(v)), "{first:?}");
        assert!(terminated ^ truncated);
        // Truncated = the 30 s timeout (600 samples at 20 Hz), no reward.
        if *truncated {
            assert_eq!(*reward, 0.0);
            assert!(*steps <= 601);
        } else {
            assert!(*reward > 0.0);
        }
    }
}

#[test]
fn goal_reward_is_discounted_by_the_time_to_goal() {
    let cfg = preset("xtcs-two").unwrap();
    let (sigma, correct, wrong) = (cfg.xtcs.sigma, cfg.protocol.correct_reward, cfg.protocol.wrong_reward);
    let mut e = env("xtcs-two", 1);
    // A seeded random policy that holds each action for 10 samples (half a second).
    let mut lcg = 0x2545_f491_4f6c_dd1d_u64;
    let mut reached = 0;
    for _ in 0..16 {
        let (_, info) = e.reset().unwrap();
        assert_eq!(info.t_s, 0.0);
        let mut steps = 0u32;
        let mut a = 1;
        loop {
            if steps.is_multiple_of(10) {
                lcg = lcg.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                a = ((lcg >> 33) % 3) as i64;
            }
            let s = e.step(a).unwrap();
            steps += 1;
            if s.terminated {
                let r0 = if s.info.success { correct } else { wrong };
                let want = r0 * (-sigma * s.info.t_s).exp();
                // The trial log keeps the reward as f32.
                assert!((s.reward - want).abs() <= 1e-3 * want, "{} vs {want}", s.reward);
                assert!(s.info.goal.is_some());
                assert_eq!(s.info.success, (s.info.energy < 0.5) == (s.info.goal == Some(msgs::Tile::Black)));
                reached += 1;
            }
            if s.terminated || s.truncated {
                assert!(s.info.t_s <= cfg.protocol.timeout_s);
                break;
            }
        }
    }
    assert!(reached > 0, "a random walk reached a goal at least once in 16 trials");
}

#[test]
fn misuse_is_refused_and_a_reset_mid_trial_runs_it_out() {
    let mut e = env("xtcs-one", 2);
    assert_eq!(e.step(1), Err(PenError::NoEpisode));
    let (_, i0) = e.reset().unwrap();
    assert_eq!(e.step(3), Err(PenError::BadAction(3)));
    assert_eq!(e.step(-1), Err(PenError::BadAction(-1)));
    e.step(0).unwrap();
    // Reset mid-trial: the running trial ends on its own, the next one starts.
    let (_, i1) = e.reset().unwrap();
    assert_eq!(i1.trial, i0.trial + 1);
    assert_eq!(i1.t_s, 0.0);
}

#[test]
fn send_then_receive_is_step_and_pens_sent_together_keep_their_streams() {
    // Two pens stepped as a batch does (send to both, then receive from both) give each the
    // episodes it gives alone with `step`.
    let alone: Vec<_> = [5, 6].iter().map(|&s| episodes(&mut env("xtcs-two", s), 3)).collect();
    let mut pens = [env("xtcs-two", 5), env("xtcs-two", 6)];
    let mut x: Vec<Vec<f64>> = pens.iter_mut().map(|p| p.reset().unwrap().0).collect();
    let mut firsts: Vec<Vec<f64>> = x.clone();
    let mut steps = [0usize; 2];
    let mut got: [Vec<Episode>; 2] = [Vec::new(), Vec::new()];
    while got.iter().any(|g| g.len() < 3) {
        for (p, xi) in pens.iter_mut().zip(&x) {
            p.send(policy(xi)).unwrap();
        }
        for i in 0..2 {
            let s = pens[i].receive().unwrap();
            steps[i] += 1;
            x[i] = s.observation;
            if s.terminated || s.truncated {
                got[i].push((steps[i], s.reward, s.terminated, s.truncated, firsts[i].clone()));
                steps[i] = 0;
                x[i] = pens[i].reset().unwrap().0;
                firsts[i] = x[i].clone();
            }
        }
    }
    for i in 0..2 {
        assert_eq!(got[i][..3], alone[i][..]);
    }
}

#[test]
fn send_and_receive_must_alternate() {
    let mut e = env("xtcs-one", 1);
    assert!(matches!(e.receive(), Err(PenError::Alternation(_))));
    let (x, _) = e.reset().unwrap();
    e.send(policy(&x)).unwrap();
    assert!(matches!(e.send(1), Err(PenError::Alternation(_))));
    assert!(e.receive().is_ok());
    assert!(matches!(e.receive(), Err(PenError::Alternation(_))));
    // A reset with a step on its way takes the step first, then runs the trial out.
    e.send(1).unwrap();
    let (x, _) = e.reset().unwrap();
    assert!(e.step(policy(&x)).is_ok());
}
