//! The view channels: what a graph's topics look like to Foxglove (and to any reader of the
//! MCAP well-known encodings), made from the wire messages as they come.
//!
//! [`View`] takes every received message in arrival order and returns the view messages it
//! makes; [`channels`] lists the view channels once, with their schemas. The recorder writes
//! them beside the postcard channels ([`crate::record`]), `lcsbot export-view` adds them to
//! an older recording ([`crate::export`]), and `lcsbot view` serves them over Foxglove's
//! WebSocket protocol ([`crate::serve`]).
//!
//! Two encodings, both in the MCAP well-known registry (the choice: `docs/architecture.md`):
//!
//! - the `foxglove.*` schemas (`SceneUpdate`, `FrameTransform`, `Log`) as **protobuf**, with
//!   the descriptor sets and encoders of Foxglove's own SDK (the `foxglove` crate), which is
//!   what Foxglove's 3-D and log panels are built for;
//! - our plottable channels (LDRs, contacts, wheels, tiles, rewards, learner statistics) as
//!   **JSON** with a **JSON Schema** per channel (`additionalProperties: false`, every field
//!   required), readable by eye and checked by any JSON Schema validator.
//!
//! Times: a view message's `stamp_ns` is the graph-clock stamp of the message it came from.
//! Where a `foxglove.*` message carries a timestamp, it is the *view time*: the stamp plus a
//! fixed offset taken from the first message seen (its receive time minus its stamp), so a
//! simulated run plays on one timeline at the speed of simulated time, starting when the
//! recording started. [`View::view_time`] gives it; the recorder uses it as the view
//! channels' `log_time`.
//!
//! The scene (`/view/scene`, frame `pen`, x east, y north, z up, metres from the south-west
//! corner) is written whole in every message (pen, tiles, lamp, robot, the trial's path), so
//! a player that seeks and shows the latest message of the topic shows all of it. It goes out
//! every [`SCENE_PERIOD_NS`] of the graph's clock, timed by the arena's poses; without poses
//! (hardware: no arena; [`NO_POSE_AFTER_NS`]) it is timed by the sensor samples and holds no
//! robot. The tiles are
//! lit while the tile monitor reports the robot on them (their supply draws current).
use crate::live::AnyMessage;
use foxglove::messages as fg;
use msgs::{Action, ClockTick, LearnerStats, MotorCommand, MotorState, RobotPose, SensorSample, StopReason};
use msgs::{Tile, TileReport, TrialEvent, TrialEventKind};
use robot::geom::{self, PEN_SIDE_M, ROBOT_RADIUS_M, TILE_M, WALL_HEIGHT_M};
use serde_json::{json, Value};
use std::borrow::Cow;
use std::collections::VecDeque;

/// How often the scene and the robot's transform go out, ns of the graph's clock (10 Hz).
pub const SCENE_PERIOD_NS: u64 = 100_000_000;
/// A point is added to the trial's path when the robot has moved this far from the last, m.
pub const PATH_STEP_M: f64 = 0.05;
/// Samples without any pose for this long (graph clock) mean there is no arena (hardware):
/// the samples then time the scene. Before it, a sample that merely arrived before the
/// arena's first pose makes no scene.
pub const NO_POSE_AFTER_NS: u64 = 1_000_000_000;
/// The frame of the pen (the scene's fixed frame).
pub const PEN_FRAME: &str = "pen";
/// The robot's frame (child of [`PEN_FRAME`] in `/view/tf`).
pub const ROBOT_FRAME: &str = "robot";

/// One view channel: its topic and how its messages are written.
#[derive(Debug, Clone)]
pub struct ViewChannel {
    /// The channel's topic (`/view/scene`, ...).
    pub topic: &'static str,
    /// The schema's name (`foxglove.SceneUpdate`, `lcsbot.view.Ldr`).
    pub schema_name: String,
    /// The schema encoding (`protobuf` or `jsonschema`).
    pub schema_encoding: String,
    /// The schema (a protobuf `FileDescriptorSet`, or a JSON Schema).
    pub schema: Cow<'static, [u8]>,
    /// The message encoding (`protobuf` or `json`).
    pub message_encoding: String,
}

/// The index of each view channel in [`channels`].
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(usize)]
pub enum Ch {
    /// `/view/scene`: `foxglove.SceneUpdate`.
    Scene,
    /// `/view/tf`: `foxglove.FrameTransform`, pen → robot.
    Tf,
    /// `/view/log`: `foxglove.Log`, the trials and lockstep skips.
    Log,
    /// `/view/ldr`: the three LDRs, raw and scaled.
    Ldr,
    /// `/view/contacts`: bumpers and IR beams.
    Contacts,
    /// `/view/wheels/cmd`: the learner's motor commands.
    WheelsCmd,
    /// `/view/wheels/state`: the motor driver's wheel targets (on change).
    WheelsState,
    /// `/view/tile`: the tile monitor's reports.
    Tile,
    /// `/view/reward`: each ended trial's outcome and reward.
    Reward,
    /// `/view/learner`: the learner's population statistics.
    Learner,
}

/// Number of view channels.
pub const CHANNEL_COUNT: usize = 10;

fn protobuf<T: foxglove::Encode>(topic: &'static str) -> ViewChannel {
    let s = T::get_schema().unwrap_or_else(|| foxglove::Schema::new("", "", Vec::new()));
    ViewChannel {
        topic,
        schema_name: s.name,
        schema_encoding: s.encoding,
        schema: s.data,
        message_encoding: T::get_message_encoding(),
    }
}

fn json_channel(topic: &'static str, name: &str, schema: Value) -> ViewChannel {
    ViewChannel {
        topic,
        schema_name: name.to_string(),
        schema_encoding: "jsonschema".into(),
        schema: Cow::Owned(serde_json::to_vec_pretty(&schema).unwrap_or_default()),
        message_encoding: "json".into(),
    }
}

