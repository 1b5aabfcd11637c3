//! The one engine for `KEY=VALUE` settings: the lab's `--set`, a pen experiment's keys, a
//! graph's `[run] set`, Python's keyword arguments and the system configs' own `set`.
//!
//! - [`Assignment`] / [`parse_assignment`]: the text `KEY=VALUE`, split and checked once.
//! - [`named_first`] / [`split_named`]: a named parameter set ([`NAMED_SET`], `params`)
//!   applies before every other key, whatever their order.
//! - One parser per value type ([`parse_bool`], [`parse_real`], [`parse_count`],
//!   [`parse_choice`]), used by the lcs parameter table ([`crate::config::PARAMS`]) and by
//!   the experiment tables built on [`Key`].
//! - [`Key`]: one row of a settings table, its name, value type, range and setter;
//!   [`apply`] finds the row, parses the value as its type, checks the range and sets it.
//! - [`KeyError`]: every failure, naming the key, the value and the valid keys.
//!
//! ```
//! use lcs::settings::{apply, Key, KeyError};
//!
//! #[derive(Default)]
//! struct Run { trials: u64, fast: bool }
//! const KEYS: &[Key<Run>] = &[
//!     Key::int("trials", 1, 100, lcs::setter!(|n| trials = n)),
//!     Key::flag("fast", lcs::setter!(|b| fast = b)),
//! ];
//! let mut run = Run::default();
//! assert!(apply(KEYS, &mut run, "trials", "20")?);
//! assert!(apply(KEYS, &mut run, "fast", "on")?);
//! assert_eq!((run.trials, run.fast), (20, true));
//! assert!(!apply(KEYS, &mut run, "slow", "1")?); // not a key of this table
//! let e = apply(KEYS, &mut run, "trials", "0").unwrap_err();
//! assert_eq!(e.to_string(), "bad value '0' for 'trials': must be an integer in 1..=100");
//! # Ok::<(), KeyError>(())
//! ```

/// The key of a named parameter set: applied before every other key.
pub const NAMED_SET: &str = "params";

/// Why a setting could not be applied.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// The key names no parameter of the experiment (or system).
    #[error("unknown parameter '{key}' for {experiment}; valid keys: {}", valid.join(", "))]
    UnknownKey {
        /// Experiment (or system) name.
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

impl KeyError {
    /// A [`KeyError::BadValue`].
    pub fn bad(key: &str, value: &str, reason: impl Into<String>) -> KeyError {
        KeyError::BadValue { key: key.to_string(), value: value.to_string(), reason: reason.into() }
    }

    /// A system config's error on `key = value` as a key error: the config's own message is
    /// the reason (it names the field and its allowed range).
    pub fn from_config(key: &str, value: &str, e: crate::ConfigError) -> KeyError {
        KeyError::bad(key, value, e.to_string())
    }
}

/// One `KEY=VALUE`, the key lower-cased and both trimmed.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Assignment {
    /// Parameter name (lower case).
    pub key: String,
    /// Value as written (trimmed).
    pub value: String,
}

