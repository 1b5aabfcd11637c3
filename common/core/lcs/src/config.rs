//! Configuration: one struct per system ([`ZcsConfig`], [`XcsConfig`],
//! [`TcsConfig`], [`XtcsConfig`]) with the defaults of lcs.md, TOML loading
//! with case-insensitive keys, `key=value` overrides and validation.
//!
//! Each struct holds only the parameters its system uses, so a key that
//! means nothing to a system (e.g. `theta_ga` in a ZCS file) is an error.

use crate::settings;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// A configuration error; every variant names the field involved.
#[derive(Debug, Error, Clone, PartialEq)]
pub enum ConfigError {
    /// A value outside its allowed range.
    #[error("parameter `{field}` = {value} is out of range: allowed {allowed}")]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// The offending value, rendered.
        value: String,
        /// The allowed range, rendered.
        allowed: &'static str,
    },
    /// A key that is not a parameter of this system.
    #[error("unknown parameter `{key}`; known: {known}")]
    UnknownKey {
        /// The key as given.
        key: String,
        /// The known keys, comma separated.
        known: String,
    },
    /// A value that does not parse as the field's type.
    #[error("parameter `{field}`: cannot parse {value:?}: {reason}")]
    BadValue {
        /// Field name.
        field: &'static str,
        /// The text given.
        value: String,
        /// Why it failed.
        reason: String,
    },
    /// A `--set` item without `=`.
    #[error("override {0:?} is not of the form key=value")]
    BadOverride(String),
    /// The TOML text itself is malformed or has a wrong-typed value.
    #[error("config TOML: {0}")]
    Toml(String),
    /// A `params` value that names no parameter set of this system.
    #[error("unknown parameter set `{name}`; known: {known}")]
    UnknownParamSet {
        /// The name as given.
        name: String,
        /// The known sets, comma separated (or a sentence when the system has none).
        known: String,
    },
    /// Two keys that differ only in case.
    #[error("parameter `{0}` given twice (keys are case-insensitive)")]
    Duplicate(String),
}

/// Explore policy for choosing an action.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Explore {
    /// Uniform over the actions present in \[M\].
    Random,
    /// Proportional to the action's value (summed strength, or prediction).
    Roulette,
    /// The best action, ties broken at random.
    Deterministic,
    /// ε-greedy, drawn per step: with probability `p_explore` an action uniformly among those
    /// present in \[M\], else the best one (ties at random). xcsf's explore steps
    /// (`xcs_rl_decision`: `rand_uniform(0, 1) < P_EXPLORE` gives `pa_rand_action`, a random
    /// action among those in \[M\], else `pa_best_action`). Not the study's: an option.
    Epsilon,
}

/// The default of `p_explore`: xcsf's `P_EXPLORE` default, 0.9 (its Python README: "xcs.P_EXPLORE
/// = 0.9 # probability of exploring vs. exploiting in a multistep trial"). Used only under
/// `explore = epsilon`, which no default or named set selects.
pub const P_EXPLORE_DEFAULT: f64 = 0.9;

/// [`P_EXPLORE_DEFAULT`] (serde's default of a saved state without the key).
pub(crate) fn p_explore_default() -> f64 {
    P_EXPLORE_DEFAULT
}

/// Whether `p` is [`P_EXPLORE_DEFAULT`] (saved states leave it out then).
pub(crate) fn is_p_explore_default(p: &f64) -> bool {
    *p == P_EXPLORE_DEFAULT
}

/// ZCS: how a deterministic (greedy) decision picks the action from \[M\].
///
/// The study (section 2.4, thesis.txt line 423) runs ZCS at the end of training in Bull and
/// Hurst's "deterministic mode", in which "actions are chosen based deterministically on their
/// strengths rather than by the use of the roulette wheel"; the roulette it replaces is "roulette
/// selection on the strengths of the classifiers in \[M\] ... such that classifiers of higher
/// strength are more likely to be selected" (section 2.2, line 375). Made greedy, that wheel can
/// be read two ways: the action with the largest summed strength (lcs.md's reading, the
/// default), or the action of the single strongest classifier of \[M\].
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Greedy {
    /// The action whose advocates' strengths sum highest (lcs.md), ties at random.
    #[default]
    Sum,
    /// The action of the strongest classifier in \[M\], ties at random.
    Strongest,
}

/// GA parent selection.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Selection {
    /// Roulette wheel on fitness (or strength).
    Roulette,
    /// Tournament over a fraction `tournament_size` of the set's numerosity.
    Tournament,
}

/// XCS: what a trial cut off at the step limit does to its last \[A\].
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum CutOff {
    /// Updated toward the step's reward like the set of any last step: lcs.md's "\[A\] with
    /// P = r on the step a trial ends", a step limit being one way a trial ends.
    Terminal,
    /// Left as it is: the cut-off step's state was not terminal, so there is no target for
    /// it. Butz & Wilson's XCS code ends a trial at the step limit this way.
    Drop,
}

/// XCS / X-TCS: how a GA child's ternary condition mutates.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Mutation {
    /// Free mutation (the default of the XCS code the study ran, XCS-C 1.1): a specified
    /// allele becomes the other bit or `#`, a `#` becomes 0 or 1, with equal chance; the
    /// child need not match the current input.
    Free,
    /// Niche mutation: an allele toggles between `#` and the current input's bit, so the
    /// child still matches the input its set matched.
    Niche,
}

/// XCS: the set the GA runs in (selects parents from, and times by its mean time stamp).
///
/// The study (thesis.txt 1425): "In the version of XCS used in this chapter, the GA is
/// restricted in its choice of parents to \[A\] rather than \[M\], as first detailed in
/// \[Wilson1998\]." Wilson 1995's XCS ran it in \[M\]; that is the option.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GaSet {
    /// The action set (the study's, Butz & Wilson 2001's and XCS-C's): \[A\]-1 after its
    /// update, the last \[A\] at the end of a trial.
    Action,
    /// The match set the action set was formed from (Wilson 1995): \[M\]-1, the last \[M\].
    Match,
}

