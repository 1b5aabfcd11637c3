//! Group checkpoints of a lockstep graph: a consistent cut of every participant's state at
//! a trial boundary, and the restart of the whole group from the last complete one
//! (`[run] group_recovery = true`; docs/architecture.md, "Group checkpoints").
//!
//! **The barrier.** When the learner's answer to the sample stamped `t(b)` (group `b`)
//! holds the `Home` event that ends trial `k − 1` and `k` is a multiple of `[run]
//! checkpoint_every` (and not past the last trial), group `b` is a barrier for trial `k`.
//! In the lockstep order ([`crate::lockstep`]) nothing is then in flight: the learner has
//! answered, the sensors have sampled `t(b)`, the tile monitor has handled every pose up to
//! `t(b)` and acknowledged `b`, the motor driver has published the wheel targets of group
//! `b`, and the arena holds them, not yet stepped. The `Home` event reaches every
//! participant's subscriber before the arena steps group `b`, so each can cut at the same
//! place: the learner right after its answer, the arena before it steps group `b`, the
//! sensors before the first `WorldState` stamped after `t(b)`, the tile monitor before the
//! first pose stamped after `t(b)`, the motor driver before the first `ClockTick` after
//! `b` ([`Barriers::take_before`]).
//!
//! **The parts.** Each participant writes its whole state as one *part*,
//! `group-checkpoints/<k>/<name>.part` in the run folder: the barrier and the participant's
//! name, then its state (postcard), in the checksummed envelope of [`lcs::persist`], written
//! durably (temporary file, flush, rename: a part on disk is whole).
//!
//! **Complete.** A checkpoint is complete when every participant's part for it is on disk
//! and opens clean (magic, length, checksum, the same barrier, its own name). The launcher
//! decides it ([`prepare_restore`]) once every participant has stopped, so no part is being
//! written: it takes the newest complete checkpoint, removes the newer (incomplete) ones
//! and the older ones, and names it in `group-checkpoints/RESTORE`; the participants,
//! started again with `--resume`, each read their part of it ([`restore`]).

use crate::lockstep::RunSpec;
use crate::Context;
use anyhow::{bail, Context as _, Result};
use graph::{Graph, ProcessKind};
use msgs::{TrialEvent, TrialEventKind};
use serde::{de::DeserializeOwned, Deserialize, Serialize};
use std::collections::VecDeque;
use std::path::{Path, PathBuf};

/// The folder of the group checkpoints in the run folder.
pub const DIR: &str = "group-checkpoints";
/// The file naming the checkpoint the restarted participants read.
pub const RESTORE: &str = "RESTORE";

const ENVELOPE: lcs::persist::Envelope<'static> =
    lcs::persist::Envelope { magic: "LCSBOT-GROUP-CHECKPOINT-PART", version: 1, kind: "group-checkpoint-part" };

/// A checkpoint barrier: the trial that runs next, and the lockstep group of the `Home`
/// event's stamp (the tile report's that ended the wander home, at or before the sample
/// `t(b)` whose answer carried it: the cut follows the first input stamped after
/// `t(group)` that comes once the event is in, which is after `t(b)`; the arena keeps the
/// group it stepped next in its own part).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Barrier {
    /// The next trial (the one the restored group runs first).
    pub trial: u64,
    /// The group of the `Home` event's stamp.
    pub group: u64,
}

/// Whether the graph asks for group checkpoints and recovery (lockstep graphs only).
pub fn enabled(g: &Graph) -> bool {
    g.run.group_recovery && g.graph.clock == graph::ClockMode::Lockstep
}

/// The names of the group's participants: the arena and every sensors, tile-monitor,
/// learner and motor-driver process of the graph.
pub fn participants(g: &Graph) -> Vec<String> {
    g.processes.iter().filter(|p| is_participant(p.kind)).map(|p| p.name.get_ref().clone()).collect()
}

/// Whether processes of `kind` take part in group checkpoints.
pub fn is_participant(kind: ProcessKind) -> bool {
    matches!(
        kind,
        ProcessKind::Arena
            | ProcessKind::Sensors
            | ProcessKind::TileMonitor
            | ProcessKind::Learner
            | ProcessKind::MotorDriver
    )
}

/// The barrier a learner's event makes, if any: a `Home` that leaves `trial + 1` next, a
/// multiple of `every` (0: never) before `trials`; `period_ns`: the sensor period.
pub fn barrier_of(e: &TrialEvent, every: usize, trials: usize, period_ns: u64) -> Option<Barrier> {
    let next = e.trial as usize + 1;
    let due = e.kind() == TrialEventKind::Home && every > 0 && next.is_multiple_of(every) && next < trials;
    due.then(|| Barrier { trial: next as u64, group: e.header.stamp_ns / period_ns.max(1) })
}