impl std::str::FromStr for Assignment {
    type Err = KeyError;
    fn from_str(s: &str) -> Result<Self, KeyError> {
        let (key, value) = parse_assignment(s)?;
        Ok(Assignment { key, value })
    }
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

/// Whether `key` names the named parameter set (case-insensitive).
pub fn is_named_set(key: &str) -> bool {
    key.trim().eq_ignore_ascii_case(NAMED_SET)
}

/// `items` split into the named parameter sets and the rest, each in their order.
pub fn split_named<T>(items: &[T], key: impl Fn(&T) -> &str) -> (Vec<&T>, Vec<&T>) {
    items.iter().partition(|i| is_named_set(key(i)))
}

/// `items` with every named parameter set moved to the front, the rest in their order: a
/// set is applied before the other keys, so those override it.
pub fn named_first<T: Clone>(items: &[T], key: impl Fn(&T) -> &str) -> Vec<T> {
    let (sets, rest) = split_named(items, key);
    sets.into_iter().chain(rest).cloned().collect()
}

/// A truth value: `true`/`on`/`yes`/`1` or `false`/`off`/`no`/`0`, any case.
pub fn parse_bool(text: &str) -> Option<bool> {
    match text.trim().to_ascii_lowercase().as_str() {
        "true" | "on" | "yes" | "1" => Some(true),
        "false" | "off" | "no" | "0" => Some(false),
        _ => None,
    }
}

/// A real number (any that Rust's `f64` parser reads, infinities and NaN included: ranges
/// are checked apart); the error is the parser's.
pub fn parse_real(text: &str) -> Result<f64, String> {
    text.trim().parse().map_err(|e: std::num::ParseFloatError| e.to_string())
}

/// A whole number >= 0; the error is the parser's.
pub fn parse_count(text: &str) -> Result<u64, String> {
    text.trim().parse().map_err(|e: std::num::ParseIntError| e.to_string())
}

/// The name among `names` that `text` spells (trimmed, quotes dropped, any case).
pub fn parse_choice(text: &str, names: &[&'static str]) -> Option<&'static str> {
    let t = text.trim().trim_matches('"');
    names.iter().copied().find(|n| n.eq_ignore_ascii_case(t))
}

/// The interval of a real-valued key: `lo` (excluded when `open_lo`) up to `hi` (included;
/// infinite: no upper bound).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Interval {
    /// The lower bound.
    pub lo: f64,
    /// Whether `lo` itself is excluded.
    pub open_lo: bool,
    /// The upper bound, included (`f64::INFINITY`: none).
    pub hi: f64,
}

impl Interval {
    /// `[lo, hi]`.
    pub const fn closed(lo: f64, hi: f64) -> Interval {
        Interval { lo, open_lo: false, hi }
    }
    /// `(lo, hi]`.
    pub const fn open_closed(lo: f64, hi: f64) -> Interval {
        Interval { lo, open_lo: true, hi }
    }
    /// `>= lo`.
    pub const fn at_least(lo: f64) -> Interval {
        Interval { lo, open_lo: false, hi: f64::INFINITY }
    }
    /// `> lo`.
    pub const fn above(lo: f64) -> Interval {
        Interval { lo, open_lo: true, hi: f64::INFINITY }
    }
    /// Whether `x` (finite) lies in it.
    pub fn contains(&self, x: f64) -> bool {
        x.is_finite() && (if self.open_lo { x > self.lo } else { x >= self.lo }) && x <= self.hi
    }
}

impl std::fmt::Display for Interval {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (self.hi.is_finite(), self.open_lo) {
            (true, true) => write!(f, "in ({}, {}]", self.lo, self.hi),
            (true, false) => write!(f, "in [{}, {}]", self.lo, self.hi),
            (false, true) => write!(f, "> {}", self.lo),
            (false, false) => write!(f, ">= {}", self.lo),
        }
    }
}

/// What a setter makes of a value it was handed: `Err` is the reason it refuses it.
pub type SetResult = Result<(), String>;

/// A key's value type, its range and what sets it on a `T`: the engine parses and checks
/// the value, the setter receives it typed.
pub enum Setter<T> {
    /// A whole number in `lo..=hi`.
    Int {
        /// Smallest allowed.
        lo: u64,
        /// Largest allowed.
        hi: u64,
        /// Sets it.
        set: fn(&mut T, u64) -> SetResult,
    },
    /// A real number in `range`; `what` names it in errors (`a number`, `a factor`, ...).
    Real {
        /// The allowed values.
        range: Interval,
        /// What the number is, for the error message.
        what: &'static str,
        /// Sets it.
        set: fn(&mut T, f64) -> SetResult,
    },
    /// A truth value ([`parse_bool`]).
    Bool(fn(&mut T, bool) -> SetResult),
    /// One of `names` (any case); the setter receives the name as listed.
    Choice(&'static [&'static str], fn(&mut T, &'static str) -> SetResult),
    /// Free text (trimmed), parsed by the setter; `allowed` says what it takes.
    Text {
        /// What the text may be, for the docs.
        allowed: &'static str,
        /// Parses and sets it.
        set: fn(&mut T, &str) -> SetResult,
    },
}

impl<T> Setter<T> {
    /// What the key takes, as the error of a bad value says it.
    pub fn allowed(&self) -> String {
        match self {
            Setter::Int { lo, hi, .. } => format!("must be an integer in {lo}..={hi}"),
            Setter::Real { range, what, .. } => format!("must be {what} {range}"),
            Setter::Bool(_) => "must be true or false".into(),
            Setter::Choice(names, _) => format!("must be one of: {}", names.join(", ")),
            Setter::Text { allowed, .. } => format!("must be {allowed}"),
        }
    }

