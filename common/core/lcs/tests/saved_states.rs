//! Saved states written by an earlier build still load, and continue exactly as the learner
//! that wrote them did: `states/<system>-before.state` is a learner after 30 trials,
//! `<system>-after.state` the same learner after 30 more; loading the first and running the
//! same 30 trials must give the second byte for byte.
//!
//! The files were written by the code before the drivers were folded onto shared cores
//! (commit 2ca0e19). `LCSBOT_WRITE_STATES=1 cargo test -p lcsbot-lcs --test saved_states`
//! rewrites them (only for a deliberate format change, said in the commit).

use std::path::PathBuf;

use lcs::{
    BitInput, Decision, EndReason, Event, Interval, Mode, Persist, StepLearner, Tcs, TcsConfig, TemporalLearner,
    Ternary, Xcs, XcsConfig, Xtcs, XtcsConfig, Zcs, ZcsConfig,
};

const TRIALS: u32 = 30;

fn path(name: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("tests/states").join(name)
}

fn writing() -> bool {
    std::env::var_os("LCSBOT_WRITE_STATES").is_some()
}

/// A corridor of 8 cells seen through 3 position bits and 9 noise bits; reward at the right.
fn run_steps<L: StepLearner<Cond = Ternary>>(sys: &mut L, first: u32) {
    let mut noise = 0x9e37_79b9_7f4a_7c15u64 ^ first as u64;
    for k in first..first + TRIALS {
        let mut pos = (k as u64 * 3) % 7;
        sys.start_trial();
        let mode = if k % 2 == 0 { Mode::Explore } else { Mode::Exploit };
        for step in 0..20 {
            noise ^= noise << 13;
            noise ^= noise >> 7;
            noise ^= noise << 17;
            let x = BitInput::from_u64(pos | ((noise & 0x1ff) << 3), 12);
            let a = sys.decide(&x, mode).unwrap();
            pos = if a % 2 == 1 { pos + 1 } else { pos.saturating_sub(1) };
            let done = pos == 7;
            if done {
                sys.reward(1000.0, true).unwrap();
                break;
            } else if step == 19 {
                sys.cut_off(0.0).unwrap();
            } else {
                sys.reward(0.0, false).unwrap();
            }
        }
    }
}

/// A line from 0.2 to 0.8: action 0 moves right, 1 left, 2 stays; reward past 0.75, bumper
/// at 0.21, timeout after 200 ticks.
fn run_temporal<L: TemporalLearner<Cond = Interval>>(sys: &mut L, first: u32) {
    for k in first..first + TRIALS {
        let mode = if k % 2 == 0 { Mode::Explore } else { Mode::Exploit };
        let mut pos = 0.3 + 0.01 * (k % 7) as f64;
        let mut t = 0.0;
        sys.start_trial(t);
        let mut a = sys.start_action(&[pos, 0.5], t, mode).unwrap();
        for tick in 0..200 {
            t += 0.1;
            pos = f64::clamp(pos + [0.01, -0.01, 0.0][a], 0.2, 0.8);
            let x = [pos, 0.5];
            let ev = if pos >= 0.75 {
                Some(Event::Reward { r: 1000.0 })
            } else if tick == 199 {
                Some(Event::Timeout)
            } else if pos <= 0.21 {
                Some(Event::Bumper)
            } else {
                None
            };
            if let Some(ev) = ev {
                let end = sys.event(ev, t).unwrap();
                if matches!(end, EndReason::Reward | EndReason::Timeout) {
                    break;
                }
                pos = 0.3;
                a = sys.start_action(&[pos, 0.5], t, mode).unwrap();
            } else if let Decision::End(_) = sys.offer(&x, t).unwrap() {
                a = sys.start_action(&x, t, mode).unwrap();
            }
        }
    }
}

fn save<L: Persist>(sys: &L) -> Vec<u8> {
    let mut v = Vec::new();
    sys.save(&mut v).unwrap();
    v
}

/// Writes or checks the two states of one system.
fn check<L: Persist + PartialEq + std::fmt::Debug>(name: &str, new: impl Fn() -> L, run: impl Fn(&mut L, u32)) {
    let (before, after) = (path(&format!("{name}-before.state")), path(&format!("{name}-after.state")));
    if writing() {
        let mut sys = new();
        run(&mut sys, 0);
        std::fs::write(&before, save(&sys)).unwrap();
        run(&mut sys, TRIALS);
        std::fs::write(&after, save(&sys)).unwrap();
        return;
    }
    let mut sys = L::load(&mut std::fs::read(&before).unwrap().as_slice()).unwrap();
    run(&mut sys, TRIALS);
    let want = std::fs::read(&after).unwrap();
    assert!(save(&sys) == want, "{name}: continuing the saved state does not give the saved continuation");
    assert_eq!(L::load(&mut want.as_slice()).unwrap(), sys);
}

#[test]
fn xcs_state_loads_and_continues() {
    let cfg = XcsConfig { n: 80, as_subsumption: true, ..Default::default() };
    check("xcs-ternary", || Xcs::<Ternary>::new(cfg.clone(), 2, 12, 11).unwrap(), run_steps);
}

#[test]
fn zcs_state_loads_and_continues() {
    let cfg = ZcsConfig { n: 80, ..Default::default() };
    check("zcs-ternary", || Zcs::<Ternary>::new(cfg.clone(), 2, 12, 12).unwrap(), run_steps);
}

#[test]
fn tcs_state_loads_and_continues() {
    let cfg = TcsConfig { n: 60, action_timeout_s: 2.0, ..Default::default() };
    check("tcs-interval", || Tcs::<Interval>::new(cfg.clone(), 3, 2, 13).unwrap(), run_temporal);
}

#[test]
fn xtcs_state_loads_and_continues() {
    let cfg = XtcsConfig { n: 80, action_timeout_s: 2.0, ..Default::default() };
    check("xtcs-interval", || Xtcs::<Interval>::new(cfg.clone(), 3, 2, 14).unwrap(), run_temporal);
}
