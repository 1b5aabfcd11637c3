//! The learner service: the trial protocol and the classifier system.
//!
//! [`robot::TrialProtocol`] runs calibration, orientation, the learner in control (X-TCS by
//! default; TCS or the Q-learning baseline by `[run] experiment`), rewards from the tile
//! monitor discounted by elapsed time, the 30 s timeout and the wander home. This crate wires
//! it to the bus: one `MotorCommand` per `SensorSample`, `TrialEvent`s, `LearnerStats` after
//! each trial, and a lockstep acknowledgement per sample. It waits, before handling a sample
//! stamped `t`, for the tile monitor's acknowledgement of `t`, so every tile report stamped at
//! or before the sample is queued first (the in-process rig's order).
//!
//! On hardware (`graph.clock = monotonic`: the serial back-ends, no arena) the same protocol
//! runs on samples as the sensor board sends them: nothing ticks and nothing acknowledges, so
//! the learner starts on the first sample and never waits for the tile monitor (a tile
//! report arriving late counts from the newest sample, as in the study's rig).
//!
//! After every `checkpoint_every` trials it writes `checkpoint.lcsbot` in the run folder
//! atomically (population, RNG state, calibration, the trial records so far, the next trial);
//! `--resume` continues from it: the trial in flight when the learner died is abandoned (a
//! `TrialEvent` of kind `Abandoned`), the robot wanders home, and the run goes on. When the
//! last trial is done it writes the run ([`robot::FinishedRun`], `run.json`) and exits once
//! every process that stops at the run's end has acknowledged it ([`service::run_end`]);
//! `lcsbot run` then writes the run folder from it (per-trial CSV, plots, `summary.json`, as
//! `lcsbot lab run` does), so this service does not depend on the lab and its plotting.

use anyhow::{bail, Context as _, Result};
use msgs::{
    topics, ClockTick, Header, LearnerStats, LockstepAck, MotorCommand, SensorSample, TileReport, TrialEvent,
    TrialEventKind,
};
use robot::trial::{ArenaTrial, TrialLog};
use robot::FinishedRun;
use serde::{Deserialize, Serialize};
use service::lockstep::{announce, is_ready, participant_id, process_of_kind, RunSpec, READY, READY_TO_CALIBRATE};
use service::{checkpoint, Context, Shutdown};
use std::path::Path;
use std::time::{Duration, Instant};
use tracing::{error, info, info_span, warn};

const CHECKPOINT: &str = "checkpoint.lcsbot";

/// The checkpoint's checksummed envelope (the one of `lcs::persist`).
const ENVELOPE: lcs::persist::Envelope<'static> =
    lcs::persist::Envelope { magic: "LCSBOT-LEARNER-CHECKPOINT", version: 2, kind: "learner-checkpoint" };

/// The first line of a checkpoint of the format before the envelope ("... 1", then an
/// `fnv1a64` line and the JSON body): still read, so a run checkpointed by an older build
/// resumes.
const LEGACY_MAGIC: &str = "LCSBOT-LEARNER-CHECKPOINT ";

/// What a checkpoint holds.
#[derive(Debug, Serialize, Deserialize)]
pub struct Checkpoint {
    /// The next trial to run.
    pub next_trial: usize,
    /// The calibration.
    pub calibration: Option<robot::Calibration>,
    /// Completed trials.
    pub records: Vec<ArenaTrial>,
    /// The learning system's exact state (lcs state format).
    pub agent: String,
    /// Simulated time of the checkpoint, ns.
    pub stamp_ns: u64,
}

/// Writes a checkpoint atomically, in its checksummed envelope (`ENVELOPE`) around the JSON.
pub fn write_checkpoint(dir: &Path, c: &Checkpoint) -> Result<()> {
    let body = serde_json::to_vec(c).context("encoding the checkpoint")?;
    runfolder::write_durable(&dir.join(CHECKPOINT), &ENVELOPE.seal(&body))?;
    Ok(())
}