    /// Parses `value` as this key's type, checks its range and sets it on `target`.
    fn set(&self, target: &mut T, value: &str) -> SetResult {
        let refused = || self.allowed();
        match self {
            Setter::Int { lo, hi, set } => match parse_count(value) {
                Ok(n) if (*lo..=*hi).contains(&n) => set(target, n),
                _ => Err(refused()),
            },
            Setter::Real { range, set, .. } => match parse_real(value) {
                Ok(x) if range.contains(x) => set(target, x),
                _ => Err(refused()),
            },
            Setter::Bool(set) => parse_bool(value).ok_or_else(refused).and_then(|b| set(target, b)),
            Setter::Choice(names, set) => parse_choice(value, names).ok_or_else(refused).and_then(|n| set(target, n)),
            Setter::Text { set, .. } => set(target, value.trim()),
        }
    }
}

/// A setter that stores the typed value in a field: `setter!(|n| trials = n as usize)` is
/// `|t, n| { t.trials = n as usize; Ok(()) }`, for the rows of a settings table.
#[macro_export]
macro_rules! setter {
    (|$v:ident| $($field:ident).+ = $value:expr) => {
        |t, $v| {
            t.$($field).+ = $value;
            Ok(())
        }
    };
}

/// One row of a settings table: the key (lower case) and its [`Setter`].
pub struct Key<T> {
    /// The key.
    pub name: &'static str,
    /// Its type, range and setter.
    pub setter: Setter<T>,
}

impl<T> Key<T> {
    /// A whole number in `lo..=hi`.
    pub const fn int(name: &'static str, lo: u64, hi: u64, set: fn(&mut T, u64) -> SetResult) -> Key<T> {
        Key { name, setter: Setter::Int { lo, hi, set } }
    }
    /// A real number in `range`, `what` naming it in errors.
    pub const fn real(
        name: &'static str,
        range: Interval,
        what: &'static str,
        set: fn(&mut T, f64) -> SetResult,
    ) -> Key<T> {
        Key { name, setter: Setter::Real { range, what, set } }
    }
    /// A truth value.
    pub const fn flag(name: &'static str, set: fn(&mut T, bool) -> SetResult) -> Key<T> {
        Key { name, setter: Setter::Bool(set) }
    }
    /// One of `names`.
    pub const fn choice(
        name: &'static str,
        names: &'static [&'static str],
        set: fn(&mut T, &'static str) -> SetResult,
    ) -> Key<T> {
        Key { name, setter: Setter::Choice(names, set) }
    }
    /// Free text the setter parses; `allowed` says what it takes.
    pub const fn text(name: &'static str, allowed: &'static str, set: fn(&mut T, &str) -> SetResult) -> Key<T> {
        Key { name, setter: Setter::Text { allowed, set } }
    }
}

/// The keys of a table, in its order.
pub fn names<T>(keys: &[Key<T>]) -> impl Iterator<Item = &'static str> + '_ {
    keys.iter().map(|k| k.name)
}

/// Sets `key` (matched case-insensitively) to `value` on `target` through the table `keys`:
/// `Ok(false)` when the table has no such key (the caller tries its other keys or reports
/// it unknown), a [`KeyError::BadValue`] naming the key, the value and what is allowed when
/// the value does not parse, is out of range or is refused by the setter.
pub fn apply<T>(keys: &[Key<T>], target: &mut T, key: &str, value: &str) -> Result<bool, KeyError> {
    let Some(k) = keys.iter().find(|k| k.name.eq_ignore_ascii_case(key.trim())) else {
        return Ok(false);
    };
    k.setter.set(target, value).map_err(|reason| KeyError::bad(k.name, value.trim(), reason))?;
    Ok(true)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, Default, PartialEq)]
    struct T {
        n: u64,
        x: f64,
        b: bool,
        c: &'static str,
        s: String,
    }

    const KEYS: &[Key<T>] = &[
        Key::int("n", 1, 10, crate::setter!(|n| n = n)),
        Key::real("x", Interval::open_closed(0.0, 1.0), "a rate", crate::setter!(|x| x = x)),
        Key::flag("b", crate::setter!(|b| b = b)),
        Key::choice("c", &["after", "before"], crate::setter!(|c| c = c)),
        Key::text("s", "a word without digits", word),
    ];

    fn word(t: &mut T, s: &str) -> SetResult {
        if s.contains(|c: char| c.is_ascii_digit()) {
            return Err("a word without digits".into());
        }
        t.s = s.to_string();
        Ok(())
    }

