//! The cross-process lockstep protocol of the simulated rig, and the run settings every
//! service of a simulated graph shares.
//!
//! The simulator's in-process rig (`arena::Rig`) defines the order of messages within a physics tick (see its
//! module docs). Across processes the same order is kept group by group, a *group* being the
//! `P = sensor period / dt` physics ticks between two sensor samples. Group `g` spans ticks
//! `gP .. gP+P-1`, and `t(g) = g·P·dt`.
//!
//! 1. **arena** publishes `ClockTick{tick: g}` stamped `t(g)` (for `g ≥ 1` after the
//!    `WorldState` stamped `t(g)`, see 4).
//! 2. **motor-driver**, on `ClockTick g`: for `g ≥ 1` waits for the learner's
//!    `MotorCommand` stamped `t(g)` (bounded by the lockstep timeout; a silent learner leaves
//!    the old command to go stale, and the watchdog stops the wheels), then publishes `P`
//!    `MotorState`s stamped `t(g) + k·dt`, `k = 0..P`: the wheel targets of each tick of
//!    group `g`.
//! 3. **arena**, in lockstep, waits for those `P` states and for the learner's
//!    `LockstepAck{tick: g-1}` (whose `TrialEvent`s, sent before it, tell it to teleport),
//!    then steps the `P` ticks of group `g`, publishing each tick's `RobotPose`.
//! 4. After the last tick it publishes `WorldState` stamped `t(g+1)` and `ClockTick{g+1}`.
//! 5. **tile-monitor** polls every pose in order, publishing `TileReport`s; on
//!    `ClockTick{g+1}` it makes sure it has handled the pose stamped `t(g+1)` and publishes
//!    `LockstepAck{tick: g+1}`.
//! 6. **sensors**, on `WorldState`, publishes the `SensorSample` stamped `t(g+1)`.
//! 7. **learner**, on a sample stamped `t`, waits for the tile monitor's ack of the group
//!    ending at `t` (so every report stamped at or before `t` is queued), handles the reports
//!    and the sample, publishes its `MotorCommand` and `TrialEvent`s, then its own ack.
//!
//! Every service's output depends only on the contents and order of its inputs, so this
//! reproduces the simulator's in-process rig (`arena::Rig`) exactly. In `realtime` and `speed` modes the arena paces the
//! groups by the wall clock instead of waiting (3), using the newest wheel targets it has.
//!
//! Start-up: each participant opens its subscribers, then repeats a `LockstepAck` with
//! `tick = READY` (a learner about to calibrate: [`READY_TO_CALIBRATE`]) until it hears from
//! the arena; the arena starts once every participant of its graph is ready.

use crate::{Context, Shutdown};
use anyhow::{bail, Context as _, Result};
use graph::Graph;
pub use graph::RunSection;
use lcs::settings;
use msgs::{ClockTick, LockstepAck};
use robot::experiment::RigExperiment;
use std::time::Duration;

/// The `tick` of a start-up "ready" acknowledgement.
pub const READY: u64 = u64::MAX;

/// The `tick` of a learner's start-up acknowledgement when it has no checkpoint and will
/// calibrate first: calibration needs the robot next to the lamp (arena.md), so an arena
/// that hears this mid-run (a learner restarted before its first checkpoint) puts the robot
/// back in the calibration pose, as the operator of the real pen would.
pub const READY_TO_CALIBRATE: u64 = u64::MAX - 1;

/// Whether an acknowledgement's `tick` is a start-up announcement rather than an answer.
pub fn is_ready(tick: u64) -> bool {
    tick >= READY_TO_CALIBRATE
}

/// Start-up of a participant: repeats its announcement `tick` ([`READY`] or
/// [`READY_TO_CALIBRATE`]) on `acks`, waiting 50 ms on `clock` after each, until the arena's
/// first tick arrives (returned, for the caller to handle as its first), `done` says to stop
/// waiting (it is asked after every wait; the learner's first sample may come first), or a
/// stop is requested (then `None`).
///
/// The caller keeps `clock` open and drained afterwards: dropping a subscriber while its
/// publisher runs was measured to slow the publisher's other deliveries by milliseconds.
pub fn announce<F: bus::Flavour>(
    acks: &mut bus::Publisher<LockstepAck, F>,
    clock: &mut bus::Subscriber<ClockTick, F>,
    (participant, tick): (u32, u64),
    stop: &Shutdown,
    mut done: impl FnMut() -> Result<bool>,
) -> Result<Option<ClockTick>> {
    while !stop.requested() {
        acks.send(&LockstepAck::new(participant, tick, 0, 0))?;
        let first = crate::recv(clock, Duration::from_millis(50))?;
        let done = done()?;
        if first.is_some() || done {
            return Ok(first);
        }
    }
    Ok(None)
}

