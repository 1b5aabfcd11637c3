//! `KEY=VALUE` overrides of an arena experiment (`lcsbot lab run --set`, a graph's
//! `[run] set`), and the typed `trials` of a graph's `[run]`.
//!
//! ```
//! let mut cfg = robot::preset("xtcs-two").unwrap();
//! robot::keys::apply("xtcs-two", &mut cfg, "n", "500").unwrap();
//! robot::keys::set_trials(&mut cfg, 8).unwrap();
//! assert_eq!((cfg.xtcs.n, cfg.trials), (500, 8));
//! ```
//!
//! Keys, matched in this order (the callers lower-case them):
//! 1. the lcs parameter names of the experiment's system (lcs.md "Parameter names"): every
//!    field of `TcsConfig` for TCS, of `XtcsConfig` for X-TCS, set through the config's own
//!    `set` and checked with its `validate`; for Q-learning the fields of [`crate::QConfig`]
//!    (`k`, `alpha`, `epsilon`, `sigma`, `eta`);
//! 2. experiment keys: `trials` (1..=100000), `scale` (a factor in (0, 100] on the number
//!    of trials, as the report passes to every experiment; the result is rounded to whole
//!    blocks of the schedule — 4 trials for an alternating system in the two-objective task,
//!    2 in the one-objective task, 1 for TCS — and at least one block), `teleport_home`
//!    (true/false), `timeout_s` (the trial timeout, in (0, 3600] s), `capture`
//!    (comma-separated trial indices whose path is drawn, or `none`), `sample_hz` (the sensor
//!    sampling rate, arena.md: sets `sim.sensors.period_ns` = 1e9 / `sample_hz`, which must
//!    come out a whole number of nanoseconds and of physics steps, 10 ms by default, so
//!    100, 50, 25, 20, 10, 5, 4, 2 Hz are the rates of the default step; it may not be
//!    slower than the motor watchdog allows, 2 Hz by default), `lamp_ratio` (the
//!    lamp-to-ambient ratio at the home tile, [`crate::PhysicsConfig::lamp_ratio_at_home`],
//!    a number in [0.01, 1000]: sets `sim.physics.ambient_lux` so that the ratio is the
//!    given value with the lamp as configured at that point — give it after any
//!    `sim.physics.lamp_intensity` — and the ambient's drift, jumps and bounds follow as
//!    fractions of it), `bumper_source` (which sensors end an action as "the bumpers":
//!    `physical`, the default, `ir` or `any`; [`crate::BumperSource`], the same field as
//!    `protocol.bumper_source`) and `bumper_reading` (when they end it: `level`, the
//!    default, `press_or_forward` or `press`; [`crate::BumperReading`], `protocol.bumper_reading`).
//!    When `trials` or `scale` changes the length and the captured
//!    trials are still the preset's first, middle and last, they follow the new length
//!    (*choice*: so a short run still draws three paths);
//! 3. any leaf of the rig configuration by dotted path under `protocol.` or `sim.`
//!    (e.g. `sim.physics.ambient_jumps=false`, `sim.monitor.query_s=[0.3,0.4]`), one typed
//!    row each (`keys/dotted.rs`), parsed as the leaf's type, set in place and checked by
//!    [`RigExperiment::validate`], the checks building the rig makes (*choice*: the fields the rig
//!    derives from others — `protocol.task`, `protocol.teleport_home` and the protocol's
//!    copies of the wheel speeds and of the kind of turn — are not keys, since an override
//!    of them would be silently replaced; set `sim.physics.turn`, `turn_outer_mps`,
//!    `turn_inner_mps` instead).
//!
//! The pen before arc turns and the stated lamp (turns on the spot, a 100 lx·m² lamp
//! against 20 lx) is restored by `sim.physics.turn=spin sim.physics.lamp_intensity=100
//! sim.physics.ambient_lux=20`: every per-trial record is then byte-identical to the code
//! before the change.
//!
//! Every table is one of `lcs::settings` ([`lcs::settings::Key`] rows, applied by
//! [`lcs::settings::apply`]), as the lab's grid keys are. A key that is none of these is
//! [`KeyError::UnknownKey`] with the full list; a value that does not parse or is out of
//! range is [`KeyError::BadValue`] naming what is allowed.
use crate::{ArenaSystem, QConfig, RigExperiment};
use dotted::checked;
use lcs::settings::{self, Interval, Key, SetResult};
pub use lcs::settings::{parse_assignment, KeyError};

