//! The grid experiments end to end: presets, overrides, errors, run folders, learning.

use std::path::PathBuf;

use gridworld::{Environment, Problem, ProblemKind};
use lab::experiment::find;
use lab::grid::{engine, presets, Settings};
use lab::{Experiment, LabError, Override, RunOptions};
use rand::{Rng, SeedableRng};

fn tmp(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("lcsbot-lab-grid-{name}-{}", std::process::id()))
}

fn ov(items: &[&str]) -> Vec<Override> {
    items.iter().map(|s| s.parse().unwrap()).collect()
}

fn opts(dir: &std::path::Path, items: &[&str], runs: usize) -> RunOptions<'static> {
    RunOptions { runs: Some(runs), overrides: ov(items), out_dir: dir.to_path_buf(), threads: 2, progress: &|_, _| {} }
}

/// The grid rows of experiments.md, expanded as named there, and the study's type-3 search
/// (section 2.10), which experiments.md leaves out.
const NAMES: &[&str] = &[
    "zcs-woods1-wilson",
    "zcs-woods1-bull",
    "zcs-key-door",
    "zcs-carry-flag",
    "zcs-woods1e-t1",
    "zcs-woods1e-t2",
    "zcs-woods1e-t2-chargefirst",
    "zcs-woods1e-t3-a",
    "zcs-woods1e-t3-b",
    "zcs-woods1em-t1",
    "zcs-woods1e-t3-search",
    "zcs-sweep-beta-gamma",
    "zcs-sweep-n-mu",
    "xcs-woods1",
    "xcs-maze5",
    "xcs-key-door",
    "xcs-carry-flag",
    "xcs-woods1e-t1",
    "xcs-woods1e-t2",
    "xcs-woods1e-t3",
    "xcs-woods1em-t1",
    "xcs-woods1em-t2",
    "xcs-maze5em",
    "xcs-sweep-beta-gamma",
    "xcs-n-sweep",
    "xcs-no-offspring-penalty",
    "xcs-specificity",
];

#[test]
fn every_grid_row_is_a_preset_with_its_published_parameters() {
    let cat = lab::grid::catalogue();
    let names: Vec<&str> = cat.iter().map(|e| e.name()).collect();
    assert_eq!(names, NAMES);
    let all = presets::all().unwrap();
    let get = |n: &str| all.iter().find(|e| e.name() == n).unwrap();
    let kd = get("zcs-key-door").settings(&[], None).unwrap();
    let z = &kd.zcs;
    assert_eq!((z.n, z.p_hash, z.s0, z.beta, z.gamma, z.tau), (800, 0.33, 20.0, 0.97, 0.17, 0.2));
    assert_eq!((z.chi, z.mu, z.rho, z.phi), (0.5, 0.002, 0.25, 0.5));
    let cf = get("zcs-carry-flag").settings(&[], None).unwrap();
    assert_eq!(
        (cf.problem, cf.zcs.n, cf.zcs.beta, cf.zcs.gamma, cf.zcs.tau),
        (ProblemKind::CarryFlag, 800, 0.985, 0.2, 0.2)
    );
    let bull = get("zcs-woods1-bull").settings(&[], None).unwrap();
    assert_eq!((bull.zcs.n, bull.zcs.beta, bull.zcs.gamma, bull.zcs.tau), (400, 0.8, 0.02, 0.1));
    let t2 = get("zcs-woods1e-t2-chargefirst").settings(&[], None).unwrap();
    assert_eq!(t2.charge_order, gridworld::ChargeOrder::BeforeReward);
    assert_eq!(t2.check().unwrap().charge_order(), gridworld::ChargeOrder::BeforeReward);
    let t3b = get("zcs-woods1e-t3-b").settings(&[], None).unwrap();
    assert_eq!((t3b.problem, t3b.zcs.beta, t3b.zcs.gamma), (ProblemKind::Woods1eType3, 0.98, 0.425));
    let w1 = get("xcs-woods1").settings(&[], None).unwrap();
    assert_eq!((w1.xcs.n, w1.xcs.explore, w1.runs, w1.trials), (800, lcs::Explore::Random, 10, 2000));
    // Treatment axes: N x gradient on maze5; 2 x 15 x 2 for the N sweep.
    let m5 = get("xcs-maze5");
    assert_eq!(m5.axes().iter().map(|a| a.key.as_str()).collect::<Vec<_>>(), ["n", "gradient"]);
    let ns = get("xcs-n-sweep");
    assert_eq!(ns.axes()[1].values.first().map(String::as_str), Some("200"));
    assert_eq!(ns.axes()[1].values.last().map(String::as_str), Some("3000"));
    assert_eq!(ns.axes().iter().map(|a| a.values.len()).product::<usize>(), 60);
    assert_eq!(ns.base().trials, 15000);
}

