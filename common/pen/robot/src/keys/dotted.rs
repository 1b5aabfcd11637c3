//! The dotted keys: every leaf of the rig configuration under `protocol.` and `sim.`, one
//! row each, set in place and checked by building the rig.
//!
//! A leaf's text is read as the JSON value of its kind (a number, an array such as
//! `[0.3, 0.4]`, a name) and then as the field's type, so `sim.physics.turn=wobble` is
//! refused with the names the field takes; a truth value takes what every other key takes
//! ([`lcs::settings::parse_bool`]). The fields the rig derives from others (`protocol.task`,
//! `protocol.teleport_home`, the protocol's copies of the wheel speeds and of the kind of
//! turn) have no row, since an override of them would be silently replaced. The rows are in
//! the order of the configuration's serialised leaves; a test holds the table to them.

use crate::RigExperiment;
use lcs::settings::{Key, SetResult};
use serde::de::DeserializeOwned;
use serde_json::Value;

/// How a leaf's text is read before it becomes the field's type.
#[derive(Clone, Copy)]
pub(super) enum Leaf {
    /// A JSON number.
    Number,
    /// A truth value.
    Bool,
    /// A name (the variants of an enumeration).
    Name,
    /// A JSON array.
    Array,
}

/// `text` read as a leaf of kind `kind`, then as the field's type `T`.
pub(super) fn read<T: DeserializeOwned>(kind: Leaf, text: &str) -> Result<T, String> {
    let value = match kind {
        Leaf::Bool => Value::Bool(lcs::settings::parse_bool(text).ok_or("must be true or false")?),
        Leaf::Name => Value::String(text.to_string()),
        Leaf::Number => match serde_json::from_str::<Value>(text) {
            Ok(n @ Value::Number(_)) => n,
            _ => return Err("must be a number".into()),
        },
        Leaf::Array => match serde_json::from_str::<Value>(text) {
            Ok(a @ Value::Array(_)) => a,
            _ => return Err("must be a JSON array such as [0.3, 0.4]".into()),
        },
    };
    serde_json::from_value(value).map_err(|e| e.to_string())
}

/// `cfg` changed by `change` if the result passes [`RigExperiment::validate`] (every check
/// building the rig would make: the learning system, the set-up, the protocol), else
/// unchanged and the reason.
pub(super) fn checked(cfg: &mut RigExperiment, change: impl FnOnce(&mut RigExperiment)) -> SetResult {
    let mut next = cfg.clone();
    change(&mut next);
    next.validate().map_err(|e| e.to_string())?;
    *cfg = next;
    Ok(())
}

/// Rows `Kind: a.b.c` → the key `"a.b.c"`, read as `Kind` and stored in `cfg.a.b.c`.
macro_rules! dotted {
    ($($kind:ident: $head:ident $(. $rest:ident)+;)+) => {
        &[$(
            Key::text(
                concat!(stringify!($head) $(, ".", stringify!($rest))+),
                "a value of the field's type",
                |cfg, text| {
                    let value = read(Leaf::$kind, text)?;
                    checked(cfg, |next| next.$head $(.$rest)+ = value)
                },
            ),
        )+]
    };
}

/// Every dotted key.
pub(super) const KEYS: &[Key<RigExperiment>] = dotted! {
    Name: protocol.bumper_reading;
    Name: protocol.bumper_source;
    Number: protocol.calib_readings;
    Number: protocol.correct_reward;
    Number: protocol.one_reward;
    Number: protocol.orient_max_s;
    Bool: protocol.timeout_as_zero_reward;
    Number: protocol.timeout_s;
    Array: protocol.wander.spin_s;
    Number: protocol.wander.veer_inner_mps;
    Number: protocol.wrong_reward;
    Number: sim.monitor.idle_a;
    Number: sim.monitor.load_a;
    Number: sim.monitor.noise_a;
    Array: sim.monitor.query_s;
    Number: sim.motor.max_wheel_mps;
    Number: sim.motor.watchdog_ns;
    Array: sim.physics.ambient_bounds_rel;
    Bool: sim.physics.ambient_drift;
    Number: sim.physics.ambient_drift_rel_sd;
    Number: sim.physics.ambient_jump_mean_s;
    Array: sim.physics.ambient_jump_rel;
    Bool: sim.physics.ambient_jumps;
    Number: sim.physics.ambient_lux;
    Number: sim.physics.ambient_tau_s;
    Number: sim.physics.dt_ns;
    Number: sim.physics.forward_mps;
    Number: sim.physics.ir_range_m;
    Number: sim.physics.lamp_intensity;
    Number: sim.physics.ldr_gamma;
    Number: sim.physics.ldr_r0;
    Number: sim.physics.lobe_power;
    Number: sim.physics.motor_tau_s;
    Number: sim.physics.slip_sd;
    Number: sim.physics.slip_tau_s;
    Name: sim.physics.turn;
    Number: sim.physics.turn_inner_mps;
    Number: sim.physics.turn_outer_mps;
    Number: sim.physics.turn_radps;
    Number: sim.physics.wheel_base_m;
    Number: sim.sensors.ldr_noise;
    Number: sim.sensors.period_ns;
};

#[cfg(test)]
mod tests {
    use super::*;

    /// The fields the rig derives from others: leaves of the configuration with no row.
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

    fn leaves(prefix: &str, v: &Value, out: &mut Vec<String>) {
        match v {
            Value::Object(m) => m.iter().for_each(|(k, x)| leaves(&format!("{prefix}.{k}"), x, out)),
            _ if DERIVED.contains(&prefix) => {}
            _ => out.push(prefix.to_string()),
        }
    }

    #[test]
    fn the_table_has_a_row_for_every_leaf_of_every_preset_and_no_other() {
        for name in crate::PRESETS {
            let cfg = serde_json::to_value(crate::preset(name).unwrap()).unwrap();
            let mut want = Vec::new();
            for top in ["protocol", "sim"] {
                leaves(top, &cfg[top], &mut want);
            }
            let have: Vec<&str> = lcs::settings::names(KEYS).collect();
            assert_eq!(have, want, "{name}");
        }
    }

    #[test]
    fn a_leaf_reads_as_its_kind_then_as_the_fields_type() {
        assert_eq!(read::<f64>(Leaf::Number, "0.25"), Ok(0.25));
        assert_eq!(read::<f64>(Leaf::Number, "x"), Err("must be a number".into()));
        assert!(read::<u64>(Leaf::Number, "3.5").unwrap_err().contains("u64"));
        assert_eq!(read::<bool>(Leaf::Bool, "off"), Ok(false));
        assert_eq!(read::<[f64; 2]>(Leaf::Array, "[0.3, 0.4]"), Ok([0.3, 0.4]));
        assert!(read::<[f64; 2]>(Leaf::Array, "0.3").unwrap_err().contains("JSON array"));
        assert_eq!(read::<crate::BumperSource>(Leaf::Name, "ir"), Ok(crate::BumperSource::Ir));
    }
}
