//! The arena service: the simulated pen's physics, owning simulated time.
//!
//! It steps [`arena::World`] group by group as [`service::lockstep`] describes, applying the
//! motor driver's wheel targets tick by tick, publishing every tick's `RobotPose`, the
//! `WorldState` the simulated sensors read and the `ClockTick` that paces the graph. It
//! teleports the robot home after a trial when the experiment asks for it, from the same
//! seeded stream as the in-process rig. It exits when the learner announces the end of the
//! run (once it has acknowledged it, [`service::run_end`]), or on SIGINT/SIGTERM. With
//! `[run] group_recovery` it writes its part of each group checkpoint (the pen, streams and
//! queued wheel targets included) at the barrier's cut, before it steps the group, and a
//! restart with `--resume` begins by stepping that group ([`service::checkpoint`]).

use anyhow::{Context as _, Result};
use arena::rig::{calibration_pose, random_home_pose};
use arena::World;
use bus::{Local, Publisher, Subscriber};
use msgs::{topics, ClockTick, Header, LockstepAck, MotorState, RobotPose, TrialEvent, TrialEventKind, WorldState};
use service::lockstep::{is_ready, participant_id, RunSpec, READY_TO_CALIBRATE};
use service::{checkpoint, Context, Shutdown};
use std::collections::VecDeque;
use std::time::{Duration, Instant};
use tracing::{debug, info, warn};

/// The longest a lockstep wait sleeps before it looks at the stop flag again.
const STOP_CHECK: Duration = Duration::from_millis(50);

struct Ports {
    pose: Publisher<RobotPose, Local>,
    world: Publisher<WorldState, Local>,
    clock: Publisher<ClockTick, Local>,
    motor: Subscriber<MotorState, Local>,
    /// The learner's acknowledgements, when the graph has a learner.
    acks: Option<Subscriber<LockstepAck, Local>>,
    trial: Subscriber<TrialEvent, Local>,
    /// The other participants' acknowledgement subscribers, kept and drained each group:
    /// dropping a subscriber while its publisher runs was measured to delay that publisher's
    /// deliveries by ms.
    others: Vec<Subscriber<LockstepAck, Local>>,
    /// This process's acknowledgement topic (it answers only the run's end) and its id.
    end_ack: (Publisher<LockstepAck, Local>, u32),
}

/// Runs the arena until the run finishes or a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    // One thread: the single-thread iceoryx2 port flavour (no lock per call).
    let local = ctx.bus.local();
    let spec = RunSpec::load(ctx)?;
    let mut barriers = checkpoint::Barriers::of(ctx, &spec);
    // A group restart begins where the checkpoint's barrier cut: its group answered, not stepped.
    let (mut pen, mut resume_at) = match checkpoint::restore::<(Pen, u64)>(ctx)? {
        Some((_, (pen, g))) => (pen, Some(g)),
        None => (Pen::new(&spec)?, None),
    };
    let Some((mut ports, learner_id)) = wait_for_graph(ctx, &local, &spec, stop)? else { return Ok(()) };
    info!(resume_at, "graph ready; simulation starts");
    let mut answer = Answer::default();
    let wall0 = Instant::now();
    if resume_at.is_none() {
        ports.clock.send(&ClockTick { header: Header::new(0, 0), tick: 0, skips: pen.skips })?;
    } else {
        // A restored group's first poses go out at once (a fresh start waits for the motor
        // driver's answer to tick 0 first): let every subscriber connect to this arena's
        // publishers before, or the tile monitor loses them (measured: one group's poses).
        for (topic, connected) in [
            (ports.pose.topic().to_string(), ports.pose.wait_for_subscribers(Duration::from_secs(5))),
            (ports.world.topic().to_string(), ports.world.wait_for_subscribers(Duration::from_secs(5))),
            (ports.clock.topic().to_string(), ports.clock.wait_for_subscribers(Duration::from_secs(5))),
        ] {
            if !connected {
                warn!(%topic, "no subscriber connected within 5 s of a group restart");
            }
        }
    }
    let mut g: u64 = resume_at.unwrap_or(0);
    while !stop.requested() {
        // Restored: the answers of group `g` are in the pen's state already.
        if resume_at.take().is_none() {
            if spec.lockstep {
                match answer.gather(&mut ports, &mut pen, &spec, learner_id, g, stop)? {
                    Some(skipped) => pen.skips += u64::from(skipped),
                    None => return Ok(()),
                }
            } else {
                // Realtime / speed: pace by the wall clock, take what has arrived.
                let due = Duration::from_secs_f64(spec.group_start_ns(g) as f64 * 1e-9 / spec.speed);
                let el = wall0.elapsed();
                if due > el {
                    std::thread::sleep(due - el);
                }
                drain_motor(&mut ports.motor, &mut pen.targets)?;
            }
            for sub in ports.others.iter_mut() {
                while sub.try_recv()?.is_some() {}
            }
            if answer.take_events(&mut ports.trial, &mut pen, barriers.as_mut())? {
                let (acks, me) = &mut ports.end_ack;
                service::run_end::acknowledge_end(acks, *me, &mut ports.trial, stop)?;
                break;
            }
            // The cut of a barrier at this group: answered, not yet stepped.
            if let Some(b) = barriers.as_mut().and_then(|b| b.take_before(spec.group_start_ns(g) + 1)) {
                checkpoint::write_part(&ctx.run_dir, ctx.name(), b, &(&pen, g))?;
            }
        }
        pen.step_group(&mut ports, &spec, g)?;
        g += 1;
    }
    let sim_s = spec.group_start_ns(g) as f64 * 1e-9;
    let wall_s = wall0.elapsed().as_secs_f64();
    info!(sim_s, wall_s, ratio = sim_s / wall_s.max(1e-9), lockstep_skips = pen.skips, "arena stopped");
    Ok(())
}

