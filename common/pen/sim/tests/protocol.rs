//! Golden input → output tests of the learner's trial protocol, on hand-made messages.
use arena::agent::{AgentError, AgentStats, CycleAgent, Offer};
use arena::rng::stream;
use arena::{CalibrationError, LearnerError, ProtocolConfig, Task, TrialPlan, TrialProtocol, Turn};
use msgs::{Action, Header, MotorCommand, SensorSample, Tile, TileReport, TrialEvent, TrialEventKind};
use std::sync::{Arc, Mutex};

#[derive(Debug, Clone, PartialEq)]
enum Call {
    Begin(bool),
    Start(Vec<f64>, f64),
    Bump(f64),
    Reward(f64, f64),
    Timeout(f64),
    Restore(Vec<u8>),
}

/// Always takes the action `action` (forward unless set), never ends an action by itself,
/// and records every call.
struct Scripted {
    calls: Arc<Mutex<Vec<Call>>>,
    action: usize,
}

impl CycleAgent for Scripted {
    fn begin_trial(&mut self, explore: bool) -> Result<(), AgentError> {
        self.calls.lock().unwrap().push(Call::Begin(explore));
        Ok(())
    }
    fn start_action(&mut self, x: &[f64], t_s: f64) -> Result<usize, AgentError> {
        self.calls.lock().unwrap().push(Call::Start(x.to_vec(), t_s));
        Ok(self.action)
    }
    fn offer(&mut self, _x: &[f64], _t_s: f64) -> Result<Offer, AgentError> {
        Ok(Offer::Continue)
    }
    fn bump(&mut self, t_s: f64) -> Result<(), AgentError> {
        self.calls.lock().unwrap().push(Call::Bump(t_s));
        Ok(())
    }
    fn reward(&mut self, r: f64, t_s: f64) -> Result<(), AgentError> {
        self.calls.lock().unwrap().push(Call::Reward(r, t_s));
        Ok(())
    }
    fn timeout(&mut self, t_s: f64) -> Result<(), AgentError> {
        self.calls.lock().unwrap().push(Call::Timeout(t_s));
        Ok(())
    }
    fn sigma(&self) -> f64 {
        0.05
    }
    fn stats(&self) -> AgentStats {
        AgentStats::default()
    }
    fn save_state(&self) -> Result<Vec<u8>, AgentError> {
        Ok(b"scripted".to_vec())
    }
    fn restore_state(&mut self, bytes: &[u8]) -> Result<(), AgentError> {
        self.calls.lock().unwrap().push(Call::Restore(bytes.to_vec()));
        Ok(())
    }
}

const PERIOD: u64 = 50_000_000;

struct Bench {
    learner: TrialProtocol,
    calls: Arc<Mutex<Vec<Call>>>,
    k: u64,
    events: Vec<TrialEvent>,
    /// The scripted agent's action.
    action: usize,
}