/// Reads a checkpoint (also one of the format before the envelope), rejecting a truncated or
/// corrupt file with the reason and the file's name.
pub fn read_checkpoint(dir: &Path) -> Result<Checkpoint> {
    let path = dir.join(CHECKPOINT);
    let bytes = std::fs::read(&path).with_context(|| format!("reading {}", path.display()))?;
    let body = match bytes.strip_prefix(LEGACY_MAGIC.as_bytes()) {
        Some(rest) => legacy_body(rest),
        None => ENVELOPE.open(&bytes).map_err(|e| match e {
            lcs::StateError::BadMagic => {
                let first = bytes.split(|b| *b == b'\n').next().unwrap_or_default();
                anyhow::anyhow!("not a learner checkpoint (first line {:?})", String::from_utf8_lossy(first))
            }
            lcs::StateError::Version { found, reads } => {
                anyhow::anyhow!("a learner checkpoint of format version {found}, this build reads {reads} (and 1)")
            }
            e => anyhow::anyhow!("{e}"),
        }),
    };
    let body = body.with_context(|| path.display().to_string())?;
    serde_json::from_slice(body).with_context(|| format!("{}: decoding", path.display()))
}

/// The body of a checkpoint of format 1 (`rest`: what follows its magic and the space):
/// `1`, then `fnv1a64 <hex>` and the JSON body on the following lines.
fn legacy_body(rest: &[u8]) -> Result<&[u8]> {
    let mut parts = rest.splitn(3, |b| *b == b'\n');
    let (version, sum, body) = (parts.next().unwrap_or(b""), parts.next().unwrap_or(b""), parts.next().unwrap_or(b""));
    if version != b"1" {
        let v = String::from_utf8_lossy(version);
        bail!("a learner checkpoint of format version {}, this build reads {} (and 1)", v.trim(), ENVELOPE.version);
    }
    let want = std::str::from_utf8(sum)
        .ok()
        .and_then(|s| s.strip_prefix("fnv1a64 "))
        .and_then(|h| u64::from_str_radix(h, 16).ok());
    if want != Some(lcs::persist::fnv1a64(body)) {
        bail!("checksum mismatch (truncated or corrupt checkpoint)");
    }
    Ok(body)
}

/// Runs the learner until its trials are done (then leaves the run in `run.json`) or a stop.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    let spec = RunSpec::load_any_clock(ctx)?;
    let group = checkpoint::Barriers::of(ctx, &spec).is_some();
    let (mut learner, mut book, mut round) = start(ctx, &spec)?;
    let _alive = declare_liveliness(ctx)?;
    // One thread: the single-thread iceoryx2 port flavour (no lock per call).
    let mut ports = Ports::open(ctx, &ctx.bus.local(), !spec.monotonic)?;
    // A learner restarted alone abandons the trial in flight; a group restarts at a barrier.
    let mut first_sample = ports.announce(ctx.resume && !group, &learner, stop)?;
    let wall0 = Instant::now();
    // The learner's own checkpoint, unless the whole group checkpoints.
    let mut checkpoints = spec.section.checkpoint_every > 0 && !group;
    let mut span = info_span!("trial", n = learner.trial_index()).entered();
    // The learning system's state when the trial in flight began, to go back to if the
    // trial is abandoned, and what the checkpoints hold (the agent does not change between a
    // trial's end and the next start). An error for a system without a state format.
    let mut at_start = learner.save_agent();
    let period_ns = spec.period_ticks * spec.dt_ns;
    while !stop.requested() {
        round.note_clock(&mut ports.clock)?;
        ports.drain_end_acks()?;
        let s = match first_sample.take() {
            Some(s) => s,
            None => match service::recv(&mut ports.samples, Duration::from_millis(200))? {
                Some(s) => s,
                None => continue,
            },
        };
        let t = s.header.stamp_ns;
        let mut out_events = Vec::with_capacity(4);
        let mut cut = None;
        round.abandon_on_gap(&mut learner, t, period_ns, at_start.as_deref().ok(), &mut out_events)?;
        round.last_t = t;
        round.first_t.get_or_insert(t);
        let tick = t / period_ns.max(1);
        round.wait_for_monitor(&mut ports, &mut learner, tick, spec.timeout, stop)?;
        let cmd = learner.on_sample(&s, &mut out_events)?;
        ports.cmds.send(&cmd)?;
        for e in &out_events {
            ports.events.send(e)?;
            if e.kind() == TrialEventKind::RunFinished {
                round.finished_event = Some(*e);
            }
            if let Some(r) = book.log.push(e).cloned() {
                book.report(&r, &spec);
            }
            match e.kind() {
                // A checkpoint right after calibration, so a learner restarted before the
                // first checkpointed trial keeps the calibration (it could not calibrate
                // again: the robot is no longer next to the lamp).
                TrialEventKind::Calibrated if checkpoints => {
                    checkpoints = save_checkpoint(ctx, &learner, &at_start, &book, learner.trial_index(), t)?;
                }
                TrialEventKind::Home => {
                    if group {
                        let every = spec.section.checkpoint_every;
                        cut = checkpoint::barrier_of(e, every, spec.cfg.trials, period_ns);
                    }
                    at_start = learner.save_agent();
                    ports.stats.send(&learner.stats_msg(t))?;
                    let next = learner.trial_index();
                    if checkpoints && next.is_multiple_of(spec.section.checkpoint_every) {
                        checkpoints = save_checkpoint(ctx, &learner, &at_start, &book, next, t)?;
                    }
                    drop(span);
                    span = info_span!("trial", n = next).entered();
                }
                _ => {}
            }
        }
        ports.ack.send(&LockstepAck::new(ports.me, tick, t, ports.events.next_seq()))?;
        if let Some(b) = cut {
            GroupPart::write(ctx, b, &learner, &book, &round)?;
        }
        if learner.finished() {
            break;
        }
    }
    drop(span);
    if !learner.finished() {
        info!(trials_done = book.all().len(), "learner stopped before the end of the run");
        return Ok(());
    }
    let end = round.finished_event;
    finish(ctx, &spec, &learner, &book, &mut ports, round, wall0.elapsed().as_secs_f64())?;
    ports.announce_end(end, stop);
    Ok(())
}