/// Opens the ports and waits until every lockstep participant of the graph is ready; `None`
/// on a stop. Returns the ports and the learner's participant id.
fn wait_for_graph(
    ctx: &Context,
    local: &bus::LocalBus,
    spec: &RunSpec,
    stop: &Shutdown,
) -> Result<Option<(Ports, Option<u32>)>> {
    let participants: Vec<(u32, String, graph::ProcessKind)> = ctx
        .graph
        .processes
        .iter()
        .filter(|p| {
            matches!(
                p.kind,
                graph::ProcessKind::Sensors
                    | graph::ProcessKind::TileMonitor
                    | graph::ProcessKind::Learner
                    | graph::ProcessKind::MotorDriver
            )
        })
        .map(|p| (participant_id(ctx, p.name.get_ref()), p.name.get_ref().clone(), p.kind))
        .collect();
    let mut ready_subs = Vec::new();
    for (_, name, _) in &participants {
        ready_subs.push((name.clone(), local.subscriber(topics::ack(name))?));
    }
    let learner = participants.iter().find(|(_, _, k)| *k == graph::ProcessKind::Learner);
    let learner_id = learner.map(|(id, _, _)| *id);
    let motor = local.subscriber(topics::MOTOR_STATE)?;
    let trial = local.subscriber(topics::TRIAL)?;
    let pose = local.publisher(topics::POSE)?;
    let world = local.publisher(topics::WORLD_STATE)?;
    let clock = local.publisher(topics::CLOCK)?;
    let end_ack = (local.publisher(topics::ack(ctx.name()))?, participant_id(ctx, ctx.name()));
    // Start-up: every lockstep participant of the graph must be ready.
    info!(participants = participants.len(), lockstep = spec.lockstep, "waiting for the graph");
    if !service::await_ready(&mut ready_subs, Duration::from_secs(60), stop)? {
        return Ok(None);
    }
    // The learner's acknowledgements come on the start-up subscriber of its topic: one
    // subscriber per topic and process, none dropped while the run goes.
    let acks = participants.iter().position(|(id, _, _)| Some(*id) == learner_id).map(|i| ready_subs.swap_remove(i).1);
    let others = ready_subs.into_iter().map(|(_, s)| s).collect();
    Ok(Some((Ports { pose, world, clock, motor, acks, trial, others, end_ack }, learner_id)))
}

/// The simulated pen and what the arena keeps between groups (its part of a group
/// checkpoint, [`service::checkpoint`]).
#[derive(serde::Serialize, serde::Deserialize)]
struct Pen {
    world: World,
    teleport_rng: arena::rng::StreamRng,
    teleport: bool,
    /// Wheel targets received, in stamp order, and the ones applied last.
    targets: VecDeque<MotorState>,
    last_target: (f32, f32),
    teleport_pending: bool,
    /// A learner (re)starting without a calibration asked for the calibration pose.
    recalibrate: bool,
    /// Rounds stepped without every answer (a run with any is no longer comparable).
    skips: u64,
}

impl Pen {
    fn new(spec: &RunSpec) -> Result<Pen> {
        let world = World::new(spec.cfg.sim.physics.clone(), spec.seed, calibration_pose()).context("arena physics")?;
        Ok(Pen {
            world,
            teleport_rng: arena::rng::stream(spec.seed, "rig.teleport"),
            teleport: spec.cfg.teleport_home,
            targets: VecDeque::new(),
            last_target: (0.0, 0.0),
            teleport_pending: false,
            recalibrate: false,
            skips: 0,
        })
    }