#[test]
fn overrides_apply_in_order_and_runs_wins() {
    let all = presets::all().unwrap();
    let e = all.iter().find(|e| e.name() == "xcs-woods1e-t1").unwrap();
    let s = e
        .settings(&ov(&["N=3200", "explore=roulette", "beta=0.15", "trials=300", "step_limit=40", "runs=4"]), Some(3))
        .unwrap();
    assert_eq!(
        (s.xcs.n, s.xcs.explore, s.xcs.beta, s.trials, s.step_limit, s.runs),
        (3200, lcs::Explore::Roulette, 0.15, 300, Some(40), 3)
    );
    let s = e.settings(&ov(&["scale=0.5", "n=100", "n=200"]), None).unwrap();
    assert_eq!((s.scaled_trials(), s.xcs.n), (1000, 200));
}

#[test]
fn bad_input_names_the_key_and_the_range_and_writes_nothing() {
    let cat = lab::grid::catalogue();
    let e = find(&cat, "xcs-woods1").unwrap();
    let dir = tmp("bad");
    match e.run(&opts(&dir, &["bogus=1"], 1)) {
        Err(LabError::Key(lab::KeyError::UnknownKey { key, valid, experiment })) => {
            assert_eq!((key.as_str(), experiment.as_str()), ("bogus", "xcs-woods1"));
            for k in ["trials", "window", "explore", "n", "gradient", "step_limit", "cell_bits"] {
                assert!(valid.iter().any(|v| v == k), "{k} not listed");
            }
        }
        other => panic!("{other:?}"),
    }
    let msg = e.run(&opts(&dir, &["beta=2"], 1)).unwrap_err().to_string();
    assert!(msg.contains("beta") && msg.contains("(0, 1]"), "{msg}");
    let msg = e.run(&opts(&dir, &["explore=sideways"], 1)).unwrap_err().to_string();
    assert!(msg.contains("explore") && msg.contains("roulette"), "{msg}");
    let msg = e.run(&opts(&dir, &["trials=0"], 1)).unwrap_err().to_string();
    assert!(msg.contains("trials") && msg.contains("1..=10000000"), "{msg}");
    let msg = e.run(&opts(&dir, &["problem=woods9"], 1)).unwrap_err().to_string();
    assert!(msg.contains("woods9") && msg.contains("maze5em-type1"), "{msg}");
    // A bad value in one treatment of a multi-treatment experiment fails before any run.
    let m = find(&cat, "xcs-maze5").unwrap();
    assert!(m.run(&opts(&dir, &["mu=-1"], 1)).is_err());
    assert!(!dir.exists());
    match find(&cat, "xcs-woods9") {
        Err(LabError::UnknownExperiment { name, valid }) => {
            assert_eq!(name, "xcs-woods9");
            assert_eq!(valid.len(), NAMES.len());
            assert!(valid.iter().any(|v| v == "zcs-woods1-wilson"));
        }
        Err(other) => panic!("{other:?}"),
        Ok(_) => panic!("found a non-existent experiment"),
    }
}

