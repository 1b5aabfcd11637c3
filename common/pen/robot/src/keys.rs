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
//!    (e.g. `sim.physics.ambient_jumps=false`, `sim.monitor.query_s=[0.3,0.4]`), parsed as
//!    the leaf's type and checked by building the rig (*choice*: the fields the rig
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
//! A key that is none of these is [`KeyError::UnknownKey`] with the full list; a value that
//! does not parse or is out of range is [`KeyError::BadValue`] naming what is allowed.
use crate::{ArenaSystem, RigExperiment};
use serde_json::Value;

/// Why an override could not be applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// The key names no parameter of the experiment.
    #[error("unknown parameter '{key}' for {experiment}; valid keys: {}", valid.join(", "))]
    UnknownKey {
        /// Experiment name.
        experiment: String,
        /// The key given.
        key: String,
        /// Keys this experiment accepts.
        valid: Vec<String>,
    },
    /// The value is malformed or out of range.
    #[error("bad value '{value}' for '{key}': {reason}")]
    BadValue {
        /// The key.
        key: String,
        /// The value given.
        value: String,
        /// What is allowed.
        reason: String,
    },
    /// The text is not of the form KEY=VALUE.
    #[error("override '{0}' is not of the form KEY=VALUE")]
    BadOverride(String),
}

/// Splits `KEY=VALUE` (both trimmed and non-empty), the key lower-cased.
pub fn parse_assignment(s: &str) -> Result<(String, String), KeyError> {
    let (k, v) = s.split_once('=').ok_or_else(|| KeyError::BadOverride(s.to_string()))?;
    let (k, v) = (k.trim(), v.trim());
    if k.is_empty() || v.is_empty() {
        return Err(KeyError::BadOverride(s.to_string()));
    }
    Ok((k.to_ascii_lowercase(), v.to_string()))
}

/// The experiment keys (beside the system's parameters and the dotted paths).
pub const EXPERIMENT_KEYS: &[&str] = &[
    "trials",
    "scale",
    "teleport_home",
    "timeout_s",
    "capture",
    "sample_hz",
    "lamp_ratio",
    "bumper_source",
    "bumper_reading",
];

/// Qualified keys that the rig overwrites from other fields, so they are not offered.
const DERIVED: &[&str] = &[
    "protocol.task",
    "protocol.teleport_home",
    "protocol.forward_mps",
    "protocol.turn_wheel_mps",
    "protocol.turn_radps",
    "protocol.turn",
    "protocol.turn_outer_mps",
    "protocol.turn_inner_mps",
];

const MAX_TRIALS: usize = 100_000;

fn bad(key: &str, value: &str, reason: impl Into<String>) -> KeyError {
    KeyError::BadValue { key: key.to_string(), value: value.to_string(), reason: reason.into() }
}

fn object_keys(v: Value) -> Vec<String> {
    match v {
        Value::Object(m) => m.keys().cloned().collect(),
        _ => Vec::new(),
    }
}

/// The parameter names of the system of `cfg` (lcs.md names; Q-learning's own fields).
pub fn system_keys(cfg: &RigExperiment) -> Vec<String> {
    // The keys come from the configs' own serialisation, so they cannot drift from the
    // structs.
    let v = match cfg.system {
        ArenaSystem::Tcs => serde_json::to_value(&cfg.tcs),
        ArenaSystem::Xtcs => serde_json::to_value(&cfg.xtcs),
        ArenaSystem::Qlearn => serde_json::to_value(&cfg.qlearn),
    };
    v.map(object_keys).unwrap_or_default()
}

fn leaves(prefix: &str, v: &Value, out: &mut Vec<String>) {
    match v {
        Value::Object(m) => {
            for (k, x) in m {
                leaves(&format!("{prefix}.{k}"), x, out);
            }
        }
        _ => {
            if !DERIVED.contains(&prefix) {
                out.push(prefix.to_string());
            }
        }
    }
}

/// The dotted paths into the rig configuration that `--set` accepts.
pub fn dotted_keys(cfg: &RigExperiment) -> Vec<String> {
    let mut out = Vec::new();
    if let Ok(v) = serde_json::to_value(cfg) {
        for top in ["protocol", "sim"] {
            if let Some(x) = v.get(top) {
                leaves(top, x, &mut out);
            }
        }
    }
    out
}

/// Every key `--set` accepts for `cfg`: system parameters, experiment keys, dotted paths.
pub fn valid_keys(cfg: &RigExperiment) -> Vec<String> {
    let mut v = system_keys(cfg);
    v.extend(EXPERIMENT_KEYS.iter().map(|s| s.to_string()));
    v.extend(dotted_keys(cfg));
    v
}

