//! Chaos: one lockstep run with group recovery (`[run] group_recovery = true`) whose
//! processes are SIGKILLed at seeded random moments, spread over every participant (arena,
//! sensors, tile monitor, motor driver, learner). The launcher restarts the whole group from
//! the last complete checkpoint each time; the run completes with a trial log byte for byte
//! the uninterrupted run's, every restored checkpoint checked clean, the recoveries and the
//! trials run again counted in `recovery.json` and `summary.json`, and no process or shared
//! memory left.
//!
//! Length: the issue asks for 300 trials and 60 kills; that is what runs here (the two runs
//! took 1.2-2.4 minutes on a 2-core machine, docs/reliability.md);
//! `LCSBOT_CHAOS_TRIALS=1000 LCSBOT_CHAOS_KILLS=200` is the longer run. The remote graph (the
//! bridge as a participant) is not covered: group recovery needs every participant on one
//! machine, and the launcher refuses a graph that spreads them.
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};
use systest::*;

/// Trials of the run: 300 (the CI length), or `LCSBOT_CHAOS_TRIALS`.
fn trials() -> usize {
    env_count("LCSBOT_CHAOS_TRIALS", 300)
}

/// Kills: 60, or `LCSBOT_CHAOS_KILLS` (the longer run: 1000 trials, 200 kills).
fn kills_wanted() -> usize {
    env_count("LCSBOT_CHAOS_KILLS", 60)
}

fn env_count(var: &str, default: usize) -> usize {
    std::env::var(var).map(|v| v.parse().unwrap_or_else(|_| panic!("{var}={v}: not a count"))).unwrap_or(default)
}
const PREFIX: &str = "lcsbot_ch_";

/// The participants as the kernel names their processes (15 characters at most).
const VICTIMS: [&str; 5] = ["lcsbot-arena", "lcsbot-sensors", "lcsbot-tile-mon", "lcsbot-motor-dr", "lcsbot-learner"];

/// The shipped `sim.toml` with group recovery, [`trials`] trials, every participant restarted
/// on failure (up to more times than there are kills), on this process's own prefix. The
/// lockstep timeout is raised so that no round is skipped while the launcher stops a group
/// (a skipped round would change the run).
fn chaos_graph(dir: &Path) -> PathBuf {
    let mut text = std::fs::read_to_string(root().join("launch/graphs/sim.toml")).expect("shipped graph");
    for (a, b) in [
        ("iceoryx2_prefix = \"lcsbot_sim_\"", format!("iceoryx2_prefix = \"{PREFIX}\"")),
        (
            "experiment = \"xtcs-two\"",
            format!("experiment = \"xtcs-two\"\ntrials = {}\ngroup_recovery = true", trials()),
        ),
        ("lockstep_timeout_ms = 1000", "lockstep_timeout_ms = 5000".into()),
        ("max_restarts = 3\n", String::new()),
        ("kind = \"arena\"\n", "kind = \"arena\"\nrestart = \"on-failure\"\n".into()),
    ] {
        assert!(text.contains(a), "sim.toml has no {a:?}");
        text = text.replacen(a, &b, 1);
    }
    let text = text.replace(
        "restart = \"on-failure\"\n",
        &format!("restart = \"on-failure\"\nmax_restarts = {}\n", kills_wanted() + 5),
    );
    let p = dir.join("chaos.toml");
    std::fs::write(&p, own_prefixes(&text)).expect("write graph");
    p
}

/// A number in `lo..hi` from a fixed-seed generator (64-bit LCG, high bits).
fn next(state: &mut u64, lo: u64, hi: u64) -> u64 {
    *state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
    lo + (*state >> 33) % (hi - lo)
}

/// The highest trial count a learner's log line reports done ("trial N/M ... energy").
fn trials_done(line: &str) -> Option<usize> {
    let rest = line.split("trial ").nth(1).filter(|_| line.contains(" energy "))?;
    rest.split('/').next()?.parse().ok()
}

/// Every part of the group checkpoints left in a run folder, opened as the participants
/// open them (magic, version, length, checksum).
fn parts_clean(run: &Path) -> usize {
    let envelope =
        lcs::persist::Envelope { magic: "LCSBOT-GROUP-CHECKPOINT-PART", version: 1, kind: "group-checkpoint-part" };
    let mut n = 0;
    for dir in std::fs::read_dir(run.join("group-checkpoints")).expect("checkpoints").flatten() {
        let Ok(parts) = std::fs::read_dir(dir.path()) else { continue };
        for part in parts.flatten() {
            let bytes = std::fs::read(part.path()).expect("part");
            envelope.open(&bytes).unwrap_or_else(|e| panic!("{}: {e}", part.path().display()));
            n += 1;
        }
    }
    n
}

/// Processes still running with `dir` on their command line.
fn processes_in(dir: &Path) -> Vec<String> {
    let needle = dir.to_string_lossy().into_owned();
    let mut left = Vec::new();
    for e in std::fs::read_dir("/proc").expect("/proc").flatten() {
        let Ok(cmd) = std::fs::read(e.path().join("cmdline")) else { continue };
        if String::from_utf8_lossy(&cmd).contains(&needle) && e.file_name() != std::process::id().to_string().as_str() {
            left.push(String::from_utf8_lossy(&cmd).replace('\0', " "));
        }
    }
    left
}

