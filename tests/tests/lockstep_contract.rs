//! The lockstep round of [`service::lockstep`], driven by the real arena service on the
//! in-process bus, with this test scripting the four other participants (sensors, tile
//! monitor, motor driver, learner): every participant answers; one is late; one is silent
//! past `lockstep_timeout_ms` and is skipped; a restarted learner rejoins.
//!
//! The arena waits for our answers, so between them it is quiet, and in-process delivery is
//! done when `send` returns: after each answer exactly the group's messages must come —
//! `P` poses stamped `t(g)+dt ..= t(g+1)`, then the `WorldState` stamped `t(g+1)`, then
//! `ClockTick{g+1}`, and nothing else — and before the answer is complete, nothing. The
//! poses must be those of an [`arena::World`] stepped here by the in-process contract
//! (`common/pen/sim/src/rig.rs`): the wheel target stamped `t_k` applies to tick `k`, a
//! teleport home after the learner's `Ended` (teleport on) and the calibration placement
//! for a restarted learner come before the group's first step.
//!
//! Waits for what must come have a 30 s deadline; "nothing yet" is watched for 200 ms, far
//! inside the arena's own wait, so a slow machine cannot turn either into a false failure.
//! The silent cases assert only that the arena waited at least the timeout, counted from
//! before our last answer to the group before (the arena's wait begins after that).

use arena::rig::{calibration_pose, random_home_pose};
use arena::World;
use bus::{Bus, BusConfig, Publisher, Subscriber};
use msgs::{topics, ClockTick, Header, LockstepAck, MotorState, RobotPose, TrialEvent, TrialEventKind, WorldState};
use service::lockstep::{RunSpec, READY, READY_TO_CALIBRATE};
use service::{Context, Shutdown};
use std::time::{Duration, Instant};

const PATIENCE: Duration = Duration::from_secs(30);
/// How long "nothing has come" is watched.
const QUIET: Duration = Duration::from_millis(200);
const PARTICIPANTS: [&str; 4] = ["sensors", "tiles", "motor", "learner"];

fn graph_text(timeout_ms: u64) -> String {
    format!(
        r#"
[graph]
name = "lockstep-test"
clock = "lockstep"
seed = 7

[run]
experiment = "xtcs-two"
lockstep_timeout_ms = {timeout_ms}
teleport_home = true

[[process]]
name = "arena"
kind = "arena"

[[process]]
name = "sensors"
kind = "sensors"

[[process]]
name = "tiles"
kind = "tile-monitor"

[[process]]
name = "motor"
kind = "motor-driver"

[[process]]
name = "learner"
kind = "learner"
"#
    )
}

fn context(name: &str, timeout_ms: u64, bus: &Bus) -> Context {
    let graph = graph::Graph::parse(&graph_text(timeout_ms), "lockstep-test.toml").expect("test graph");
    Context::with_bus(graph, name, "lockstep-test.toml".into(), std::env::temp_dir(), bus.clone()).expect("context")
}

/// The learner's two publishers (a restarted learner makes new ones, numbered from 0).
struct LearnerPorts {
    acks: Publisher<LockstepAck>,
    trial: Publisher<TrialEvent>,
}

/// What the participants answer to one group.
#[derive(Clone, Copy)]
struct Answer {
    /// The motor driver sends the group's wheel targets.
    motor: bool,
    /// The learner acknowledges the group (from group 1 on).
    learner: bool,
    /// Trial events the learner sends before its acknowledgement.
    events: &'static [TrialEventKind],
}

const ALL: Answer = Answer { motor: true, learner: true, events: &[] };
/// The wheel targets alone (the first group, or a silent learner).
const WHEELS_ONLY: Answer = Answer { motor: true, learner: false, events: &[] };