/// The barriers a participant has heard of and not yet cut at.
#[derive(Debug)]
pub struct Barriers {
    every: usize,
    trials: usize,
    period_ns: u64,
    due: VecDeque<Barrier>,
}

impl Barriers {
    /// The barriers of the run of `spec`, when the graph asks for group checkpoints.
    pub fn of(ctx: &Context, spec: &RunSpec) -> Option<Barriers> {
        enabled(&ctx.graph).then(|| Barriers {
            every: spec.section.checkpoint_every,
            trials: spec.cfg.trials,
            period_ns: spec.period_ticks * spec.dt_ns,
            due: VecDeque::new(),
        })
    }

    /// Notes one learner event; `true` when it is the end of the run.
    pub fn note(&mut self, e: &TrialEvent) -> bool {
        if let Some(b) = barrier_of(e, self.every, self.trials, self.period_ns) {
            self.due.push_back(b);
        }
        e.kind() == TrialEventKind::RunFinished
    }

    /// Takes every event that has arrived on `trial`; `true` when the run's end was among them.
    pub fn poll<F: bus::Flavour>(&mut self, trial: &mut bus::Subscriber<TrialEvent, F>) -> Result<bool> {
        let mut finished = false;
        while let Some(e) = trial.try_recv()? {
            finished |= self.note(&e);
        }
        Ok(finished)
    }

    /// The barrier to cut at before handling an input stamped `stamp_ns`: the oldest heard
    /// of whose boundary `t(group)` lies before the stamp.
    pub fn take_before(&mut self, stamp_ns: u64) -> Option<Barrier> {
        let b = *self.due.front()?;
        (b.group * self.period_ns < stamp_ns).then(|| self.due.pop_front()).flatten()
    }
}

/// A participant's cuts at the barriers (the sensors, the tile monitor, the motor driver):
/// before each input it handles, [`Cut::before`] writes its part of every barrier due.
#[derive(Debug)]
pub struct Cut {
    barriers: Barriers,
    run_dir: PathBuf,
    name: String,
    finished: bool,
}

impl Cut {
    /// This process's cuts, when the graph asks for group checkpoints.
    pub fn of(ctx: &Context, spec: &RunSpec) -> Option<Cut> {
        let barriers = Barriers::of(ctx, spec)?;
        Some(Cut { barriers, run_dir: ctx.run_dir.clone(), name: ctx.name().to_string(), finished: false })
    }

    /// Before handling an input stamped `stamp_ns`: takes the learner's events that have
    /// arrived on `trial` and writes `state()` as this process's part of each barrier due.
    pub fn before<T: Serialize, F: bus::Flavour>(
        &mut self,
        trial: &mut bus::Subscriber<TrialEvent, F>,
        stamp_ns: u64,
        state: impl FnOnce() -> T,
    ) -> Result<()> {
        self.finished |= self.barriers.poll(trial)?;
        if let Some(b) = self.barriers.take_before(stamp_ns) {
            write_part(&self.run_dir, &self.name, b, &state())?;
        }
        Ok(())
    }

    /// Whether the run's end was among the events taken.
    pub fn finished(&self) -> bool {
        self.finished
    }
}

fn barrier_dir(run_dir: &Path, trial: u64) -> PathBuf {
    run_dir.join(DIR).join(format!("{trial:06}"))
}

fn part_path(run_dir: &Path, trial: u64, name: &str) -> PathBuf {
    barrier_dir(run_dir, trial).join(format!("{name}.part"))
}

/// Writes participant `name`'s part of the checkpoint at `barrier`, durably.
pub fn write_part<T: Serialize>(run_dir: &Path, name: &str, barrier: Barrier, state: &T) -> Result<()> {
    let dir = barrier_dir(run_dir, barrier.trial);
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let mut body = postcard::to_stdvec(&(barrier, name)).context("encoding a checkpoint part's header")?;
    body.extend(postcard::to_stdvec(state).with_context(|| format!("encoding {name}'s checkpoint part"))?);
    runfolder::write_durable(&part_path(run_dir, barrier.trial, name), &ENVELOPE.seal(&body))?;
    Ok(())
}