impl Bench {
    fn new(task: Task, plan: Vec<TrialPlan>) -> Self {
        Self::with(ProtocolConfig { task, ..ProtocolConfig::default() }, 1, plan)
    }
    fn with(cfg: ProtocolConfig, action: usize, plan: Vec<TrialPlan>) -> Self {
        let calls = Arc::new(Mutex::new(Vec::new()));
        let agent = Scripted { calls: calls.clone(), action };
        let learner = TrialProtocol::new(cfg, Box::new(agent), plan, stream(1, "w")).unwrap();
        Self { learner, calls, k: 0, events: Vec::new(), action }
    }
    fn now(&self) -> u64 {
        self.k * PERIOD
    }
    fn sample(&mut self, ldr: [f32; 3], bumper: [u8; 2]) -> (MotorCommand, Vec<TrialEvent>) {
        let mut ev = Vec::new();
        let cmd = self.try_sample(ldr, bumper, &mut ev).unwrap();
        (cmd, ev)
    }
    /// The next sample, its events appended to `ev`, the learner's error passed on.
    fn try_sample(
        &mut self,
        ldr: [f32; 3],
        bumper: [u8; 2],
        ev: &mut Vec<TrialEvent>,
    ) -> Result<MotorCommand, LearnerError> {
        self.k += 1;
        let s =
            SensorSample { header: Header::new(self.k, self.now()), ldr_ohm: ldr, ir: [0; 3], bumper, _pad: [0; 3] };
        let cmd = self.learner.on_sample(&s, ev)?;
        self.events.extend_from_slice(ev);
        Ok(cmd)
    }
    /// Queues a tile report stamped at the last sample's time (handled with the next sample).
    fn tile(&mut self, tile: Tile) {
        self.tile_at(tile, self.now());
    }
    /// Queues a tile report stamped `stamp_ns`.
    fn tile_at(&mut self, tile: Tile, stamp_ns: u64) {
        let r = TileReport {
            header: Header::new(self.k, stamp_ns),
            tile: tile as u8,
            stale: 0,
            _pad: [0; 2],
            current_a: [0.05; 3],
        };
        self.learner.on_tile_report(&r);
    }
    fn calibrate(&mut self) {
        for _ in 0..100 {
            let (c, _) = self.sample([500.0, 400.0, 500.0], [0, 0]);
            assert_eq!(c.action(), Action::Stop);
        }
        let mut turned = 0;
        for _ in 0..400 {
            let (c, ev) = self.sample([12_000.0; 3], [0, 0]);
            if c.action() == Action::Left {
                // The calibration turn spins on the spot whatever the learner's turns are.
                assert_eq!((c.left_mps, c.right_mps), (-0.195, 0.195));
                turned += 1;
            }
            if ev.iter().any(|e| e.kind() == TrialEventKind::Calibrated) {
                break;
            }
        }
        // π rad at 1.5 rad/s = 2.094 s: the samples 0.05 s … 2.05 s after the last bright
        // one (41 of them) command the turn.
        assert_eq!(turned, 41);
        let c = self.learner.calibration().expect("calibrated");
        assert_eq!(c.bright_ohm, [500.0, 400.0, 500.0]);
        assert_eq!(c.dark_ohm, [12_000.0; 3]);
        assert!((c.scale(1, 400.0) - 0.8).abs() < 1e-12 && (c.scale(1, 12_000.0) - 0.2).abs() < 1e-12);
    }
    /// Home report, then two samples facing the lamp: the trial starts on the second.
    fn go_home_and_start(&mut self) -> u64 {
        self.tile(Tile::Home);
        let lamp = [3000.0, 1000.0, 3000.0];
        let (c, ev) = self.sample(lamp, [0, 0]);
        assert!(ev.iter().all(|e| e.kind() != TrialEventKind::Started));
        assert_eq!(c.action(), Action::Stop, "holds still while confirming the heading");
        let (c, ev) = self.sample(lamp, [0, 0]);
        assert_eq!(ev.len(), 1);
        assert_eq!(ev[0].kind(), TrialEventKind::Started);
        assert_eq!(Some(c.action()), Action::from_learner_index(self.action));
        self.now()
    }
    fn drive(&mut self, secs: u64) {
        for _ in 0..secs * 20 {
            let (c, ev) = self.sample([3000.0, 1000.0, 3000.0], [0, 0]);
            assert!(ev.is_empty());
            assert_eq!(c.action(), Action::Forward);
        }
    }
}