mod dotted;

/// The experiment keys (beside the system's parameters and the dotted paths), one row each:
/// name, value type and range, and what the value sets.
pub const EXPERIMENT_KEYS: &[Key<RigExperiment>] = &[
    Key::int("trials", 1, MAX_TRIALS as u64, set_trials_key),
    Key::real("scale", Interval::open_closed(0.0, 100.0), "a factor", scale),
    Key::flag("teleport_home", lcs::setter!(|b| teleport_home = b)),
    Key::real(
        "timeout_s",
        Interval::open_closed(0.0, 3600.0),
        "a number of seconds",
        lcs::setter!(|t| protocol.timeout_s = t),
    ),
    Key::text("capture", "comma-separated trial indices (from 0) or none", capture),
    Key::real("sample_hz", Interval::above(0.0), "a rate in Hz", sample_hz),
    Key::real("lamp_ratio", Interval::closed(0.01, 1000.0), "a lamp-to-ambient ratio", lamp_ratio),
    Key::choice("bumper_source", &["physical", "ir", "any"], |cfg, v| protocol_field(cfg, "protocol.bumper_source", v)),
    Key::choice("bumper_reading", &["level", "press_or_forward", "press"], |cfg, v| {
        protocol_field(cfg, "protocol.bumper_reading", v)
    }),
];

/// Q-learning's parameters ([`crate::QConfig`]), in alphabetical order (as the valid keys were
/// listed before they had a table).
const Q_KEYS: &[Key<QConfig>] = &[
    Key::real("alpha", Interval::open_closed(0.0, 1.0), "a number", lcs::setter!(|x| alpha = x)),
    Key::real("epsilon", Interval::closed(0.0, 1.0), "a number", lcs::setter!(|x| epsilon = x)),
    Key::real("eta", Interval::at_least(0.0), "a number", lcs::setter!(|x| eta = x)),
    Key::int("k", 2, 64, lcs::setter!(|k| k = k as usize)),
    Key::real("sigma", Interval::at_least(0.0), "a number", lcs::setter!(|x| sigma = x)),
];

const MAX_TRIALS: usize = 100_000;

/// The parameter names of the system of `cfg` (lcs.md names; Q-learning's own fields).
pub fn system_keys(cfg: &RigExperiment) -> Vec<String> {
    let keys: Vec<&str> = match cfg.system {
        ArenaSystem::Tcs => lcs::TcsConfig::KEYS.to_vec(),
        ArenaSystem::Xtcs => lcs::XtcsConfig::KEYS.to_vec(),
        ArenaSystem::Qlearn => settings::names(Q_KEYS).collect(),
    };
    keys.into_iter().map(String::from).collect()
}

/// The dotted paths into the rig configuration that `--set` accepts.
pub fn dotted_keys() -> Vec<String> {
    settings::names(dotted::KEYS).map(String::from).collect()
}

/// Every key `--set` accepts for `cfg`: system parameters, experiment keys, dotted paths.
pub fn valid_keys(cfg: &RigExperiment) -> Vec<String> {
    let mut v = system_keys(cfg);
    v.extend(settings::names(EXPERIMENT_KEYS).map(String::from));
    v.extend(dotted_keys());
    v
}

/// Applies one override, `key` (lower case) set to `value`, to `cfg` (`experiment` names it
/// in errors): a parameter of the system, else an experiment key, else a dotted path.
pub fn apply(experiment: &str, cfg: &mut RigExperiment, key: &str, value: &str) -> Result<(), KeyError> {
    if set_system_key(cfg, key, value)?
        || settings::apply(EXPERIMENT_KEYS, cfg, key, value)?
        || settings::apply(dotted::KEYS, cfg, key, value)?
    {
        return Ok(());
    }
    Err(KeyError::UnknownKey { experiment: experiment.to_string(), key: key.to_string(), valid: valid_keys(cfg) })
}

fn set_trials_key(cfg: &mut RigExperiment, n: u64) -> SetResult {
    resize(cfg, n as usize);
    Ok(())
}

