//! The run folder's disk fills mid-run.
//!
//! `sim.toml` with its run folder on a small tmpfs that this test mounts (as root; where it
//! cannot, the test says why and passes without running: a container without the right to
//! mount). Once the learner's first checkpoint is there, a file takes all the space that is
//! left; the learner's next checkpoint cannot be written. What must happen: the learner
//! names the file and the cause and exits with `service::EXIT_STORAGE_FULL`; the launcher
//! does not restart it into the same full disk but stops the graph and exits 1; the
//! checkpoint on disk is the last complete one, whole (it opens, checksum and all), with no
//! partial temporary file beside it; no shared memory and no process is left.
//!
//! And with group recovery (`[run] group_recovery = true`): once space is freed,
//! `lcsbot run --resume` goes on from the newest complete group checkpoint and the run's
//! trial log comes out byte for byte the uninterrupted run's, the resumption counted in
//! `summary.json` and `recovery.json`.
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};
use systest::*;

/// A tmpfs of `size` mounted at a fresh folder, unmounted (and removed) on drop.
struct SmallDisk(PathBuf);

impl SmallDisk {
    fn mount(tag: &str, size: &str) -> Result<SmallDisk, String> {
        let dir = std::env::temp_dir().join(format!("lcsbot-diskfull-{tag}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|e| format!("creating {}: {e}", dir.display()))?;
        let out = Command::new("mount")
            .args(["-t", "tmpfs", "-o", &format!("size={size}"), "tmpfs"])
            .arg(&dir)
            .output()
            .map_err(|e| format!("running mount: {e}"))?;
        if !out.status.success() {
            let _ = std::fs::remove_dir(&dir);
            return Err(format!("mount -t tmpfs failed: {}", String::from_utf8_lossy(&out.stderr).trim()));
        }
        Ok(SmallDisk(dir))
    }

    /// As [`SmallDisk::mount`], or `None` after saying why the test is skipped.
    fn mount_or_skip(tag: &str, size: &str) -> Option<SmallDisk> {
        SmallDisk::mount(tag, size)
            .map_err(|why| eprintln!("skipped: cannot make a small filesystem here ({why})"))
            .ok()
    }

    /// Writes zeros to `name` until the disk is full; returns the bytes written.
    fn fill(&self, name: &str) -> u64 {
        use std::io::Write;
        let mut f = std::fs::File::create(self.0.join(name)).expect("create the filler");
        let block = vec![0u8; 4096];
        let mut written = 0;
        while f.write_all(&block).is_ok() {
            written += block.len() as u64;
        }
        let _ = f.sync_all();
        written
    }
}

impl Drop for SmallDisk {
    fn drop(&mut self) {
        let _ = Command::new("umount").arg(&self.0).status();
        let _ = std::fs::remove_dir(&self.0);
    }
}

/// Waits until `ready` holds, failing with `what` after `limit`.
fn wait_until(what: &str, limit: Duration, ready: impl Fn() -> bool) {
    let t0 = Instant::now();
    while !ready() {
        assert!(t0.elapsed() < limit, "no {what} within {limit:?}");
        std::thread::sleep(Duration::from_millis(5));
    }
}

#[test]
fn a_full_disk_stops_the_run_naming_the_file_and_keeps_the_last_checkpoint_whole() {
    let Some(disk) = SmallDisk::mount_or_skip("stop", "4m") else { return };
    let prefix = "lcsbot_dfull_";
    let s = Scratch::new("disk-full");
    let g = sim_graph(&s.0, prefix, "trials = 200");
    let run = disk.0.join("run");
    let launcher = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", run.to_str().unwrap()]));
    let checkpoint = run.join("checkpoint.lcsbot");
    wait_until(&checkpoint.display().to_string(), Duration::from_secs(60), || checkpoint.is_file());
    let before = svc_learner::read_checkpoint(&run).expect("the first checkpoint opens");
    let filled = disk.fill("filler");
    assert!(filled > 0, "the filler wrote nothing");
    let out = launcher.finish(Duration::from_secs(60), "the launcher on a full disk");
    let log = text(&out);
    assert_eq!(out.status.code(), Some(1), "{log}");
    assert!(
        log.contains(&format!("cannot write {}", checkpoint.display())) && log.contains("No space left on device"),
        "the learner names the file and the cause\n{log}"
    );
    assert!(log.contains("the disk is full; stopping the graph (not restarted)"), "{log}");
    assert!(!log.contains("restart 1 of"), "restarted into the full disk\n{log}");
    let after = svc_learner::read_checkpoint(&run).expect("the checkpoint on the full disk still opens");
    assert!(after.next_trial >= before.next_trial, "an older checkpoint than the first");
    assert_eq!(after.records.len(), after.next_trial, "the checkpoint's records and its next trial agree");
    let tmp: Vec<_> = std::fs::read_dir(&run)
        .unwrap()
        .flatten()
        .filter(|e| e.path().extension().is_some_and(|x| x == "tmp"))
        .collect();
    assert!(tmp.is_empty(), "partial files left: {tmp:?}");
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
}

/// Whether a group checkpoint of the run has every participant's part (the newest complete
/// one is what `--resume` goes on from).
fn has_complete_checkpoint(run: &Path) -> bool {
    let Ok(dirs) = std::fs::read_dir(run.join("group-checkpoints")) else { return false };
    dirs.flatten().any(|d| {
        std::fs::read_dir(d.path())
            .map(|p| p.flatten().filter(|f| f.path().extension().is_some_and(|x| x == "part")).count() == 5)
            .unwrap_or(false)
    })
}

#[test]
fn after_space_is_freed_resume_completes_the_run_with_the_uninterrupted_trial_log() {
    let Some(disk) = SmallDisk::mount_or_skip("resume", "16m") else { return };
    let prefix = "lcsbot_dres_";
    let s = Scratch::new("disk-full-resume");
    let g = sim_graph(&s.0, prefix, "trials = 60\ngroup_recovery = true");
    let gs = g.to_str().unwrap();
    let clean = s.0.join("clean");
    let out = run_lcsbot(&["run", gs, "--out", clean.to_str().unwrap()], Duration::from_secs(120));
    assert!(out.status.success(), "the uninterrupted run\n{}", text(&out));
    let run = disk.0.join("run");
    let launcher = Watched::new(spawn_lcsbot(&["run", gs, "--out", run.to_str().unwrap()]));
    wait_until("complete group checkpoint", Duration::from_secs(60), || has_complete_checkpoint(&run));
    assert!(disk.fill("filler") > 0, "the filler wrote nothing");
    let out = launcher.finish(Duration::from_secs(60), "the launcher on a full disk");
    let log = text(&out);
    assert_eq!(out.status.code(), Some(1), "{log}");
    assert!(log.contains("the disk is full; stopping the graph (not restarted)"), "{log}");
    assert!(!run.join("trials.csv").exists(), "the stopped run wrote its trial log\n{log}");
    std::fs::remove_file(disk.0.join("filler")).expect("free the space");
    let out = run_lcsbot(&["run", gs, "--out", run.to_str().unwrap(), "--resume"], Duration::from_secs(120));
    let log = text(&out);
    assert!(out.status.success(), "the resumed run\n{log}");
    assert!(log.contains("group recovery 1 after the run's previous launcher"), "{log}");
    for line in log.lines().filter(|l| l.contains("group recover")) {
        eprintln!("{line}");
    }
    assert!(
        !log.contains("restarted every participant from the start"),
        "no complete checkpoint was found to go on from\n{log}"
    );
    let want = std::fs::read(clean.join("trials.csv")).expect("the clean trial log");
    let got = std::fs::read(run.join("trials.csv")).expect("the resumed run's trial log");
    assert!(want == got, "the resumed run's trial log differs from the uninterrupted run's");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["group_recovery"]["recoveries"], 1, "{summary}");
    let recovery: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run.join("recovery.json")).unwrap()).unwrap();
    assert_eq!(recovery["each"][0]["failed"], "the run's previous launcher (lcsbot run --resume)");
    assert_eq!(recovery["trials_replayed"], summary["group_recovery"]["trials_replayed"]);
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
}
