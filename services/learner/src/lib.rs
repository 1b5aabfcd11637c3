//! The learner service: the trial protocol and the classifier system.
//!
//! [`arena::Learner`] runs calibration, orientation, the learner in control (X-TCS by
//! default; TCS or the Q-learning baseline by `[run] experiment`), rewards from the tile
//! monitor discounted by elapsed time, the 30 s timeout and the wander home. This crate wires
//! it to the bus: one `MotorCommand` per `SensorSample`, `TrialEvent`s, `LearnerStats` after
//! each trial, and a lockstep acknowledgement per sample. It waits, before handling a sample
//! stamped `t`, for the tile monitor's acknowledgement of `t`, so every tile report stamped at
//! or before the sample is queued first (the in-process rig's order).
//!
//! After every `checkpoint_every` trials it writes `checkpoint.lcsbot` in the run folder
//! atomically (population, RNG state, calibration, the trial records so far, the next trial);
//! `--resume` continues from it: the trial in flight when the learner died is abandoned (a
//! `TrialEvent` of kind `Abandoned`), the robot wanders home, and the run goes on. When the
//! last trial is done it writes the run folder (per-trial CSV, plots, `summary.json`, as
//! `lcsbot lab run` does) and exits.

use anyhow::{bail, Context as _, Result};
use arena::rig::{TrialLog, TrialRecord};
use msgs::{
    topics, ClockTick, Header, LearnerStats, LockstepAck, MotorCommand, SensorSample, TileReport, TrialEvent,
    TrialEventKind,
};
use serde::{Deserialize, Serialize};
use service::lockstep::{is_ready, participant_id, process_of_kind, RunSpec, READY, READY_TO_CALIBRATE};
use service::{Context, Shutdown};
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{info, info_span, warn};

const CHECKPOINT: &str = "checkpoint.lcsbot";
const MAGIC_NAME: &str = "LCSBOT-LEARNER-CHECKPOINT ";
const MAGIC: &str = "LCSBOT-LEARNER-CHECKPOINT 1";

/// What a checkpoint holds.
#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The next trial to run.
    pub next_trial: usize,
    /// The calibration.
    pub calibration: Option<arena::Calibration>,
    /// Completed trials.
    pub records: Vec<TrialRecord>,
    /// The learning system's exact state (lcs state format).
    pub agent: String,
    /// Simulated time of the checkpoint, ns.
    pub stamp_ns: u64,
}

/// Writes a checkpoint atomically: magic line, checksum line, JSON.
pub fn write_checkpoint(dir: &Path, c: &Checkpoint) -> Result<()> {
    let body = serde_json::to_string(c).context("encoding the checkpoint")?;
    let text = format!("{MAGIC}\nfnv1a64 {:016x}\n{body}", lcs::persist::fnv1a64(body.as_bytes()));
    lab::out::write_durable(&dir.join(CHECKPOINT), text.as_bytes())?;
    Ok(())
}

/// Reads a checkpoint, rejecting a truncated or corrupt file with the reason.
pub fn read_checkpoint(dir: &Path) -> Result<Checkpoint> {
    let path = dir.join(CHECKPOINT);
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut parts = text.splitn(3, '\n');
    let (magic, sum, body) = (parts.next().unwrap_or(""), parts.next().unwrap_or(""), parts.next().unwrap_or(""));
    if magic != MAGIC {
        if let Some(v) = magic.strip_prefix(MAGIC_NAME) {
            bail!(
                "{}: a learner checkpoint of format version {}, this build reads {}",
                path.display(),
                v.trim(),
                MAGIC.strip_prefix(MAGIC_NAME).unwrap_or("").trim()
            );
        }
        bail!("{}: not a learner checkpoint (first line {magic:?})", path.display());
    }
    let want = sum.strip_prefix("fnv1a64 ").and_then(|h| u64::from_str_radix(h, 16).ok());
    let got = lcs::persist::fnv1a64(body.as_bytes());
    if want != Some(got) {
        bail!("{}: checksum mismatch (truncated or corrupt checkpoint)", path.display());
    }
    serde_json::from_str(body).with_context(|| format!("{}: decoding", path.display()))
}