/// The arena in a thread, the scripted participants, and the reference world.
struct Round {
    spec: RunSpec,
    ids: Vec<u32>,
    bus: Bus,
    stop: Shutdown,
    arena: Option<std::thread::JoinHandle<anyhow::Result<()>>>,
    ticks: Subscriber<ClockTick>,
    poses: Subscriber<RobotPose>,
    worlds: Subscriber<WorldState>,
    motor: Publisher<MotorState>,
    acks: Vec<Publisher<LockstepAck>>,
    learner: LearnerPorts,
    /// The in-process contract, stepped alongside.
    reference: World,
    teleport_rng: arena::rng::StreamRng,
    last_target: (f32, f32),
    /// The group the arena is about to step (the last tick seen).
    g: u64,
    /// When we began answering the previous group and this one (the arena's wait for this
    /// group began after the former).
    began_prev: Instant,
    began: Option<Instant>,
    /// Every message in the order seen, for failure messages.
    transcript: Vec<String>,
}

impl Round {
    /// Starts the arena with the given lockstep timeout; nothing is ready yet.
    fn new(timeout_ms: u64) -> Round {
        let bus = Bus::new(BusConfig::default()).expect("in-process bus");
        let ctx = context("arena", timeout_ms, &bus);
        let spec = RunSpec::load(&ctx).expect("run spec");
        let ids = PARTICIPANTS.iter().map(|n| service::lockstep::participant_id(&ctx, n)).collect();
        let ticks = bus.subscriber(topics::CLOCK).unwrap();
        let poses = bus.subscriber(topics::POSE).unwrap();
        let worlds = bus.subscriber(topics::WORLD_STATE).unwrap();
        let motor = bus.publisher(topics::MOTOR_STATE).unwrap();
        let acks = PARTICIPANTS.iter().map(|n| bus.publisher(topics::ack(n)).unwrap()).collect();
        let learner = LearnerPorts {
            acks: bus.publisher(topics::ack("learner")).unwrap(),
            trial: bus.publisher(topics::TRIAL).unwrap(),
        };
        let reference = World::new(spec.cfg.sim.physics.clone(), spec.seed, calibration_pose()).unwrap();
        let teleport_rng = arena::rng::stream(spec.seed, "rig.teleport");
        let stop = Shutdown::never();
        let arena = {
            let stop = stop.clone();
            Some(std::thread::spawn(move || svc_arena::run(&ctx, &stop)))
        };
        Round {
            spec,
            ids,
            bus,
            stop,
            arena,
            ticks,
            poses,
            worlds,
            motor,
            acks,
            learner,
            reference,
            teleport_rng,
            last_target: (0.0, 0.0),
            g: 0,
            began_prev: Instant::now(),
            began: None,
            transcript: Vec::new(),
        }
    }

    fn id(&self, name: &str) -> u32 {
        self.ids[PARTICIPANTS.iter().position(|n| *n == name).expect("participant")]
    }

    fn ack(&self, name: &str, tick: u64, covers: u64) -> LockstepAck {
        LockstepAck::new(self.id(name), tick, 0, covers)
    }

    fn fail(&self, what: &str) -> ! {
        panic!("{what}\nmessages so far:\n{}", self.transcript.join("\n"));
    }

    /// Announces `ready` (by name) as the real participants do, repeating until the arena
    /// speaks; fails if it speaks before every participant is ready.
    fn start(&mut self) {
        let (first, last) = PARTICIPANTS.split_at(PARTICIPANTS.len() - 1);
        let t0 = Instant::now();
        while t0.elapsed() < QUIET {
            for n in first {
                let a = self.ack(n, READY, 0);
                self.send_ack(n, a);
            }
            if let Some(t) = self.ticks.recv_timeout(Duration::from_millis(20)).unwrap() {
                self.fail(&format!("the arena started ({t:?}) before the {} was ready", last[0]));
            }
        }
        let deadline = Instant::now() + PATIENCE;
        self.began_prev = Instant::now();
        let tick = loop {
            for n in PARTICIPANTS {
                let a = self.ack(n, READY, 0);
                self.send_ack(n, a);
            }
            if let Some(t) = self.ticks.recv_timeout(Duration::from_millis(20)).unwrap() {
                break t;
            }
            if Instant::now() > deadline {
                self.fail("the arena never started with every participant ready");
            }
        };
        self.transcript.push(format!("tick {} @{}", tick.tick, tick.header.stamp_ns));
        assert_eq!((tick.tick, tick.header.stamp_ns), (0, 0), "the first tick");
        self.began = None;
        self.expect_no_more("after the first tick");
    }

