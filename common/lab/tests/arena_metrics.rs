//! The figures of arena runs, on hand-made trial records, and the t-tests on hand-made
//! summaries.
use lab::arena_exp::metrics::{self, Kind};
use lab::arena_exp::summary::PenSummary;
use lab::arena_exp::{comparisons, folder};
use serde_json::{json, Value};

/// A trial record (built through serde: the goal tile is an enum of the messages crate).
fn rec(
    trial: u32,
    explore: bool,
    goal: Option<&str>,
    success: bool,
    t: Option<f64>,
    actions: u32,
) -> arena::ArenaTrial {
    serde_json::from_value(json!({
        "trial": trial, "explore": explore, "energy": 0.3, "goal": goal, "success": success,
        "time_to_goal_s": t, "actions": actions, "return_home_s": 1.0, "reward": 0.0, "start_s": 0.0
    }))
    .unwrap()
}

#[test]
fn figures_of_a_window_by_hand() {
    let w = [
        rec(0, true, Some("Black"), true, Some(10.0), 4),
        rec(1, false, Some("White"), false, Some(5.0), 2),
        rec(2, true, None, false, None, 9),
    ];
    let refs: Vec<&arena::ArenaTrial> = w.iter().collect();
    let f = metrics::figures(&refs);
    assert_eq!(f.trials, 3);
    assert!((f.success_pct.unwrap() - 100.0 / 3.0).abs() < 1e-12);
    // Only the successful trial counts toward the time to goal.
    assert_eq!(f.time_to_goal_s, Some(10.0));
    assert_eq!(f.failure_success_ratio, Some(2.0));
    assert_eq!(f.actions_mean, Some(5.0));
    // No success: the divisor is floored at 1, no time to goal.
    let g = metrics::figures(&refs[1..]);
    assert_eq!((g.success_pct, g.failure_success_ratio, g.time_to_goal_s), (Some(0.0), Some(2.0), None));
    assert_eq!(metrics::figures(&[]).success_pct, None);

    // Series: the last 1 explore trial is trial 2, the exploit series is trial 1.
    assert_eq!(metrics::tail_figures(&w, Kind::Explore, 1).success_pct, Some(0.0));
    assert_eq!(metrics::tail_figures(&w, Kind::Explore, 2).success_pct, Some(50.0));
    assert_eq!(metrics::tail_figures(&w, Kind::Exploit, 20).trials, 1);
    assert_eq!(metrics::success_window(arena::ArenaSystem::Tcs), 50);
    assert_eq!(metrics::success_window(arena::ArenaSystem::Xtcs), 20);
}

#[test]
fn final_figures_average_the_defined_runs() {
    let a = [rec(0, true, Some("Black"), true, Some(8.0), 3), rec(1, false, Some("Black"), true, Some(6.0), 5)];
    let b = [rec(0, true, None, false, None, 7), rec(1, false, None, false, None, 9)];
    let per_run = [metrics::series_figures(&a, 20), metrics::series_figures(&b, 20)];
    let ratios = [metrics::run_ratio(&a), metrics::run_ratio(&b)];
    let f = metrics::final_figures(&per_run, &ratios, [5.0, 9.0]);
    assert_eq!(f.success_pct_all, Some(50.0));
    assert_eq!(f.success_pct_exploit, Some(50.0));
    // Run b has no success: only run a's time counts.
    assert_eq!((f.time_to_goal_explore_s, f.time_to_goal_exploit_s), (Some(8.0), Some(6.0)));
    // a: 0 failures / 2 successes = 0; b: 2 failures / max(0, 1) = 2.
    assert_eq!(f.failure_success_ratio, Some(1.0));
    assert_eq!(f.actions_mean, Some(6.0));
    assert_eq!(f.optimal_band_s, [5.0, 9.0]);
    // Whole-run ratios: a has 0 failures / 2 successes; b has no success, so no ratio, and
    // is counted instead; one defined run has no standard error.
    assert_eq!(ratios, [Some(0.0), None]);
    assert_eq!(f.failure_success_ratio_run_mean, Some(0.0));
    assert_eq!((f.failure_success_ratio_run_se, f.failure_success_ratio_runs_without_success), (None, 1));
    // Goals reached only in run a (3 and 5 actions).
    assert_eq!(f.actions_to_goal_mean, Some(4.0));
}