/// A closed JSON Schema object: every property required, nothing else allowed.
fn object(title: Option<&str>, props: &[(&str, Value)]) -> Value {
    let mut p = serde_json::Map::new();
    for (k, v) in props {
        p.insert((*k).to_string(), v.clone());
    }
    let required: Vec<&str> = props.iter().map(|(k, _)| *k).collect();
    let mut o = json!({"type": "object", "properties": p, "required": required, "additionalProperties": false});
    if let Some(t) = title {
        o["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
        o["title"] = json!(t);
    }
    o
}

fn num(what: &str) -> Value {
    json!({"type": "number", "description": what})
}
fn int(what: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "description": what})
}
fn flag(what: &str) -> Value {
    json!({"type": "integer", "minimum": 0, "maximum": 1, "description": what})
}
fn text(what: &str, values: &[&str]) -> Value {
    json!({"type": "string", "enum": values, "description": what})
}
fn lcr(each: Value) -> Value {
    object(None, &[("left", each.clone()), ("centre", each.clone()), ("right", each)])
}
fn tiles3(each: Value) -> Value {
    object(None, &[("home", each.clone()), ("black", each.clone()), ("white", each)])
}

const ACTIONS: [&str; 5] = ["left", "forward", "right", "stop", "wheels"];
const STOPS: [&str; 4] = ["running", "commanded", "watchdog", "shutdown"];
const TILES: [&str; 4] = ["none", "home", "black", "white"];

/// Every view channel, in [`Ch`] order.
pub fn channels() -> Vec<ViewChannel> {
    let mut v = vec![
        protobuf::<fg::SceneUpdate>("/view/scene"),
        protobuf::<fg::FrameTransform>("/view/tf"),
        protobuf::<fg::Log>("/view/log"),
    ];
    v.extend(sensor_channels());
    v.extend(wheel_channels());
    v.extend(outcome_channels());
    debug_assert_eq!(v.len(), CHANNEL_COUNT);
    v
}

/// The stamp field every JSON view channel starts with.
fn stamp() -> (&'static str, Value) {
    ("stamp_s", num("the message's stamp, s of the graph's clock"))
}

/// `/view/ldr` and `/view/contacts`: what the robot senses.
fn sensor_channels() -> Vec<ViewChannel> {
    let stamp = stamp();
    vec![
        json_channel(
            "/view/ldr",
            "lcsbot.view.Ldr",
            object(
                Some("The three light sensors: raw resistance, and scaled by the learner's calibration"),
                &[
                    stamp.clone(),
                    ("raw_ohm", lcr(num("resistance, ohm (brighter: lower)"))),
                    (
                        "scaled",
                        json!({"description": "calibrated input in [0.2, 0.8]; null before calibration",
                               "anyOf": [lcr(json!({"type": "number", "minimum": 0.2, "maximum": 0.8})),
                                         {"type": "null"}]}),
                    ),
                ],
            ),
        ),
        json_channel(
            "/view/contacts",
            "lcsbot.view.Contacts",
            object(
                Some("Bumpers and IR proximity beams (1 = contact / wall in range)"),
                &[
                    stamp.clone(),
                    ("bumper", object(None, &[("left", flag("left half")), ("right", flag("right half"))])),
                    ("ir", lcr(flag("wall within range"))),
                ],
            ),
        ),
    ]
}

/// `/view/wheels/cmd` and `/view/wheels/state`: what the learner commands and the driver holds.
fn wheel_channels() -> Vec<ViewChannel> {
    let stamp = stamp();
    vec![
        json_channel(
            "/view/wheels/cmd",
            "lcsbot.view.WheelsCmd",
            object(
                Some("The learner's motor command"),
                &[
                    stamp.clone(),
                    ("action", text("the action", &ACTIONS)),
                    ("action_code", int("Action code (0 left, 1 forward, 2 right, 3 stop, 4 wheels)")),
                    ("left_mps", num("left wheel, m/s (for action wheels)")),
                    ("right_mps", num("right wheel, m/s (for action wheels)")),
                ],
            ),
        ),
        json_channel(
            "/view/wheels/state",
            "lcsbot.view.WheelsState",
            object(
                Some("The motor driver's wheel targets, written when they change"),
                &[
                    stamp.clone(),
                    ("left_mps", num("left wheel target, m/s")),
                    ("right_mps", num("right wheel target, m/s")),
                    ("stop_reason", text("why the wheels are stopped", &STOPS)),
                    ("stopped", flag("1 when the driver holds the wheels stopped")),
                ],
            ),
        ),
    ]
}

/// `/view/tile`, `/view/reward` and `/view/learner`: the tile monitor, trial outcomes and the
/// population.
fn outcome_channels() -> Vec<ViewChannel> {
    let stamp = stamp();
    vec![
        json_channel(
            "/view/tile",
            "lcsbot.view.Tile",
            object(
                Some("The tile monitor's report"),
                &[
                    stamp.clone(),
                    ("tile", text("the tile the monitor believes the robot is on", &TILES)),
                    ("tile_code", int("Tile code (0 none, 1 home, 2 black, 3 white)")),
                    ("current_a", tiles3(num("supply current, A"))),
                    ("stale", tiles3(flag("1: the supply did not answer its last query"))),
                ],
            ),
        ),
        json_channel(
            "/view/reward",
            "lcsbot.view.Reward",
            object(
                Some("An ended trial: its outcome and reward"),
                &[
                    stamp.clone(),
                    ("trial", int("trial number, from 0")),
                    ("explore", flag("1 explore, 0 exploit")),
                    ("goal", text("the goal tile reached (none: timeout)", &TILES)),
                    ("outcome", text("why the trial ended", &["correct goal", "wrong goal", "timeout"])),
                    ("success", flag("1 when the correct goal was reached")),
                    ("reward", num("the reward given")),
                    ("time_to_goal_s", num("time from the start to the monitor's report, s")),
                    ("energy", num("internal energy level")),
                    ("actions", int("actions (drop-decision cycles) in the trial")),
                ],
            ),
        ),
        json_channel(
            "/view/learner",
            "lcsbot.view.Learner",
            object(
                Some("The learner's population statistics, after each trial"),
                &[
                    stamp.clone(),
                    ("trial", int("the trial they follow")),
                    ("macro_size", int("macroclassifiers")),
                    ("micro_size", int("summed numerosity")),
                    ("covers", int("covering events so far")),
                    ("ga_runs", int("GA invocations so far")),
                    ("mean_error", num("numerosity-weighted mean prediction error")),
                    ("mean_generality", num("numerosity-weighted mean generality, [0, 1]")),
                ],
            ),
        ),
    ]
}

