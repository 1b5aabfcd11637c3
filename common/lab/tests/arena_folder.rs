//! The run folder of an arena experiment: every file, every summary key, determinism, and
//! the report section built from folders.
use lab::arena_exp::{self, ArenaExperiment, CompareExperiment};
use lab::{Experiment, Override, RunOptions};
use std::path::{Path, PathBuf};

struct TempDir(PathBuf);
impl TempDir {
    fn new(tag: &str) -> Self {
        let p = std::env::temp_dir().join(format!("lcsbot-arena-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        TempDir(p)
    }
}
impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn o(s: &str) -> Override {
    s.parse().unwrap()
}

fn run(name: &str, sets: &[&str], runs: usize, dir: &Path) -> lab::RunReport {
    let progress = |_: usize, _: usize| {};
    let opts = RunOptions {
        runs: Some(runs),
        overrides: sets.iter().map(|s| o(s)).collect(),
        out_dir: dir.to_path_buf(),
        threads: 2,
        progress: &progress,
    };
    ArenaExperiment::new(name).unwrap().run(&opts).unwrap()
}

const FINAL_KEYS: [&str; 12] = [
    "success_pct_all",
    "success_pct_exploit",
    "success_pct_explore",
    "time_to_goal_exploit_s",
    "time_to_goal_explore_s",
    "failure_success_ratio",
    "actions_mean",
    "actions_to_goal_mean",
    "failure_success_ratio_run_mean",
    "failure_success_ratio_run_se",
    "failure_success_ratio_runs_without_success",
    "optimal_band_s",
];

#[test]
fn a_short_run_writes_every_file_and_every_key() {
    let tmp = TempDir::new("folder");
    let rep = run("xtcs-two", &["trials=8"], 2, &tmp.0);
    for f in [
        "params.json",
        "trials.csv",
        "success.svg",
        "failure_success.svg",
        "actions.svg",
        "time_to_goal_all.svg",
        "time_to_goal_explore.svg",
        "time_to_goal_exploit.svg",
        "paths/run-0.svg",
        "paths/run-1.svg",
        "learned_path.svg",
        "summary.json",
        "summary.md",
    ] {
        let p = tmp.0.join(f);
        assert!(p.is_file(), "{f} missing");
        assert!(std::fs::metadata(&p).unwrap().len() > 0, "{f} empty");
    }
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(tmp.0.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s, rep.summary.to_value());
    for k in ["experiment", "system", "runs", "seeds", "params", "per_run", "wall_s", "final"] {
        assert!(s.get(k).is_some(), "summary.json lacks {k}");
    }
    assert_eq!(
        (s["experiment"].as_str(), s["system"].as_str(), s["runs"].as_u64()),
        (Some("xtcs-two"), Some("xtcs"), Some(2))
    );
    assert_eq!(s["seeds"], serde_json::json!([0, 1]));
    assert_eq!(s["params"]["trials"], 8);
    assert_eq!(s["per_run"].as_array().unwrap().len(), 2);
    for k in FINAL_KEYS {
        assert!(s["final"].get(k).is_some(), "final lacks {k}");
    }
    let band = arena::optimal_band(&arena::preset("xtcs-two").unwrap().sim);
    assert_eq!(s["final"]["optimal_band_s"], serde_json::json!([band.0, band.1]));
    // Both series exist for X-TCS, so their success % is a number.
    assert!(s["final"]["success_pct_exploit"].is_number() && s["final"]["success_pct_explore"].is_number());
    // The pen is stated: the default lamp against the default ambient, about 5:1 at home.
    let ratio = s["pen"]["lamp_ratio_at_home"].as_f64().unwrap();
    assert!((ratio - arena::PhysicsConfig::default().lamp_ratio_at_home()).abs() < 1e-12, "{ratio}");
    assert_eq!(s["pen"]["turn"], "arc");
    assert_eq!(s["pen"]["sample_hz"], 20.0);
    assert_eq!(s["per_run"].as_array().unwrap().len(), 2);
    assert!(s["per_run"][0].get("failure_success_ratio_run").is_some());
    let md = std::fs::read_to_string(tmp.0.join("summary.md")).unwrap();
    assert!(md.contains("| actions per trial, goal reached |") && md.contains("ratio of the whole run"), "{md}");
    assert!(md.contains("lamp-to-ambient ratio 5.12"), "{md}");

    // The CSV: a header and one row per trial; the final figures agree with it.
    let csv = std::fs::read_to_string(tmp.0.join("trials.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "run,seed,trial,mode,energy,goal,success,time_to_goal_s,actions,return_home_s,reward,start_s");
    assert_eq!(lines.len(), 1 + 2 * 8);
    // 8 trials < 20: the final window of "all" is the whole run; success % = mean over runs.
    let pct = |run: &str| {
        let rows: Vec<&&str> = lines[1..].iter().filter(|l| l.starts_with(&format!("{run},"))).collect();
        100.0 * rows.iter().filter(|l| l.split(',').nth(6) == Some("1")).count() as f64 / rows.len() as f64
    };
    let want = (pct("0") + pct("1")) / 2.0;
    assert!((s["final"]["success_pct_all"].as_f64().unwrap() - want).abs() < 1e-9);
    // Why the actions ended: per run and over runs, mean counts per trial whose causes sum to
    // the actions per trial (the same window as actions_mean: 8 trials, all of them).
    let causes = [
        "drop_won",
        "all_dropped",
        "action_timeout",
        "agent_other",
        "bumper_press",
        "bumper_contact_forward",
        "bumper_contact_turn",
        "goal",
        "trial_timeout",
    ];
    for (ends, actions) in [
        (&s["final"]["action_ends"], &s["final"]["actions_mean"]),
        (&s["per_run"][0]["action_ends"], &s["per_run"][0]["final"]["all"]["actions_mean"]),
    ] {
        let sum: f64 = causes.iter().map(|k| ends[k].as_f64().unwrap_or_else(|| panic!("no {k}: {ends}"))).sum();
        assert!((sum - actions.as_f64().unwrap()).abs() < 1e-9, "{sum} against {actions}: {ends}");
        assert!((ends["goal"].as_f64().unwrap() + ends["trial_timeout"].as_f64().unwrap() - 1.0).abs() < 1e-9);
        let share = ends["left_interval_share"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&share));
    }
    assert_eq!(s["final"]["action_ends"]["trials"], 16);
    assert!(s["final"]["action_ends_whole_run"].is_object() && s["per_run"][1]["action_ends_whole_run"].is_object());
    // Modes follow the schedule explore, exploit, explore, exploit.
    let modes: Vec<&str> = lines[1..5].iter().map(|l| l.split(',').nth(3).unwrap()).collect();
    assert_eq!(modes, ["explore", "exploit", "explore", "exploit"]);
    let md = std::fs::read_to_string(tmp.0.join("summary.md")).unwrap();
    assert!(md.contains("success % (all trials)") && md.contains(&format!("{:.2}–{:.2}", band.0, band.1)));
}

#[test]
fn tcs_has_no_exploit_series() {
    let tmp = TempDir::new("tcs");
    let rep = run("tcs-two", &["trials=6", "teleport_home=true"], 1, &tmp.0);
    let summary = rep.summary.to_value();
    let f = &summary["final"];
    assert!(f["success_pct_exploit"].is_null() && f["time_to_goal_exploit_s"].is_null());
    assert!(f["success_pct_all"].is_number());
    assert_eq!(f["success_pct_all"], f["success_pct_explore"]);
    assert!(!tmp.0.join("time_to_goal_exploit.svg").exists());
    assert!(tmp.0.join("time_to_goal_explore.svg").is_file());
}

#[test]
fn same_seed_same_csv() {
    let (a, b, c) = (TempDir::new("det-a"), TempDir::new("det-b"), TempDir::new("det-c"));
    run("xtcs-one", &["trials=6"], 1, &a.0);
    run("xtcs-one", &["trials=6"], 1, &b.0);
    let read = |d: &Path| std::fs::read_to_string(d.join("trials.csv")).unwrap();
    assert_eq!(read(&a.0), read(&b.0));
    // A different seed (run 1 of a two-run experiment) gives a different log.
    run("xtcs-one", &["trials=6"], 2, &c.0);
    let two = read(&c.0);
    let (seed0, seed1): (Vec<&str>, Vec<&str>) = two.lines().skip(1).partition(|l| l.starts_with("0,"));
    let strip = |v: &[&str]| {
        v.iter().map(|l| l.split_once(',').unwrap().1.split_once(',').unwrap().1.to_string()).collect::<Vec<_>>()
    };
    assert_eq!(seed0.join("\n") + "\n", read(&a.0).lines().skip(1).collect::<Vec<_>>().join("\n") + "\n");
    assert_ne!(strip(&seed0), strip(&seed1));
}

#[test]
fn compare_writes_both_folders_and_the_tests_and_the_report_reads_them() {
    let tmp = TempDir::new("compare");
    let progress = |_: usize, _: usize| {};
    let opts = RunOptions {
        runs: Some(2),
        overrides: vec![o("trials=8"), o("teleport_home=true")],
        out_dir: tmp.0.join("cmp"),
        threads: 2,
        progress: &progress,
    };
    let rep = CompareExperiment::new().unwrap().run(&opts).unwrap();
    for f in [
        "tcs-two/summary.json",
        "xtcs-two/summary.json",
        "xtcs-two/learned_path.svg",
        "compare.json",
        "summary.json",
        "summary.md",
    ] {
        assert!(tmp.0.join("cmp").join(f).is_file(), "{f} missing");
    }
    let summary = rep.summary.to_value();
    let tests = summary["tests"].as_array().unwrap();
    assert_eq!(tests.len(), 7);
    for (i, t) in tests.iter().enumerate() {
        for k in ["a", "b", "t", "t_crit", "significant"] {
            assert!(t.get(k).is_some(), "test lacks {k}: {t}");
        }
        // Ratio, actions and success % are defined in every run; a time to goal only in
        // runs with a success.
        if i < 3 {
            assert_eq!((t["n_a"].as_u64(), t["n_b"].as_u64()), (Some(2), Some(2)), "{t}");
        } else {
            assert!(t["n_a"].as_u64().unwrap() <= 2);
        }
    }
    let docs = tmp.0.join("docs");
    let md = arena_exp::report_section(&[tmp.0.join("cmp")], &docs).unwrap();
    assert!(md.starts_with("## Robot arena"));
    assert!(md.contains("| tcs-two |") && md.contains("| xtcs-two |"), "{md}");
    assert!(md.contains("X-TCS vs TCS: failure-to-success ratio"));
    assert!(md.contains("](img/arena-xtcs-two-learned.svg)"));
    assert!(docs.join("img/arena-xtcs-two-learned.svg").is_file());
    let rendered = arena_exp::render(&rep);
    assert!(rendered.contains("#### xtcs-two") && rendered.contains("Welch"));
}