    /// Notes that answering the current group has begun.
    fn mark(&mut self) {
        self.began.get_or_insert_with(Instant::now);
    }

    fn send_ack(&mut self, name: &str, a: LockstepAck) {
        self.mark();
        if name == "learner" {
            self.learner.acks.send(&a).unwrap();
        } else {
            let i = PARTICIPANTS.iter().position(|n| *n == name).unwrap();
            self.acks[i].send(&a).unwrap();
        }
        self.transcript.push(format!("ack {name} tick {} covers {}", a.tick, a.covers));
    }

    /// The wheel targets the motor driver gives for tick `k` of group `g`: all different.
    fn target(g: u64, k: u64) -> (f32, f32) {
        (0.02 * (1 + k) as f32, 0.03 * (1 + g % 4) as f32)
    }

    /// The motor driver's wheel targets for the current group, one per tick.
    fn motor_answers(&mut self) {
        self.mark();
        let (g, p, dt) = (self.g, self.spec.period_ticks, self.spec.dt_ns);
        for k in 0..p {
            let (l, r) = Self::target(g, k);
            let s = MotorState {
                header: Header::new(0, self.spec.group_start_ns(g) + k * dt),
                left_mps: l,
                right_mps: r,
                ..MotorState::default()
            };
            self.motor.send(&s).unwrap();
        }
        self.transcript.push(format!("motor states of group {g}"));
    }

    fn learner_events(&mut self, events: &[TrialEventKind]) {
        self.mark();
        for &kind in events {
            let e = TrialEvent {
                header: Header::new(0, self.spec.group_start_ns(self.g)),
                kind: kind as u8,
                ..TrialEvent::default()
            };
            self.learner.trial.send(&e).unwrap();
            self.transcript.push(format!("trial event {kind:?}"));
        }
    }

    fn learner_ack(&mut self, covers: u64) {
        let a = self.ack("learner", self.g, covers);
        self.send_ack("learner", a);
    }

    /// Answers the current group as `a` says (the tile monitor always acknowledges, which
    /// the arena does not wait for).
    fn answer(&mut self, a: Answer) {
        let t = self.ack("tiles", self.g, 0);
        self.send_ack("tiles", t);
        if a.motor {
            self.motor_answers();
        }
        if a.learner && self.g > 0 {
            self.learner_events(a.events);
            let covers = self.learner.trial.next_seq();
            self.learner_ack(covers);
        }
    }

    /// Steps the reference world through the current group as the arena must: `events`
    /// (teleport home), `recalibrate`, then each tick with its target (the wheels stopped
    /// when the motor driver was silent).
    fn reference_group(&mut self, motor: bool, events: &[TrialEventKind], recalibrate: bool) -> Vec<RobotPose> {
        if events
            .iter()
            .any(|k| matches!(k, TrialEventKind::Ended | TrialEventKind::Calibrated | TrialEventKind::Abandoned))
        {
            self.reference.teleport(random_home_pose(&mut self.teleport_rng));
        }
        if recalibrate {
            self.reference.teleport(calibration_pose());
        }
        (0..self.spec.period_ticks)
            .map(|k| {
                self.last_target = if motor { Self::target(self.g, k) } else { (0.0, 0.0) };
                self.reference.set_wheel_targets(f64::from(self.last_target.0), f64::from(self.last_target.1));
                self.reference.step();
                self.reference.pose_msg()
            })
            .collect()
    }