/// One view message: the channel ([`Ch`] as index of [`channels`]), the stamp of the wire
/// message it came from (graph clock, ns), its bytes.
#[derive(Debug, Clone, PartialEq)]
pub struct ViewMessage {
    /// Index into [`channels`].
    pub channel: usize,
    /// The graph-clock stamp, ns.
    pub stamp_ns: u64,
    /// The encoded message.
    pub data: Vec<u8>,
}

/// Options of the view.
#[derive(Debug, Clone)]
pub struct ViewConfig {
    /// Readings per calibration end of the learner (to rebuild its calibration for the
    /// scaled LDRs: the first this many samples are the bright end, the last this many
    /// before the `Calibrated` event the dark end, as `robot::TrialProtocol` takes them).
    pub calib_readings: usize,
}

impl Default for ViewConfig {
    fn default() -> Self {
        ViewConfig { calib_readings: robot::ProtocolConfig::default().calib_readings }
    }
}

/// Makes view messages from wire messages (module docs).
#[derive(Debug)]
pub struct View {
    cfg: ViewConfig,
    offset_ns: Option<i128>,
    pose: Option<RobotPose>,
    next_scene_ns: u64,
    path: Vec<(f64, f64)>,
    lit: Option<Tile>,
    trial: Option<(u32, bool)>,
    last_outcome: Option<String>,
    bright: Vec<[f32; 3]>,
    recent: VecDeque<SensorSample>,
    calib: Option<robot::Calibration>,
    skips: u64,
    last_state: Option<(f32, f32, u8)>,
    first_sample_ns: Option<u64>,
}

impl View {
    /// A view that has seen nothing yet.
    pub fn new(cfg: ViewConfig) -> View {
        View {
            cfg,
            offset_ns: None,
            pose: None,
            next_scene_ns: 0,
            path: Vec::new(),
            lit: None,
            trial: None,
            last_outcome: None,
            bright: Vec::new(),
            recent: VecDeque::new(),
            calib: None,
            skips: 0,
            last_state: None,
            first_sample_ns: None,
        }
    }

    /// The view time of a graph-clock stamp (module docs), ns since the Unix epoch; the stamp
    /// itself before any message was seen.
    pub fn view_time(&self, stamp_ns: u64) -> u64 {
        let t = self.offset_ns.unwrap_or(0) + i128::from(stamp_ns);
        u64::try_from(t.max(0)).unwrap_or(u64::MAX)
    }

    /// Takes one wire message received at `log_time_ns` (ns since the Unix epoch) and appends
    /// the view messages it makes to `out`. Messages of a type the view does not show
    /// (acknowledgements, world state, peers) make none.
    pub fn on_message(&mut self, m: &dyn AnyMessage, log_time_ns: u64, out: &mut Vec<ViewMessage>) {
        let stamp = m.header().stamp_ns;
        if self.offset_ns.is_none() {
            self.offset_ns = Some(i128::from(log_time_ns) - i128::from(stamp));
        }
        let any = m.as_any();
        if let Some(p) = any.downcast_ref::<RobotPose>() {
            self.on_pose(p, out);
        } else if let Some(s) = any.downcast_ref::<SensorSample>() {
            self.on_sample(s, out);
        } else if let Some(t) = any.downcast_ref::<TileReport>() {
            self.on_tile(t, out);
        } else if let Some(e) = any.downcast_ref::<TrialEvent>() {
            self.on_trial(e, out);
        } else if let Some(s) = any.downcast_ref::<LearnerStats>() {
            self.push_json(out, Ch::Learner, stamp, learner_json(s));
        } else if let Some(c) = any.downcast_ref::<MotorCommand>() {
            self.push_json(out, Ch::WheelsCmd, stamp, cmd_json(c));
        } else if let Some(s) = any.downcast_ref::<MotorState>() {
            let key = (s.left_mps, s.right_mps, s.stop_reason);
            if self.last_state != Some(key) {
                self.last_state = Some(key);
                self.push_json(out, Ch::WheelsState, stamp, state_json(s));
            }
        } else if let Some(c) = any.downcast_ref::<ClockTick>() {
            if c.skips > self.skips {
                let msg = format!(
                    "lockstep: {} round(s) stepped without every answer ({} so far): this run is no longer the in-process run",
                    c.skips - self.skips,
                    c.skips
                );
                self.skips = c.skips;
                self.push_log(out, stamp, fg::log::Level::Warning, "lockstep", msg);
            }
        }
    }

    fn push_json(&self, out: &mut Vec<ViewMessage>, ch: Ch, stamp_ns: u64, v: Value) {
        let data = serde_json::to_vec(&v).unwrap_or_default();
        out.push(ViewMessage { channel: ch as usize, stamp_ns, data });
    }