#[test]
fn reward_is_discounted_by_elapsed_time_and_timeout_gives_none() {
    let plan = vec![
        TrialPlan { explore: true, energy: 0.3 },
        TrialPlan { explore: false, energy: 0.7 },
        TrialPlan { explore: true, energy: 0.9 },
    ];
    let mut b = Bench::new(Task::Two, plan);
    b.calibrate();

    // Trial 0: energy 0.3, black reported 5 s after the start → correct goal.
    let start = b.go_home_and_start();
    b.drive(5);
    assert_eq!(b.now() - start, 5_000_000_000);
    b.tile(Tile::Black);
    let (_, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    let end = ev.iter().find(|e| e.kind() == TrialEventKind::Ended).expect("ended");
    assert_eq!(end.goal, Tile::Black as u8);
    assert_eq!(end.success, 1);
    assert!((end.time_to_goal_s - 5.0).abs() < 1e-6);
    // 10000 · e^{-0.05 · 5} = 7788.007830714049
    assert!((f64::from(end.reward) - 7_788.007_830_714_049).abs() < 0.01, "{}", end.reward);
    {
        let calls = b.calls.lock().unwrap();
        assert_eq!(calls[0], Call::Begin(true));
        match &calls[1] {
            Call::Start(x, t) => {
                assert_eq!(x.len(), 4);
                // Energy 0.3 enters as 0.2 + 0.6 · 0.3.
                assert!((x[3] - 0.38).abs() < 1e-12 && *t == 0.0);
            }
            c => panic!("{c:?}"),
        }
        assert_eq!(calls.last(), Some(&Call::Reward(10_000.0, 5.0)));
    }
    // Wander home: free wheel commands until the home report.
    let (c, _) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    assert_eq!(c.action(), Action::Wheels);
    assert_eq!((c.left_mps, c.right_mps), (0.30, 0.30));

    // Trial 1: energy 0.7 (white is correct), black reported 2 s in → wrong goal, 10 e^{-0.1}.
    let start = b.go_home_and_start();
    let home = b.events.iter().find(|e| e.kind() == TrialEventKind::Home).expect("home event");
    assert_eq!(home.trial, 0);
    assert!((home.return_home_s - 0.1).abs() < 1e-6, "{}", home.return_home_s);
    b.drive(2);
    assert_eq!(b.now() - start, 2_000_000_000);
    b.tile(Tile::Black);
    let (_, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    let end = ev.iter().find(|e| e.kind() == TrialEventKind::Ended).expect("ended");
    assert_eq!((end.goal, end.success, end.explore), (Tile::Black as u8, 0, 0));
    assert!((f64::from(end.reward) - 10.0 * (-0.1f64).exp()).abs() < 1e-4);

    // Trial 2: nothing reported → timeout at 30 s, no reward.
    let start = b.go_home_and_start();
    let mut ended = None;
    for _ in 0..700 {
        let (_, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
        if let Some(e) = ev.iter().find(|e| e.kind() == TrialEventKind::Ended) {
            ended = Some((*e, b.now()));
            break;
        }
    }
    let (end, at) = ended.expect("timed out");
    assert_eq!(at - start, 30_000_000_000);
    assert_eq!((end.goal, end.success, end.reward), (Tile::None as u8, 0, 0.0));
    assert_eq!(b.calls.lock().unwrap().last(), Some(&Call::Timeout(30.0)));
    // A goal report after the timeout is ignored (the learner is wandering home).
    b.tile(Tile::White);
    let (_, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    assert!(ev.is_empty());
    b.tile(Tile::Home);
    let (c, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    let kinds: Vec<_> = ev.iter().map(|e| e.kind()).collect();
    assert_eq!(kinds, [TrialEventKind::Home, TrialEventKind::RunFinished]);
    assert!(b.learner.finished());
    assert_eq!(c.action(), Action::Stop);
}

#[test]
fn one_objective_ignores_white_and_bumpers_end_actions() {
    let mut b = Bench::new(Task::One, vec![TrialPlan { explore: true, energy: 0.5 }]);
    b.calibrate();
    b.go_home_and_start();
    b.drive(1);
    b.tile(Tile::White);
    let (_, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    assert!(ev.is_empty(), "white is no goal in the one-objective task");
    // A fresh contact ends the action; with the scripted forward action, holding the
    // bumper keeps ending it (pushing into the wall).
    let before = b.calls.lock().unwrap().len();
    b.sample([3000.0, 1000.0, 3000.0], [1, 0]);
    b.sample([3000.0, 1000.0, 3000.0], [1, 1]);
    let calls = b.calls.lock().unwrap()[before..].to_vec();
    assert!(matches!(calls[0], Call::Bump(_)) && matches!(calls[1], Call::Start(..)));
    assert!(matches!(calls[2], Call::Bump(_)) && matches!(calls[3], Call::Start(ref x, _) if x.len() == 3));
    b.tile(Tile::Black);
    let (_, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    let end = ev.iter().find(|e| e.kind() == TrialEventKind::Ended).expect("ended");
    // 1000 e^{-0.05 · 1.15}; the scripted agent's sigma is 0.05.
    assert_eq!(end.actions, 3);
    assert!((f64::from(end.reward) - 1000.0 * (-0.05f64 * 1.15).exp()).abs() < 1e-3, "{}", end.reward);
}

#[test]
fn an_empty_plan_finishes_after_calibration_and_home() {
    let mut b = Bench::new(Task::Two, Vec::new());
    b.calibrate();
    b.tile(Tile::Home);
    let (c, ev) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
    assert_eq!(ev.iter().map(|e| e.kind()).collect::<Vec<_>>(), [TrialEventKind::RunFinished]);
    assert_eq!(c.action(), Action::Stop);
    assert!(b.learner.finished());
}

/// The learner's left and right actions are arcs by default (outer wheel 0.30, inner 0.10
/// m/s, the inner wheel on the side turned to) and the old turns on the spot with
/// `turn = spin`; forward, the calibration turn and the wander are the same either way.
#[test]
fn learner_turns_are_arcs_by_default_and_spins_as_an_option() {
    let plan = vec![TrialPlan { explore: true, energy: 0.5 }];
    let wheels = |turn: Turn, action: usize| {
        let cfg = ProtocolConfig { task: Task::One, turn, ..ProtocolConfig::default() };
        let mut b = Bench::with(cfg, action, plan.clone());
        b.calibrate();
        b.go_home_and_start();
        let (c, _) = b.sample([3000.0, 1000.0, 3000.0], [0, 0]);
        assert_eq!(Some(c.action()), Action::from_learner_index(action));
        (c.left_mps, c.right_mps)
    };
    assert_eq!(wheels(Turn::Arc, 0), (0.10, 0.30), "left arc: left wheel inner");
    assert_eq!(wheels(Turn::Arc, 2), (0.30, 0.10), "right arc: right wheel inner");
    assert_eq!(wheels(Turn::Spin, 0), (-0.195, 0.195), "left spin: the old wheel speeds");
    assert_eq!(wheels(Turn::Spin, 2), (0.195, -0.195), "right spin: the old wheel speeds");
    assert_eq!(wheels(Turn::Arc, 1), (0.30, 0.30));
    assert_eq!(wheels(Turn::Spin, 1), (0.30, 0.30));
    // The physics defaults reach the protocol through learner_protocol.
    let sim = arena::SimConfig::default();
    let p = arena::rig::learner_protocol(&sim, ProtocolConfig::default());
    assert_eq!((p.turn, p.turn_outer_mps, p.turn_inner_mps, p.turn_wheel_mps), (Turn::Arc, 0.30, 0.10, 0.195));
    let mut spin = arena::SimConfig::default();
    spin.physics.turn = Turn::Spin;
    spin.physics.turn_inner_mps = 0.05;
    let p = arena::rig::learner_protocol(&spin, ProtocolConfig::default());
    assert_eq!((p.turn, p.turn_inner_mps), (Turn::Spin, 0.05));
}

const LAMP: [f32; 3] = [3000.0, 1000.0, 3000.0];

/// The one `Ended` event among `ev`.
fn ended(ev: &[TrialEvent]) -> TrialEvent {
    let ends: Vec<_> = ev.iter().filter(|e| e.kind() == TrialEventKind::Ended).collect();
    assert_eq!(ends.len(), 1, "{ev:?}");
    *ends[0]
}

#[test]
fn a_tile_report_stamped_after_the_sample_is_held_back() {
    let plan = vec![TrialPlan { explore: true, energy: 0.3 }, TrialPlan { explore: true, energy: 0.3 }];
    let mut b = Bench::new(Task::Two, plan);
    b.calibrate();
    // Trial 0: black reported at start + 2.11 s, queued before the samples at 2.05 and 2.10 s.
    let start = b.go_home_and_start();
    b.drive(2);
    b.tile_at(Tile::Black, start + 2_110_000_000);
    for _ in 0..2 {
        let (c, ev) = b.sample(LAMP, [0, 0]);
        assert!(ev.is_empty(), "a report from the future was handled at {}", b.now() - start);
        assert_eq!(c.action(), Action::Forward);
    }
    let (_, ev) = b.sample(LAMP, [0, 0]);
    assert_eq!(b.now() - start, 2_150_000_000);
    // Counted at its own stamp, not at the sample that handled it.
    let end = ended(&ev);
    assert!((end.time_to_goal_s - 2.11).abs() < 1e-6, "{}", end.time_to_goal_s);
    assert!((f64::from(end.reward) - 10_000.0 * (-0.05f64 * 2.11).exp()).abs() < 0.01, "{}", end.reward);
    match b.calls.lock().unwrap().last() {
        Some(Call::Reward(r, t)) => assert!(*r == 10_000.0 && (t - 2.11).abs() < 1e-12, "{t}"),
        c => panic!("{c:?}"),
    }
    // Trial 1: a report stamped exactly at a sample is handled with that sample.
    b.sample(LAMP, [0, 0]);
    let start = b.go_home_and_start();
    b.tile_at(Tile::Black, start + 2 * PERIOD);
    let (_, ev) = b.sample(LAMP, [0, 0]);
    assert!(ev.is_empty());
    let (_, ev) = b.sample(LAMP, [0, 0]);
    assert!((ended(&ev).time_to_goal_s - 0.1).abs() < 1e-6);
}

#[test]
fn a_late_report_counts_from_the_newest_sample() {
    // A report stamped 3 s into the trial reaches the learner only after the sample at 5 s
    // (another network path): the trial ends at 5 s, the newest time the learner has seen,
    // not at 3 s (time would run backwards for the agent) nor at the 5.05 s sample.
    let mut b = Bench::new(Task::Two, vec![TrialPlan { explore: false, energy: 0.8 }]);
    b.calibrate();
    let start = b.go_home_and_start();
    b.drive(5);
    assert_eq!(b.now() - start, 5_000_000_000);
    b.tile_at(Tile::White, start + 3_000_000_000);
    let (_, ev) = b.sample(LAMP, [0, 0]);
    let end = ended(&ev);
    assert_eq!((end.goal, end.success), (Tile::White as u8, 1));
    assert!((end.time_to_goal_s - 5.0).abs() < 1e-6, "{}", end.time_to_goal_s);
    assert_eq!(end.header.stamp_ns, start + 5_000_000_000);
    assert!((f64::from(end.reward) - 10_000.0 * (-0.25f64).exp()).abs() < 0.01, "{}", end.reward);
    assert_eq!(b.calls.lock().unwrap().last(), Some(&Call::Reward(10_000.0, 5.0)));
}

#[test]
fn a_failed_calibration_is_an_error_through_the_learner() {
    // Facing away reads brighter (lower) than next to the lamp on the centre sensor: no
    // contrast. The learner reports it on the last dark reading instead of scaling with it.
    let run = |bright: [f32; 3], dark: [f32; 3]| {
        let mut b = Bench::new(Task::Two, vec![TrialPlan { explore: true, energy: 0.3 }]);
        for _ in 0..100 {
            b.sample(bright, [0, 0]);
        }
        let mut ev = Vec::new();
        for k in 0..400 {
            if let Err(e) = b.try_sample(dark, [0, 0], &mut ev) {
                assert!(ev.is_empty(), "{ev:?}");
                assert!(b.learner.calibration().is_none());
                // 42 turn samples, 10 settling, 100 dark readings.
                assert_eq!(k, 151);
                return e;
            }
        }
        panic!("calibrated on {bright:?} / {dark:?}");
    };
    let e = run([500.0; 3], [12_000.0, 400.0, 12_000.0]);
    assert_eq!(
        e,
        LearnerError::Calibration(CalibrationError::NoContrast { sensor: 1, bright_ohm: 500.0, dark_ohm: 400.0 })
    );
    assert!(e.to_string().starts_with("calibration: sensor 1:"), "{e}");
    let e = run([500.0; 3], [12_000.0, 12_000.0, 0.0]);
    assert_eq!(e, LearnerError::Calibration(CalibrationError::BadReading(2, 0.0)));
}

#[test]
fn a_resumed_learner_wanders_home_before_its_next_trial() {
    let plan = vec![
        TrialPlan { explore: true, energy: 0.3 },
        TrialPlan { explore: true, energy: 0.7 },
        TrialPlan { explore: false, energy: 0.2 },
    ];
    // The first learner is checkpointed in the middle of trial 1.
    let mut first = Bench::new(Task::Two, plan.clone());
    first.calibrate();
    first.go_home_and_start();
    first.tile(Tile::Black);
    first.sample(LAMP, [0, 0]);
    first.go_home_and_start();
    first.drive(1);
    assert!(first.learner.in_trial() && first.learner.trial_index() == 1);
    let saved = first.learner.save_agent().unwrap();
    let calibration = first.learner.calibration().copied();

    let mut b = Bench::new(Task::Two, plan.clone());
    b.k = first.k;
    b.learner.restore(2, calibration, &saved).unwrap();
    assert_eq!(b.calls.lock().unwrap()[..], [Call::Restore(b"scripted".to_vec())]);
    assert_eq!((b.learner.trial_index(), b.learner.in_trial()), (2, false));
    assert_eq!(b.learner.calibration(), calibration.as_ref());
    // No calibration again, no trial: the wander, whatever the light; a goal tile on the way
    // is no goal.
    for k in 0..40 {
        if k == 20 {
            b.tile(Tile::Black);
        }
        let (c, ev) = b.sample(LAMP, [0, 0]);
        assert_eq!(c.action(), Action::Wheels, "sample {k}");
        assert!(ev.is_empty(), "{ev:?}");
    }
    assert_eq!(b.calls.lock().unwrap().len(), 1, "the agent was driven before the robot was home");
    // Home: orient and start trial 2 (the trial in flight, 1, is not run again), without a
    // Home event for it.
    b.go_home_and_start();
    let kinds: Vec<_> = b.events.iter().map(|e| (e.kind(), e.trial)).collect();
    assert_eq!(kinds, [(TrialEventKind::Started, 2)]);
    assert_eq!(b.calls.lock().unwrap()[1], Call::Begin(false));
    match &b.calls.lock().unwrap()[2] {
        // Energy 0.2 of trial 2 enters as 0.2 + 0.6 · 0.2.
        Call::Start(x, t) => assert!((x[3] - 0.32).abs() < 1e-12 && *t == 0.0, "{x:?}"),
        c => panic!("{c:?}"),
    }

    // Resumed without a calibration (the learner in flight restored in place): calibrate
    // first, then wander home.
    first.learner.restore(1, None, &saved).unwrap();
    assert!(!first.learner.in_trial() && first.learner.calibration().is_none());
    first.calibrate();
    let (c, _) = first.sample(LAMP, [0, 0]);
    assert_eq!(c.action(), Action::Wheels);
    first.go_home_and_start();
    assert_eq!(first.events.last().map(|e| (e.kind(), e.trial)), Some((TrialEventKind::Started, 1)));
}

#[test]
fn an_abandoned_trial_rolls_the_agent_back_and_runs_again_once_home() {
    let plan = vec![TrialPlan { explore: true, energy: 0.3 }, TrialPlan { explore: false, energy: 0.7 }];
    let mut b = Bench::new(Task::Two, plan);
    b.calibrate();
    let mut ev = Vec::new();
    // Not in a trial (home, before orienting): nothing to abandon.
    assert!(!b.learner.abandon_trial(b.now(), Some(b"at start"), &mut ev).unwrap());
    assert!(ev.is_empty());
    b.go_home_and_start();
    b.drive(1);
    let before = b.calls.lock().unwrap().len();
    assert!(b.learner.abandon_trial(b.now(), Some(b"at start"), &mut ev).unwrap());
    assert_eq!(ev.iter().map(|e| (e.kind(), e.trial)).collect::<Vec<_>>(), [(TrialEventKind::Abandoned, 0)]);
    assert_eq!(ev[0].header.stamp_ns, b.now());
    assert_eq!(b.calls.lock().unwrap()[before..], [Call::Restore(b"at start".to_vec())], "the agent rolled back");
    assert!(!b.learner.in_trial() && b.learner.trial_index() == 0);
    // The wander home (no teleport), a goal on the way is no goal, nothing asked of the agent.
    for k in 0..20 {
        if k == 10 {
            b.tile(Tile::Black);
        }
        let (c, ev) = b.sample(LAMP, [0, 0]);
        assert_eq!(c.action(), Action::Wheels, "sample {k}");
        assert!(ev.is_empty(), "{ev:?}");
    }
    assert_eq!(b.calls.lock().unwrap().len(), before + 1);
    // Home: the same trial starts again (no Home event for the abandoned one), then ends once.
    b.events.clear();
    b.go_home_and_start();
    b.tile(Tile::Black);
    b.sample(LAMP, [0, 0]);
    let kinds: Vec<_> = b.events.iter().map(|e| (e.kind(), e.trial)).collect();
    assert_eq!(kinds, [(TrialEventKind::Started, 0), (TrialEventKind::Ended, 0)]);
}

/// Which sensors end an action (`bumper_source`) and when (`bumper_reading`), counted by
/// cause in [`arena::ActionEnds`]: one scripted trial, the same six samples under each
/// reading, with the agent's action forward or a left turn.
#[test]
fn bumper_source_and_reading_decide_which_contacts_end_an_action() {
    use arena::{ActionEnds, BumperReading as R, BumperSource as S};
    // (physical bumpers, IR beams) of the six samples after the start.
    let script: [([u8; 2], [u8; 3]); 6] = [
        ([0, 0], [0, 0, 0]),
        ([1, 0], [0, 0, 0]),
        ([1, 1], [0, 0, 0]),
        ([0, 0], [0, 0, 0]),
        ([0, 0], [0, 1, 0]),
        ([1, 0], [1, 0, 0]),
    ];
    let run = |source: S, reading: R, action: usize| -> (usize, ActionEnds) {
        let cfg = ProtocolConfig {
            task: Task::One,
            bumper_source: source,
            bumper_reading: reading,
            ..ProtocolConfig::default()
        };
        let mut b = Bench::with(cfg, action, vec![TrialPlan { explore: true, energy: 0.5 }]);
        b.calibrate();
        b.go_home_and_start();
        let before = b.calls.lock().unwrap().len();
        for (bumper, ir) in script {
            b.k += 1;
            let s = SensorSample { header: Header::new(b.k, b.now()), ldr_ohm: LAMP, ir, bumper, _pad: [0; 3] };
            b.learner.on_sample(&s, &mut Vec::new()).unwrap();
        }
        let bumps = b.calls.lock().unwrap()[before..].iter().filter(|c| matches!(c, Call::Bump(_))).count();
        b.tile(Tile::Black);
        let (_, ev) = b.sample(LAMP, [0, 0]);
        let end = ended(&ev);
        let ends = b.learner.action_ends();
        assert_eq!(ends.len(), 1);
        let e = ends[0];
        assert_eq!((e.actions, e.ended(), e.goal), (end.actions, end.actions, 1), "{e:?}");
        assert_eq!(e.samples_offered as usize, script.len() - bumps, "{e:?}");
        (bumps, e)
    };
    let counts = |e: ActionEnds| (e.bumper_press, e.bumper_contact_forward, e.bumper_contact_turn);
    let forward = 1;
    let left = 0;
    // The default (physical, level: line 1209's "if the bumpers are on").
    assert_eq!(ProtocolConfig::default().bumper_source, S::Physical);
    assert_eq!(ProtocolConfig::default().bumper_reading, R::Level);
    // Press or forward (the default before): a press ends any action, a held contact only
    // a forward one.
    assert_eq!(counts(run(S::Physical, R::PressOrForward, forward).1), (2, 1, 0));
    assert_eq!(counts(run(S::Physical, R::PressOrForward, left).1), (2, 0, 0));
    // Press only: the held contact of sample 3 ends nothing.
    assert_eq!(counts(run(S::Physical, R::Press, forward).1), (2, 0, 0));
    // Level: every sample with a bumper on ends the action, a turn too.
    assert_eq!(counts(run(S::Physical, R::Level, left).1), (2, 0, 1));
    assert_eq!(counts(run(S::Physical, R::Level, forward).1), (2, 1, 0));
    // IR only: samples 5 (press) and 6 (held); the physical bumpers end nothing.
    assert_eq!(counts(run(S::Ir, R::PressOrForward, forward).1), (1, 1, 0));
    assert_eq!(counts(run(S::Ir, R::Press, forward).1), (1, 0, 0));
    // Any of the five: presses at 2 and 5, held contacts at 3 and 6.
    assert_eq!(counts(run(S::Any, R::Level, left).1), (2, 0, 2));
    let (bumps, e) = run(S::Any, R::PressOrForward, forward);
    assert_eq!((bumps, counts(e), e.actions), (4, (2, 2, 0), 5));
}

/// The readings are keys of an experiment (`--set bumper_source=ir`,
/// `--set bumper_reading=level`), the same fields as the dotted `protocol.` paths.
#[test]
fn bumper_readings_are_experiment_keys() {
    let mut cfg = arena::preset("xtcs-two").unwrap();
    arena::keys::apply("xtcs-two", &mut cfg, "bumper_source", "IR").unwrap();
    arena::keys::apply("xtcs-two", &mut cfg, "bumper_reading", "level").unwrap();
    assert_eq!(
        (cfg.protocol.bumper_source, cfg.protocol.bumper_reading),
        (arena::BumperSource::Ir, arena::BumperReading::Level)
    );
    arena::keys::apply("xtcs-two", &mut cfg, "protocol.bumper_reading", "press").unwrap();
    assert_eq!(cfg.protocol.bumper_reading, arena::BumperReading::Press);
    let e = arena::keys::apply("xtcs-two", &mut cfg, "bumper_reading", "edge").unwrap_err().to_string();
    assert!(e.contains("level, press_or_forward, press"), "{e}");
    let e = arena::keys::apply("xtcs-two", &mut cfg, "bumper_source", "sonar").unwrap_err().to_string();
    assert!(e.contains("physical, ir, any"), "{e}");
    // X-TCS's drop decision is a parameter of the system.
    arena::keys::apply("xtcs-two", &mut cfg, "drop_decision", "array").unwrap();
    assert_eq!(cfg.xtcs.drop_decision, lcs::DropDecision::Array);
    let mut tcs = arena::preset("tcs-one").unwrap();
    assert!(arena::keys::apply("tcs-one", &mut tcs, "drop_decision", "array").is_err());
}