#[test]
fn actions_to_goal_and_the_run_ratio_by_hand() {
    // Run 1: 2 successes (4 and 6 actions), a wrong goal (10 actions), 3 timeouts.
    let r1 = [
        rec(0, true, Some("Black"), true, Some(10.0), 4),
        rec(1, false, None, false, None, 40),
        rec(2, true, Some("White"), false, Some(7.0), 10),
        rec(3, false, Some("Black"), true, Some(9.0), 6),
        rec(4, true, None, false, None, 50),
        rec(5, false, None, false, None, 60),
    ];
    let refs: Vec<&arena::ArenaTrial> = r1.iter().collect();
    let f = metrics::figures(&refs);
    // Over all trials: (4+40+10+6+50+60)/6; over the goal-reaching ones (wrong goal
    // included): (4+10+6)/3.
    assert_eq!(f.actions_mean, Some(170.0 / 6.0));
    assert_eq!(f.actions_to_goal_mean, Some(20.0 / 3.0));
    assert_eq!(metrics::figures(&refs[4..]).actions_to_goal_mean, None);
    // 4 failures / 2 successes.
    assert_eq!(metrics::run_ratio(&r1), Some(2.0));
    // Run 2: 1 success, 3 failures → 3; run 3: 4 successes, 1 failure → 0.25; run 4: none.
    let r2 = [
        rec(0, true, Some("Black"), true, Some(5.0), 3),
        rec(1, true, None, false, None, 9),
        rec(2, true, None, false, None, 9),
        rec(3, true, None, false, None, 9),
    ];
    let r3: Vec<_> = (0..5).map(|i| rec(i, true, Some("Black"), i != 2, Some(5.0), 3)).collect();
    let r4 = [rec(0, true, None, false, None, 9)];
    let rr = metrics::run_ratios(&[
        metrics::run_ratio(&r1),
        metrics::run_ratio(&r2),
        metrics::run_ratio(&r3),
        metrics::run_ratio(&r4),
    ]);
    // Mean of 2, 3, 0.25 = 5.25/3 = 1.75; sample sd = sqrt(((0.25)^2 + 1.25^2 + 1.5^2)/2)
    // = sqrt(1.9375); se = sd/sqrt(3).
    assert_eq!((rr.runs, rr.runs_without_success), (3, 1));
    assert!((rr.mean.unwrap() - 1.75).abs() < 1e-12);
    assert!((rr.se.unwrap() - (1.9375f64 / 3.0).sqrt()).abs() < 1e-12, "{:?}", rr.se);
    assert_eq!(
        metrics::run_ratios(&[None, None]),
        metrics::RunRatios { mean: None, se: None, runs: 0, runs_without_success: 2 }
    );
}

#[test]
fn curves_average_over_runs_and_skip_undefined_points() {
    let run = |succ: [bool; 3]| arena::RunResult {
        seed: 0,
        system: arena::ArenaSystem::Tcs,
        task: arena::Task::One,
        trials: (0..3)
            .map(|i| {
                rec(
                    i,
                    true,
                    succ[i as usize].then_some("Black"),
                    succ[i as usize],
                    succ[i as usize].then_some(7.0 + i as f64),
                    1,
                )
            })
            .collect(),
        trajectories: vec![],
        sim_time_s: 0.0,
        calibration: None,
        stats: Default::default(),
        optimal_band_s: [0.0, 0.0],
        action_ends: vec![],
    };
    let rs = [run([true, false, false]), run([false, false, true])];
    let c = metrics::curve(&rs, Kind::All, 2, &metrics::success_pct);
    assert_eq!(c.x, vec![1.0, 2.0, 3.0]);
    // Windows of 2: run 1 → 100, 50, 0; run 2 → 0, 0, 50.
    assert_eq!(c.band.mean, vec![50.0, 25.0, 25.0]);
    let t = metrics::curve(&rs, Kind::All, 1, &metrics::time_to("black"));
    // Trial 2 reached no goal in either run: dropped. Trial 1: run 1 only (7 s).
    assert_eq!(t.x, vec![1.0, 3.0]);
    assert_eq!(t.band.mean, vec![7.0, 9.0]);
    assert!(metrics::curve(&rs, Kind::Exploit, 2, &metrics::success_pct).is_empty());
}