    /// Waits for the group's messages and checks them against the reference: exactly
    /// `want` poses, the world state and the next tick, nothing more. Returns how long the
    /// arena took at least (from before our first answer to the group before).
    fn expect_group(&mut self, want: Vec<RobotPose>) -> Duration {
        let tick = match self.ticks.recv_timeout(PATIENCE).unwrap() {
            Some(t) => t,
            None => self.fail(&format!("no tick {} within {PATIENCE:?}", self.g + 1)),
        };
        let waited = self.began_prev.elapsed();
        self.began_prev = self.began.take().unwrap_or_else(Instant::now);
        let t_next = self.spec.group_start_ns(self.g + 1);
        let mut got = Vec::new();
        while let Some(p) = self.poses.try_recv().unwrap() {
            got.push(p);
        }
        let world = self.worlds.try_recv().unwrap();
        self.transcript.push(format!(
            "{} poses @{:?}, world state @{:?}, tick {} @{}",
            got.len(),
            got.iter().map(|p| p.header.stamp_ns).collect::<Vec<_>>(),
            world.map(|w| w.header.stamp_ns),
            tick.tick,
            tick.header.stamp_ns
        ));
        // Publishers number their own messages: the bus's count replaces the reference's.
        let strip = |v: &[RobotPose]| {
            v.iter().map(|p| RobotPose { header: Header::new(0, p.header.stamp_ns), ..*p }).collect::<Vec<_>>()
        };
        if strip(&got) != strip(&want) {
            self.fail(&format!("group {}: poses\n got {got:?}\nwant {want:?}", self.g));
        }
        let first_seq = self.g * self.spec.period_ticks;
        if got.iter().enumerate().any(|(i, p)| p.header.seq != first_seq + i as u64) {
            self.fail(&format!(
                "group {}: pose numbers {:?}",
                self.g,
                got.iter().map(|p| p.header.seq).collect::<Vec<_>>()
            ));
        }
        match world {
            Some(w) if w.header.stamp_ns == t_next && w.header.seq == self.g => {}
            _ => self.fail(&format!("group {}: world state {world:?}, want one stamped {t_next}", self.g)),
        }
        if (tick.tick, tick.header.stamp_ns, tick.header.seq) != (self.g + 1, t_next, self.g + 1) {
            self.fail(&format!("group {}: tick {tick:?}", self.g));
        }
        self.g += 1;
        self.expect_no_more(&format!("after tick {}", self.g));
        waited
    }

    /// Nothing beyond what has been taken: the arena published the group's messages before
    /// its tick, and waits for our answer before the next.
    fn expect_no_more(&mut self, when: &str) {
        let (t, p, w) =
            (self.ticks.try_recv().unwrap(), self.poses.try_recv().unwrap(), self.worlds.try_recv().unwrap());
        if t.is_some() || p.is_some() || w.is_some() {
            self.fail(&format!("{when}: more than the group: {t:?} {p:?} {w:?}"));
        }
    }

    /// Nothing more from the arena for [`QUIET`] (it waits for an answer meanwhile).
    fn expect_nothing(&mut self, when: &str) {
        let t = self.ticks.recv_timeout(QUIET).unwrap();
        let (p, w) = (self.poses.try_recv().unwrap(), self.worlds.try_recv().unwrap());
        if t.is_some() || p.is_some() || w.is_some() {
            self.fail(&format!("{when}: the arena went on without an answer: {t:?} {p:?} {w:?}"));
        }
    }

    /// One whole group: answers, the reference, the check.
    fn group(&mut self, a: Answer) -> Duration {
        let events = if a.learner { a.events } else { &[] };
        let want = self.reference_group(a.motor, events, false);
        self.answer(a);
        self.expect_group(want)
    }

    /// The learner ends the run: the arena acknowledges it and stops without stepping the
    /// group.
    fn finish(mut self) {
        let mut end_acks = self.bus.subscriber(topics::ack("arena")).unwrap();
        let a = Answer { motor: true, learner: true, events: &[TrialEventKind::RunFinished] };
        self.answer(a);
        let h = self.arena.take().expect("arena thread");
        let deadline = Instant::now() + PATIENCE;
        while !h.is_finished() {
            if Instant::now() > deadline {
                self.fail("the arena did not stop after the learner's RunFinished");
            }
            std::thread::sleep(Duration::from_millis(5));
        }
        h.join().expect("arena thread").expect("the arena's run");
        match end_acks.try_recv().unwrap() {
            Some(a) if a.tick == service::run_end::RUN_END => {}
            other => self.fail(&format!("the arena did not acknowledge RunFinished: {other:?}")),
        }
        let (t, p) = (self.ticks.try_recv().unwrap(), self.poses.try_recv().unwrap());
        if t.is_some() || p.is_some() {
            self.fail(&format!("the arena stepped after RunFinished: {t:?} {p:?}"));
        }
    }
}