/// The experiment of a graph's `[run]` section (`experiment` with `trials`, `teleport_home`
/// and `set` applied), as `lcsbot lab run --set` applies them, so a graph and the lab
/// configure an experiment identically: a named parameter set (`set = ["params=..."]`)
/// first, then `trials` and `teleport_home` (typed values, set directly), then the rest of
/// `set` in order. Every error names the graph file and the line of the value at fault.
pub fn experiment_config(g: &Graph) -> Result<RigExperiment> {
    let run = &g.run;
    let name = run.experiment.get_ref();
    let mut cfg = robot::preset(name).with_context(|| {
        format!(
            "{}: [run] experiment: unknown arena experiment '{name}' (valid: {})",
            g.place(run.experiment.span()),
            robot::experiment::PRESETS.join(", ")
        )
    })?;
    let sets = run
        .set
        .iter()
        .map(|s| {
            let kv =
                settings::parse_assignment(s.get_ref()).with_context(|| format!("{}: [run] set", g.place(s.span())))?;
            Ok((kv, s.span()))
        })
        .collect::<Result<Vec<_>>>()?;
    let (named, rest) = settings::split_named(&sets, |((k, _), _)| k.as_str());
    let apply = |cfg: &mut RigExperiment, ((k, v), span): &((String, String), std::ops::Range<usize>)| {
        robot::keys::apply(name, cfg, k, v).with_context(|| format!("{}: [run] set", g.place(span.clone())))
    };
    for kv in named {
        apply(&mut cfg, kv)?;
    }
    if let Some(n) = run.trials {
        robot::keys::set_trials(&mut cfg, n).with_context(|| format!("{}: [run] trials", g.place(0..0)))?;
    }
    if let Some(t) = run.teleport_home {
        cfg.teleport_home = t;
    }
    for kv in rest {
        apply(&mut cfg, kv)?;
    }
    Ok(cfg)
}

/// Everything a simulated service needs to know about the run.
#[derive(Debug, Clone)]
pub struct RunSpec {
    /// The `[run]` section as written.
    pub section: RunSection,
    /// The experiment, with every override applied.
    pub cfg: RigExperiment,
    /// Run seed (`graph.seed`).
    pub seed: u64,
    /// Physics step, ns.
    pub dt_ns: u64,
    /// Ticks per group (sensor period / dt).
    pub period_ticks: u64,
    /// True in lockstep mode.
    pub lockstep: bool,
    /// Speed factor (1 in realtime, graph.speed in speed mode; unused in lockstep).
    pub speed: f64,
    /// The lockstep wait bound.
    pub timeout: Duration,
    /// True on hardware (`graph.clock = monotonic`): stamps are the machine's monotonic
    /// clock, nothing ticks and no service acknowledges (see [`RunSpec::load_any_clock`]).
    pub monotonic: bool,
}

impl RunSpec {
    /// Reads `[run]` and the clock settings of the graph, for a simulated service: a
    /// hardware graph (`graph.clock = monotonic`) is refused.
    pub fn load(ctx: &Context) -> Result<RunSpec> {
        let spec = Self::load_any_clock(ctx)?;
        if spec.monotonic {
            bail!(
                "graph.clock = monotonic is for hardware graphs; the simulated rig needs lockstep, realtime or speed"
            );
        }
        Ok(spec)
    }

    /// As [`RunSpec::load`], also on hardware: for the learner, which runs the same trial
    /// protocol on a simulated robot and on a real one (the experiment's `sim` section then
    /// only gives the sensor period, which must be the sensor board's, and the robot's
    /// speeds and turning rate, which should be the rebuild's).
    pub fn load_any_clock(ctx: &Context) -> Result<RunSpec> {
        Self::from_graph(&ctx.graph)
    }

    /// The run of a parsed graph, on any clock: the launcher calls it before starting any
    /// process, so a bad `[run]` is refused with its file and line, and every service
    /// reading the run then reads a checked one.
    pub fn from_graph(g: &Graph) -> Result<RunSpec> {
        let section = g.run.clone();
        let cfg = experiment_config(g)?;
        let dt_ns = cfg.sim.physics.dt_ns;
        let period = cfg.sim.sensors.period_ns;
        if dt_ns == 0 || period == 0 || period % dt_ns != 0 {
            bail!(
                "{}: [run]: sensor period {period} ns is not a whole number of physics steps of {dt_ns} ns",
                g.place(0..0)
            );
        }
        let (lockstep, speed) = match g.graph.clock {
            graph::ClockMode::Lockstep => (true, 1.0),
            graph::ClockMode::Realtime => (false, 1.0),
            graph::ClockMode::Speed => (false, g.graph.speed),
            graph::ClockMode::Monotonic => (false, 1.0),
        };
        Ok(RunSpec {
            timeout: Duration::from_millis(section.lockstep_timeout_ms.max(1)),
            section,
            cfg,
            seed: g.graph.seed,
            dt_ns,
            period_ticks: period / dt_ns,
            lockstep,
            speed,
            monotonic: g.graph.clock == graph::ClockMode::Monotonic,
        })
    }

    /// Stamp of the start of group `g`.
    pub fn group_start_ns(&self, g: u64) -> u64 {
        g * self.period_ticks * self.dt_ns
    }
}

/// A participant's id in lockstep acknowledgements: its index in the graph's process list.
pub fn participant_id(ctx: &Context, name: &str) -> u32 {
    ctx.graph.processes.iter().position(|p| p.name.get_ref() == name).map(|i| i as u32).unwrap_or(u32::MAX)
}

/// The first process of `kind` in the graph (its name and participant id), if there is one.
pub fn process_of_kind(ctx: &Context, kind: graph::ProcessKind) -> Option<(&str, u32)> {
    ctx.graph
        .processes
        .iter()
        .find(|p| p.kind == kind)
        .map(|p| (p.name.get_ref().as_str(), participant_id(ctx, p.name.get_ref())))
}
