//! A learner asked to resume from a checkpoint it cannot trust stops with an error naming
//! the file, and leaves the file as it was (the operator can still inspect or repair it).
use std::process::{Command, Stdio};
use std::time::Duration;
use systest::*;

#[test]
fn a_learner_resuming_from_a_corrupt_checkpoint_fails_naming_it_and_keeps_it() {
    let s = Scratch::new("bad-checkpoint");
    let g = graph_copy(
        "sim.toml",
        &s.0,
        "sim.toml",
        &[("iceoryx2_prefix = \"lcsbot_sim_\"", "iceoryx2_prefix = \"lcsbot_ck1_\"")],
    );
    let run_dir = s.0.join("run");
    std::fs::create_dir_all(&run_dir).expect("run dir");
    let ck = run_dir.join("checkpoint.lcsbot");
    for (what, bytes, want) in [
        (
            "torn",
            b"LCSBOT-LEARNER-CHECKPOINT 1\nfnv1a64 0123456789abcdef\n{\"next_trial\": 4".to_vec(),
            "checksum mismatch",
        ),
        ("foreign", b"#!/bin/sh\necho hello\n".to_vec(), "not a learner checkpoint"),
        ("newer", b"LCSBOT-LEARNER-CHECKPOINT 9\nfnv1a64 0\n{}".to_vec(), "format version 9"),
    ] {
        std::fs::write(&ck, &bytes).expect("write the bad checkpoint");
        let child = Command::new(bin_dir().join("lcsbot-learner"))
            .args(["--graph", g.to_str().unwrap(), "--name", "learner", "--run-dir", run_dir.to_str().unwrap()])
            .arg("--resume")
            .stdin(Stdio::null())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .expect("start the learner");
        let out = wait_with_watchdog(child, Duration::from_secs(60), "learner with a bad checkpoint");
        let all = text(&out);
        assert!(!out.status.success(), "{what}: the learner ran on a bad checkpoint\n{all}");
        assert!(all.contains(want) && all.contains(&ck.display().to_string()), "{what}: unclear error\n{all}");
        assert_eq!(std::fs::read(&ck).expect("checkpoint still there"), bytes, "{what}: the checkpoint was changed");
    }
    assert!(shm_files("lcsbot_ck1_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_ck1_"));
}