    fn push_proto<T: foxglove::Encode>(out: &mut Vec<ViewMessage>, ch: Ch, stamp_ns: u64, msg: &T) {
        let mut data = Vec::with_capacity(msg.encoded_len().unwrap_or(256));
        // Encoding into a Vec cannot run out of room; a failure would leave the message out.
        if msg.encode(&mut data).is_ok() {
            out.push(ViewMessage { channel: ch as usize, stamp_ns, data });
        }
    }

    fn timestamp(&self, stamp_ns: u64) -> fg::Timestamp {
        let t = self.view_time(stamp_ns);
        fg::Timestamp::new_checked(u32::try_from(t / 1_000_000_000).unwrap_or(u32::MAX), (t % 1_000_000_000) as u32)
            .unwrap_or(fg::Timestamp::MAX)
    }

    fn push_log(&self, out: &mut Vec<ViewMessage>, stamp_ns: u64, level: fg::log::Level, name: &str, message: String) {
        let log = fg::Log {
            timestamp: Some(self.timestamp(stamp_ns)),
            level: level as i32,
            message,
            name: name.to_string(),
            file: String::new(),
            line: 0,
        };
        Self::push_proto(out, Ch::Log, stamp_ns, &log);
    }

    fn on_pose(&mut self, p: &RobotPose, out: &mut Vec<ViewMessage>) {
        let (x, y) = (f64::from(p.x_m), f64::from(p.y_m));
        let in_trial = self.trial.is_some() && self.last_outcome.is_none();
        if in_trial && self.path.last().is_none_or(|&(px, py)| (x - px).hypot(y - py) >= PATH_STEP_M) {
            self.path.push((x, y));
        }
        self.pose = Some(*p);
        self.maybe_scene(p.header.stamp_ns, out);
    }

    fn maybe_scene(&mut self, stamp: u64, out: &mut Vec<ViewMessage>) {
        if stamp < self.next_scene_ns {
            return;
        }
        self.next_scene_ns = (stamp / SCENE_PERIOD_NS + 1) * SCENE_PERIOD_NS;
        let scene = self.scene(stamp);
        Self::push_proto(out, Ch::Scene, stamp, &scene);
        if let Some(p) = self.pose {
            let tf = fg::FrameTransform {
                timestamp: Some(self.timestamp(stamp)),
                parent_frame_id: PEN_FRAME.into(),
                child_frame_id: ROBOT_FRAME.into(),
                translation: Some(fg::Vector3 { x: f64::from(p.x_m), y: f64::from(p.y_m), z: 0.0 }),
                rotation: Some(yaw(f64::from(p.heading_rad))),
            };
            Self::push_proto(out, Ch::Tf, stamp, &tf);
        }
    }

    fn on_sample(&mut self, s: &SensorSample, out: &mut Vec<ViewMessage>) {
        let n = self.cfg.calib_readings.max(1);
        if self.calib.is_none() {
            if self.bright.len() < n {
                self.bright.push(s.ldr_ohm);
            }
            self.recent.push_back(*s);
            while self.recent.len() > 2 * n {
                self.recent.pop_front();
            }
        }
        let r = s.ldr_ohm;
        let scaled = match &self.calib {
            Some(c) => {
                let v = c.scale_all(&r);
                json!({"left": v[0], "centre": v[1], "right": v[2]})
            }
            None => Value::Null,
        };
        let stamp = s.header.stamp_ns;
        let raw = json!({"left": r[0], "centre": r[1], "right": r[2]});
        self.push_json(out, Ch::Ldr, stamp, json!({"stamp_s": s.header.stamp_s(), "raw_ohm": raw, "scaled": scaled}));
        let contacts = json!({
            "stamp_s": s.header.stamp_s(),
            "bumper": {"left": s.bumper[0], "right": s.bumper[1]},
            "ir": {"left": s.ir[0], "centre": s.ir[1], "right": s.ir[2]},
        });
        self.push_json(out, Ch::Contacts, stamp, contacts);
        let first = *self.first_sample_ns.get_or_insert(stamp);
        if self.pose.is_none() && stamp >= first + NO_POSE_AFTER_NS {
            // Hardware: no arena, so the samples time the scene (the pen without a robot).
            self.maybe_scene(stamp, out);
        }
    }

    fn on_tile(&mut self, t: &TileReport, out: &mut Vec<ViewMessage>) {
        let tile = t.tile();
        self.lit = Some(tile);
        let c = t.current_a;
        let st = |i| u8::from(t.is_stale(i));
        let v = json!({
            "stamp_s": t.header.stamp_s(),
            "tile": tile.name(),
            "tile_code": t.tile,
            "current_a": {"home": c[0], "black": c[1], "white": c[2]},
            "stale": {"home": st(0), "black": st(1), "white": st(2)},
        });
        self.push_json(out, Ch::Tile, t.header.stamp_ns, v);
    }