/// The learner's part of a group checkpoint ([`service::checkpoint`]): the protocol's whole
/// state, the trials so far and the lockstep bookkeeping.
#[derive(Serialize)]
struct GroupPart<'a> {
    protocol: robot::ProtocolState,
    book: &'a Book,
    round: &'a Round,
}

impl GroupPart<'_> {
    /// Writes the learner's part of the checkpoint at `b`.
    fn write(
        ctx: &Context,
        b: checkpoint::Barrier,
        learner: &robot::TrialProtocol,
        book: &Book,
        round: &Round,
    ) -> Result<()> {
        let part = GroupPart { protocol: learner.save_state()?, book, round };
        checkpoint::write_part(&ctx.run_dir, ctx.name(), b, &part)
    }
}

/// [`GroupPart`] as read back.
#[derive(Deserialize)]
struct GroupPartOwned {
    protocol: robot::ProtocolState,
    book: Book,
    round: Round,
}

/// The learner of the run, with its trials so far and its lockstep bookkeeping: in a
/// group restart, exactly as at the checkpoint's barrier; on `--resume` of a learner
/// restarted alone, from its own checkpoint (the trials done before it), else fresh.
fn start(ctx: &Context, spec: &RunSpec) -> Result<(robot::TrialProtocol, Book, Round)> {
    let mut learner = robot::experiment::build_learner(&spec.cfg, spec.seed)?;
    let fresh = |earlier| Book { earlier, log: TrialLog::new() };
    if let Some((b, part)) = checkpoint::restore::<GroupPartOwned>(ctx)? {
        info!(next_trial = b.trial, group = b.group, "restarting the group from its checkpoint");
        learner.restore_state(part.protocol)?;
        return Ok((learner, part.book, part.round));
    }
    if checkpoint::enabled(&ctx.graph) || !(ctx.resume && ctx.run_dir.join(CHECKPOINT).is_file()) {
        return Ok((learner, fresh(Vec::new()), Round::default()));
    }
    let c = read_checkpoint(&ctx.run_dir)?;
    info!(next_trial = c.next_trial, done = c.records.len(), "resuming from the checkpoint");
    learner.restore(c.next_trial, c.calibration, c.agent.as_bytes())?;
    Ok((learner, fresh(c.records), Round::default()))
}

/// On another machine than the motor driver, this process's zenoh liveliness token tells the
/// robot side (its bridge, and from it the motor driver) that the learner is there.
fn declare_liveliness(ctx: &Context) -> Result<Option<bus::Liveliness>> {
    let here = ctx.graph.machine_of(&ctx.process);
    let remote = ctx
        .graph
        .processes
        .iter()
        .any(|p| p.kind == graph::ProcessKind::MotorDriver && ctx.graph.machine_of(p) != here);
    if !remote {
        return Ok(None);
    }
    Ok(Some(ctx.bus.liveliness().context("declaring the learner's liveliness")?))
}

