//! The learner killed (SIGKILL) at twenty pseudo-random points of one lockstep run: the
//! launcher restarts it, it resumes from its checkpoint, the run completes, the checkpoint is
//! whole after every kill (its checksum verified), each kill costs at most the trial in
//! flight, and the final checkpoint holds exactly the run's trials.
use std::time::{Duration, Instant};
use systest::*;

const KILLS: usize = 20;
const TRIALS: usize = 200;

/// Checks a checkpoint the way the learner reads it: its checksummed envelope (magic,
/// version, kind, length, FNV-1a 64 of the body), then the JSON body.
fn checkpoint_whole(path: &std::path::Path) -> Result<serde_json::Value, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let envelope =
        lcs::persist::Envelope { magic: "LCSBOT-LEARNER-CHECKPOINT", version: 2, kind: "learner-checkpoint" };
    let body = envelope.open(&bytes).map_err(|e| format!("a torn checkpoint: {e}"))?;
    serde_json::from_slice(body).map_err(|e| format!("body: {e}"))
}

/// A number in `lo..hi` from a fixed-seed generator (64-bit LCG, high bits).
fn next(state: &mut u64, lo: u64, hi: u64) -> u64 {
    *state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
    lo + (*state >> 33) % (hi - lo)
}

#[test]
fn the_learner_killed_twenty_times_loses_at_most_the_trial_in_flight_each_time() {
    let s = Scratch::new("kills");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_k1_\""),
            ("lockstep_timeout_ms = 1000", "lockstep_timeout_ms = 200"),
            (
                "experiment = \"xtcs-two\"",
                &format!("experiment = \"xtcs-two\"\ntrials = {TRIALS}\nteleport_home = true"),
            ),
            ("max_restarts = 3", &format!("max_restarts = {}", KILLS + 1)),
        ],
    );
    let out_dir = s.0.join("run");
    let ck = out_dir.join("checkpoint.lcsbot");
    let mut w = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]));
    // The log as it comes: the highest trial the learner has reported done, and its resumes.
    let mut done = 0usize; // trials reported done (1-based count) so far
    let take = |line: &str, done: &mut usize| -> Option<usize> {
        if let Some(rest) = line.split("trial ").nth(1).filter(|_| line.contains(" energy ")) {
            if let Some(n) = rest.split('/').next().and_then(|n| n.parse::<usize>().ok()) {
                *done = (*done).max(n);
            }
        }
        line.split("next_trial=").nth(1).and_then(|r| r.split_whitespace().next()).and_then(|n| n.parse().ok())
    };
    let mut rng = 0x5eed_u64;
    let mut kills = 0;
    let mut repeated = 0usize;
    let t0 = Instant::now();
    // The first kill only once a trial is done, so there is a checkpoint to resume from (a
    // learner killed before its first checkpoint starts afresh and says no `next_trial=`; on
    // a loaded machine the start-up can outlast the first random delay).
    while done < 1 {
        let Some(l) = w.next_line(Duration::from_secs(120).saturating_sub(t0.elapsed())) else {
            panic!("no trial done within 120 s\n{}", w.text_so_far());
        };
        take(&l, &mut done);
    }
    while kills < KILLS {
        // Let the learner run for a while (after its first trial, or after its resume).
        let delay = Duration::from_millis(next(&mut rng, 50, 700));
        let until = Instant::now() + delay;
        while Instant::now() < until {
            if let Some(l) = w.next_line(Duration::from_millis(10)) {
                take(&l, &mut done);
            }
        }
        assert!(t0.elapsed() < Duration::from_secs(400), "the run took too long ({kills} kills so far)");
        if done >= TRIALS - 5 {
            break; // too near the end for another kill to land mid-run
        }
        let Some(learner) = child_named(w.id(), "lcsbot-learner") else { continue };
        let before = done;
        signal(learner, libc::SIGKILL);
        kills += 1;
        // The checkpoint on disk is whole whatever the moment of the kill.
        if ck.is_file() {
            checkpoint_whole(&ck).unwrap_or_else(|e| panic!("after kill {kills}: {e}"));
        }
        // Wait for the restarted learner to say where it resumes: at most the trial in flight
        // (or, between a trial's end and its checkpoint at home, that trial) is run again.
        let deadline = Instant::now() + Duration::from_secs(60);
        let resumed = loop {
            let l = w.next_line(deadline.saturating_duration_since(Instant::now())).expect("no resume after a kill");
            if let Some(n) = take(&l, &mut done) {
                break n;
            }
        };
        assert!(resumed + 1 >= before, "kill {kills}: resumed at trial {resumed} after {before} were done");
        repeated += before - resumed.min(before);
    }
    eprintln!("{kills} kills; {repeated} finished trials run again in all; {:.1} s", t0.elapsed().as_secs_f64());
    let out = w.finish(Duration::from_secs(400), "graph with a learner killed twenty times");
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    assert!(kills >= 15, "only {kills} kills landed mid-run\n{all}");
    let rows = csv_rows(&out_dir.join("trials.csv"));
    assert_eq!(rows.len(), TRIALS + 1, "every trial once, and a header\n{all}");
    let trials: Vec<usize> = rows[1..].iter().map(|r| r[2].parse().expect("trial index")).collect();
    assert_eq!(trials, (0..TRIALS).collect::<Vec<_>>(), "trial indices");
    let fin = checkpoint_whole(&ck).unwrap_or_else(|e| panic!("final checkpoint: {e}"));
    assert_eq!(fin["next_trial"].as_u64(), Some(TRIALS as u64), "final checkpoint's next trial");
    assert_eq!(fin["records"].as_array().map(Vec::len), Some(TRIALS), "final checkpoint's records");
    assert!(!fin["agent"].as_str().unwrap_or("").is_empty(), "final checkpoint holds no population");
    assert!(shm_files("lcsbot_k1_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_k1_"));
}

#[test]
fn the_motor_driver_and_the_sensors_killed_mid_run_are_restarted_and_the_run_goes_on() {
    let s = Scratch::new("kill-drivers");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_k2_\""),
            ("lockstep_timeout_ms = 1000", "lockstep_timeout_ms = 200"),
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 30\nteleport_home = true"),
        ],
    );
    let out_dir = s.0.join("run");
    let mut w = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", out_dir.to_str().unwrap()]));
    // (Process names as the kernel keeps them: 15 characters at most.)
    for (at, comm, name) in
        [("trial 3/30", "lcsbot-motor-dr", "motor-driver"), ("trial 8/30", "lcsbot-sensors", "sensors")]
    {
        w.wait_for_line(at, Duration::from_secs(120));
        let pid = child_named(w.id(), comm).unwrap_or_else(|| panic!("no {comm} process"));
        signal(pid, libc::SIGKILL);
        w.wait_for_line(&format!("lcsbot: {name} failed (signal 9); restart 1 of"), Duration::from_secs(120));
    }
    let out = w.finish(Duration::from_secs(300), "graph with its motor driver and sensors killed");
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    // While the driver was gone the arena stopped the wheels rather than hold the last targets.
    assert!(
        all.contains("no wheel targets from the motor driver within the lockstep timeout; wheels stopped"),
        "{all}"
    );
    assert_eq!(csv_rows(&out_dir.join("trials.csv")).len(), 31, "30 trials and a header\n{all}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out_dir.join("summary.json")).expect("summary")).expect("json");
    assert!(summary["lockstep_skips"].as_u64().is_some_and(|n| n >= 1), "a run with kills is not comparable\n{all}");
    assert!(shm_files("lcsbot_k2_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_k2_"));
}
