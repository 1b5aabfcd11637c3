//! The arena service: the simulated pen's physics, owning simulated time.
//!
//! It steps [`arena::World`] group by group as [`service::lockstep`] describes, applying the
//! motor driver's wheel targets tick by tick, publishing every tick's `RobotPose`, the
//! `WorldState` the simulated sensors read and the `ClockTick` that paces the graph. It
//! teleports the robot home after a trial when the experiment asks for it, from the same
//! seeded stream as the in-process rig. It exits when the learner announces the end of the
//! run, or on SIGINT/SIGTERM.

use anyhow::{Context as _, Result};
use arena::rig::{calibration_pose, random_home_pose};
use arena::World;
use bus::{Local, Publisher, Subscriber};
use msgs::{topics, ClockTick, Header, LockstepAck, MotorState, RobotPose, TrialEvent, TrialEventKind, WorldState};
use service::lockstep::{is_ready, participant_id, RunSpec, READY_TO_CALIBRATE};
use service::{Context, Shutdown};
use std::collections::{BTreeSet, VecDeque};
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
}

/// Runs the arena until the run finishes or a stop is requested.
pub fn run(ctx: &Context, stop: &Shutdown) -> Result<()> {
    // One thread: the single-thread iceoryx2 port flavour (no lock per call).
    let local = ctx.bus.local();
    let spec = RunSpec::load(ctx)?;
    let sim = &spec.cfg.sim;
    let mut world = World::new(sim.physics.clone(), spec.seed, calibration_pose()).context("arena physics")?;
    let mut teleport_rng = arena::rng::stream(spec.seed, "rig.teleport");
    let teleport = spec.cfg.teleport_home;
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
    for (id, name, _) in &participants {
        ready_subs.push((*id, local.subscriber::<LockstepAck>(&topics::ack(name))?));
    }
    let learner = participants.iter().find(|(_, _, k)| *k == graph::ProcessKind::Learner);
    let learner_id = learner.map(|(id, _, _)| *id);
    let mut ports = Ports {
        motor: local.subscriber(topics::MOTOR_STATE)?,
        // The learner's acknowledgements come on the start-up subscriber of its topic (moved
        // out below): one subscriber per topic and process, none dropped while the run goes.
        acks: None,
        trial: local.subscriber(topics::TRIAL)?,
        pose: local.publisher(topics::POSE)?,
        world: local.publisher(topics::WORLD_STATE)?,
        clock: local.publisher(topics::CLOCK)?,
    };
    // Start-up: every lockstep participant of the graph must be ready.
    let mut waiting: BTreeSet<u32> = participants.iter().map(|(id, _, _)| *id).collect();
    info!(participants = waiting.len(), lockstep = spec.lockstep, "waiting for the graph");
    let start_wait = Instant::now();
    while !waiting.is_empty() {
        if stop.requested() {
            return Ok(());
        }
        for (id, sub) in ready_subs.iter_mut() {
            while let Some(a) = sub.try_recv()? {
                if is_ready(a.tick) {
                    waiting.remove(id);
                }
            }
        }
        if start_wait.elapsed() > Duration::from_secs(60) {
            let names: Vec<&str> =
                participants.iter().filter(|(id, _, _)| waiting.contains(id)).map(|(_, n, _)| n.as_str()).collect();
            anyhow::bail!("{} did not become ready within 60 s", names.join(", "));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    // Keep the other participants' subscribers (drained each group): dropping a subscriber
    // while its publisher runs was measured to delay that publisher's deliveries by ms.
    if let Some(i) = ready_subs.iter().position(|(id, _)| Some(*id) == learner_id) {
        ports.acks = Some(ready_subs.swap_remove(i).1);
    }
    info!("graph ready; simulation starts");
    let p = spec.period_ticks;
    let dt = spec.dt_ns;
    let mut targets: VecDeque<MotorState> = VecDeque::new();
    let mut last_target = (0.0f32, 0.0f32);
    let mut teleport_pending = false;
    // A learner (re)starting without a calibration asked for the calibration pose.
    let mut recalibrate = false;
    let mut learner_silent = false;
    let wall0 = Instant::now();
    let mut finished = false;
    // Rounds stepped without every answer (a run with any is no longer comparable).
    let mut skips: u64 = 0;
    ports.clock.send(&ClockTick { header: Header::new(0, 0), tick: 0, skips })?;
    let mut g: u64 = 0;
    // The learner's trial events as they arrive, with the sequence numbers seen, and what its
    // latest acknowledgement covers.
    let mut trial_events: Vec<TrialEvent> = Vec::new();
    let mut events_seen: u64 = 0;
    let mut learner_covers: u64 = 0;
    while !stop.requested() && !finished {
        let t_g = spec.group_start_ns(g);
        // 3. wheel targets of group g and, from g >= 1, the learner's answer to the sample at t(g).
        // The learner answers within one lockstep timeout or is skipped for this group; the
        // motor driver itself waits up to one timeout for the learner's command before it sends
        // the group's wheel targets, so those get two (a hung learner must not make the arena
        // hold the old wheel targets and miss the driver's watchdog stop).
        let start = Instant::now();
        let ack_deadline = start + spec.timeout;
        let state_deadline = start + 2 * spec.timeout;
        if spec.lockstep {
            let mut have_ack = g == 0 || learner_id.is_none();
            let mut skipped = false;
            loop {
                // Take whatever has arrived, then decide: done, out of time, or sleep on the
                // input still missing (the other one is drained again on waking). The learner's
                // answer is in once its ack is and every trial event the ack covers (the ack
                // may overtake them: a bridge forwards each topic on its own).
                drain_motor(&mut ports.motor, &mut targets)?;
                drain_trial(&mut ports.trial, &mut trial_events, &mut events_seen)?;
                if let Some(acks) = ports.acks.as_mut() {
                    let mut a = AckState { have: &mut have_ack, covers: &mut learner_covers };
                    drain_acks(acks, learner_id, g, &mut a, &mut learner_silent, &mut recalibrate)?;
                }
                let answered = have_ack && events_seen >= learner_covers;
                let enough = targets.iter().filter(|s| s.header.stamp_ns >= t_g).count() as u64 >= p;
                if answered && enough {
                    break;
                }
                if stop.requested() {
                    return Ok(());
                }
                let now = Instant::now();
                if !answered && now >= ack_deadline {
                    if !learner_silent {
                        if have_ack {
                            warn!(
                                group = g,
                                seen = events_seen,
                                covered = learner_covers,
                                "trial events the learner acknowledged did not arrive in time; stepping on"
                            );
                        } else {
                            warn!(group = g, "learner silent: stepping on without it");
                        }
                        learner_silent = true;
                    }
                    have_ack = true;
                    learner_covers = 0;
                    skipped = true;
                    continue;
                }
                if now >= state_deadline {
                    // A motor driver that is not there drives nothing: the wheels stop (a real
                    // motor controller's own timeout), rather than keep the last targets.
                    warn!(
                        group = g,
                        "no wheel targets from the motor driver within the lockstep timeout; wheels stopped"
                    );
                    last_target = (0.0, 0.0);
                    skipped = true;
                    break;
                }
                // Bounded so a stop request is seen within STOP_CHECK.
                match ports.acks.as_mut() {
                    Some(acks) if !have_ack => {
                        let slice = (ack_deadline - now).min(STOP_CHECK);
                        if let Some(a) = service::recv(acks, slice)? {
                            let mut st = AckState { have: &mut have_ack, covers: &mut learner_covers };
                            note_ack(&a, learner_id, g, &mut st, &mut learner_silent, &mut recalibrate);
                        }
                    }
                    Some(_) if !answered => {
                        let slice = (ack_deadline - now).min(STOP_CHECK);
                        if let Some(e) = service::recv(&mut ports.trial, slice)? {
                            events_seen = events_seen.max(e.header.seq + 1);
                            trial_events.push(e);
                        }
                    }
                    _ => {
                        let slice = (state_deadline - now).min(STOP_CHECK);
                        if let Some(s) = service::recv(&mut ports.motor, slice)? {
                            targets.push_back(s);
                        }
                    }
                }
            }
            skips += u64::from(skipped);
        } else {
            // Realtime / speed: pace by the wall clock, take what has arrived.
            let due = Duration::from_secs_f64(t_g as f64 * 1e-9 / spec.speed);
            let el = wall0.elapsed();
            if due > el {
                std::thread::sleep(due - el);
            }
            drain_motor(&mut ports.motor, &mut targets)?;
        }
        for (_, sub) in ready_subs.iter_mut() {
            while sub.try_recv()?.is_some() {}
        }
        drain_trial(&mut ports.trial, &mut trial_events, &mut events_seen)?;
        for e in trial_events.drain(..) {
            match e.kind() {
                // A restarted learner abandons the trial in flight and starts by going home: with
                // teleport-home on, the arena moves the robot then too.
                TrialEventKind::Ended | TrialEventKind::Calibrated | TrialEventKind::Abandoned if teleport => {
                    teleport_pending = true
                }
                TrialEventKind::RunFinished => finished = true,
                _ => {}
            }
        }
        if finished {
            break;
        }
        if teleport_pending {
            world.teleport(random_home_pose(&mut teleport_rng));
            teleport_pending = false;
        }
        if recalibrate {
            // At the start the robot is there already (and stopped): a no-op then.
            debug!(group = g, "the learner will calibrate: robot placed next to the lamp");
            world.teleport(calibration_pose());
            recalibrate = false;
        }
        // Step the group.
        for k in 0..p {
            let t_k = t_g + k * dt;
            while targets.front().is_some_and(|s| s.header.stamp_ns < t_k) {
                targets.pop_front();
            }
            if let Some(s) = targets.front().filter(|s| s.header.stamp_ns == t_k) {
                last_target = (s.left_mps, s.right_mps);
                targets.pop_front();
            }
            world.set_wheel_targets(f64::from(last_target.0), f64::from(last_target.1));
            world.step();
            ports.pose.send(&world.pose_msg())?;
        }
        // 4. the state the sensors read, then the next group's tick.
        let t_next = spec.group_start_ns(g + 1);
        let mut state = arena::SensorSim::world_state(&world);
        state.header.stamp_ns = t_next;
        ports.world.send(&state)?;
        g += 1;
        ports.clock.send(&ClockTick { header: Header::new(0, t_next), tick: g, skips })?;
    }
    let sim_s = spec.group_start_ns(g) as f64 * 1e-9;
    let wall_s = wall0.elapsed().as_secs_f64();
    info!(sim_s, wall_s, ratio = sim_s / wall_s.max(1e-9), lockstep_skips = skips, "arena stopped");
    Ok(())
}

fn drain_trial(sub: &mut Subscriber<TrialEvent, Local>, q: &mut Vec<TrialEvent>, seen: &mut u64) -> Result<()> {
    while let Some(e) = sub.try_recv()? {
        *seen = (*seen).max(e.header.seq + 1);
        q.push(e);
    }
    Ok(())
}

/// What the arena knows of the learner's answer to the current group: whether its ack is in,
/// and the trial events that ack covers.
struct AckState<'a> {
    have: &'a mut bool,
    covers: &'a mut u64,
}

fn drain_motor(sub: &mut Subscriber<MotorState, Local>, q: &mut VecDeque<MotorState>) -> Result<()> {
    while let Some(s) = sub.try_recv()? {
        q.push_back(s);
    }
    Ok(())
}

/// Takes one of the learner's acknowledgements: an answer for group `g` (or later) sets
/// `have` and raises `covers` to what it vouches for; a start-up announcement that it will
/// calibrate sets `recalibrate`.
fn note_ack(
    a: &LockstepAck,
    learner: Option<u32>,
    g: u64,
    st: &mut AckState<'_>,
    silent: &mut bool,
    recalibrate: &mut bool,
) {
    if Some(a.participant) == learner && a.tick == READY_TO_CALIBRATE {
        *recalibrate = true;
    }
    if Some(a.participant) == learner && !is_ready(a.tick) && a.tick >= g {
        *st.have = true;
        *st.covers = (*st.covers).max(a.covers);
        if *silent {
            info!(group = g, "learner answering again");
            *silent = false;
        }
    }
}

fn drain_acks(
    sub: &mut Subscriber<LockstepAck, Local>,
    learner: Option<u32>,
    g: u64,
    st: &mut AckState<'_>,
    silent: &mut bool,
    recalibrate: &mut bool,
) -> Result<()> {
    while let Some(a) = sub.try_recv()? {
        note_ack(&a, learner, g, st, silent, recalibrate);
    }
    Ok(())
}