/// A subscriber of another process's acknowledgements.
type AckSub = bus::Subscriber<LockstepAck, bus::Local>;

/// The learner's ports.
struct Ports {
    samples: bus::Subscriber<SensorSample, bus::Local>,
    tiles: bus::Subscriber<TileReport, bus::Local>,
    clock: bus::Subscriber<ClockTick, bus::Local>,
    cmds: bus::Publisher<MotorCommand, bus::Local>,
    events: bus::Publisher<TrialEvent, bus::Local>,
    stats: bus::Publisher<LearnerStats, bus::Local>,
    ack: bus::Publisher<LockstepAck, bus::Local>,
    me: u32,
    /// The tile monitor's participant id and its acknowledgements (it may run on another
    /// machine); none on hardware, where nothing acknowledges and a tile report comes when
    /// the supply answers (a late report counts from the newest sample).
    monitor: Option<(u32, bus::Subscriber<LockstepAck, bus::Local>)>,
    /// The acknowledgement topics of the other processes that stop at the run's end
    /// ([`service::run_end::receivers`]), `None` for the tile monitor's when it is `monitor`.
    end_acks: Vec<(String, u32, Option<AckSub>)>,
}

impl Ports {
    fn open(ctx: &Context, local: &bus::LocalBus, wait_for_monitor: bool) -> Result<Ports> {
        let samples = local.subscriber(topics::SENSORS)?;
        let tiles = local.subscriber(topics::TILE)?;
        let clock = local.subscriber(topics::CLOCK)?;
        let cmds = local.publisher(topics::MOTOR_CMD)?;
        let events = local.publisher(topics::TRIAL)?;
        let stats = local.publisher(topics::LEARNER_STATS)?;
        let ack = local.publisher(topics::ack(ctx.name()))?;
        let me = participant_id(ctx, ctx.name());
        let monitor = match process_of_kind(ctx, graph::ProcessKind::TileMonitor) {
            Some((name, id)) if wait_for_monitor => Some((id, local.subscriber(topics::ack(name))?)),
            _ => None,
        };
        let mut end_acks = Vec::new();
        for (name, id) in service::run_end::receivers(ctx) {
            let own = monitor.as_ref().is_none_or(|(m, _)| *m != id);
            let sub = if own { Some(local.subscriber(topics::ack(&name))?) } else { None };
            end_acks.push((name, id, sub));
        }
        Ok(Ports { samples, tiles, clock, cmds, events, stats, ack, me, monitor, end_acks })
    }

    /// Drops what came on the end-acknowledgement topics during the run (nothing there
    /// answers a round, and a full queue would block its publisher in lockstep).
    fn drain_end_acks(&mut self) -> Result<()> {
        for (_, _, sub) in self.end_acks.iter_mut() {
            if let Some(sub) = sub {
                while sub.try_recv()?.is_some() {}
            }
        }
        Ok(())
    }

    /// Leaves only once every process that stops at the run's end (`end`) has acknowledged
    /// it, sending it again to whoever has not, up to [`service::run_end::ANSWER_WITHIN`]:
    /// one on another machine hears it through two bridges, and the launcher stops the
    /// bridges as soon as the learner exits. The run is written by then, so one that does not
    /// answer is reported as an error, not made a failure of the run (which would restart
    /// the learner).
    fn announce_end(&mut self, end: Option<TrialEvent>, stop: &Shutdown) {
        let Some(end) = end else { return };
        if let Err(e) = self.send_end(&end, stop) {
            error!("{e:#}; they may still be running (is their clock/ack/<name> topic bridged to this machine?)");
        }
    }

    fn send_end(&mut self, end: &TrialEvent, stop: &Shutdown) -> Result<()> {
        let mut monitor = self.monitor.as_mut().map(|(_, acks)| acks);
        let mut receivers = Vec::new();
        for (name, id, sub) in self.end_acks.iter_mut() {
            let Some(acks) = sub.as_mut().or_else(|| monitor.take()) else { continue };
            receivers.push(service::run_end::Receiver { name, id: *id, acks });
        }
        service::run_end::announce_end(&mut self.events, end, &mut receivers, service::run_end::ANSWER_WITHIN, stop)
    }