/// A pen summary to build test cases from: the committed cache's xtcs-two.
fn template() -> PenSummary {
    let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/reproduction-cache/xtcs-two.json");
    let v: Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
    serde_json::from_value(v["summary"].clone()).unwrap()
}

#[test]
fn t_tests_pair_seeds_by_hand() {
    let base = template();
    let figures = |f: &mut metrics::Figures, success: f64, v: f64| {
        (f.failure_success_ratio, f.actions_mean, f.success_pct, f.time_to_goal_s) =
            (Some(v), Some(v), Some(success), Some(v));
    };
    let summary = |vals: &[(u64, f64)]| {
        let mut s = base.clone();
        s.per_run = vals
            .iter()
            .map(|&(seed, v)| {
                let mut r = base.per_run[0].clone();
                r.seed = seed;
                r.failure_success_ratio_run = if v == 2.0 { None } else { Some(v * 2.0) };
                figures(&mut r.final_figures.all, v, v);
                figures(&mut r.final_figures.explore, v + 1.0, v);
                figures(&mut r.final_figures.exploit, v + 3.0, v);
                r
            })
            .collect();
        s
    };
    let x = summary(&[(0, 1.0), (1, 2.0), (2, 3.0)]);
    // Seed 3 of TCS has no X-TCS partner and is left out.
    let t = summary(&[(0, 3.0), (1, 4.0), (2, 5.0), (3, 100.0)]);
    let tests = comparisons(Some(&t), Some(&x));
    assert_eq!(tests.len(), 7);
    let r = &tests[0];
    assert_eq!((r.a, r.b, r.n_b), (Some(2.0), Some(4.0), 3));
    // t = (2 - 4) / sqrt(1/3 + 1/3) = -2.449; df = 4; two-tailed 95% critical value 2.776.
    assert!((r.test.t.unwrap() - -2.449_49).abs() < 1e-4, "{r:?}");
    assert!((r.test.df.unwrap() - 4.0).abs() < 1e-9);
    assert!((r.test.t_crit.unwrap() - 2.776).abs() < 1e-3);
    assert!(!r.test.significant);
    // The whole-run ratio: X-TCS seed 1 had no success (null), so it and its TCS partner are
    // left out: X-TCS {2, 6} against TCS {6, 10} (seed 3 unpaired).
    let w = &tests[3];
    assert!(w.name.contains("whole run"), "{w:?}");
    assert_eq!((w.a, w.b, w.n_a, w.n_b), (Some(4.0), Some(8.0), 2, 2));
    // Explore (v + 1) against exploit (v + 3): same spread, means 3 and 5.
    let e = &tests[4];
    assert_eq!((e.a, e.b), (Some(3.0), Some(5.0)));
    // A constant sample pair has no spread: undefined, not significant.
    let flat = summary(&[(0, 1.0), (1, 1.0)]);
    let u = &comparisons(Some(&flat), Some(&flat))[0];
    assert!(u.test.t.is_none() && !u.test.significant);
    let mut empty = base.clone();
    empty.final_figures.figures.success_pct_all = None;
    assert!(folder::summary_markdown(&empty).contains("| success % (all trials) | — |"));
}