/// Runs the learner until its trials are done (then writes the run folder) or a stop.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    // One thread: the single-thread iceoryx2 port flavour (no lock per call).
    let local = ctx.bus.local();
    let spec = RunSpec::load(ctx)?;
    let name = spec.section.experiment.clone();
    let mut log = TrialLog::new();
    // Trials completed before a restart (from the checkpoint); `log` holds the ones since.
    let mut earlier: Vec<TrialRecord> = Vec::new();
    let mut learner = if ctx.resume && ctx.run_dir.join(CHECKPOINT).is_file() {
        let c = read_checkpoint(&ctx.run_dir)?;
        info!(next_trial = c.next_trial, done = c.records.len(), "resuming from the checkpoint");
        earlier = c.records;
        let mut l = arena::experiment::build_learner(&spec.cfg, spec.seed)?;
        l.restore(c.next_trial, c.calibration, c.agent.as_bytes())?;
        l
    } else {
        arena::experiment::build_learner(&spec.cfg, spec.seed)?
    };
    // On another machine than the motor driver, this process's zenoh liveliness token tells
    // the robot side (its bridge, and from it the motor driver) that the learner is there.
    let here = ctx.graph.machine_of(&ctx.process);
    let remote = ctx
        .graph
        .processes
        .iter()
        .any(|p| p.kind == graph::ProcessKind::MotorDriver && ctx.graph.machine_of(p) != here);
    let _alive = if remote { Some(ctx.bus.liveliness().context("declaring the learner's liveliness")?) } else { None };
    let mut samples = local.subscriber::<SensorSample>(topics::SENSORS)?;
    let mut tiles = local.subscriber::<TileReport>(topics::TILE)?;
    let mut clock = local.subscriber::<ClockTick>(topics::CLOCK)?;
    let mut cmds = local.publisher::<MotorCommand>(topics::MOTOR_CMD)?;
    let mut events = local.publisher::<TrialEvent>(topics::TRIAL)?;
    let mut stats = local.publisher::<LearnerStats>(topics::LEARNER_STATS)?;
    let mut ack_pub = local.publisher::<LockstepAck>(&topics::ack(ctx.name()))?;
    let me = participant_id(ctx, ctx.name());
    let tile_monitor = process_of_kind(ctx, graph::ProcessKind::TileMonitor);
    let monitor = tile_monitor.map(|(_, id)| id);
    // The tile monitor's acknowledgements (it may run on another machine).
    let mut acks = match tile_monitor {
        Some((name, _)) => Some(local.subscriber::<LockstepAck>(&topics::ack(name))?),
        None => None,
    };
    if ctx.resume {
        // The trial in flight when we died is not counted.
        let t = learner.trial_index() as u32;
        events.send(&TrialEvent {
            header: Header::new(0, 0),
            trial: t,
            kind: TrialEventKind::Abandoned as u8,
            ..Default::default()
        })?;
    }
    // Without a calibration to resume, the learner calibrates first and asks for the robot
    // to be next to the lamp.
    let ready = if learner.calibration().is_some() { READY } else { READY_TO_CALIBRATE };
    // The arena's first tick, or the first sample if it comes first (a graph that does not
    // bridge the clock to this machine): that sample is kept, it is the first to answer.
    let mut heard = false;
    let mut first_sample: Option<SensorSample> = None;
    while !heard && first_sample.is_none() && !stop.requested() {
        ack_pub.send(&LockstepAck { header: Header::new(0, 0), participant: me, _pad: 0, tick: ready, covers: 0 })?;
        heard = service::recv(&mut clock, Duration::from_millis(50))?.is_some();
        first_sample = samples.try_recv()?;
    }
    // Keep the handshake subscriber alive and drained: dropping a subscriber while its
    // publisher runs was measured to slow the publisher's other deliveries by milliseconds.
    let group_ns = spec.period_ticks * spec.dt_ns;
    let trials = spec.cfg.trials;
    let every = spec.section.checkpoint_every;
    let mut monitor_acked: u64 = 0;
    // The monitor's reports covered by its latest acknowledgement, and those seen (sequence
    // numbers, so counts from 0).
    let mut monitor_covers: u64 = 0;
    let mut tiles_seen: u64 = 0;
    let mut out_events = Vec::with_capacity(4);
    let wall0 = Instant::now();
    let mut last_t = 0u64;
    let mut checkpoints = true;
    let mut finished_event: Option<TrialEvent> = None;
    let mut span = info_span!("trial", n = learner.trial_index()).entered();
    // Rounds that went on without an answer: the arena's count (on its clock ticks) and the
    // waits for the tile monitor that timed out here.
    let (mut arena_skips, mut own_skips) = (0u64, 0u64);
    while !stop.requested() {
        while let Some(c) = clock.try_recv()? {
            arena_skips = arena_skips.max(c.skips);
        }
        let s = match first_sample.take() {
            Some(s) => s,
            None => match service::recv(&mut samples, Duration::from_millis(200))? {
                Some(s) => s,
                None => continue,
            },
        };
        let t = s.header.stamp_ns;
        last_t = t;
        let tick = t / group_ns.max(1);
        // Every tile report stamped at or before t is out once the monitor has acked tick t,
        // and it is in once every report the ack covers has arrived: the ack may overtake them
        // on its own topic (a bridge forwards each topic on its own), so arrival order across
        // the two topics does not matter.
        take_tiles(&mut tiles, &mut learner, &mut tiles_seen)?;
        if let (Some(m), Some(acks)) = (monitor, acks.as_mut()) {
            let deadline = Instant::now() + spec.timeout;
            while (monitor_acked < tick || tiles_seen < monitor_covers)
                && Instant::now() < deadline
                && !stop.requested()
            {
                if monitor_acked < tick {
                    if let Some(a) = service::recv(acks, Duration::from_millis(20))? {
                        if a.participant == m && !is_ready(a.tick) && a.tick >= monitor_acked {
                            monitor_acked = a.tick;
                            monitor_covers = monitor_covers.max(a.covers);
                        }
                    }
                } else if let Some(r) = service::recv(&mut tiles, Duration::from_millis(20))? {
                    // The ack is in; wait on the reports it covers.
                    tiles_seen = tiles_seen.max(r.header.seq + 1);
                    learner.on_tile_report(&r);
                }
                take_tiles(&mut tiles, &mut learner, &mut tiles_seen)?;
            }
            if monitor_acked < tick || tiles_seen < monitor_covers {
                own_skips += 1;
            }
            if monitor_acked < tick {
                warn!(tick, "tile monitor did not acknowledge in time; going on with the reports at hand");
            } else if tiles_seen < monitor_covers {
                warn!(
                    tick,
                    seen = tiles_seen,
                    covered = monitor_covers,
                    "tile reports the monitor acknowledged did not arrive in time"
                );
            }
        }
        out_events.clear();
        let cmd = learner.on_sample(&s, &mut out_events)?;
        cmds.send(&cmd)?;
        for e in &out_events {
            events.send(e)?;
            if e.kind() == TrialEventKind::RunFinished {
                finished_event = Some(*e);
            }
            let done = log.push(e).cloned();
            if let Some(r) = &done {
                let recent: Vec<&TrialRecord> = earlier.iter().chain(log.records()).collect();
                let w = recent.len().min(20);
                let succ = recent[recent.len() - w..].iter().filter(|r| r.success).count();
                info!(
                    "trial {}/{} {} energy {:.2}: {}, {} actions; success over the last {w}: {:.0}%",
                    r.trial + 1,
                    trials,
                    if r.explore { "explore" } else { "exploit" },
                    r.energy,
                    r.outcome(spec.cfg.protocol.timeout_s),
                    r.actions,
                    100.0 * succ as f64 / w.max(1) as f64
                );
            }
            match e.kind() {
                // A checkpoint right after calibration, so a learner restarted before the
                // first checkpointed trial keeps the calibration (it could not calibrate
                // again: the robot is no longer next to the lamp).
                TrialEventKind::Calibrated if checkpoints && every > 0 => {
                    if let Ok(bytes) = learner.save_agent() {
                        let c = Checkpoint {
                            next_trial: learner.trial_index(),
                            calibration: learner.calibration().copied(),
                            records: all_records(&earlier, &log),
                            agent: String::from_utf8(bytes).context("agent state is not text")?,
                            stamp_ns: t,
                        };
                        write_checkpoint(&ctx.run_dir, &c)?;
                    }
                }
                TrialEventKind::Home => {
                    stats.send(&learner.stats_msg(t))?;
                    let next = learner.trial_index();
                    if every > 0 && next.is_multiple_of(every) && checkpoints {
                        match learner.save_agent() {
                            Ok(bytes) => {
                                let agent = String::from_utf8(bytes).context("agent state is not text")?;
                                let c = Checkpoint {
                                    next_trial: next,
                                    calibration: learner.calibration().copied(),
                                    records: all_records(&earlier, &log),
                                    agent,
                                    stamp_ns: t,
                                };
                                write_checkpoint(&ctx.run_dir, &c)?;
                            }
                            Err(e) => {
                                warn!("no checkpoints for this run: {e}");
                                checkpoints = false;
                            }
                        }
                    }
                    drop(span);
                    span = info_span!("trial", n = next).entered();
                }
                _ => {}
            }
        }
        ack_pub.send(&LockstepAck {
            header: Header::new(0, t),
            participant: me,
            _pad: 0,
            tick,
            covers: events.next_seq(),
        })?;
        if learner.finished() {
            break;
        }
    }
    drop(span);
    if !learner.finished() {
        info!(trials_done = earlier.len() + log.records().len(), "learner stopped before the end of the run");
        return Ok(());
    }
    let wall_s = wall0.elapsed().as_secs_f64();
    let result = arena::experiment::RunResult {
        seed: spec.seed,
        system: spec.cfg.system,
        task: spec.cfg.task,
        trials: all_records(&earlier, &log),
        trajectories: Vec::new(),
        sim_time_s: last_t as f64 * 1e-9,
        calibration: learner.calibration().copied(),
        stats: learner.agent().stats(),
        optimal_band_s: {
            let (lo, hi) = arena::optimal::optimal_band(&spec.cfg.sim);
            [lo, hi]
        },
    };
    lab::arena_exp::write_run_folder(&ctx.run_dir, &name, &spec.cfg, std::slice::from_ref(&result), wall_s)?;
    while let Some(c) = clock.try_recv()? {
        arena_skips = arena_skips.max(c.skips);
    }
    if spec.lockstep {
        note_lockstep_skips(&ctx.run_dir, arena_skips + own_skips)?;
        if arena_skips + own_skips > 0 {
            warn!(
                arena = arena_skips,
                learner = own_skips,
                "lockstep rounds went on without an answer: this run is not comparable with the in-process one"
            );
        }
    }
    // Say that the run is over a few more times before leaving: a process on another machine
    // hears it through two bridges, and the launcher stops the bridges as soon as we exit.
    if let Some(fin) = finished_event {
        for _ in 0..10 {
            events.send(&fin)?;
            std::thread::sleep(Duration::from_millis(100));
        }
    }
    info!(trials = result.trials.len(), wall_s, dir = %ctx.run_dir.display(), "run finished; run folder written");
    Ok(())
}