    /// Start-up: a learner resumed alone (`abandon`) abandons the trial in flight when it died; then it
    /// announces itself until the arena's first tick, or the first sample if it comes first
    /// (a graph that does not bridge the clock to this machine): that sample is returned, it
    /// is the first to answer.
    fn announce(
        &mut self,
        abandon: bool,
        learner: &robot::TrialProtocol,
        stop: &Shutdown,
    ) -> Result<Option<SensorSample>> {
        if abandon {
            self.events.send(&TrialEvent {
                header: Header::new(0, 0),
                trial: learner.trial_index() as u32,
                kind: TrialEventKind::Abandoned as u8,
                ..Default::default()
            })?;
        }
        // Without a calibration to resume, the learner calibrates first and asks for the
        // robot to be next to the lamp.
        let ready = if learner.calibration().is_some() { READY } else { READY_TO_CALIBRATE };
        let mut first_sample = None;
        let samples = &mut self.samples;
        announce(&mut self.ack, &mut self.clock, (self.me, ready), stop, || {
            first_sample = samples.try_recv()?;
            Ok(first_sample.is_some())
        })?;
        Ok(first_sample)
    }
}

/// The lockstep bookkeeping of the learner's rounds (in a group checkpoint without the
/// sequence numbers: a restarted tile monitor numbers its reports from 0 again).
#[derive(Default, Serialize, Deserialize)]
struct Round {
    /// The tile monitor's latest acknowledged tick, and the reports it covers (sequence
    /// numbers, so counts from 0).
    monitor_acked: u64,
    #[serde(skip)]
    monitor_covers: u64,
    /// One past the highest tile report sequence number seen.
    #[serde(skip)]
    tiles_seen: u64,
    /// The newest sample's stamp, and the first's.
    last_t: u64,
    first_t: Option<u64>,
    /// Trials abandoned because samples were missed mid-trial.
    abandoned: u64,
    /// The run's end, to be acknowledged before leaving.
    finished_event: Option<TrialEvent>,
    /// Rounds that went on without an answer: the arena's count (on its clock ticks) and the
    /// waits for the tile monitor that timed out here.
    arena_skips: u64,
    own_skips: u64,
}

impl Round {
    /// A sample stamped `t` more than two sensor periods after the previous one means the
    /// learner missed samples (its link was down, or the sensors were): the wheels ran on
    /// its old command and then stopped without it, so the trial in flight no longer measures
    /// it and is abandoned (the learning system goes back to `at_start`, the trial runs
    /// again after the robot is home). Late samples that all arrive are no gap.
    fn abandon_on_gap(
        &mut self,
        learner: &mut robot::TrialProtocol,
        t: u64,
        period_ns: u64,
        at_start: Option<&[u8]>,
        events: &mut Vec<TrialEvent>,
    ) -> Result<()> {
        let gap = t.saturating_sub(self.last_t);
        if self.last_t == 0 || gap <= 2 * period_ns {
            return Ok(());
        }
        if learner.abandon_trial(t, at_start, events)? {
            self.abandoned += 1;
            warn!(
                trial = learner.trial_index(),
                gap_s = gap as f64 * 1e-9,
                "samples missed mid-trial: the trial in flight is abandoned and runs again"
            );
        }
        Ok(())
    }

    fn note_clock(&mut self, clock: &mut bus::Subscriber<ClockTick, bus::Local>) -> Result<()> {
        while let Some(c) = clock.try_recv()? {
            self.arena_skips = self.arena_skips.max(c.skips);
        }
        Ok(())
    }