/// XCS / X-TCS: where a GA child's prediction and error come from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum OffspringInit {
    /// Copied from the parent (the parents' means after crossover), then the error times
    /// `offspring_error_factor` (Butz & Wilson 2001's pseudo-code).
    Parents,
    /// XCS-C 1.1's initialisation mode 3: prediction = the reward the code hands its GA,
    /// error = the numerosity-weighted mean error of the set the GA ran in.
    Reward,
}

/// TCS: how a split of \[A\] into continue/drop is decided.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DropChoice {
    /// The strongest member of \[A\] decides (the thesis's setting); ties at random.
    Strongest,
    /// A member drawn by roulette on strength decides.
    Roulette,
}

/// X-TCS: what a continue/drop split is decided on.
///
/// The study, section 5.2 (thesis.txt line 2052): "Rather than basing the drop decision on
/// the fitness of the classifiers in drop and continue sets, X-TCS uses the values in the
/// prediction array. In this way the drop decision is reward-based as is the fitness-based
/// decision in TCS." The decision is still the one of section 3.2.6 (line 1137: "If some
/// classifiers are in \[drop\], and some are in \[continue\], a decision must be made on
/// whether to continue or terminate the current action"); only what it is based on
/// changes. Which prediction array the text does not say.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum DropDecision {
    /// The fitness-weighted mean prediction of \[drop\] against that of \[continue\] (each
    /// set's prediction-array value for the running action); the higher wins, a tie goes
    /// to continue. lcs.md's reading.
    Sets,
    /// The prediction array over the actions of the match set of the current sample (the
    /// classifiers of \[P\] that match it; no covering): drop wins when another action
    /// has a higher value than the running one, so the action goes on while it stays the
    /// best valued (a tie goes to continue).
    Array,
}

/// A parameter type: parse from text and check against a range.
trait Param: Sized + std::fmt::Display {
    /// The values the type takes whatever the range (enumerations, flags), if it says.
    const ALLOWED: Option<&'static str> = None;
    fn parse_param(field: &'static str, s: &str) -> Result<Self, ConfigError>;
    fn check(&self, field: &'static str, range: Range) -> Result<(), ConfigError>;
}

/// Allowed ranges.
#[derive(Clone, Copy)]
enum Range {
    Any,
    /// [0, 1]
    Unit,
    /// (0, 1]
    OpenUnit,
    /// >= 0
    NonNeg,
    /// > 0
    Positive,
    /// integer >= 1
    AtLeastOne,
}

/// The allowed values of a parameter of type `T` in `range`, rendered.
const fn allowed<T: Param>(range: Range) -> &'static str {
    match T::ALLOWED {
        Some(s) => s,
        None => range.text(),
    }
}

impl Range {
    const fn text(self) -> &'static str {
        match self {
            Range::Any => "any finite value",
            Range::Unit => "[0, 1]",
            Range::OpenUnit => "(0, 1]",
            Range::NonNeg => ">= 0",
            Range::Positive => "> 0",
            Range::AtLeastOne => ">= 1",
        }
    }
    fn ok(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Range::Any => true,
                Range::Unit => (0.0..=1.0).contains(&v),
                Range::OpenUnit => v > 0.0 && v <= 1.0,
                Range::NonNeg => v >= 0.0,
                Range::Positive => v > 0.0,
                Range::AtLeastOne => v >= 1.0,
            }
    }
}

fn bad(field: &'static str, s: &str, reason: impl ToString) -> ConfigError {
    ConfigError::BadValue { field, value: s.to_string(), reason: reason.to_string() }
}

impl Param for f64 {
    fn parse_param(field: &'static str, s: &str) -> Result<Self, ConfigError> {
        settings::parse_real(s).map_err(|e| bad(field, s, e))
    }
    fn check(&self, field: &'static str, range: Range) -> Result<(), ConfigError> {
        if range.ok(*self) {
            Ok(())
        } else {
            Err(ConfigError::OutOfRange { field, value: self.to_string(), allowed: range.text() })
        }
    }
}

impl Param for usize {
    fn parse_param(field: &'static str, s: &str) -> Result<Self, ConfigError> {
        let n = settings::parse_count(s).map_err(|e| bad(field, s, e))?;
        usize::try_from(n).map_err(|e| bad(field, s, e))
    }
    fn check(&self, field: &'static str, range: Range) -> Result<(), ConfigError> {
        (*self as f64).check(field, range)
    }
}

impl Param for bool {
    const ALLOWED: Option<&'static str> = Some("true or false");
    fn parse_param(field: &'static str, s: &str) -> Result<Self, ConfigError> {
        settings::parse_bool(s).ok_or_else(|| bad(field, s, "expected true or false"))
    }
    fn check(&self, _: &'static str, _: Range) -> Result<(), ConfigError> {
        Ok(())
    }
}

impl Param for String {
    const ALLOWED: Option<&'static str> = Some("a parameter set's name");
    fn parse_param(_: &'static str, s: &str) -> Result<Self, ConfigError> {
        Ok(s.trim().trim_matches('"').to_string())
    }
    fn check(&self, _: &'static str, _: Range) -> Result<(), ConfigError> {
        Ok(())
    }
}