    fn on_trial(&mut self, e: &TrialEvent, out: &mut Vec<ViewMessage>) {
        use fg::log::Level;
        let stamp = e.header.stamp_ns;
        let mode = if e.explore == 1 { "explore" } else { "exploit" };
        match e.kind() {
            TrialEventKind::Calibrated => {
                self.calibrate(stamp);
                let how =
                    if self.calib.is_some() { "" } else { " (the view could not rebuild it: LDRs stay unscaled)" };
                self.push_log(out, stamp, Level::Info, "learner", format!("calibrated{how}"));
            }
            TrialEventKind::Started => {
                self.trial = Some((e.trial, e.explore == 1));
                self.path.clear();
                self.last_outcome = None;
                if let Some(p) = self.pose {
                    self.path.push((f64::from(p.x_m), f64::from(p.y_m)));
                }
                self.push_log(out, stamp, Level::Info, "trial", format!("trial {} started ({mode})", e.trial));
            }
            TrialEventKind::Ended => {
                let goal = Tile::from_code(e.goal).unwrap_or(Tile::None);
                let outcome = outcome(e);
                let msg = format!(
                    "trial {} ended ({mode}): {outcome}, goal {}, reward {}, {:.2} s, {} action(s), energy {:.2}",
                    e.trial,
                    goal.name(),
                    e.reward,
                    e.time_to_goal_s,
                    e.actions,
                    e.energy
                );
                self.last_outcome = Some(outcome.to_string());
                self.push_log(out, stamp, Level::Info, "trial", msg);
                let v = json!({
                    "stamp_s": e.header.stamp_s(),
                    "trial": e.trial,
                    "explore": e.explore,
                    "goal": goal.name(),
                    "outcome": outcome,
                    "success": e.success,
                    "reward": e.reward,
                    "time_to_goal_s": e.time_to_goal_s,
                    "energy": e.energy,
                    "actions": e.actions,
                });
                self.push_json(out, Ch::Reward, stamp, v);
            }
            TrialEventKind::Home => {
                let msg = format!("back home after {:.2} s", e.return_home_s);
                self.push_log(out, stamp, Level::Info, "trial", msg);
            }
            TrialEventKind::Abandoned => {
                self.trial = None;
                let msg = format!("trial {} abandoned (the learner lost its input); it runs again", e.trial);
                self.push_log(out, stamp, Level::Warning, "trial", msg);
            }
            TrialEventKind::RunFinished => {
                self.push_log(out, stamp, Level::Info, "run", "the run has finished".into());
            }
        }
    }

    /// Rebuilds the learner's calibration: the first `calib_readings` samples (bright end),
    /// the last `calib_readings` stamped at or before the `Calibrated` event (dark end).
    fn calibrate(&mut self, stamp: u64) {
        let n = self.cfg.calib_readings.max(1);
        let dark: Vec<[f32; 3]> = {
            let upto: Vec<&SensorSample> = self.recent.iter().filter(|s| s.header.stamp_ns <= stamp).collect();
            upto[upto.len().saturating_sub(n)..].iter().map(|s| s.ldr_ohm).collect()
        };
        if self.bright.len() == n && dark.len() == n {
            self.calib = robot::Calibration::from_readings(&self.bright, &dark).ok();
        }
        self.bright = Vec::new();
        self.recent = VecDeque::new();
    }

    /// The whole scene at `stamp` (module docs).
    fn scene(&self, stamp: u64) -> fg::SceneUpdate {
        let ts = Some(self.timestamp(stamp));
        let mut entities = Vec::with_capacity(8);
        entities.push(pen_entity(ts));
        entities.extend(self.tile_entities(ts));
        entities.push(lamp_entity(ts));
        entities.extend(self.robot_entity(ts));
        entities.push(self.path_entity(ts));
        entities.push(self.label_entity(ts));
        fg::SceneUpdate { deletions: Vec::new(), entities }
    }

    /// The three monitored tiles, coloured by role, lit while the monitor reports the robot
    /// on them.
    fn tile_entities(&self, ts: Option<fg::Timestamp>) -> Vec<fg::SceneEntity> {
        let mut out = Vec::with_capacity(3);
        for tile in [Tile::Home, Tile::White, Tile::Black] {
            let Some((c, r)) = geom::monitored_cell(tile) else { continue };
            let rect = geom::tile_rect(c, r);
            let (cx, cy) = rect.centre();
            let lit = self.lit == Some(tile);
            let (role, base) = match tile {
                Tile::Home => ("home", (0.5, 0.5, 0.5)),
                Tile::White => ("energy (white goal)", (0.95, 0.95, 0.95)),
                _ => ("goal (black)", (0.08, 0.08, 0.08)),
            };
            let mut e =
                entity(ts, &format!("tile/{}", tile.name()), vec![("role", role.into()), ("lit", lit.to_string())]);
            e.cubes.push(cube((cx, cy, 0.004), (TILE_M, TILE_M, 0.008), rgba(base.0, base.1, base.2, 1.0)));
            if lit {
                let (x0, y0, x1, y1) = (rect.x0, rect.y0, rect.x1, rect.y1);
                let ring = vec![pt(x0, y0, 0.01), pt(x1, y0, 0.01), pt(x1, y1, 0.01), pt(x0, y1, 0.01)];
                e.lines.push(line(fg::line_primitive::Type::LineLoop, ring, 0.03, rgba(1.0, 0.85, 0.1, 1.0)));
            }
            out.push(e);
        }
        out
    }

    /// The robot, a disc with its heading, once a pose is known.
    fn robot_entity(&self, ts: Option<fg::Timestamp>) -> Option<fg::SceneEntity> {
        let p = self.pose?;
        let (x, y, h) = (f64::from(p.x_m), f64::from(p.y_m), f64::from(p.heading_rad));
        let meta =
            vec![("x_m", p.x_m.to_string()), ("y_m", p.y_m.to_string()), ("heading_rad", p.heading_rad.to_string())];
        let mut robot = entity(ts, "robot", meta);
        robot.cylinders.push(fg::CylinderPrimitive {
            pose: Some(pose(x, y, 0.05, h)),
            size: Some(fg::Vector3 { x: 2.0 * ROBOT_RADIUS_M, y: 2.0 * ROBOT_RADIUS_M, z: 0.1 }),
            bottom_scale: 1.0,
            top_scale: 1.0,
            color: Some(rgba(0.1, 0.4, 0.9, 1.0)),
        });
        robot.arrows.push(fg::ArrowPrimitive {
            pose: Some(pose(x, y, 0.11, h)),
            shaft_length: 0.15,
            shaft_diameter: 0.03,
            head_length: 0.07,
            head_diameter: 0.07,
            color: Some(rgba(1.0, 0.3, 0.1, 1.0)),
        });
        Some(robot)
    }

