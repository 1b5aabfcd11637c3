//! A sweep spread over machines: three shards run as separate processes and merged give the
//! sweep.json, heat-maps and summary of one unsharded run; bad shards are refused by name.
use serde_json::Value;
use std::path::Path;
use std::time::Duration;
use systest::{run_lcsbot, spawn_lcsbot, text, wait_with_watchdog, Scratch};

const LIMIT: Duration = Duration::from_secs(300);

/// The sweep's arguments: a 2 x 2 grid over a short XCS experiment, one run per cell.
fn sweep_args(out: &Path, shard: Option<&str>) -> Vec<String> {
    let mut v: Vec<String> = [
        "lab",
        "sweep",
        "xcs-woods1",
        "--vary",
        "n=200,400",
        "--vary",
        "beta=0.1,0.2",
        "--set",
        "trials=60",
        "--runs",
        "1",
        "--threads",
        "1",
        "--quiet",
        "--out",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    v.push(out.display().to_string());
    if let Some(s) = shard {
        v.push("--shard".into());
        v.push(s.into());
    }
    v
}

fn lcsbot(args: &[String]) -> std::process::Output {
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    run_lcsbot(&a, LIMIT)
}

/// `doc` without the fields that measure the machine rather than the run.
fn without_timing(mut doc: Value) -> Value {
    fn strip(v: &mut Value) {
        match v {
            Value::Object(m) => {
                m.retain(|k, _| !matches!(k.as_str(), "wall_s" | "env_steps_per_s" | "sim_to_wall"));
                m.values_mut().for_each(strip);
            }
            Value::Array(a) => a.iter_mut().for_each(strip),
            _ => {}
        }
    }
    strip(&mut doc);
    doc
}

fn json(p: &Path) -> Value {
    serde_json::from_str(&std::fs::read_to_string(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))).unwrap()
}

#[test]
fn three_shards_merged_equal_one_unsharded_sweep() {
    let dir = Scratch::new("shards");
    let whole = dir.0.join("whole");
    let o = lcsbot(&sweep_args(&whole, None));
    assert!(o.status.success(), "{}", text(&o));

    // The three shards as three processes at once, as three machines would run them.
    let shard_dirs: Vec<_> = (0..3).map(|i| dir.0.join(format!("shard{i}"))).collect();
    let children: Vec<_> = shard_dirs
        .iter()
        .enumerate()
        .map(|(i, d)| {
            let args = sweep_args(d, Some(&format!("{i}/3")));
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            spawn_lcsbot(&a)
        })
        .collect();
    for c in children {
        let o = wait_with_watchdog(c, LIMIT, "shard");
        assert!(o.status.success(), "{}", text(&o));
    }
    for d in &shard_dirs {
        assert!(d.join("shard.json").exists() && !d.join("sweep.json").exists());
    }
    // Round robin: 4 cells over 3 shards → 2, 1, 1.
    let counts: Vec<usize> =
        shard_dirs.iter().map(|d| json(&d.join("shard.json"))["cells"].as_array().unwrap().len()).collect();
    assert_eq!(counts, vec![2, 1, 1]);

    let merged = dir.0.join("merged");
    let mut args: Vec<String> = vec!["lab".into(), "merge".into(), merged.display().to_string()];
    // Given in any order.
    for i in [2, 0, 1] {
        args.push(shard_dirs[i].display().to_string());
    }
    let o = lcsbot(&args);
    assert!(o.status.success(), "{}", text(&o));

    for f in ["summary.md", "heatmap_performance.svg", "heatmap_steps_mean.svg", "heatmap_reward_mean.svg"] {
        let (a, b) = (std::fs::read(whole.join(f)).unwrap(), std::fs::read(merged.join(f)).unwrap());
        assert!(a == b, "{f} differs between the unsharded sweep and the merge");
    }
    assert_eq!(without_timing(json(&whole.join("sweep.json"))), without_timing(json(&merged.join("sweep.json"))));
    // Every cell's folder came along, with the same per-trial records.
    for cell in ["n=200,beta=0.1", "n=200,beta=0.2", "n=400,beta=0.1", "n=400,beta=0.2"] {
        let (a, b) = (whole.join(cell).join("trials.csv"), merged.join(cell).join("trials.csv"));
        assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap(), "{cell}");
    }

    // A missing shard, a shard twice, a shard of another sweep: refused, naming what.
    let o = lcsbot(&[
        "lab".into(),
        "merge".into(),
        dir.0.join("m2").display().to_string(),
        shard_dirs[0].display().to_string(),
        shard_dirs[2].display().to_string(),
    ]);
    assert!(!o.status.success() && text(&o).contains("1/3 missing"), "{}", text(&o));
    let o = lcsbot(&[
        "lab".into(),
        "merge".into(),
        dir.0.join("m3").display().to_string(),
        shard_dirs[0].display().to_string(),
        shard_dirs[0].display().to_string(),
    ]);
    assert!(!o.status.success() && text(&o).contains("given twice"), "{}", text(&o));
    let other = dir.0.join("other");
    let mut a = sweep_args(&other, Some("1/3"));
    a[8] = "trials=40".into();
    let o = lcsbot(&a);
    assert!(o.status.success(), "{}", text(&o));
    let o = lcsbot(&[
        "lab".into(),
        "merge".into(),
        dir.0.join("m4").display().to_string(),
        shard_dirs[0].display().to_string(),
        other.display().to_string(),
        shard_dirs[2].display().to_string(),
    ]);
    assert!(!o.status.success() && text(&o).contains("another sweep") && text(&o).contains("other"), "{}", text(&o));
}