macro_rules! enum_param {
    ($t:ty, $($name:literal => $v:expr),+) => {
        impl Param for $t {
            const ALLOWED: Option<&'static str> = Some(concat!("one of:", $(" ", $name),+));
            fn parse_param(field: &'static str, s: &str) -> Result<Self, ConfigError> {
                match settings::parse_choice(s, &[$($name),+]) {
                    $(Some($name) => Ok($v),)+
                    _ => Err(bad(field, s, concat!("expected one of:", $(" ", $name),+))),
                }
            }
            fn check(&self, _: &'static str, _: Range) -> Result<(), ConfigError> {
                Ok(())
            }
        }
        impl std::fmt::Display for $t {
            fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
                $(if *self == $v { return f.write_str($name); })+
                Ok(())
            }
        }
    };
}
enum_param!(Explore, "random" => Explore::Random, "roulette" => Explore::Roulette, "deterministic" => Explore::Deterministic, "epsilon" => Explore::Epsilon);
enum_param!(Greedy, "sum" => Greedy::Sum, "strongest" => Greedy::Strongest);
enum_param!(Selection, "roulette" => Selection::Roulette, "tournament" => Selection::Tournament);
enum_param!(DropChoice, "strongest" => DropChoice::Strongest, "roulette" => DropChoice::Roulette);
enum_param!(DropDecision, "sets" => DropDecision::Sets, "array" => DropDecision::Array);
enum_param!(CutOff, "terminal" => CutOff::Terminal, "drop" => CutOff::Drop);
enum_param!(Mutation, "free" => Mutation::Free, "niche" => Mutation::Niche);
enum_param!(OffspringInit, "parents" => OffspringInit::Parents, "reward" => OffspringInit::Reward);
enum_param!(GaSet, "action" => GaSet::Action, "match" => GaSet::Match);

/// The key of a `key=value` item (all of it when there is no `=`).
fn settings_key(item: &str) -> &str {
    item.split_once('=').map_or(item, |(k, _)| k)
}

/// Lower-cases every key of a TOML table, rejecting case-only duplicates.
fn lowercase_keys(t: toml::Table) -> Result<toml::Table, ConfigError> {
    let mut out = toml::Table::new();
    for (k, v) in t {
        let lk = k.to_ascii_lowercase();
        if out.insert(lk.clone(), v).is_some() {
            return Err(ConfigError::Duplicate(lk));
        }
    }
    Ok(out)
}

/// What a config key is: its name (the field's), what it means and the values it takes.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ParamInfo {
    /// The key, which is also the field's name.
    pub key: &'static str,
    /// What it means (one line).
    pub doc: &'static str,
    /// Its allowed range, rendered (`[0, 1]`, `> 0`, ...); enumerations list their values.
    pub allowed: &'static str,
}