/// Opens the part at `path` and checks it belongs to `name`: its barrier and the state bytes.
fn open_part(path: &Path, name: &str) -> Result<(Barrier, Vec<u8>)> {
    let bytes = std::fs::read(path).with_context(|| format!("reading {}", path.display()))?;
    let body = ENVELOPE.open(&bytes).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))?;
    let ((barrier, owner), state): ((Barrier, String), &[u8]) =
        postcard::take_from_bytes(body).with_context(|| format!("{}: decoding the header", path.display()))?;
    if owner != name {
        bail!("{}: a part of '{owner}', not of '{name}'", path.display());
    }
    Ok((barrier, state.to_vec()))
}

/// Participant `name`'s state from the checkpoint the launcher named in `RESTORE`, when the
/// process was started with `--resume` and the graph asks for group checkpoints; `None` for
/// a fresh start.
pub fn restore<T: DeserializeOwned>(ctx: &Context) -> Result<Option<(Barrier, T)>> {
    if !(ctx.resume && enabled(&ctx.graph)) {
        return Ok(None);
    }
    let mark = ctx.run_dir.join(DIR).join(RESTORE);
    let text = std::fs::read_to_string(&mark).with_context(|| format!("reading {}", mark.display()))?;
    let trial: u64 = text.trim().parse().with_context(|| format!("{}: not a trial number", mark.display()))?;
    let path = part_path(&ctx.run_dir, trial, ctx.name());
    let (barrier, state) = open_part(&path, ctx.name())?;
    let state = postcard::from_bytes(&state).with_context(|| format!("{}: decoding the state", path.display()))?;
    Ok(Some((barrier, state)))
}

/// The checkpoints on disk, by trial, oldest first.
fn on_disk(run_dir: &Path) -> Vec<u64> {
    let Ok(rd) = std::fs::read_dir(run_dir.join(DIR)) else { return Vec::new() };
    let mut v: Vec<u64> = rd.flatten().filter_map(|e| e.file_name().to_str()?.parse().ok()).collect();
    v.sort_unstable();
    v
}

/// Whether the checkpoint of `trial` is complete: every one of `names` has a part that opens
/// clean, all at the same barrier. `Err` names the first part missing or at fault.
pub fn check_complete(run_dir: &Path, trial: u64, names: &[String]) -> Result<Barrier> {
    let mut seen: Option<Barrier> = None;
    for name in names {
        let (b, _) = open_part(&part_path(run_dir, trial, name), name)?;
        if b.trial != trial || seen.is_some_and(|s| s != b) {
            bail!("{}: barrier {b:?} differs from its checkpoint's", part_path(run_dir, trial, name).display());
        }
        seen = Some(b);
    }
    seen.context("a group checkpoint without participants")
}

/// What [`prepare_restore`] found.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct RestorePlan {
    /// The checkpoint chosen (`None`: none complete, the group starts afresh).
    pub from: Option<Barrier>,
    /// The newest barrier any part was written for (how far the run had come).
    pub reached: Option<u64>,
    /// Parts opened and found clean.
    pub parts_checked: usize,
    /// Incomplete or faulty checkpoints passed over (newest first), with the reason.
    pub passed_over: Vec<(u64, String)>,
}

/// Chooses the newest complete checkpoint of `names` (every participant stopped), names it
/// in `RESTORE`, and removes every other checkpoint (the newer ones are incomplete, the
/// older ones no longer needed). Without a complete one, `RESTORE` is removed.
pub fn prepare_restore(run_dir: &Path, names: &[String]) -> Result<RestorePlan> {
    let all = on_disk(run_dir);
    let mut plan = RestorePlan { reached: all.last().copied(), ..Default::default() };
    for &trial in all.iter().rev() {
        match check_complete(run_dir, trial, names) {
            Ok(b) => {
                plan.from = Some(b);
                plan.parts_checked += names.len();
                break;
            }
            Err(e) => plan.passed_over.push((trial, format!("{e:#}"))),
        }
    }
    let keep = plan.from.map(|b| b.trial);
    for trial in all.into_iter().filter(|t| Some(*t) != keep) {
        let d = barrier_dir(run_dir, trial);
        std::fs::remove_dir_all(&d).with_context(|| format!("removing {}", d.display()))?;
    }
    let mark = run_dir.join(DIR).join(RESTORE);
    match keep {
        Some(t) => runfolder::write_durable(&mark, t.to_string().as_bytes())?,
        None if mark.exists() => std::fs::remove_file(&mark).with_context(|| format!("removing {}", mark.display()))?,
        None => {}
    }
    Ok(plan)
}