    /// The current trial's path (kept until the next trial starts).
    fn path_entity(&self, ts: Option<fg::Timestamp>) -> fg::SceneEntity {
        let mut path = entity(ts, "path", vec![]);
        if self.path.len() >= 2 {
            let pts = self.path.iter().map(|&(x, y)| pt(x, y, 0.02)).collect();
            path.lines.push(line(fg::line_primitive::Type::LineStrip, pts, 0.015, rgba(0.9, 0.1, 0.6, 1.0)));
        }
        path
    }

    /// What is going on, above the north wall.
    fn label_entity(&self, ts: Option<fg::Timestamp>) -> fg::SceneEntity {
        let label = match (self.trial, &self.last_outcome) {
            (Some((n, ex)), None) => format!("trial {n} ({})", if ex { "explore" } else { "exploit" }),
            (Some((n, _)), Some(o)) => format!("trial {n}: {o}; going home"),
            (None, _) if self.calib.is_none() && self.pose.is_some() => "calibrating".into(),
            (None, _) => String::new(),
        };
        let mut text_e = entity(ts, "label", vec![]);
        text_e.texts.push(fg::TextPrimitive {
            pose: Some(pose(PEN_SIDE_M / 2.0, PEN_SIDE_M + 0.25, 0.3, 0.0)),
            billboard: true,
            font_size: 14.0,
            scale_invariant: true,
            color: Some(rgba(1.0, 1.0, 1.0, 1.0)),
            text: label,
        });
        text_e
    }
}

/// An empty entity of the pen's frame at `ts`, with `meta` as its metadata.
fn entity(ts: Option<fg::Timestamp>, id: &str, meta: Vec<(&str, String)>) -> fg::SceneEntity {
    fg::SceneEntity {
        timestamp: ts,
        frame_id: PEN_FRAME.into(),
        id: id.into(),
        metadata: meta.into_iter().map(|(k, v)| fg::KeyValuePair { key: k.into(), value: v }).collect(),
        ..Default::default()
    }
}

/// The pen: floor, walls, tile grid.
fn pen_entity(ts: Option<fg::Timestamp>) -> fg::SceneEntity {
    let l = PEN_SIDE_M;
    let mut pen = entity(ts, "pen", vec![("side_m", l.to_string())]);
    pen.cubes.push(cube((l / 2.0, l / 2.0, -0.005), (l, l, 0.01), rgba(0.55, 0.5, 0.45, 1.0)));
    let t = 0.02;
    for (c, s) in [
        ((l / 2.0, -t / 2.0), (l + 2.0 * t, t)),
        ((l / 2.0, l + t / 2.0), (l + 2.0 * t, t)),
        ((-t / 2.0, l / 2.0), (t, l)),
        ((l + t / 2.0, l / 2.0), (t, l)),
    ] {
        let h = WALL_HEIGHT_M;
        pen.cubes.push(cube((c.0, c.1, h / 2.0), (s.0, s.1, h), rgba(0.75, 0.7, 0.6, 1.0)));
    }
    let mut grid = Vec::new();
    for i in 1..geom::TILES_PER_SIDE {
        let v = i as f64 * TILE_M;
        grid.extend([pt(v, 0.0, 0.001), pt(v, l, 0.001), pt(0.0, v, 0.001), pt(l, v, 0.001)]);
    }
    pen.lines.push(line(fg::line_primitive::Type::LineList, grid, 0.005, rgba(0.3, 0.3, 0.3, 1.0)));
    pen
}

/// The lamp on its mast.
fn lamp_entity(ts: Option<fg::Timestamp>) -> fg::SceneEntity {
    let (lx, ly) = geom::LAMP_XY;
    let mut lamp = entity(ts, "lamp", vec![]);
    lamp.cylinders.push(fg::CylinderPrimitive {
        pose: Some(pose(lx, ly, 0.4, 0.0)),
        size: Some(fg::Vector3 { x: 0.04, y: 0.04, z: 0.8 }),
        bottom_scale: 1.0,
        top_scale: 1.0,
        color: Some(rgba(0.3, 0.3, 0.3, 1.0)),
    });
    lamp.spheres.push(fg::SpherePrimitive {
        pose: Some(pose(lx, ly, 0.85, 0.0)),
        size: Some(fg::Vector3 { x: 0.16, y: 0.16, z: 0.16 }),
        color: Some(rgba(1.0, 0.9, 0.3, 1.0)),
    });
    lamp
}

fn outcome(e: &TrialEvent) -> &'static str {
    if e.goal == Tile::None as u8 {
        "timeout"
    } else if e.success == 1 {
        "correct goal"
    } else {
        "wrong goal"
    }
}

fn learner_json(s: &LearnerStats) -> Value {
    json!({
        "stamp_s": s.header.stamp_s(),
        "trial": s.trial,
        "macro_size": s.macro_size,
        "micro_size": s.micro_size,
        "covers": s.covers,
        "ga_runs": s.ga_runs,
        "mean_error": s.mean_error,
        "mean_generality": s.mean_generality,
    })
}

fn cmd_json(c: &MotorCommand) -> Value {
    let a = c.action as usize;
    json!({
        "stamp_s": c.header.stamp_s(),
        "action": ACTIONS.get(a).copied().unwrap_or("stop"),
        "action_code": c.action,
        "left_mps": c.left_mps,
        "right_mps": c.right_mps,
    })
}

fn state_json(s: &MotorState) -> Value {
    let r = s.stop_reason as usize;
    json!({
        "stamp_s": s.header.stamp_s(),
        "left_mps": s.left_mps,
        "right_mps": s.right_mps,
        "stop_reason": STOPS.get(r).copied().unwrap_or("shutdown"),
        "stopped": u8::from(s.stop_reason != StopReason::Running as u8),
    })
}