/// Declares every parameter once: its key (= field), type, range and meaning. It defines
/// [`PARAMS`] and the lookups `param_type!`, `param_range!` and `param_doc!` that
/// `config_struct!` builds each system's struct, `set`, `get` and `validate` from.
macro_rules! params {
    ($( #[doc = $doc:literal] $field:ident : $ty:ty, $range:expr; )+) => {
        /// Every parameter of every system, in one table: the keys `set`, `get`, TOML files and
        /// `--set` take, the ranges `validate` checks, and the list in `docs/lcs.md`.
        pub const PARAMS: &[ParamInfo] = &[
            $( ParamInfo { key: stringify!($field), doc: $doc, allowed: allowed::<$ty>($range) }, )+
        ];
        macro_rules! param_type { $( ($field) => { $ty }; )+ }
        macro_rules! param_range { $( ($field) => { $range }; )+ }
        macro_rules! param_doc { $( ($field) => { $doc }; )+ }
    };
}

/// A system's config struct over parameters declared in [`params!`], each with this
/// system's default, in the order of its file and saved-state keys.
macro_rules! config_struct {
    (
        $(#[doc = $sdoc:literal])+
        $name:ident { $( $field:ident = $default:expr, )+ }
        param_sets = $sets:expr $(, check = $check:path)? $(,)?
    ) => {
        $(#[doc = $sdoc])+
        #[derive(Clone, Debug, PartialEq, Deserialize)]
        #[serde(default, deny_unknown_fields)]
        pub struct $name {
            $( #[doc = param_doc!($field)] pub $field: param_type!($field), )+
        }

        // As `derive(Serialize)` writes it (every field in order), but for the keys
        // `recorded` leaves out, so records of runs without an option stay as they were.
        impl Serialize for $name {
            fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
                use serde::ser::SerializeStruct;
                let mut st = s.serialize_struct(stringify!($name), Self::KEYS.len())?;
                $(
                    if self.recorded(stringify!($field)) {
                        st.serialize_field(stringify!($field), &self.$field)?;
                    } else {
                        st.skip_field(stringify!($field))?;
                    }
                )+
                st.end()
            }
        }

        impl Default for $name {
            fn default() -> Self {
                Self { $( $field: $default, )+ }
            }
        }

        impl $name {
            /// Every parameter key, in declaration order.
            pub const KEYS: &'static [&'static str] = &[$(stringify!($field)),+];

            /// Named parameter sets (`params = NAME`).
            pub const PARAM_SETS: &'static [ParamSet] = $sets;

            /// Sets every parameter of the named set (on top of the current values; keys set
            /// afterwards override it) and records its name in `params`. A system without
            /// sets has none to name: always an error saying so.
            pub fn apply_param_set(&mut self, name: &str) -> Result<(), ConfigError> {
                self.set("params", name)
            }

            /// Sets one parameter from text; `key` is matched case-insensitively.
            /// Does not validate ranges (call [`Self::validate`]).
            pub fn set(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
                let k = key.trim().to_ascii_lowercase();
                let mut value = value;
                if k == settings::NAMED_SET {
                    // The set's items first; then its own spelling of its name is recorded.
                    value = apply_set(Self::PARAM_SETS, value.trim().trim_matches('"'), |k, v| self.set(k, v))?;
                }
                $(
                    if k == stringify!($field) {
                        self.$field = <param_type!($field) as Param>::parse_param(stringify!($field), value)?;
                        return Ok(());
                    }
                )+
                Err(ConfigError::UnknownKey { key: key.to_string(), known: Self::KEYS.join(", ") })
            }
            /// Applies `key=value` overrides (as given to `--set`; a named set, `params`,
            /// first) then validates.
            pub fn apply_overrides<S: AsRef<str> + Clone>(&mut self, items: &[S]) -> Result<(), ConfigError> {
                for item in settings::named_first(items, |i| settings_key(i.as_ref())) {
                    let item = item.as_ref();
                    let (k, v) = item.split_once('=').ok_or_else(|| ConfigError::BadOverride(item.to_string()))?;
                    self.set(k, v)?;
                }
                self.validate()
            }

            /// Whether `key` goes into the config's serialised form (records, saved states,
            /// TOML): every key but `p_explore` while it is unused (`explore` is not
            /// `epsilon`) and at its default, so it comes back the same on loading.
            fn recorded(&self, key: &str) -> bool {
                key != "p_explore" || self.explore == Explore::Epsilon || self.p_explore != P_EXPLORE_DEFAULT
            }

            /// The value of one parameter as text (case-insensitive key).
            pub fn get(&self, key: &str) -> Option<String> {
                let k = key.trim().to_ascii_lowercase();
                $( if k == stringify!($field) { return Some(self.$field.to_string()); } )+
                None
            }

            /// Checks every field against its allowed range.
            pub fn validate(&self) -> Result<(), ConfigError> {
                $( Param::check(&self.$field, stringify!($field), param_range!($field))?; )+
                $( $check(self)?; )?
                Ok(())
            }

            /// Parses TOML (keys case-insensitive, unknown keys rejected,
            /// missing keys take the defaults) and validates.
            pub fn from_toml_str(s: &str) -> Result<Self, ConfigError> {
                let table: toml::Table = toml::from_str(s).map_err(|e| ConfigError::Toml(e.to_string()))?;
                let mut table = lowercase_keys(table)?;
                // A named set first, then every other key of the file on top of it.
                let named = match table.remove("params") {
                    Some(toml::Value::String(name)) if !name.is_empty() => Some(name),
                    Some(toml::Value::String(_)) | None => None,
                    Some(other) => return Err(ConfigError::Toml(format!("`params` must be a string, got {other}"))),
                };
                let mut cfg: Self = toml::Value::Table(table.clone()).try_into().map_err(|e: toml::de::Error| ConfigError::Toml(e.to_string()))?;
                if let Some(name) = named {
                    cfg = Self::default();
                    cfg.apply_param_set(&name)?;
                    for (k, v) in &table {
                        let text = match v {
                            toml::Value::String(s) => s.clone(),
                            other => other.to_string(),
                        };
                        cfg.set(k, &text)?;
                    }
                }
                cfg.validate()?;
                Ok(cfg)
            }

            /// The configuration as TOML, one `key = value` a line.
            pub fn to_toml_string(&self) -> String {
                // Plain scalars only, so serialisation cannot fail.
                toml::to_string(self).unwrap_or_default()
            }
        }

        impl SystemConfig for $name {
            fn keys() -> &'static [&'static str] {
                Self::KEYS
            }
            fn set_key(&mut self, key: &str, value: &str) -> Result<(), ConfigError> {
                self.set(key, value)
            }
            fn get_key(&self, key: &str) -> Option<String> {
                self.get(key)
            }
            fn check(&self) -> Result<(), ConfigError> {
                self.validate()
            }
        }
    };
}

params! {
    /// N: population size (ZCS, TCS: classifiers, kept constant; XCS, X-TCS: maximum summed numerosity).
    n: usize, Range::AtLeastOne;
    /// P#: probability of `#` per position when covering or creating a random ternary condition.
    p_hash: f64, Range::Unit;
    /// S0: strength of the initial classifiers (ZCS, TCS).
    s0: f64, Range::Positive;
    /// beta: learning rate.
    beta: f64, Range::OpenUnit;
    /// gamma: discount (ZCS: of the bucket passed to \[A\]-1; XCS: of max PA).
    gamma: f64, Range::Unit;
    /// tau: tax on \[M\] \ \[A\].
    tau: f64, Range::Unit;
    /// chi: crossover probability.
    chi: f64, Range::Unit;
    /// mu: mutation probability per allele (condition and action).
    mu: f64, Range::Unit;
    /// rho: GA probability per step (TCS: per action end).
    rho: f64, Range::Unit;
    /// phi: cover when the strength of \[M\] < phi x the mean strength of \[P\].
    phi: f64, Range::NonNeg;
    /// C_max: cover spread of interval conditions.
    c_max: f64, Range::OpenUnit;
    /// m: the step of interval mutation.
    mutation_step: f64, Range::Unit;
    /// Explore policy of explore trials (X-TCS never explores at random; `epsilon`: ε-greedy per step with `p_explore`, xcsf's).
    explore: Explore, Range::Any;
    /// Under `explore = epsilon`: the probability per explore step of a random action among those in \[M\] (xcsf's P_EXPLORE, default 0.9).
    p_explore: f64, Range::Unit;
    /// ZCS: the deterministic phase's action: `sum` (largest summed strength, lcs.md) or `strongest` (the strongest classifier's; thesis.txt lines 375 and 423).
    greedy: Greedy, Range::Any;
    /// sigma: reward discount rate per unit of trial time, exp(-sigma t').
    sigma: f64, Range::NonNeg;
    /// eta: pass-back discount rate per unit of action time, exp(-eta t_i).
    eta: f64, Range::NonNeg;
    /// TCS: who decides a continue/drop split (the thesis: the strongest member of \[A\]).
    drop_choice: DropChoice, Range::Any;
    /// X-TCS: what a continue/drop split is decided on: `sets` (the two sets' predictions) or `array` (the current sample's prediction array).
    drop_decision: DropDecision, Range::Any;
    /// Action time-out, s (0 = off): the action ends, its \[A\] is not carried into \[A\]-1, and a new \[M\] and \[A\] form.
    action_timeout_s: f64, Range::NonNeg;
    /// theta_GA: GA threshold on the age of the set's mean time stamp.
    theta_ga: usize, Range::Any;
    /// eps0: error below which a classifier is accurate (0.01 x the reward range).
    eps0: f64, Range::Positive;
    /// alpha: accuracy fall-off.
    alpha: f64, Range::OpenUnit;
    /// nu: accuracy exponent (5, the XCS code's; 0.1 in `thesis-table`).
    nu: f64, Range::Positive;
    /// theta_del: experience needed for the low-fitness deletion term.
    theta_del: usize, Range::Any;
    /// delta: fraction of the mean fitness below which the deletion vote is boosted.
    delta: f64, Range::Unit;
    /// p_I: initial prediction.
    p_i: f64, Range::Any;
    /// eps_I: initial error.
    eps_i: f64, Range::NonNeg;
    /// F_I: initial fitness (0.01, the XCS code's; 10 in `thesis-table`).
    f_i: f64, Range::Positive;
    /// theta_sub: experience needed to subsume.
    theta_sub: usize, Range::Any;
    /// theta_mna: distinct actions required in \[M\]; 0 = the number of actions.
    theta_mna: usize, Range::Any;
    /// GA subsumption.
    ga_subsumption: bool, Range::Any;
    /// Action-set subsumption (X-TCS: off, as it would empty the variability the drop decision relies on).
    as_subsumption: bool, Range::Any;
    /// Fitness factor of GA children (1 switches the reduction off).
    offspring_fitness_factor: f64, Range::OpenUnit;
    /// Error factor of GA children (1 switches the reduction off).
    offspring_error_factor: f64, Range::NonNeg;
    /// Where a child's prediction and error come from: `parents` or `reward` (XCS-C's mode 3).
    offspring_init: OffspringInit, Range::Any;
    /// A child's fitness starts from its parent's micro fitness F/n (XCS-C), not the macroclassifier's F.
    offspring_micro_fitness: bool, Range::Any;
    /// Tournament selection: the second parent must differ from the first (XCS-C).
    distinct_parents: bool, Range::Any;
    /// Exploit trials update \[A\]-1 and the last \[A\] (no GA); `false` is Wilson 1995's exploit without updates.
    exploit_learns: bool, Range::Any;
    /// GA mutation of ternary conditions: `free` (XCS-C's default) or `niche`.
    mutation: Mutation, Range::Any;
    /// The named parameter set applied first (see `PARAM_SETS`; empty: none).
    params: String, Range::Any;
    /// Gradient prediction update (XCSG).
    gradient: bool, Range::Any;
    /// GA parent selection.
    selection: Selection, Range::Any;
    /// Tournament size as a fraction of the set's numerosity.
    tournament_size: f64, Range::OpenUnit;
    /// XCS: the last \[A\] of a trial cut off at the step limit: `drop` (no update, no GA) or `terminal`.
    cutoff: CutOff, Range::Any;
    /// XCS: the set the GA runs in: `action` (\[A\], the study's) or `match` (\[M\], Wilson 1995).
    ga_set: GaSet, Range::Any;
}

config_struct! {
    /// ZCS parameters (defaults: Wilson 1994).
    ZcsConfig {
        n = 400, p_hash = 0.33, s0 = 20.0, beta = 0.2, gamma = 0.71, tau = 0.1, chi = 0.5, mu = 0.002, rho = 0.25,
        phi = 0.5, c_max = 0.2, mutation_step = 0.005, explore = Explore::Roulette, greedy = Greedy::Sum,
        p_explore = P_EXPLORE_DEFAULT,
    }
    param_sets = &[],
}

config_struct! {
    /// TCS parameters (defaults: the thesis's single-objective robot).
    TcsConfig {
        n = 600, p_hash = 0.33, s0 = 10.0, beta = 0.2, tau = 0.1, chi = 0.5, mu = 0.05, rho = 0.25, phi = 0.5,
        sigma = 0.1, eta = 0.7, c_max = 0.2, mutation_step = 0.005, explore = Explore::Roulette, p_explore = P_EXPLORE_DEFAULT,
        drop_choice = DropChoice::Strongest, action_timeout_s = 0.0,
    }
    param_sets = &[],
}

config_struct! {
    /// XCS parameters (defaults: the thesis's common XCS settings; eps0 = 10 is 0.01 x a reward
    /// range of 1000, see [`XcsConfig::for_reward_range`]).
    XcsConfig {
        n = 1600, beta = 0.2, gamma = 0.71, theta_ga = 25, eps0 = 10.0, alpha = 0.1, nu = 5.0, chi = 0.8, mu = 0.01,
        theta_del = 20, delta = 0.1, p_hash = 0.33, p_i = 10.0, eps_i = 0.0, f_i = 0.01, theta_sub = 20,
        theta_mna = 0, ga_subsumption = true, as_subsumption = false, offspring_fitness_factor = 0.1,
        offspring_error_factor = 0.25, offspring_init = OffspringInit::Parents, offspring_micro_fitness = false,
        distinct_parents = false, exploit_learns = true, mutation = Mutation::Free, params = String::new(),
        c_max = 0.2, mutation_step = 0.005, gradient = false, selection = Selection::Roulette,
        tournament_size = 0.4, explore = Explore::Random, cutoff = CutOff::Drop, ga_set = GaSet::Action,
        p_explore = P_EXPLORE_DEFAULT,
    }
    param_sets = &[("thesis-table", THESIS_TABLE), ("xcs-c-1.1", XCS_C_1_1)],
}

config_struct! {
    /// X-TCS parameters (defaults: the thesis's two-objective robot task).
    XtcsConfig {
        n = 2000, beta = 0.2, theta_ga = 25, eps0 = 10.0, alpha = 0.1, nu = 5.0, chi = 0.8, mu = 0.01,
        theta_del = 20, delta = 0.1, p_hash = 0.33, p_i = 10.0, eps_i = 0.0, f_i = 0.01, theta_sub = 20,
        theta_mna = 0, ga_subsumption = true, as_subsumption = false, offspring_fitness_factor = 0.1,
        offspring_error_factor = 0.25, exploit_learns = true, mutation = Mutation::Free, action_timeout_s = 0.0,
        drop_decision = DropDecision::Sets, params = String::new(), sigma = 0.05, eta = 0.1, c_max = 0.2, mutation_step = 0.005, gradient = false,
        selection = Selection::Roulette, tournament_size = 0.4, explore = Explore::Roulette,
        p_explore = P_EXPLORE_DEFAULT,
    }
    param_sets = &[("thesis-table", THESIS_TABLE)],
    check = XtcsConfig::check_explore,
}

/// The study's printed XCS parameter table where it differs from the defaults: nu = 0.1 and
/// F_I = 10 (values the XCS code the study ran does not use; lcs.md keeps them as this set).
const THESIS_TABLE: &[(&str, &str)] = &[("nu", "0.1"), ("f_i", "10")];

/// Every default of XCS-C 1.1's constants header (`xcsMacros.h`) as it ships, for users who
/// want Butz's code rather than the study's reading of it. Beside the header's values: its
/// children take the parent's micro fitness F/n with no fitness reduction (its
/// `FITNESS_REDUCTION` is 1) and no error reduction, then initialisation mode 3
/// (`DO_INITIALIZE_P_E 3`: prediction = the reward handed to the GA, error = the set's mean
/// error); tournament selection over 0.4 of \[A\] with the second parent forced different
/// (`FORCE_DIFFERENT_IN_TOURNAMENT 1`); gradient update on (`DO_GRADIENT 1`); free mutation
/// (`DO_NICHE_MUTATION 0`); 50-step trials dropped at the limit (`TELETRANSPORTATION 50`,
/// the lab's `step_limit`, which the lab sets with this set). eps0 = 0.01 x the reward range
/// is ours already; theta_mna = the number of actions (the code covers until every action is
/// present).
const XCS_C_1_1: &[(&str, &str)] = &[
    ("n", "2000"),
    ("beta", "0.2"),
    ("alpha", "0.1"),
    ("gamma", "0.95"),
    ("nu", "5"),
    ("theta_ga", "25"),
    ("chi", "0.8"),
    ("mu", "0.04"),
    ("mutation", "free"),
    ("theta_del", "20"),
    ("delta", "0.1"),
    ("p_hash", "0.6"),
    // Its header's PRE_INI 10 and PREER_INI 0 are unused: `setInitialVariables` starts every
    // covered classifier at prediction = error = payment range / 2 (500 for rewards to 1000).
    ("p_i", "500"),
    ("eps_i", "500"),
    ("f_i", "0.01"),
    ("theta_sub", "20"),
    ("theta_mna", "0"),
    ("ga_subsumption", "true"),
    ("as_subsumption", "true"),
    ("selection", "tournament"),
    ("tournament_size", "0.4"),
    ("distinct_parents", "true"),
    ("gradient", "true"),
    ("offspring_fitness_factor", "1"),
    ("offspring_micro_fitness", "true"),
    ("offspring_error_factor", "1"),
    ("offspring_init", "reward"),
    ("exploit_learns", "true"),
    ("cutoff", "drop"),
    ("explore", "random"),
];

/// What every system's config struct offers the settings engine (the lab, the pen's keys,
/// a graph's `[run] set`, Python's keyword arguments), so each caller handles any system
/// alike.
pub trait SystemConfig: Default + Clone {
    /// Every parameter key, in declaration order.
    fn keys() -> &'static [&'static str];
    /// Sets one parameter from text (case-insensitive key); ranges are checked by
    /// [`SystemConfig::check`].
    fn set_key(&mut self, key: &str, value: &str) -> Result<(), ConfigError>;
    /// One parameter as text (case-insensitive key).
    fn get_key(&self, key: &str) -> Option<String>;
    /// Checks every field against its allowed range.
    fn check(&self) -> Result<(), ConfigError>;

    /// Whether `key` is a parameter of this system.
    fn has_key(&self, key: &str) -> bool {
        self.get_key(key).is_some()
    }
    /// A copy with `key` set to `value`, checked; `self` is left as it was on error.
    fn with_checked(&self, key: &str, value: &str) -> Result<Self, ConfigError> {
        let mut c = self.clone();
        c.set_key(key, value)?;
        c.check()?;
        Ok(c)
    }
    /// The defaults with `items` (key, value) applied, a named set first, then checked.
    fn from_items(items: &[(String, String)]) -> Result<Self, ConfigError> {
        let mut c = Self::default();
        for (k, v) in settings::named_first(items, |(k, _)| k.as_str()) {
            c.set_key(&k, &v)?;
        }
        c.check()?;
        Ok(c)
    }
}