fn parse_bool(key: &str, value: &str) -> Result<bool, KeyError> {
    match value.trim().to_ascii_lowercase().as_str() {
        "true" | "on" | "yes" | "1" => Ok(true),
        "false" | "off" | "no" | "0" => Ok(false),
        _ => Err(bad(key, value, "must be true or false")),
    }
}

/// Applies one override, `key` (lower case) set to `value`, to `cfg` (`experiment` names it
/// in errors).
pub fn apply(experiment: &str, cfg: &mut RigExperiment, key: &str, value: &str) -> Result<(), KeyError> {
    if set_system_key(cfg, key, value)? {
        return Ok(());
    }
    match key {
        "trials" => {
            let n: usize = value
                .parse()
                .ok()
                .filter(|n| (1..=MAX_TRIALS).contains(n))
                .ok_or_else(|| bad(key, value, trials_range()))?;
            resize(cfg, n);
        }
        "scale" => {
            let f: f64 = value
                .parse()
                .ok()
                .filter(|f: &f64| *f > 0.0 && *f <= 100.0)
                .ok_or_else(|| bad(key, value, "must be a factor in (0, 100]"))?;
            let block = block_len(cfg) as f64;
            let blocks = (cfg.trials as f64 * f / block).round().max(1.0);
            resize(cfg, ((blocks * block) as usize).min(MAX_TRIALS));
        }
        "teleport_home" => cfg.teleport_home = parse_bool(key, value)?,
        "timeout_s" => {
            let t: f64 = value
                .parse()
                .ok()
                .filter(|t: &f64| *t > 0.0 && *t <= 3600.0)
                .ok_or_else(|| bad(key, value, "must be a number of seconds in (0, 3600]"))?;
            cfg.protocol.timeout_s = t;
        }
        "capture" => {
            cfg.capture = if value.eq_ignore_ascii_case("none") {
                Vec::new()
            } else {
                value
                    .split(',')
                    .map(|s| s.trim().parse::<u32>())
                    .collect::<Result<Vec<u32>, _>>()
                    .map_err(|_| bad(key, value, "must be comma-separated trial indices (from 0) or none"))?
            };
        }
        "sample_hz" => {
            let hz: f64 = value
                .parse()
                .ok()
                .filter(|f: &f64| *f > 0.0 && f.is_finite())
                .ok_or_else(|| bad(key, value, "must be a rate in Hz > 0"))?;
            let dt = cfg.sim.physics.dt_ns;
            let period = 1e9 / hz;
            let whole = period.round();
            if (period - whole).abs() > 1e-6 * period || whole < 1.0 || dt == 0 || !(whole as u64).is_multiple_of(dt) {
                return Err(bad(
                    key,
                    value,
                    format!(
                        "the sampling period 1e9/sample_hz = {period} ns (sim.sensors.period_ns) is not a whole number of physics steps (sim.physics.dt_ns = {dt} ns)"
                    ),
                ));
            }
            let mut next = cfg.clone();
            next.sim.sensors.period_ns = whole as u64;
            next.validate().map_err(|e| bad(key, value, e.to_string()))?;
            *cfg = next;
        }
        "lamp_ratio" => {
            let r: f64 = value
                .parse()
                .ok()
                .filter(|f: &f64| (0.01..=1000.0).contains(f))
                .ok_or_else(|| bad(key, value, "must be a lamp-to-ambient ratio in [0.01, 1000]"))?;
            let mut next = cfg.clone();
            next.sim.physics.set_lamp_ratio_at_home(r);
            next.validate().map_err(|e| bad(key, value, e.to_string()))?;
            *cfg = next;
        }
        "bumper_source" | "bumper_reading" => set_dotted(cfg, &format!("protocol.{key}"), &value.to_ascii_lowercase())
            .map_err(|_| {
                let allowed = if key == "bumper_source" {
                    "one of: physical ir any"
                } else {
                    "one of: level press_or_forward press"
                };
                bad(key, value, allowed)
            })?,
        k if dotted_keys(cfg).iter().any(|d| d == k) => set_dotted(cfg, k, value)?,
        _ => {
            return Err(KeyError::UnknownKey {
                experiment: experiment.to_string(),
                key: key.to_string(),
                valid: valid_keys(cfg),
            })
        }
    }
    Ok(())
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

fn trials_range() -> String {
    format!("must be an integer in 1..={MAX_TRIALS}")
}

/// Sets the number of trials (1..=100000); captured trials that are the first, middle and
/// last follow the new length.
pub fn set_trials(cfg: &mut RigExperiment, n: usize) -> Result<(), KeyError> {
    if !(1..=MAX_TRIALS).contains(&n) {
        return Err(bad("trials", &n.to_string(), trials_range()));
    }
    resize(cfg, n);
    Ok(())
}

fn resize(cfg: &mut RigExperiment, n: usize) {
    if cfg.capture == first_middle_last(cfg.trials) {
        cfg.capture = first_middle_last(n);
    }
    cfg.trials = n;
}

/// Sets a parameter of the system; `Ok(false)` when `key` is not one of its names.
fn set_system_key(cfg: &mut RigExperiment, key: &str, value: &str) -> Result<bool, KeyError> {
    let msg = |e: &dyn std::fmt::Display| bad(key, value, e.to_string());
    match cfg.system {
        ArenaSystem::Tcs => {
            if cfg.tcs.get(key).is_none() {
                return Ok(false);
            }
            let mut c = cfg.tcs.clone();
            c.set(key, value).map_err(|e| msg(&e))?;
            c.validate().map_err(|e| msg(&e))?;
            cfg.tcs = c;
        }
        ArenaSystem::Xtcs => {
            if cfg.xtcs.get(key).is_none() {
                return Ok(false);
            }
            let mut c = cfg.xtcs.clone();
            c.set(key, value).map_err(|e| msg(&e))?;
            c.validate().map_err(|e| msg(&e))?;
            cfg.xtcs = c;
        }
        ArenaSystem::Qlearn => {
            let q = &mut cfg.qlearn;
            let num = |range: &str| -> Result<f64, KeyError> {
                value.parse::<f64>().ok().filter(|x| x.is_finite()).ok_or_else(|| bad(key, value, range.to_string()))
            };
            match key {
                "k" => {
                    q.k = value
                        .parse()
                        .ok()
                        .filter(|k| (2..=64).contains(k))
                        .ok_or_else(|| bad(key, value, "must be an integer in 2..=64"))?;
                }
                "alpha" => {
                    let r = "must be a number in (0, 1]";
                    q.alpha = Some(num(r)?).filter(|a| *a > 0.0 && *a <= 1.0).ok_or_else(|| bad(key, value, r))?;
                }
                "epsilon" => {
                    let r = "must be a number in [0, 1]";
                    q.epsilon = Some(num(r)?).filter(|a| (0.0..=1.0).contains(a)).ok_or_else(|| bad(key, value, r))?;
                }
                "sigma" | "eta" => {
                    let r = "must be a number >= 0";
                    let x = Some(num(r)?).filter(|a| *a >= 0.0).ok_or_else(|| bad(key, value, r))?;
                    if key == "sigma" {
                        q.sigma = x;
                    } else {
                        q.eta = x;
                    }
                }
                _ => return Ok(false),
            }
        }
    }
    Ok(true)
}

fn leaf_mut<'a>(v: &'a mut Value, path: &str) -> Option<&'a mut Value> {
    path.split('.').try_fold(v, |v, seg| v.get_mut(seg))
}

