//! Checks of construction arguments and inputs, shared by every system.

use crate::api::LcsError;
use crate::condition::Condition;
use crate::config::ConfigError;

/// Checks input length and content for a system of `len` positions.
pub(crate) fn check_input<C: Condition>(x: &C::Input, len: usize) -> Result<(), LcsError> {
    let got = C::input_len(x);
    if got != len {
        return Err(LcsError::InputLength { expected: len, got });
    }
    C::check_input(x).map_err(LcsError::BadInput)
}

/// The number of actions and the input length a system is built for.
pub(crate) fn check_args(n_actions: usize, input_len: usize) -> Result<(), ConfigError> {
    if n_actions == 0 || n_actions > u32::MAX as usize {
        return Err(ConfigError::OutOfRange { field: "n_actions", value: n_actions.to_string(), allowed: ">= 1" });
    }
    if input_len == 0 {
        return Err(ConfigError::OutOfRange { field: "input_len", value: "0".into(), allowed: ">= 1" });
    }
    Ok(())
}

/// theta_mna (0 = the number of actions) against the number of actions, and N against the
/// theta_mna classifiers covering puts into one \[M\]: with fewer, deletion always removes one
/// of them and covering never ends.
pub(crate) fn check_theta_mna(theta_mna: usize, n_actions: usize, n: usize) -> Result<(), ConfigError> {
    if theta_mna > n_actions {
        return Err(ConfigError::OutOfRange {
            field: "theta_mna",
            value: theta_mna.to_string(),
            allowed: "<= number of actions",
        });
    }
    let effective = if theta_mna == 0 { n_actions } else { theta_mna };
    if n < effective {
        return Err(ConfigError::OutOfRange {
            field: "n",
            value: n.to_string(),
            allowed: ">= theta_mna (the number of actions when theta_mna = 0)",
        });
    }
    Ok(())
}