    /// Every tile report stamped at or before the sample of `tick` is out once the monitor has
    /// acked `tick`, and it is in once every report the ack covers has arrived: the ack may
    /// overtake them on its own topic (a bridge forwards each topic on its own), so arrival
    /// order across the two topics does not matter. Waits (up to `timeout`) for both.
    fn wait_for_monitor(
        &mut self,
        ports: &mut Ports,
        learner: &mut robot::TrialProtocol,
        tick: u64,
        timeout: Duration,
        stop: &Shutdown,
    ) -> Result<()> {
        take_tiles(&mut ports.tiles, learner, &mut self.tiles_seen)?;
        let Some((m, acks)) = ports.monitor.as_mut() else { return Ok(()) };
        let deadline = Instant::now() + timeout;
        if self.monitor_acked < tick {
            let tiles = &mut ports.tiles;
            let seen = &mut self.tiles_seen;
            let (acked, covers) = (&mut self.monitor_acked, &mut self.monitor_covers);
            service::recv_until(acks, deadline, stop, |a| {
                if a.participant == *m && !is_ready(a.tick) && a.tick >= *acked {
                    *acked = a.tick;
                    *covers = (*covers).max(a.covers);
                }
                take_tiles(tiles, learner, seen)?;
                Ok(*acked >= tick)
            })?;
        }
        if self.monitor_acked >= tick && self.tiles_seen < self.monitor_covers {
            // The ack is in; wait on the reports it covers.
            let (seen, covers) = (&mut self.tiles_seen, self.monitor_covers);
            service::recv_until(&mut ports.tiles, deadline, stop, |r| {
                *seen = (*seen).max(r.header.seq + 1);
                learner.on_tile_report(&r);
                Ok(*seen >= covers)
            })?;
        }
        take_tiles(&mut ports.tiles, learner, &mut self.tiles_seen)?;
        if self.monitor_acked < tick || self.tiles_seen < self.monitor_covers {
            self.own_skips += 1;
        }
        if self.monitor_acked < tick {
            warn!(tick, "tile monitor did not acknowledge in time; going on with the reports at hand");
        } else if self.tiles_seen < self.monitor_covers {
            warn!(
                tick,
                seen = self.tiles_seen,
                covered = self.monitor_covers,
                "tile reports the monitor acknowledged did not arrive in time"
            );
        }
        Ok(())
    }
}

/// The trials of the run: those completed before a restart (from the checkpoint) and those
/// since.
#[derive(Serialize, Deserialize)]
struct Book {
    earlier: Vec<ArenaTrial>,
    log: TrialLog,
}

impl Book {
    fn all(&self) -> Vec<ArenaTrial> {
        self.earlier.iter().chain(self.log.records()).cloned().collect()
    }

    /// One line per trial, with the success over the last 20.
    fn report(&self, r: &ArenaTrial, spec: &RunSpec) {
        let recent: Vec<&ArenaTrial> = self.earlier.iter().chain(self.log.records()).collect();
        let w = recent.len().min(20);
        let succ = recent[recent.len() - w..].iter().filter(|r| r.success).count();
        info!(
            "trial {}/{} {} energy {:.2}: {}, {} actions; success over the last {w}: {:.0}%",
            r.trial + 1,
            spec.cfg.trials,
            if r.explore { "explore" } else { "exploit" },
            r.energy,
            r.outcome(spec.cfg.protocol.timeout_s),
            r.actions,
            100.0 * succ as f64 / w.max(1) as f64
        );
    }
}

/// The one place a checkpoint is taken: the learning system's state `agent` (taken once per
/// trial, shared with the abandon rule), `next_trial` to run next. `Ok(false)` when its
/// system cannot save its state: the run goes on without checkpoints.
fn save_checkpoint(
    ctx: &Context,
    learner: &robot::TrialProtocol,
    agent: &Result<Vec<u8>, robot::LearnerError>,
    book: &Book,
    next_trial: usize,
    t: u64,
) -> Result<bool> {
    let bytes = match agent {
        Ok(b) => b,
        Err(e) => {
            warn!("no checkpoints for this run: {e}");
            return Ok(false);
        }
    };
    let c = Checkpoint {
        next_trial,
        calibration: learner.calibration().copied(),
        records: book.all(),
        agent: std::str::from_utf8(bytes).context("agent state is not text")?.to_owned(),
        stamp_ns: t,
    };
    write_checkpoint(&ctx.run_dir, &c)?;
    Ok(true)
}