#[test]
fn a_shard_out_of_range_is_an_error() {
    let dir = Scratch::new("shard-range");
    for bad in ["3/3", "0/0", "x/2", "1"] {
        let o = lcsbot(&sweep_args(&dir.0.join("s"), Some(bad)));
        assert!(!o.status.success() && text(&o).contains("shard"), "{bad}: {}", text(&o));
    }
    let o = lcsbot(&["lab".into(), "merge".into(), dir.0.join("m").display().to_string(), dir.0.display().to_string()]);
    assert!(!o.status.success() && text(&o).contains("shard.json"), "{}", text(&o));
}

/// `report` with every wall time in seconds replaced by `_`: the figure after the run folder in
/// each entry's line and the last column of the overview's rows (five columns).
fn wall_times_masked(report: &str) -> String {
    let mask = |l: &str| -> String {
        if let (true, Some(i)) = (l.ends_with(" s.)"), l.rfind("; ")) {
            return format!("{}; _ s.)", &l[..i]);
        }
        if l.starts_with("| ") && l.ends_with(" |") && l.matches('|').count() == 6 {
            if let Some(j) = l[..l.len() - 2].rfind("| ") {
                return format!("{}| _ |", &l[..j]);
            }
        }
        l.to_string()
    };
    report.lines().map(mask).collect::<Vec<_>>().join("\n")
}

#[test]
fn two_report_shards_merged_give_the_unsharded_report() {
    let dir = Scratch::new("report-shards");
    let d = |p: &str| dir.0.join(p).display().to_string();
    let base = |extra: &[String]| -> Vec<String> {
        let mut v: Vec<String> = [
            "lab",
            "report",
            "--only",
            "ZCS in the grid",
            "--scale",
            "0.02",
            "--runs",
            "1",
            "--threads",
            "1",
            "--quiet",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        v.extend(["--runs-dir".to_string(), d("runs")]);
        v.extend(extra.iter().cloned());
        v
    };
    let o = lcsbot(&base(&["--out".into(), d("whole.md")]));
    assert!(o.status.success(), "{}", text(&o));
    let children: Vec<_> = (0..2)
        .map(|i| {
            let args = base(&["--cache".into(), d(&format!("c{i}")), "--shard".into(), format!("{i}/2")]);
            let a: Vec<&str> = args.iter().map(String::as_str).collect();
            spawn_lcsbot(&a)
        })
        .collect();
    // The ZCS section's 13 entries, round robin: 7 to shard 0, 6 to shard 1.
    for (c, held) in children.into_iter().zip(["7 of 13 entries", "6 of 13 entries"]) {
        let o = wait_with_watchdog(c, LIMIT, "report shard");
        assert!(o.status.success(), "{}", text(&o));
        assert!(text(&o).contains(held), "{}", text(&o));
    }
    let o = lcsbot(&["lab".into(), "merge".into(), d("merged"), d("c1"), d("c0")]);
    assert!(o.status.success(), "{}", text(&o));
    let whole = std::fs::read_to_string(dir.0.join("whole.md")).unwrap();
    let merged = std::fs::read_to_string(dir.0.join("merged/report.md")).unwrap();
    // Everything from the overview on is the same text; the header names the merge command
    // and says the entries came from the shards.
    // Wall times are the one thing two runs of the same entries may print differently (the
    // shards ran side by side): each entry's "; N s.)" and the overview's last column.
    let body = |t: &str| wall_times_masked(&t[t.find("## Overview").expect("overview")..]);
    assert_eq!(body(&whole), body(&merged));
    assert!(merged.contains("Command: `lcsbot lab merge") && merged.contains("Resumed: 13 of 13"));
    // A missing shard is refused before anything runs.
    let o = lcsbot(&["lab".into(), "merge".into(), d("m2"), d("c0")]);
    assert!(!o.status.success() && text(&o).contains("1/2 missing"), "{}", text(&o));
    // A sharded report needs a cache to leave its entries in.
    let o = lcsbot(&base(&["--shard".into(), "0/2".into()]));
    assert!(!o.status.success() && text(&o).contains("--cache"), "{}", text(&o));
}