/// Sets a leaf of the rig configuration by dotted path, parsed as the leaf's current type,
/// then checks the result by building the rig of seed 0.
fn set_dotted(cfg: &mut RigExperiment, key: &str, value: &str) -> Result<(), KeyError> {
    let mut doc = serde_json::to_value(&*cfg).map_err(|e| bad(key, value, format!("config to JSON: {e}")))?;
    let leaf = leaf_mut(&mut doc, key).ok_or_else(|| bad(key, value, "no such field"))?;
    let new = match leaf {
        Value::Bool(_) => Value::Bool(parse_bool(key, value)?),
        Value::String(_) => Value::String(value.to_string()),
        Value::Number(_) => match serde_json::from_str::<Value>(value) {
            Ok(n @ Value::Number(_)) => n,
            _ => return Err(bad(key, value, "must be a number")),
        },
        Value::Array(_) => match serde_json::from_str::<Value>(value) {
            Ok(a @ Value::Array(_)) => a,
            _ => return Err(bad(key, value, "must be a JSON array such as [0.3, 0.4]")),
        },
        _ => return Err(bad(key, value, "this field cannot be set from text")),
    };
    *leaf = new;
    let next: RigExperiment = serde_json::from_value(doc).map_err(|e| bad(key, value, e.to_string()))?;
    // Building the rig runs every range check of the arena and the learning system.
    next.validate().map_err(|e| bad(key, value, e.to_string()))?;
    *cfg = next;
    Ok(())
}