/// The end of a finished run: the run in `run.json` (from which `lcsbot run` writes the run
/// folder) and a warning if lockstep rounds went on without an answer.
fn finish(
    ctx: &Context,
    spec: &RunSpec,
    learner: &robot::TrialProtocol,
    book: &Book,
    ports: &mut Ports,
    mut round: Round,
    wall_s: f64,
) -> Result<()> {
    round.note_clock(&mut ports.clock)?;
    let skips = round.arena_skips + round.own_skips;
    let result = robot::experiment::RunResult {
        seed: spec.seed,
        system: spec.cfg.system,
        task: spec.cfg.task,
        trials: book.all(),
        trajectories: Vec::new(),
        // Simulated time starts at 0; on hardware the stamps are the machine's monotonic
        // clock, so the robot time the run took is counted from its first sample.
        sim_time_s: (round.last_t - if spec.monotonic { round.first_t.unwrap_or(0) } else { 0 }) as f64 * 1e-9,
        calibration: learner.calibration().copied(),
        stats: learner.agent().stats(),
        optimal_band_s: {
            let (lo, hi) = robot::optimal::optimal_band(&spec.cfg.sim);
            [lo, hi]
        },
        action_ends: learner.action_ends().to_vec(),
    };
    let n = result.trials.len();
    let run = FinishedRun {
        experiment: spec.section.experiment.get_ref().clone(),
        cfg: spec.cfg.clone(),
        result,
        wall_s,
        lockstep_skips: spec.lockstep.then_some(skips),
        abandoned_trials: round.abandoned,
    };
    let text = serde_json::to_string(&run).context("encoding the finished run")?;
    runfolder::write_durable(&ctx.run_dir.join(FinishedRun::FILE), text.as_bytes())?;
    if spec.lockstep && skips > 0 {
        warn!(
            arena = round.arena_skips,
            learner = round.own_skips,
            "lockstep rounds went on without an answer: this run is not comparable with the in-process one"
        );
    }
    info!(trials = n, wall_s, dir = %ctx.run_dir.display(), "run finished; run written");
    Ok(())
}

/// Hands every tile report that has arrived to the learner (held back there until its stamp
/// is reached) and raises `seen` to one past the highest sequence number among them.
fn take_tiles<F: bus::Flavour>(
    tiles: &mut bus::Subscriber<TileReport, F>,
    learner: &mut robot::TrialProtocol,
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
        let body_at = good.iter().enumerate().filter(|(_, b)| **b == b'\n').nth(4).map(|(i, _)| i + 1).unwrap();
        let mut flipped = good.clone();
        flipped[body_at + 5] ^= 0x01;
        let legacy = |version: u32, body: &str| {
            format!(
                "LCSBOT-LEARNER-CHECKPOINT {version}\nfnv1a64 {:016x}\n{body}",
                lcs::persist::fnv1a64(body.as_bytes())
            )
        };
        let cases: Vec<(&str, Vec<u8>, &str)> = vec![
            ("one bit flipped in the body", flipped, "checksum mismatch"),
            ("cut in the body", good[..good.len() - 7].to_vec(), "truncated"),
            ("cut in the header", good[..body_at - 10].to_vec(), "header"),
            ("empty", Vec::new(), "not a learner checkpoint"),
            ("another file", b"hello\n".to_vec(), "not a learner checkpoint"),
            (
                "a newer format",
                String::from_utf8(good.clone()).unwrap().replacen("version 2", "version 3", 1).into_bytes(),
                "format version 3, this build reads 2",
            ),
            (
                "a torn checkpoint of format 1",
                b"LCSBOT-LEARNER-CHECKPOINT 1\nfnv1a64 0123456789abcdef\n{\"next_trial\": 4".to_vec(),
                "checksum mismatch",
            ),
            (
                "a format-1 magic of another version",
                legacy(9, "{}").into_bytes(),
                "format version 9, this build reads 2",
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

    #[test]
    fn a_checkpoint_written_in_format_1_still_reads() {
        let d = scratch("legacy");
        let body = serde_json::to_string(&sample()).expect("encode");
        let text =
            format!("LCSBOT-LEARNER-CHECKPOINT 1\nfnv1a64 {:016x}\n{body}", lcs::persist::fnv1a64(body.as_bytes()));
        std::fs::write(d.join(CHECKPOINT), text).expect("write");
        let c = read_checkpoint(&d).expect("read");
        assert_eq!((c.next_trial, c.agent.as_str(), c.stamp_ns), (3, "state", 42));
        let _ = std::fs::remove_dir_all(&d);
    }
}