/// Adds `lockstep_skips` to the run folder's `summary.json`: the rounds of a lockstep run that
/// went on without every answer (the arena stepping on without the learner or the motor
/// driver, the learner without the tile monitor). 0 means the run's trials are the ones the
/// in-process run gives; anything else means they are not.
fn note_lockstep_skips(dir: &Path, skips: u64) -> Result<()> {
    let path = dir.join("summary.json");
    let text = std::fs::read_to_string(&path).with_context(|| format!("reading {}", path.display()))?;
    let mut v: serde_json::Value =
        serde_json::from_str(&text).with_context(|| format!("{}: decoding", path.display()))?;
    let Some(map) = v.as_object_mut() else { bail!("{}: not a JSON object", path.display()) };
    map.insert("lockstep_skips".into(), skips.into());
    let out = serde_json::to_string_pretty(&v).context("encoding summary.json")?;
    lab::out::write_durable(&path, format!("{out}\n").as_bytes())?;
    Ok(())
}

fn all_records(earlier: &[TrialRecord], log: &TrialLog) -> Vec<TrialRecord> {
    earlier.iter().chain(log.records()).cloned().collect()
}

/// Hands every tile report that has arrived to the learner (held back there until its stamp
/// is reached) and raises `seen` to one past the highest sequence number among them.
fn take_tiles<F: bus::Flavour>(
    tiles: &mut bus::Subscriber<TileReport, F>,
    learner: &mut arena::Learner,
    seen: &mut u64,
) -> Result<()> {
    while let Some(r) = tiles.try_recv()? {
        *seen = (*seen).max(r.header.seq + 1);
        learner.on_tile_report(&r);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sample() -> Checkpoint {
        Checkpoint { next_trial: 3, calibration: None, records: Vec::new(), agent: "state".into(), stamp_ns: 42 }
    }

    fn scratch(name: &str) -> std::path::PathBuf {
        let d = std::env::temp_dir().join(format!("lcsbot-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).expect("scratch");
        d
    }

    #[test]
    fn a_checkpoint_reads_back_as_written() {
        let d = scratch("ok");
        write_checkpoint(&d, &sample()).expect("write");
        let c = read_checkpoint(&d).expect("read");
        assert_eq!((c.next_trial, c.agent.as_str(), c.stamp_ns), (3, "state", 42));
        assert!(!d.join("checkpoint.lcsbot.tmp").exists(), "temporary file left behind");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn corrupt_truncated_and_foreign_checkpoints_are_refused_naming_the_file() {
        let d = scratch("bad");
        write_checkpoint(&d, &sample()).expect("write");
        let path = d.join(CHECKPOINT);
        let good = std::fs::read(&path).expect("read back");
        let body_at = good.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(1).map(|(i, _)| i + 1).unwrap();
        let mut flipped = good.clone();
        flipped[body_at + 5] ^= 0x01;
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            ("one bit flipped in the body", flipped, "checksum mismatch"),
            ("cut in the body", good[..good.len() - 7].to_vec(), "checksum mismatch"),
            ("cut after the magic line", good[..body_at - 10].to_vec(), "checksum mismatch"),
            ("empty", Vec::new(), "not a learner checkpoint"),
            ("another file", b"hello\n".to_vec(), "not a learner checkpoint"),
            (
                "a newer format",
                String::from_utf8(good.clone()).unwrap().replacen("CHECKPOINT 1", "CHECKPOINT 2", 1).into_bytes(),
                "format version 2, this build reads 1",
            ),
        ];
        for (what, bytes, want) in cases {
            std::fs::write(&path, &bytes).expect("write case");
            let e = format!("{:#}", read_checkpoint(&d).expect_err(what));
            assert!(e.contains(want), "{what}: {e}");
            assert!(e.contains(&path.display().to_string()), "{what}: the error does not name the file: {e}");
            assert_eq!(std::fs::read(&path).expect("still there"), bytes, "{what}: the file was changed");
        }
        let _ = std::fs::remove_dir_all(&d);
    }
}