// Keep the action names in step with the wire codes.
const _: () = assert!(Action::Wheels as usize == ACTIONS.len() - 1);
const _: () = assert!(StopReason::Shutdown as usize == STOPS.len() - 1);

fn rgba(r: f64, g: f64, b: f64, a: f64) -> fg::Color {
    fg::Color { r, g, b, a }
}

fn pt(x: f64, y: f64, z: f64) -> fg::Point3 {
    fg::Point3 { x, y, z }
}

/// The rotation by `h` radians about z.
fn yaw(h: f64) -> fg::Quaternion {
    fg::Quaternion { x: 0.0, y: 0.0, z: (h / 2.0).sin(), w: (h / 2.0).cos() }
}

fn pose(x: f64, y: f64, z: f64, heading: f64) -> fg::Pose {
    fg::Pose { position: Some(fg::Vector3 { x, y, z }), orientation: Some(yaw(heading)) }
}

fn cube(c: (f64, f64, f64), s: (f64, f64, f64), color: fg::Color) -> fg::CubePrimitive {
    fg::CubePrimitive {
        pose: Some(pose(c.0, c.1, c.2, 0.0)),
        size: Some(fg::Vector3 { x: s.0, y: s.1, z: s.2 }),
        color: Some(color),
    }
}

fn line(
    kind: fg::line_primitive::Type,
    points: Vec<fg::Point3>,
    thickness: f64,
    color: fg::Color,
) -> fg::LinePrimitive {
    fg::LinePrimitive {
        r#type: kind as i32,
        pose: Some(pose(0.0, 0.0, 0.0, 0.0)),
        thickness,
        scale_invariant: false,
        points,
        color: Some(color),
        colors: Vec::new(),
        indices: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use foxglove::Decode as _;
    use msgs::Header;

    fn pose(stamp_ns: u64, x: f32, y: f32, h: f32) -> RobotPose {
        RobotPose { header: Header::new(stamp_ns / 10_000_000, stamp_ns), x_m: x, y_m: y, heading_rad: h, _pad: 0 }
    }

    fn feed(v: &mut View, m: &dyn AnyMessage) -> Vec<ViewMessage> {
        let mut out = Vec::new();
        v.on_message(m, 1_000_000_000_000 + m.header().stamp_ns, &mut out);
        out
    }

    fn scenes(out: &[ViewMessage]) -> Vec<fg::SceneUpdate> {
        out.iter()
            .filter(|m| m.channel == Ch::Scene as usize)
            .map(|m| fg::SceneUpdate::decode(&m.data[..]).expect("a scene decodes"))
            .collect()
    }

    #[test]
    fn every_channel_has_a_well_known_encoding_and_json_schemas_parse() {
        let cs = channels();
        assert_eq!(cs.len(), CHANNEL_COUNT);
        for (i, c) in cs.iter().enumerate() {
            match (c.schema_encoding.as_str(), c.message_encoding.as_str()) {
                ("protobuf", "protobuf") => assert!(c.schema_name.starts_with("foxglove.") && !c.schema.is_empty()),
                ("jsonschema", "json") => {
                    let s: Value = serde_json::from_slice(&c.schema).expect("a JSON Schema");
                    assert_eq!(s["additionalProperties"], json!(false), "{}", c.topic);
                }
                other => panic!("{}: {other:?}", c.topic),
            }
            assert!(c.topic.starts_with("/view/"));
            assert!(cs[..i].iter().all(|o| o.topic != c.topic), "{} twice", c.topic);
        }
        assert_eq!(cs[Ch::Scene as usize].schema_name, "foxglove.SceneUpdate");
        assert_eq!(cs[Ch::Learner as usize].topic, "/view/learner");
    }

    #[test]
    fn the_scene_puts_the_robot_at_its_pose_every_period_and_lights_the_reported_tile() {
        let mut v = View::new(ViewConfig::default());
        let mut out = Vec::new();
        for k in 0..30u64 {
            let t = k * 10_000_000;
            out.extend(feed(&mut v, &pose(t, 1.0 + k as f32 * 0.01, 0.5, 0.3)));
        }
        let s = scenes(&out);
        assert_eq!(s.len(), 3, "one scene per 100 ms: at 0, 100 and 200 ms");
        let stamps: Vec<u64> = out.iter().filter(|m| m.channel == Ch::Scene as usize).map(|m| m.stamp_ns).collect();
        assert_eq!(stamps, vec![0, 100_000_000, 200_000_000]);
        let robot = s[1].entities.iter().find(|e| e.id == "robot").expect("a robot");
        let p = robot.cylinders[0].pose.unwrap();
        assert_eq!(p.position.unwrap().x, f64::from(1.1f32));
        let q = p.orientation.unwrap();
        assert!((2.0 * q.z.atan2(q.w) - f64::from(0.3f32)).abs() < 1e-12);
        assert_eq!(out.iter().filter(|m| m.channel == Ch::Tf as usize).count(), 3);
        // Nothing lit until the monitor says so; then only that tile.
        let lit = |s: &fg::SceneUpdate| -> Vec<String> {
            s.entities
                .iter()
                .filter(|e| e.metadata.iter().any(|kv| kv.key == "lit" && kv.value == "true"))
                .map(|e| e.id.clone())
                .collect()
        };
        assert!(lit(&s[2]).is_empty());
        feed(
            &mut v,
            &TileReport { header: Header::new(0, 250_000_000), tile: Tile::White as u8, ..Default::default() },
        );
        let s = scenes(&feed(&mut v, &pose(300_000_000, 1.0, 2.4, 0.0)));
        assert_eq!(lit(&s[0]), vec!["tile/white".to_string()]);
        let ids: Vec<&str> = s[0].entities.iter().map(|e| e.id.as_str()).collect();
        for id in ["pen", "tile/home", "tile/white", "tile/black", "lamp", "robot", "path", "label"] {
            assert!(ids.contains(&id), "{id} missing from {ids:?}");
        }
    }

    #[test]
    fn without_poses_the_samples_time_a_scene_without_a_robot() {
        let mut v = View::new(ViewConfig::default());
        let mut out = Vec::new();
        for k in 0..25u64 {
            let s = SensorSample { header: Header::new(k, k * 50_000_000), ldr_ohm: [1e3; 3], ..Default::default() };
            out.extend(feed(&mut v, &s));
        }
        // None in the first second (a pose may still come), then one per 100 ms: 1.0 .. 1.2 s.
        let s = scenes(&out);
        assert_eq!(s.len(), 3);
        assert!(s.iter().all(|s| s.entities.iter().all(|e| e.id != "robot")));
        assert_eq!(out.iter().filter(|m| m.channel == Ch::Tf as usize).count(), 0);
        assert_eq!(out.iter().filter(|m| m.channel == Ch::Ldr as usize).count(), 25);
    }

    #[test]
    fn the_calibration_is_rebuilt_as_the_learner_takes_it() {
        let n = 4;
        let mut v = View::new(ViewConfig { calib_readings: n });
        let sample = |k: u64, ohm: f32| SensorSample {
            header: Header::new(k, k * 50_000_000),
            ldr_ohm: [ohm, ohm * 2.0, ohm * 3.0],
            ..Default::default()
        };
        let ldr = |out: &[ViewMessage]| -> Value {
            let m = out.iter().find(|m| m.channel == Ch::Ldr as usize).unwrap();
            serde_json::from_slice(&m.data).unwrap()
        };
        // n bright samples, some turning, n dark ones, then the event.
        let mut k = 0;
        for _ in 0..n {
            assert_eq!(ldr(&feed(&mut v, &sample(k, 100.0)))["scaled"], Value::Null);
            k += 1;
        }
        for _ in 0..3 {
            feed(&mut v, &sample(k, 5_000.0));
            k += 1;
        }
        for _ in 0..n {
            feed(&mut v, &sample(k, 10_000.0));
            k += 1;
        }
        let ev = TrialEvent {
            header: Header::new(0, (k - 1) * 50_000_000),
            kind: TrialEventKind::Calibrated as u8,
            ..Default::default()
        };
        let out = feed(&mut v, &ev);
        let log = fg::Log::decode(&out[0].data[..]).unwrap();
        assert_eq!(log.message, "calibrated");
        let expect =
            robot::Calibration::from_readings(&[[100.0, 200.0, 300.0]; 4], &[[10_000.0, 20_000.0, 30_000.0]; 4])
                .unwrap();
        let got = ldr(&feed(&mut v, &sample(k, 5_050.0)));
        let want = expect.scale_all(&[5_050.0, 10_100.0, 15_150.0]);
        assert_eq!(got["scaled"]["left"].as_f64().unwrap(), want[0]);
        assert_eq!(got["scaled"]["right"].as_f64().unwrap(), want[2]);
        assert!((want[0] - 0.5).abs() < 1e-9);
    }

    #[test]
    fn trials_log_their_start_and_outcome_and_lockstep_skips_warn() {
        let mut v = View::new(ViewConfig::default());
        let ev = |kind: TrialEventKind, goal: Tile, success: u8| TrialEvent {
            header: Header::new(0, 1_000_000_000),
            trial: 7,
            kind: kind as u8,
            explore: 1,
            goal: goal as u8,
            success,
            reward: 12.5,
            ..Default::default()
        };
        let logs = |out: &[ViewMessage]| -> Vec<fg::Log> {
            out.iter()
                .filter(|m| m.channel == Ch::Log as usize)
                .map(|m| fg::Log::decode(&m.data[..]).unwrap())
                .collect()
        };
        assert_eq!(
            logs(&feed(&mut v, &ev(TrialEventKind::Started, Tile::None, 0)))[0].message,
            "trial 7 started (explore)"
        );
        let out = feed(&mut v, &ev(TrialEventKind::Ended, Tile::Black, 0));
        assert!(logs(&out)[0].message.starts_with("trial 7 ended (explore): wrong goal, goal black, reward 12.5"));
        let r: Value =
            serde_json::from_slice(&out.iter().find(|m| m.channel == Ch::Reward as usize).unwrap().data).unwrap();
        assert_eq!(
            (r["outcome"].as_str(), r["goal"].as_str(), r["reward"].as_f64()),
            (Some("wrong goal"), Some("black"), Some(12.5))
        );
        let out = feed(&mut v, &ev(TrialEventKind::Ended, Tile::None, 0));
        assert!(logs(&out)[0].message.contains("timeout"));
        assert!(feed(&mut v, &ClockTick { header: Header::new(1, 5), tick: 1, skips: 0 }).is_empty());
        let w = logs(&feed(&mut v, &ClockTick { header: Header::new(2, 6), tick: 2, skips: 2 }));
        assert_eq!(w[0].level, fg::log::Level::Warning as i32);
        assert!(w[0].message.starts_with("lockstep: 2 round(s)"), "{}", w[0].message);
        assert!(feed(&mut v, &ClockTick { header: Header::new(3, 7), tick: 3, skips: 2 }).is_empty());
    }

    #[test]
    fn the_view_time_is_the_stamp_on_the_first_message_s_clock() {
        let mut v = View::new(ViewConfig::default());
        let mut out = Vec::new();
        v.on_message(&pose(2_000_000_000, 1.0, 1.0, 0.0), 5_000_000_000, &mut out);
        assert_eq!(v.view_time(2_000_000_000), 5_000_000_000);
        assert_eq!(v.view_time(3_500_000_000), 6_500_000_000);
        assert_eq!(v.view_time(0), 3_000_000_000);
    }
}