impl Drop for Round {
    fn drop(&mut self) {
        // A failed test still stops the arena (it sees the flag within 50 ms).
        self.stop.request();
        if let Some(h) = self.arena.take() {
            let _ = h.join();
        }
    }
}

#[test]
fn every_participant_answers_and_each_group_comes_once_in_order() {
    let mut r = Round::new(30_000);
    r.start();
    // Group 0 waits for the wheel targets only (the learner has had no sample yet).
    r.group(WHEELS_ONLY);
    for _ in 1..5 {
        r.group(ALL);
    }
    // The learner's trial ended: the robot goes home before the next group's first step.
    r.group(Answer { motor: true, learner: true, events: &[TrialEventKind::Ended] });
    r.group(ALL);
    r.finish();
}

#[test]
fn a_late_answer_is_waited_for_and_so_are_the_events_an_ack_covers() {
    let mut r = Round::new(30_000);
    r.start();
    r.group(WHEELS_ONLY);
    r.group(ALL);
    // The learner late: the wheel targets alone do not step the group.
    let want = r.reference_group(true, &[TrialEventKind::Ended], false);
    r.answer(WHEELS_ONLY);
    r.expect_nothing("with the learner's answer missing");
    // Its ack overtakes the trial event it covers (as through a bridge): still nothing.
    let covers = r.learner.trial.next_seq() + 1;
    r.learner_ack(covers);
    r.expect_nothing("with an acknowledged trial event missing");
    // The event: the group comes, the teleport home before its first step.
    r.learner_events(&[TrialEventKind::Ended]);
    r.expect_group(want);
    // The motor driver late.
    let want = r.reference_group(true, &[], false);
    r.answer(Answer { motor: false, learner: true, events: &[] });
    r.expect_nothing("with the wheel targets missing");
    r.motor_answers();
    r.expect_group(want);
    r.finish();
}

#[test]
fn a_silent_participant_is_skipped_after_the_lockstep_timeout() {
    // Long against the moments between a tick and our answer, so only the silent ones are
    // skipped.
    let timeout = Duration::from_secs(1);
    let mut r = Round::new(timeout.as_millis() as u64);
    r.start();
    r.group(WHEELS_ONLY);
    r.group(ALL);
    // A silent learner: the group comes, no sooner than the timeout.
    let waited = r.group(WHEELS_ONLY);
    assert!(waited >= timeout, "stepped on after {waited:?}, before the {timeout:?} timeout");
    // It answers again and is heard.
    r.group(Answer { motor: true, learner: true, events: &[TrialEventKind::Ended] });
    // A silent motor driver: the wheels are stopped, after twice the timeout (the driver
    // itself waits up to one timeout for the learner).
    let waited = r.group(Answer { motor: false, learner: true, events: &[] });
    assert!(waited >= 2 * timeout, "stepped on after {waited:?}, before twice the {timeout:?} timeout");
    r.group(ALL);
    r.finish();
}

#[test]
fn a_restarted_learner_rejoins_from_the_calibration_pose() {
    // Long enough that "nothing yet" is watched well inside the arena's wait.
    let timeout = Duration::from_secs(2);
    let mut r = Round::new(timeout.as_millis() as u64);
    r.start();
    r.group(WHEELS_ONLY);
    r.group(ALL);
    r.group(ALL);
    // The learner dies: skipped after the timeout.
    r.learner = LearnerPorts {
        acks: r.bus.publisher(topics::ack("learner")).unwrap(),
        trial: r.bus.publisher(topics::TRIAL).unwrap(),
    };
    let waited = r.group(WHEELS_ONLY);
    assert!(waited >= timeout, "stepped on after {waited:?}");
    // The new one (its publishers number from 0) announces it will calibrate, then
    // answers: the robot is put back next to the lamp before the group's first step.
    let a = r.ack("learner", READY_TO_CALIBRATE, 0);
    r.send_ack("learner", a);
    let want = r.reference_group(true, &[], true);
    r.answer(ALL);
    r.expect_group(want);
    // It is waited for again like any participant.
    let want = r.reference_group(true, &[], false);
    r.answer(WHEELS_ONLY);
    r.expect_nothing("with the rejoined learner's answer missing");
    r.learner_ack(r.learner.trial.next_seq());
    r.expect_group(want);
    r.finish();
}