#[test]
fn a_run_folder_holds_the_summary_keys_and_every_file() {
    let cat = lab::grid::catalogue();
    let dir = tmp("folder");
    let rep = find(&cat, "xcs-woods1").unwrap().run(&opts(&dir, &["trials=60", "window=20"], 2)).unwrap();
    let text = std::fs::read_to_string(dir.join("summary.json")).unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc, rep.summary.to_value());
    for k in ["experiment", "system", "runs", "seeds", "params", "optimum", "final", "per_run", "wall_s"] {
        assert!(doc.get(k).is_some(), "summary.json lacks {k}");
    }
    assert_eq!(
        (doc["experiment"].as_str(), doc["system"].as_str(), doc["runs"].as_u64()),
        (Some("xcs-woods1"), Some("xcs"), Some(2))
    );
    assert_eq!(doc["seeds"], serde_json::json!([0, 1]));
    assert_eq!(doc["optimum"]["steps"].as_f64(), Some(27.0 / 16.0));
    assert_eq!(doc["optimum"]["reward"].as_f64(), Some(1000.0));
    for k in ["window", "steps_mean", "steps_sd", "reward_mean", "reward_sd", "performance"] {
        assert!(doc["final"][k].is_number(), "final.{k}");
    }
    assert_eq!(doc["final"]["window"].as_u64(), Some(20));
    let per_run = doc["per_run"].as_array().unwrap();
    assert_eq!(per_run.len(), 2);
    for (i, r) in per_run.iter().enumerate() {
        assert_eq!(r["seed"].as_u64(), Some(i as u64));
        assert!(r["steps"].is_number() && r["reward"].is_number());
    }
    // The mean of the per-run figures is the final figure.
    let m = (per_run[0]["steps"].as_f64().unwrap() + per_run[1]["steps"].as_f64().unwrap()) / 2.0;
    assert!((doc["final"]["steps_mean"].as_f64().unwrap() - m).abs() < 1e-12);
    assert_eq!(doc["params"]["lcs"]["n"].as_u64(), Some(800));
    assert_eq!(doc["params"]["protocol"]["total_trials"].as_u64(), Some(120));
    for f in ["params.json", "trials.csv", "curve.csv", "specificity.csv", "steps.svg", "reward.svg", "summary.md"] {
        assert!(dir.join(f).is_file(), "{f} missing");
    }
    let csv = std::fs::read_to_string(dir.join("trials.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 2 * 120);
    assert!(csv.lines().nth(2).unwrap().contains(",exploit,"));
    let svg = std::fs::read_to_string(dir.join("steps.svg")).unwrap();
    assert!(svg.contains("optimum 1.688"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn goal_choice_figures_count_correct_goals_and_the_charge_first_mismatches() {
    let cat = lab::grid::catalogue();
    let final_of = |name: &str, items: &[&str]| {
        let dir = tmp(&format!("choice-{name}-{}", items.join("-")));
        let rep = find(&cat, name).unwrap().run(&opts(&dir, items, 2)).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        rep.summary.to_value()["final"].clone()
    };
    // Without energy the figures are null.
    let f = final_of("xcs-woods1", &["trials=40", "window=20"]);
    assert!(f["correct_goal_rate"].is_null() && f["bit_mismatch_rate"].is_null() && f["reward_correct_mean"].is_null());
    // Woods1e-type2 with a wide cost (a quarter of the energy per move): charging after the
    // reward never mismatches; charging before does, in about a quarter of the trials. The
    // payoff is stepwise, so a correct goal is a trial paid 1000 and the rate is the share of them.
    let base = ["trials=200", "window=50", "move_cost=0.25"];
    for order in ["after", "before"] {
        let items: Vec<&str> = base
            .iter()
            .copied()
            .chain([if order == "after" { "charge_order=after" } else { "charge_order=before" }])
            .collect();
        let f = final_of("zcs-woods1e-t2", &items);
        let mismatch = f["bit_mismatch_rate"].as_f64().unwrap();
        if order == "after" {
            assert_eq!(mismatch, 0.0);
        } else {
            assert!(mismatch > 0.05 && mismatch < 0.5, "before: {mismatch}");
        }
        let rate = f["correct_goal_rate"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&rate));
        if rate > 0.0 {
            assert_eq!(f["reward_correct_mean"].as_f64(), Some(1000.0));
        }
        // The same share from the final reward: a correct goal pays 1000, a wrong one 1, a
        // cut-off trial nothing, so reward = 1000 x rate + (1 - rate - cut).
        let reward = f["reward_mean"].as_f64().unwrap();
        let cut = f["cut_off_rate"].as_f64().unwrap();
        assert!((reward - (1000.0 * rate + 1.0 - rate - cut)).abs() < 1e-6, "{order}: {reward} against {rate}");
    }
}

#[test]
fn a_multi_treatment_run_writes_cells_and_ttests() {
    let cat = lab::grid::catalogue();
    let dir = tmp("multi");
    let e = find(&cat, "zcs-woods1em-t1").unwrap();
    let rep = e.run(&opts(&dir, &["trials=40", "window=10"], 3)).unwrap();
    let doc: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap();
    assert_eq!(doc, rep.summary.to_value());
    let cells = doc["cells"].as_array().unwrap();
    assert_eq!(cells.len(), 3);
    assert_eq!(cells[2]["params"]["lcs"]["n"].as_u64(), Some(3200));
    assert_eq!(cells[0]["params"]["protocol"]["reported_trials"].as_u64(), Some(8));
    // N adjacent pairs (800-1600, 1600-3200) x 3 metrics.
    let tests = doc["ttests"].as_array().unwrap();
    assert_eq!(tests.len(), 6);
    for t in tests {
        for k in ["a", "b", "t", "t_crit", "significant"] {
            assert!(t.get(k).is_some(), "ttest lacks {k}");
        }
    }
    assert_eq!(tests[0]["a"].as_str(), Some("n=800"));
    assert_eq!(tests[0]["b"].as_str(), Some("n=1600"));
    assert!(dir.join("n=1600").join("summary.json").is_file());
    // Giving the treatment key runs just that treatment.
    let one = e.run(&opts(&dir.join("one"), &["trials=40", "n=1600"], 2)).unwrap();
    let lab::summary::Summary::Grid(one) = &one.summary else { panic!("one treatment: {}", one.summary.kind()) };
    assert_eq!(one.params["lcs"]["n"].as_u64(), Some(1600));
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Mean steps of a uniform random walk in woods1 (fixed seed, 4000 trials).
fn random_walk_steps() -> f64 {
    let mut env = Environment::new(Problem::new(ProblemKind::Woods1));
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(99);
    let mut total = 0u64;
    for _ in 0..4000 {
        env.reset(&mut rng);
        while !env.step(rng.random_range(0..8)).unwrap().done {}
        total += u64::from(env.record().steps);
    }
    total as f64 / 4000.0
}

#[test]
fn xcs_learns_woods1() {
    let walk = random_walk_steps();
    // The food is one of 8 neighbours of 5 cells, 2 steps from the rest: a random walk
    // takes far longer than the optimum 27/16.
    assert!(walk > 8.0, "random walk {walk}");
    let mut s = Settings::xcs(ProblemKind::Woods1);
    s.set("t", "n", "800").unwrap();
    // Butz & Wilson's nu = 5: with lcs.md's default nu = 0.1 the accuracy hardly falls with
    // the error and XCS does not learn woods1 at this length (the report shows both).
    s.set("t", "nu", "5").unwrap();
    s.trials = 1500;
    let p = s.check().unwrap();
    let run = engine::run(&s, &p, 0).unwrap();
    let exploit: Vec<f64> = run.reported().map(|t| f64::from(t.steps)).collect();
    let last = lab::curves::tail_mean(&exploit, 100);
    assert!(last < 0.4 * walk, "exploit steps {last} vs random walk {walk}");
    assert!(last < 3.0, "exploit steps {last}");
    // And the first exploit trials were no better than that (it learned, it did not start there).
    let first: f64 = exploit[..20].iter().sum::<f64>() / 20.0;
    assert!(first > last, "first {first} last {last}");
}

#[test]
fn named_parameter_sets_resolve_before_other_keys_and_keep_the_presets_values() {
    let all = presets::all().unwrap();
    let get = |n: &str| all.iter().find(|e| e.name() == n).unwrap();
    // New defaults: nu 5, F_I 0.01, 50-step trials dropped at the limit, free mutation.
    let d = get("xcs-woods1").settings(&[], None).unwrap();
    assert_eq!((d.xcs.nu, d.xcs.f_i, d.step_limit, d.xcs.cutoff), (5.0, 0.01, Some(50), lcs::CutOff::Drop));
    let p = d.check().unwrap();
    let json = d.params_json(&p);
    assert_eq!(json["lcs"]["nu"], 5.0);
    assert_eq!(json["lcs"]["mutation"], "free");
    assert_eq!(json["lcs"]["exploit_learns"], true);
    assert_eq!(json["problem"]["step_limit"], 50);
    // The set first whatever its place; a later key still overrides it; the preset's N stands.
    let s = get("xcs-woods1").settings(&ov(&["f_i=2", "params=thesis-table"]), None).unwrap();
    assert_eq!((s.xcs.nu, s.xcs.f_i, s.xcs.n, s.xcs.params.as_str()), (0.1, 2.0, 800, "thesis-table"));
    assert_eq!(s.params_json(&s.check().unwrap())["lcs"]["params"], "thesis-table");
    // xcs-c-1.1: the header's values, except what the experiment states (maze5em's P# axis,
    // the specificity study's N = 6400).
    let c = get("xcs-specificity").settings(&ov(&["params=xcs-c-1.1", "explore=random"]), None).unwrap();
    assert_eq!((c.xcs.n, c.xcs.gamma, c.xcs.mu, c.xcs.p_hash, c.step_limit), (6400, 0.95, 0.04, 0.6, Some(50)));
    assert!(c.xcs.gradient && c.xcs.as_subsumption);
    let m = get("xcs-maze5em").settings(&ov(&["params=xcs-c-1.1", "p_hash=0.1"]), None).unwrap();
    assert_eq!(m.xcs.p_hash, 0.1);
    // Unknown names list the known sets; ZCS has none; the old step limit is `problem`.
    let e = get("xcs-woods1").settings(&ov(&["params=butz"]), None).unwrap_err().to_string();
    assert!(e.contains("butz") && e.contains("thesis-table, xcs-c-1.1"), "{e}");
    assert!(get("zcs-woods1-wilson").settings(&ov(&["params=thesis-table"]), None).is_err());
    let old = get("xcs-maze5em").settings(&ov(&["step_limit=problem"]), None).unwrap();
    assert_eq!(old.check().unwrap().step_limit(), 200);
}