fn run_args<'a>(g: &'a Path, out: &'a Path) -> [&'a str; 4] {
    ["run", g.to_str().expect("path"), "--out", out.to_str().expect("path")]
}

#[test]
fn sixty_kills_over_every_participant_leave_the_trial_log_of_the_uninterrupted_run() {
    let (trials, wanted) = (trials(), kills_wanted());
    // Time limits scale with the length (the CI length's: 300 s clean, 600 s with kills).
    let limit = |s: u64| Duration::from_secs(s * trials.max(300) as u64 / 300);
    let s = Scratch::new("chaos");
    let g = chaos_graph(&s.0);
    // The uninterrupted run.
    let clean_dir = s.0.join("clean");
    let t_clean = Instant::now();
    let out = run_lcsbot(&run_args(&g, &clean_dir), limit(300));
    let clean_s = t_clean.elapsed().as_secs_f64();
    assert!(out.status.success(), "{}", text(&out));
    let clean = std::fs::read(clean_dir.join("trials.csv")).expect("clean trials.csv");
    assert_eq!(csv_rows(&clean_dir.join("trials.csv")).len(), trials + 1);
    assert_eq!(lockstep_skips(&clean_dir), Some(0), "{}", text(&out));

    // The run with kills.
    let run = s.0.join("chaos");
    let t0 = Instant::now();
    let mut w = Watched::new(spawn_lcsbot(&run_args(&g, &run)));
    let mut rng = 0xc4a0_5eed_u64;
    let (mut done, mut kills, mut by_victim) = (0usize, 0usize, [0usize; 5]);
    let see = |l: &str, done: &mut usize| {
        if let Some(n) = trials_done(l) {
            *done = (*done).max(n);
        }
    };
    while kills < wanted {
        let delay = Duration::from_millis(next(&mut rng, 100, 700));
        let until = Instant::now() + delay;
        while Instant::now() < until {
            if let Some(l) = w.next_line(Duration::from_millis(10)) {
                see(&l, &mut done);
            }
        }
        assert!(t0.elapsed() < limit(600), "the run took too long ({kills} kills so far)");
        if done >= trials - 3 {
            break; // too near the end for another kill to land mid-run
        }
        let v = next(&mut rng, 0, VICTIMS.len() as u64) as usize;
        let Some(pid) = child_named(w.id(), VICTIMS[v]) else { continue };
        signal(pid, libc::SIGKILL);
        kills += 1;
        by_victim[v] += 1;
        // The launcher restores the group from a checkpoint whose every part it opened clean
        // (or from the start, before the first checkpoint is complete).
        let l = w.wait_for_line(&format!("lcsbot: group recovery {kills} after "), Duration::from_secs(120));
        let checked = l.split(" parts checked clean").next().and_then(|h| h.rsplit('(').next()?.parse::<usize>().ok());
        assert!(
            (l.contains("from the start (") && checked == Some(0)) || checked == Some(VICTIMS.len()),
            "kill {kills}: the restored checkpoint was not checked whole: {l}"
        );
    }
    let out = w.finish(limit(600), "graph with participants killed at random");
    let chaos_s = t0.elapsed().as_secs_f64();
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    assert!(kills >= wanted * 3 / 4, "only {kills} kills landed mid-run\n{all}");
    assert!(by_victim.iter().all(|&n| n > 0), "every participant killed at least once: {by_victim:?}");
    let chaos = std::fs::read(run.join("trials.csv")).expect("chaos trials.csv");
    assert!(chaos == clean, "the trial log differs from the uninterrupted run's\n{all}");
    assert_eq!(lockstep_skips(&run), Some(0), "{all}");
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("recovery.json")).expect("recovery.json"))
            .expect("recovery.json is JSON");
    assert_eq!(report["recoveries"].as_u64(), Some(kills as u64), "{report}");
    let replayed = report["trials_replayed"].as_u64().expect("trials_replayed");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).expect("summary.json")).unwrap();
    assert_eq!(summary["group_recovery"]["recoveries"].as_u64(), Some(kills as u64), "summary.json counts them");
    assert_eq!(summary["group_recovery"]["trials_replayed"].as_u64(), Some(replayed), "summary.json counts them");
    let restart: Vec<f64> =
        report["each"].as_array().expect("each").iter().map(|r| r["restart_s"].as_f64().expect("restart_s")).collect();
    assert!(parts_clean(&run) >= VICTIMS.len(), "the last complete checkpoint is on disk");
    let prefix = own_prefix(PREFIX);
    assert!(shm_files(&prefix).is_empty(), "stale shared memory: {:?}", shm_files(&prefix));
    assert!(processes_in(&s.0).is_empty(), "processes left: {:?}", processes_in(&s.0));
    let mean_restart = restart.iter().sum::<f64>() / restart.len().max(1) as f64;
    eprintln!(
        "chaos: {kills} kills {by_victim:?} (arena, sensors, tile monitor, motor driver, learner); {replayed} finished \
         trials run again; clean run {clean_s:.1} s, run with kills {chaos_s:.1} s ({:.2} s per recovery overall); \
         launcher's stop-and-restart {mean_restart:.2} s on average",
        (chaos_s - clean_s) / kills.max(1) as f64
    );
}