    /// Teleports as asked, steps the `P` ticks of group `g` (each tick's `RobotPose`), then
    /// publishes the state the sensors read and the next group's tick (steps 3 and 4).
    fn step_group(&mut self, ports: &mut Ports, spec: &RunSpec, g: u64) -> Result<()> {
        if self.teleport_pending {
            self.world.teleport(random_home_pose(&mut self.teleport_rng));
            self.teleport_pending = false;
        }
        if self.recalibrate {
            // At the start the robot is there already (and stopped): a no-op then.
            debug!(group = g, "the learner will calibrate: robot placed next to the lamp");
            self.world.teleport(calibration_pose());
            self.recalibrate = false;
        }
        let t_g = spec.group_start_ns(g);
        for k in 0..spec.period_ticks {
            let t_k = t_g + k * spec.dt_ns;
            while self.targets.front().is_some_and(|s| s.header.stamp_ns < t_k) {
                self.targets.pop_front();
            }
            if let Some(s) = self.targets.front().filter(|s| s.header.stamp_ns == t_k) {
                self.last_target = (s.left_mps, s.right_mps);
                self.targets.pop_front();
            }
            self.world.set_wheel_targets(f64::from(self.last_target.0), f64::from(self.last_target.1));
            self.world.step();
            ports.pose.send(&self.world.pose_msg())?;
        }
        // 4. the state the sensors read, then the next group's tick.
        let t_next = spec.group_start_ns(g + 1);
        let mut state = arena::SensorSim::world_state(&self.world);
        state.header.stamp_ns = t_next;
        ports.world.send(&state)?;
        ports.clock.send(&ClockTick { header: Header::new(0, t_next), tick: g + 1, skips: self.skips })?;
        Ok(())
    }
}

/// The learner's answer to the current group, as it arrives.
#[derive(Default)]
struct Answer {
    /// Its trial events as they arrive, and one past the highest sequence number seen.
    trial_events: Vec<TrialEvent>,
    events_seen: u64,
    /// What its latest acknowledgement covers.
    covers: u64,
    /// Whether it was skipped (said once, until it answers again).
    silent: bool,
}

impl Answer {
    /// Step 3 in lockstep: waits for the wheel targets of group `g` and, from `g >= 1`, the
    /// learner's answer to the sample at `t(g)`. `Some(skipped)` when the group may be
    /// stepped (`skipped`: without every answer), `None` on a stop.
    ///
    /// The learner answers within one lockstep timeout or is skipped for this group; the
    /// motor driver itself waits up to one timeout for the learner's command before it sends
    /// the group's wheel targets, so those get two (a hung learner must not make the arena
    /// hold the old wheel targets and miss the driver's watchdog stop).
    fn gather(
        &mut self,
        ports: &mut Ports,
        pen: &mut Pen,
        spec: &RunSpec,
        learner: Option<u32>,
        g: u64,
        stop: &Shutdown,
    ) -> Result<Option<bool>> {
        let t_g = spec.group_start_ns(g);
        let start = Instant::now();
        let ack_deadline = start + spec.timeout;
        let state_deadline = start + 2 * spec.timeout;
        let mut have_ack = g == 0 || learner.is_none();
        let mut skipped = false;
        loop {
            // Take whatever has arrived, then decide: done, out of time, or sleep on the
            // input still missing (the other one is drained again on waking). The learner's
            // answer is in once its ack is and every trial event the ack covers (the ack
            // may overtake them: a bridge forwards each topic on its own).
            drain_motor(&mut ports.motor, &mut pen.targets)?;
            drain_trial(&mut ports.trial, &mut self.trial_events, &mut self.events_seen)?;
            if let Some(acks) = ports.acks.as_mut() {
                while let Some(a) = acks.try_recv()? {
                    self.note_ack(&a, learner, g, &mut have_ack, &mut pen.recalibrate);
                }
            }
            let answered = have_ack && self.events_seen >= self.covers;
            let enough = pen.targets.iter().filter(|s| s.header.stamp_ns >= t_g).count() as u64 >= spec.period_ticks;
            if answered && enough {
                return Ok(Some(skipped));
            }
            if stop.requested() {
                return Ok(None);
            }
            let now = Instant::now();
            if !answered && now >= ack_deadline {
                self.step_on_without_learner(g, have_ack);
                have_ack = true;
                skipped = true;
                continue;
            }
            if now >= state_deadline {
                // A motor driver that is not there drives nothing: the wheels stop (a real
                // motor controller's own timeout), rather than keep the last targets.
                warn!(group = g, "no wheel targets from the motor driver within the lockstep timeout; wheels stopped");
                pen.last_target = (0.0, 0.0);
                return Ok(Some(true));
            }
            let deadline = if answered { state_deadline } else { ack_deadline };
            self.sleep_on_missing(ports, pen, learner, g, &mut have_ack, (deadline - now).min(STOP_CHECK))?;
        }
    }