/// `scale`: the trials times the factor, in whole blocks of the schedule, at least one.
fn scale(cfg: &mut RigExperiment, f: f64) -> SetResult {
    let block = block_len(cfg) as f64;
    let blocks = (cfg.trials as f64 * f / block).round().max(1.0);
    resize(cfg, ((blocks * block) as usize).min(MAX_TRIALS));
    Ok(())
}

/// `capture`: comma-separated trial indices, or `none`.
fn capture(cfg: &mut RigExperiment, value: &str) -> SetResult {
    cfg.capture = if value.eq_ignore_ascii_case("none") {
        Vec::new()
    } else {
        value
            .split(',')
            .map(|s| s.trim().parse::<u32>())
            .collect::<Result<Vec<u32>, _>>()
            .map_err(|_| "must be comma-separated trial indices (from 0) or none".to_string())?
    };
    Ok(())
}

/// `sample_hz`: the sensor period 1e9 / rate ns, a whole number of physics steps.
fn sample_hz(cfg: &mut RigExperiment, hz: f64) -> SetResult {
    let dt = cfg.sim.physics.dt_ns;
    let period = 1e9 / hz;
    let whole = period.round();
    if (period - whole).abs() > 1e-6 * period || whole < 1.0 || dt == 0 || !(whole as u64).is_multiple_of(dt) {
        return Err(format!(
            "the sampling period 1e9/sample_hz = {period} ns (sim.sensors.period_ns) is not a whole number of physics steps (sim.physics.dt_ns = {dt} ns)"
        ));
    }
    checked(cfg, |next| next.sim.sensors.period_ns = whole as u64)
}

/// `lamp_ratio`: the ambient that gives this lamp-to-ambient ratio at the home tile.
fn lamp_ratio(cfg: &mut RigExperiment, r: f64) -> SetResult {
    checked(cfg, |next| next.sim.physics.set_lamp_ratio_at_home(r))
}

/// `bumper_source`, `bumper_reading`: the protocol's field of that name.
fn protocol_field(cfg: &mut RigExperiment, path: &str, value: &str) -> SetResult {
    settings::apply(dotted::KEYS, cfg, path, value).map(|_| ()).map_err(|e| match e {
        KeyError::BadValue { reason, .. } => reason,
        other => other.to_string(),
    })
}

/// The first, middle and last trial of a run of `n` (the presets' capture).
pub fn first_middle_last(n: usize) -> Vec<u32> {
    if n == 0 {
        return Vec::new();
    }
    let mut v = vec![0, (n / 2) as u32, (n - 1) as u32];
    v.dedup();
    v
}

/// Trials per block of the schedule (see the module docs on `scale`).
fn block_len(cfg: &RigExperiment) -> usize {
    match (cfg.system, cfg.task) {
        (ArenaSystem::Tcs, _) => 1,
        (_, crate::Task::One) => 2,
        (_, crate::Task::Two) => 4,
    }
}

/// Sets the number of trials (1..=100000); captured trials that are the first, middle and
/// last follow the new length.
pub fn set_trials(cfg: &mut RigExperiment, n: usize) -> Result<(), KeyError> {
    settings::apply(EXPERIMENT_KEYS, cfg, "trials", &n.to_string()).map(|_| ())
}

fn resize(cfg: &mut RigExperiment, n: usize) {
    if cfg.capture == first_middle_last(cfg.trials) {
        cfg.capture = first_middle_last(n);
    }
    cfg.trials = n;
}

/// Sets a parameter of the system; `Ok(false)` when `key` is not one of its names. The
/// learning systems' parameters go through their config's own `set` (the lcs parameter
/// table) and are checked with its `validate`.
fn set_system_key(cfg: &mut RigExperiment, key: &str, value: &str) -> Result<bool, KeyError> {
    fn config<C: lcs::SystemConfig>(c: &mut C, key: &str, value: &str) -> Result<bool, KeyError> {
        if !c.has_key(key) {
            return Ok(false);
        }
        *c = c.with_checked(key, value).map_err(|e| KeyError::from_config(key, value, e))?;
        Ok(true)
    }
    match cfg.system {
        ArenaSystem::Tcs => config(&mut cfg.tcs, key, value),
        ArenaSystem::Xtcs => config(&mut cfg.xtcs, key, value),
        ArenaSystem::Qlearn => settings::apply(Q_KEYS, &mut cfg.qlearn, key, value),
    }
}