/// A named parameter set: its name and its `(key, value)` items.
pub type ParamSet = (&'static str, &'static [(&'static str, &'static str)]);

/// Looks `name` up in `sets` (case-insensitive), or names the known ones.
fn find_set(sets: &[ParamSet], name: &str) -> Result<ParamSet, ConfigError> {
    sets.iter().find(|(n, _)| n.eq_ignore_ascii_case(name.trim())).copied().ok_or_else(|| {
        ConfigError::UnknownParamSet {
            name: name.to_string(),
            known: if sets.is_empty() {
                "none (this system has no named parameter sets)".into()
            } else {
                sets.iter().map(|(n, _)| *n).collect::<Vec<_>>().join(", ")
            },
        }
    })
}

/// Sets every item of the named set through `set`; returns the set's own spelling of its name.
fn apply_set(
    sets: &[ParamSet],
    name: &str,
    mut set: impl FnMut(&str, &str) -> Result<(), ConfigError>,
) -> Result<&'static str, ConfigError> {
    let (canonical, items) = find_set(sets, name)?;
    for (k, v) in items {
        set(k, v)?;
    }
    Ok(canonical)
}

impl XcsConfig {
    /// Defaults with `eps0 = 0.01 x range` (lcs.md: eps0 = 0.01 x reward range).
    pub fn for_reward_range(range: f64) -> Self {
        XcsConfig { eps0: 0.01 * range, ..Self::default() }
    }
}
impl XtcsConfig {
    /// X-TCS never explores at random.
    fn check_explore(&self) -> Result<(), ConfigError> {
        if self.explore == Explore::Random {
            return Err(ConfigError::OutOfRange {
                field: "explore",
                value: "random".into(),
                allowed: "roulette, deterministic or epsilon (X-TCS never explores at random)",
            });
        }
        Ok(())
    }
    /// Defaults with `eps0 = 0.01 x range`.
    pub fn for_reward_range(range: f64) -> Self {
        XtcsConfig { eps0: 0.01 * range, ..Self::default() }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The key list of `docs/lcs.md`, rendered from [`PARAMS`] and the systems' keys.
    fn key_table() -> String {
        let mut s =
            String::from("| key | ZCS | XCS | TCS | X-TCS | allowed | meaning |\n|---|---|---|---|---|---|---|\n");
        for p in PARAMS {
            let has = |keys: &[&str]| if keys.contains(&p.key) { "x" } else { "" };
            let systems = [ZcsConfig::KEYS, XcsConfig::KEYS, TcsConfig::KEYS, XtcsConfig::KEYS].map(has);
            s += &format!("| `{}` | {} | {} | {} |\n", p.key, systems.join(" | "), p.allowed, p.doc.trim());
        }
        s
    }

    #[test]
    fn docs_list_every_key_as_declared() {
        for p in PARAMS {
            let used = [ZcsConfig::KEYS, XcsConfig::KEYS, TcsConfig::KEYS, XtcsConfig::KEYS]
                .iter()
                .any(|k| k.contains(&p.key));
            assert!(used, "parameter `{}` is declared but no system has it", p.key);
        }
        let docs = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../docs/lcs.md"));
        let table = key_table();
        assert!(docs.contains(&table), "docs/lcs.md's key list differs from config::PARAMS; it should read:\n{table}");
    }

    #[test]
    fn p_explore_is_recorded_only_when_used_or_set() {
        // Records and saved states of runs without the option read as they did before it.
        let d = serde_json::to_value(XcsConfig::default()).unwrap();
        assert!(d.get("p_explore").is_none() && d.get("explore").is_some());
        assert!(!XtcsConfig::default().to_toml_string().contains("p_explore"));
        let eps = XcsConfig { explore: Explore::Epsilon, ..Default::default() };
        assert_eq!(serde_json::to_value(&eps).unwrap()["p_explore"], 0.9);
        let set = ZcsConfig { p_explore: 0.25, ..Default::default() };
        let back = ZcsConfig::from_toml_str(&set.to_toml_string()).unwrap();
        assert_eq!(back, set, "a p_explore set away from its default comes back");
        assert_eq!(XcsConfig::default().get("p_explore").as_deref(), Some("0.9"));
    }

    #[test]
    fn defaults_are_lcs_md() {
        let z = ZcsConfig::default();
        assert_eq!((z.n, z.p_hash, z.s0, z.beta, z.gamma), (400, 0.33, 20.0, 0.2, 0.71));
        assert_eq!((z.tau, z.chi, z.mu, z.rho, z.phi), (0.1, 0.5, 0.002, 0.25, 0.5));
        let x = XcsConfig::default();
        assert_eq!((x.n, x.theta_ga, x.alpha, x.nu, x.chi, x.mu), (1600, 25, 0.1, 5.0, 0.8, 0.01));
        assert_eq!((x.theta_del, x.delta, x.p_i, x.eps_i, x.f_i, x.theta_sub), (20, 0.1, 10.0, 0.0, 0.01, 20));
        assert_eq!(
            (x.offspring_error_factor, x.exploit_learns, x.mutation, x.cutoff),
            (0.25, true, Mutation::Free, CutOff::Drop)
        );
        assert_eq!(
            (x.offspring_init, x.offspring_micro_fitness, x.distinct_parents),
            (OffspringInit::Parents, false, false)
        );
        assert!(x.ga_subsumption && !x.as_subsumption && !x.gradient);
        assert_eq!(x.ga_set, GaSet::Action);
        assert_eq!((x.selection, x.tournament_size, x.offspring_fitness_factor), (Selection::Roulette, 0.4, 0.1));
        let t = TcsConfig::default();
        assert_eq!(
            (t.n, t.s0, t.beta, t.sigma, t.eta, t.tau, t.chi, t.mu, t.c_max),
            (600, 10.0, 0.2, 0.1, 0.7, 0.1, 0.5, 0.05, 0.2)
        );
        let xt = XtcsConfig::default();
        assert_eq!((xt.n, xt.sigma, xt.eta, xt.explore), (2000, 0.05, 0.1, Explore::Roulette));
        assert_eq!((xt.nu, xt.f_i, xt.offspring_error_factor, xt.exploit_learns), (5.0, 0.01, 0.25, true));
        assert_eq!((xt.action_timeout_s, t.action_timeout_s), (0.0, 0.0));
        assert_eq!(xt.drop_decision, DropDecision::Sets);
        for c in [z.validate(), t.validate()] {
            c.unwrap();
        }
        x.validate().unwrap();
        xt.validate().unwrap();
    }

    #[test]
    fn set_is_case_insensitive_and_validates() {
        let mut c = XcsConfig::default();
        c.set("THETA_GA", "30").unwrap();
        c.set("Selection", "tournament").unwrap();
        c.set("gradient", "true").unwrap();
        assert_eq!((c.theta_ga, c.selection, c.gradient), (30, Selection::Tournament, true));
        c.set("GA_SET", "Match").unwrap();
        assert_eq!(c.ga_set, GaSet::Match);
        assert!(matches!(c.set("ga_set", "population"), Err(ConfigError::BadValue { field: "ga_set", .. })));
        assert!(matches!(c.set("bogus", "1"), Err(ConfigError::UnknownKey { .. })));
        assert!(matches!(c.set("beta", "x"), Err(ConfigError::BadValue { field: "beta", .. })));
        let e = c.apply_overrides(&["beta=-0.1"]).unwrap_err();
        assert!(matches!(e, ConfigError::OutOfRange { field: "beta", .. }));
        assert!(e.to_string().contains("beta") && e.to_string().contains("(0, 1]"));
        let mut c = XcsConfig::default();
        assert!(matches!(c.apply_overrides(&["p_hash=1.5"]), Err(ConfigError::OutOfRange { field: "p_hash", .. })));
        let mut c = XcsConfig::default();
        assert!(matches!(c.apply_overrides(&["n=0"]), Err(ConfigError::OutOfRange { field: "n", .. })));
        assert!(matches!(c.apply_overrides(&["n"]), Err(ConfigError::BadOverride(_))));
    }

    #[test]
    fn toml_round_trip_and_errors() {
        let c = ZcsConfig::from_toml_str("N = 300\nP_HASH = 0.5\nexplore = \"deterministic\"\n").unwrap();
        assert_eq!((c.n, c.p_hash, c.explore, c.beta), (300, 0.5, Explore::Deterministic, 0.2));
        assert!(matches!(ZcsConfig::from_toml_str("theta_ga = 3"), Err(ConfigError::Toml(_))));
        assert!(matches!(ZcsConfig::from_toml_str("n = 1\nN = 2"), Err(ConfigError::Duplicate(_))));
        assert!(matches!(ZcsConfig::from_toml_str("tau = -1.0"), Err(ConfigError::OutOfRange { field: "tau", .. })));
        let x = XcsConfig { selection: Selection::Tournament, gamma: 0.5, ..Default::default() };
        assert_eq!(XcsConfig::from_toml_str(&x.to_toml_string()).unwrap(), x);
        let t = TcsConfig::default();
        assert_eq!(TcsConfig::from_toml_str(&t.to_toml_string()).unwrap(), t);
        assert!(XtcsConfig::from_toml_str("explore = \"random\"").is_err());
    }

    #[test]
    fn system_config_applies_a_named_set_first_and_checks_every_value() {
        let items = [("nu".to_string(), "2".to_string()), ("PARAMS".to_string(), "thesis-table".to_string())];
        let c = XcsConfig::from_items(&items).unwrap();
        assert_eq!((c.nu, c.f_i, c.params.as_str()), (2.0, 10.0, "thesis-table"));
        let e = XcsConfig::from_items(&[("beta".into(), "7".into())]).unwrap_err().to_string();
        assert!(e.contains("beta") && e.contains("(0, 1]"), "{e}");
        let e = TcsConfig::from_items(&[("theta_ga".into(), "3".into())]).unwrap_err().to_string();
        assert!(e.contains("theta_ga") && e.contains("sigma, eta"), "{e}");
        let t = TcsConfig::default();
        assert!(t.has_key("S0") && !t.has_key("theta_ga"));
        assert!(t.with_checked("beta", "0").is_err());
        assert_eq!(t.with_checked("beta", "0.5").unwrap().beta, 0.5);
        assert_eq!(<ZcsConfig as SystemConfig>::keys(), ZcsConfig::KEYS);
    }

    #[test]
    fn named_parameter_sets_apply_first_and_record_their_name() {
        let mut c = XcsConfig::default();
        c.apply_overrides(&["params=Thesis-Table", "f_i=3"]).unwrap();
        assert_eq!((c.nu, c.f_i, c.params.as_str()), (0.1, 3.0, "thesis-table"));
        assert_eq!(c.get("params").as_deref(), Some("thesis-table"));
        let mut x = XcsConfig::default();
        x.set("params", "xcs-c-1.1").unwrap();
        assert_eq!((x.n, x.gamma, x.mu, x.p_hash, x.f_i, x.p_i, x.eps_i), (2000, 0.95, 0.04, 0.6, 0.01, 500.0, 500.0));
        assert!(x.gradient && x.as_subsumption && x.ga_subsumption && x.distinct_parents && x.offspring_micro_fitness);
        assert_eq!(
            (x.selection, x.tournament_size, x.mutation, x.cutoff),
            (Selection::Tournament, 0.4, Mutation::Free, CutOff::Drop)
        );
        assert_eq!(
            (x.offspring_init, x.offspring_fitness_factor, x.offspring_error_factor),
            (OffspringInit::Reward, 1.0, 1.0)
        );
        x.validate().unwrap();
        // Unknown names list the known ones; systems without sets say so.
        let e = XcsConfig::default().set("params", "xcs-2001").unwrap_err();
        assert!(matches!(&e, ConfigError::UnknownParamSet { .. }), "{e}");
        assert!(e.to_string().contains("thesis-table, xcs-c-1.1"), "{e}");
        let e = XtcsConfig::default().set("params", "xcs-c-1.1").unwrap_err().to_string();
        assert!(e.contains("known: thesis-table"), "{e}");
        let mut xt = XtcsConfig::default();
        xt.set("params", "thesis-table").unwrap();
        assert_eq!((xt.nu, xt.f_i), (0.1, 10.0));
        assert!(ZcsConfig::default().set("params", "thesis-table").unwrap_err().to_string().contains("none"));
        // A file naming a set: the set first, then the file's own keys, whatever their order.
        let f = XcsConfig::from_toml_str("nu = 2.0\nparams = \"thesis-table\"\n").unwrap();
        assert_eq!((f.nu, f.f_i, f.params.as_str()), (2.0, 10.0, "thesis-table"));
        assert_eq!(XcsConfig::from_toml_str(&f.to_toml_string()).unwrap(), f);
        assert!(XcsConfig::from_toml_str("params = \"nope\"").is_err());
    }
}