    fn reason(key: &str, value: &str) -> String {
        match apply(KEYS, &mut T::default(), key, value) {
            Err(KeyError::BadValue { key: k, value: v, reason }) => {
                assert_eq!((k.as_str(), v.as_str()), (key.to_ascii_lowercase().as_str(), value.trim()));
                reason
            }
            other => panic!("{key}={value}: expected BadValue, got {other:?}"),
        }
    }

    #[test]
    fn each_value_type_parses_and_sets() {
        let mut t = T::default();
        for (k, v) in [("N", " 7 "), ("x", "1"), ("b", "Yes"), ("c", "\"BEFORE\""), ("s", " word ")] {
            assert!(apply(KEYS, &mut t, k, v).unwrap(), "{k}");
        }
        assert_eq!(t, T { n: 7, x: 1.0, b: true, c: "before", s: "word".into() });
        for (text, want) in [("on", true), ("1", true), ("FALSE", false), ("off", false), ("no", false)] {
            assert_eq!(parse_bool(text), Some(want), "{text}");
        }
        assert_eq!(parse_bool("maybe"), None);
        assert!(parse_real("1e-3").unwrap() == 1e-3 && parse_real("x").is_err());
        assert!(parse_count("12").unwrap() == 12 && parse_count("-1").is_err());
        assert_eq!(parse_choice(" Roulette ", &["random", "roulette"]), Some("roulette"));
    }

    #[test]
    fn bad_values_name_key_value_and_what_is_allowed() {
        assert_eq!(reason("n", "0"), "must be an integer in 1..=10");
        assert_eq!(reason("n", "2.5"), "must be an integer in 1..=10");
        assert_eq!(reason("x", "0"), "must be a rate in (0, 1]");
        assert_eq!(reason("x", "inf"), "must be a rate in (0, 1]");
        assert_eq!(reason("b", "maybe"), "must be true or false");
        assert_eq!(reason("c", "during"), "must be one of: after, before");
        assert_eq!(reason("s", "w0rd"), "a word without digits");
        let e = apply(KEYS, &mut T::default(), "x", "nan").unwrap_err().to_string();
        assert_eq!(e, "bad value 'nan' for 'x': must be a rate in (0, 1]");
        assert_eq!(Interval::at_least(0.0).to_string(), ">= 0");
        assert_eq!(Interval::above(0.0).to_string(), "> 0");
        assert_eq!(Interval::closed(0.01, 1000.0).to_string(), "in [0.01, 1000]");
    }

    #[test]
    fn unknown_keys_are_left_to_the_caller_and_list_the_valid_ones() {
        let mut t = T::default();
        assert!(!apply(KEYS, &mut t, "bogus", "1").unwrap());
        assert_eq!(t, T::default());
        let e = KeyError::UnknownKey {
            experiment: "demo".into(),
            key: "bogus".into(),
            valid: names(KEYS).map(String::from).collect(),
        };
        assert_eq!(e.to_string(), "unknown parameter 'bogus' for demo; valid keys: n, x, b, c, s");
    }

    #[test]
    fn assignments_split_once_and_refuse_empty_sides() {
        let a: Assignment = " Beta = 0.85 ".parse().unwrap();
        assert_eq!(a, Assignment { key: "beta".into(), value: "0.85".into() });
        assert_eq!(parse_assignment("sim.monitor.query_s=[0.3,0.4]").unwrap().1, "[0.3,0.4]");
        assert_eq!(parse_assignment("a=b=c").unwrap(), ("a".into(), "b=c".into()));
        for bad in ["beta", "=3", "beta=", " = "] {
            assert_eq!(parse_assignment(bad), Err(KeyError::BadOverride(bad.into())), "{bad}");
        }
    }

    #[test]
    fn named_set_goes_first_the_rest_keep_their_order() {
        let items = ["beta=0.1", "params=thesis-table", "nu=2", "PARAMS=xcs-c-1.1", "beta=0.3"];
        let first = named_first(&items, |s| s.split('=').next().unwrap_or(""));
        assert_eq!(first, ["params=thesis-table", "PARAMS=xcs-c-1.1", "beta=0.1", "nu=2", "beta=0.3"]);
        let (sets, rest) = split_named(&items, |s| s.split('=').next().unwrap_or(""));
        assert_eq!((sets.len(), rest.len()), (2, 3));
        assert!(is_named_set(" Params ") && !is_named_set("param"));
    }
}
