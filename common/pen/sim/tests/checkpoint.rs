//! The learner's checkpoint: its learning state saves and restores exactly; corrupt bytes
//! are refused; a restored learner starts by wandering home at the checkpoint's trial.
use arena::experiment::{build_learner, build_rig, preset};

#[test]
fn learner_state_round_trips_and_corruption_is_refused() {
    let mut cfg = preset("xtcs-two").unwrap();
    cfg.trials = 3;
    cfg.teleport_home = true;
    let mut rig = build_rig(&cfg, 4).unwrap();
    rig.run_trials(2).unwrap();
    let saved = rig.learner().save_agent().unwrap();
    assert!(!saved.is_empty());
    let mut fresh = build_learner(&cfg, 4).unwrap();
    fresh.restore(2, rig.learner().calibration().copied(), &saved).unwrap();
    assert_eq!(fresh.save_agent().unwrap(), saved, "restored state differs");
    assert_eq!(fresh.trial_index(), 2);
    assert!(!fresh.in_trial());
    assert_eq!(fresh.agent().stats(), rig.learner().agent().stats());
    // One flipped byte in the payload: the checksum refuses it.
    let mut bad = saved.clone();
    let i = bad.len() - 10;
    bad[i] ^= 0x01;
    let mut other = build_learner(&cfg, 4).unwrap();
    assert!(other.restore(2, None, &bad).is_err());
    // A truncated state too.
    assert!(other.restore(2, None, &saved[..saved.len() / 2]).is_err());
    // And the Q-learning baseline says it has no checkpoint instead of writing garbage.
    let q = build_learner(&preset("qlearn-grid-3-two").unwrap(), 0).unwrap();
    assert!(q.save_agent().is_err());
}