/// Removes every checkpoint older than the newest one whose parts are all on disk (a
/// running group: the parts are not opened, a part on disk is whole). Returns how many.
pub fn prune(run_dir: &Path, names: &[String]) -> usize {
    let all = on_disk(run_dir);
    let whole = |t: u64| names.iter().all(|n| part_path(run_dir, t, n).is_file());
    let Some(newest) = all.iter().rev().copied().find(|t| whole(*t)) else { return 0 };
    all.into_iter()
        .filter(|t| *t < newest)
        .filter(|t| std::fs::remove_dir_all(barrier_dir(run_dir, *t)).is_ok())
        .count()
}

#[cfg(test)]
mod tests {
    use super::*;
    use msgs::Header;

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("lcsbot-group-ckpt-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        d
    }

    fn home(trial: u32, stamp_ns: u64) -> TrialEvent {
        TrialEvent { header: Header::new(0, stamp_ns), trial, kind: TrialEventKind::Home as u8, ..Default::default() }
    }

    #[test]
    fn a_home_event_makes_a_barrier_every_k_trials_before_the_last() {
        assert_eq!(barrier_of(&home(1, 500), 2, 10, 50), Some(Barrier { trial: 2, group: 10 }));
        assert_eq!(barrier_of(&home(0, 500), 2, 10, 50), None);
        assert_eq!(barrier_of(&home(9, 500), 1, 10, 50), None, "no barrier after the last trial");
        assert_eq!(barrier_of(&home(3, 500), 0, 10, 50), None, "0: never");
        let mut ended = home(3, 500);
        ended.kind = TrialEventKind::Ended as u8;
        assert_eq!(barrier_of(&ended, 1, 10, 50), None);
    }

    #[test]
    fn a_barrier_is_cut_before_the_first_input_stamped_after_its_boundary() {
        let mut b = Barriers { every: 1, trials: 10, period_ns: 50, due: VecDeque::new() };
        assert!(!b.note(&home(2, 500)));
        assert_eq!(b.take_before(500), None, "an input at the boundary itself is before the cut");
        assert_eq!(b.take_before(501), Some(Barrier { trial: 3, group: 10 }));
        assert_eq!(b.take_before(10_000), None);
    }

    #[test]
    fn the_newest_complete_checkpoint_is_chosen_and_the_others_removed() {
        let d = tmp("choose");
        let names = vec!["a".to_string(), "b".to_string()];
        for (trial, who) in [(1u64, &names[..]), (2, &names[..]), (3, &names[..1])] {
            for n in who {
                write_part(&d, n, Barrier { trial, group: trial * 10 }, &(trial, n.clone())).expect("write");
            }
        }
        // A torn part makes checkpoint 2 incomplete too.
        let torn = part_path(&d, 2, "b");
        let bytes = std::fs::read(&torn).expect("read");
        std::fs::write(&torn, &bytes[..bytes.len() - 1]).expect("tear");
        let plan = prepare_restore(&d, &names).expect("plan");
        assert_eq!(plan.from, Some(Barrier { trial: 1, group: 10 }));
        assert_eq!((plan.reached, plan.parts_checked, plan.passed_over.len()), (Some(3), 2, 2));
        assert!(plan.passed_over[1].1.contains("b.part"), "{:?}", plan.passed_over);
        assert_eq!(on_disk(&d), vec![1]);
        assert_eq!(std::fs::read_to_string(d.join(DIR).join(RESTORE)).expect("mark"), "1");
        let (b, state) = open_part(&part_path(&d, 1, "b"), "b").expect("open");
        assert_eq!((b.trial, postcard::from_bytes::<(u64, String)>(&state).expect("state")), (1, (1, "b".into())));
        assert!(open_part(&part_path(&d, 1, "b"), "a").is_err(), "a part names its owner");
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn without_a_complete_checkpoint_the_group_starts_afresh() {
        let d = tmp("fresh");
        let names = vec!["a".to_string(), "b".to_string()];
        write_part(&d, "a", Barrier { trial: 1, group: 3 }, &1u8).expect("write");
        let plan = prepare_restore(&d, &names).expect("plan");
        assert_eq!((plan.from, plan.reached), (None, Some(1)));
        assert!(on_disk(&d).is_empty() && !d.join(DIR).join(RESTORE).exists());
        let _ = std::fs::remove_dir_all(&d);
    }

    #[test]
    fn pruning_keeps_the_newest_whole_checkpoint_and_what_follows() {
        let d = tmp("prune");
        let names = vec!["a".to_string()];
        for trial in 1..=3 {
            write_part(&d, "a", Barrier { trial, group: trial }, &0u8).expect("write");
        }
        std::fs::create_dir_all(barrier_dir(&d, 4)).expect("dir");
        assert_eq!(prune(&d, &names), 2);
        assert_eq!(on_disk(&d), vec![3, 4]);
        let _ = std::fs::remove_dir_all(&d);
    }
}