    /// Out of time for the learner's answer to group `g`: say so once (until it answers
    /// again) and stop waiting for the trial events its last ack covers.
    fn step_on_without_learner(&mut self, g: u64, have_ack: bool) {
        if !self.silent {
            if have_ack {
                warn!(
                    group = g,
                    seen = self.events_seen,
                    covered = self.covers,
                    "trial events the learner acknowledged did not arrive in time; stepping on"
                );
            } else {
                warn!(group = g, "learner silent: stepping on without it");
            }
            self.silent = true;
        }
        self.covers = 0;
    }

    /// Sleeps up to `slice` on the input of group `g` still missing: the learner's ack, then
    /// the trial events it covers, then the motor driver's wheel targets (whatever arrives is
    /// taken; the others are drained on waking).
    fn sleep_on_missing(
        &mut self,
        ports: &mut Ports,
        pen: &mut Pen,
        learner: Option<u32>,
        g: u64,
        have_ack: &mut bool,
        slice: Duration,
    ) -> Result<()> {
        let answered = *have_ack && self.events_seen >= self.covers;
        match ports.acks.as_mut() {
            Some(acks) if !*have_ack => {
                if let Some(a) = service::recv(acks, slice)? {
                    self.note_ack(&a, learner, g, have_ack, &mut pen.recalibrate);
                }
            }
            Some(_) if !answered => {
                if let Some(e) = service::recv(&mut ports.trial, slice)? {
                    self.events_seen = self.events_seen.max(e.header.seq + 1);
                    self.trial_events.push(e);
                }
            }
            _ => {
                if let Some(s) = service::recv(&mut ports.motor, slice)? {
                    pen.targets.push_back(s);
                }
            }
        }
        Ok(())
    }

    /// Takes one of the learner's acknowledgements: an answer for group `g` (or later) sets
    /// `have` and raises `covers` to what it vouches for; a start-up announcement that it will
    /// calibrate sets `recalibrate`.
    fn note_ack(&mut self, a: &LockstepAck, learner: Option<u32>, g: u64, have: &mut bool, recalibrate: &mut bool) {
        if Some(a.participant) == learner && a.tick == READY_TO_CALIBRATE {
            *recalibrate = true;
        }
        if Some(a.participant) == learner && !is_ready(a.tick) && a.tick >= g {
            *have = true;
            self.covers = self.covers.max(a.covers);
            if self.silent {
                info!(group = g, "learner answering again");
                self.silent = false;
            }
        }
    }

    /// Handles the learner's trial events that have arrived: a teleport home when the
    /// experiment asks for one, the group checkpoints' barriers (noted in `barriers`); `true`
    /// at the end of the run.
    fn take_events(
        &mut self,
        trial: &mut Subscriber<TrialEvent, Local>,
        pen: &mut Pen,
        mut barriers: Option<&mut checkpoint::Barriers>,
    ) -> Result<bool> {
        drain_trial(trial, &mut self.trial_events, &mut self.events_seen)?;
        let mut finished = false;
        for e in self.trial_events.drain(..) {
            if let Some(b) = barriers.as_deref_mut() {
                b.note(&e);
            }
            match e.kind() {
                // A restarted learner abandons the trial in flight and starts by going home:
                // with teleport-home on, the arena moves the robot then too.
                TrialEventKind::Ended | TrialEventKind::Calibrated | TrialEventKind::Abandoned if pen.teleport => {
                    pen.teleport_pending = true
                }
                TrialEventKind::RunFinished => finished = true,
                _ => {}
            }
        }
        Ok(finished)
    }
}

fn drain_trial(sub: &mut Subscriber<TrialEvent, Local>, q: &mut Vec<TrialEvent>, seen: &mut u64) -> Result<()> {
    while let Some(e) = sub.try_recv()? {
        *seen = (*seen).max(e.header.seq + 1);
        q.push(e);
    }
    Ok(())
}

fn drain_motor(sub: &mut Subscriber<MotorState, Local>, q: &mut VecDeque<MotorState>) -> Result<()> {
    while let Some(s) = sub.try_recv()? {
        q.push_back(s);
    }
    Ok(())
}
