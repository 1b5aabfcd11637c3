//! Everything one grid treatment needs: the system and its config, the problem and its
//! parameters, the protocol lengths; `--set` overrides with named errors.
//!
//! # Keys
//!
//! Besides the lcs parameter names of the system (`n`, `beta`, `gamma`, ..., `explore`; see
//! lcs.md), every grid experiment accepts these experiment-level keys:
//!
//! | key | meaning | range |
//! |---|---|---|
//! | `trials` | ZCS: on-line trials; XCS: exploit trials (as many explore trials alternate) | 1..=10000000 |
//! | `scale` | multiplies `trials` (rounded, at least `window`); the report's `--scale` | (0, 100] |
//! | `runs` | independent runs, seeds 0..runs-1 (`--runs` wins over it) | 1..=10000 |
//! | `window` | trials per windowed mean and for the final figures | 1..=100000 |
//! | `deterministic_fraction` | ZCS: deterministic-phase trials as a fraction of `trials` | [0, 10] |
//! | `problem` | the problem (gridworlds.md names, e.g. `woods1e-type1`) | the ten problems |
//! | `map` | the map the problem runs on: a built-in map's name or the path of a map file | a map that fits the problem |
//! | `step_limit` | steps after which a trial is cut off; `problem` = the problem's own limit (100, 200 for Maze5em) | 1..=100000, `problem` |
//! | `cell_bits` | bits per neighbour cell (2 only where the map allows it) | 2, 3 |
//! | `move_cost` | energy per move of the problems with energy | [0, 1] |
//! | `charge_order` | `after` (the spec's: reward assessed first) or `before` | after, before |
//! | `energy_draw` | woods1e's starting energy: `uniform` (the spec's, independent draws) or `alternate` (the halves below and above 0.5 alternate, thesis.txt line 504; [`gridworld::EnergyDraw`]) | uniform, alternate |
//! | `trial_csv` | write the per-trial CSV (output only, not a parameter of the run) | true, false |
//!
//! XCS trials stop at 50 steps by default (the `TELETRANSPORTATION` constant of the XCS code
//! the study ran, gridworlds.md); ZCS keeps the problem's limit. With XCS's default `cutoff =
//! drop` the last \[A\] of a trial cut off there is not updated.
//!
//! `params = NAME` (XCS: `thesis-table`, `xcs-c-1.1`) applies a named parameter set of
//! [`lcs::XcsConfig::PARAM_SETS`] before the other keys, whatever their order on the command
//! line; the preset's own parameters (its N, P#, explore, ... as experiments.md states them)
//! are then applied again, so a set replaces defaults, not the study's per-experiment values,
//! and any other `--set` key still overrides both. `xcs-c-1.1` also sets `step_limit = 50`.
//! `params.json` records the set's name (`lcs.params`) beside every resolved value.
//!
//! `map` is how a user adds a map without recompiling: write it in the text format of
//! `common/core/gridworld/maps/*.txt` and run any grid preset on it (`--set map=my-woods.txt`).
//! The problem keeps its rules (goals, energy, key); the map must hold the tiles those rules
//! need and no others, and a malformed file is reported with its line and column.

use gridworld::{CellWidth, ChargeOrder, EnergyDraw, Map, Problem, ProblemKind};
use lcs::setter;
use lcs::settings::{self, Interval, Key, KeyError, SetResult};
use lcs::{ConfigError, XcsConfig, ZcsConfig};
use serde_json::{json, Value};

use crate::experiment::LabError;

/// XCS's step limit: the `TELETRANSPORTATION` constant (50) of the XCS code the study ran.
pub const XCS_STEP_LIMIT: u32 = 50;

/// The classifier system of a grid experiment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum GridSystem {
    /// Wilson's ZCS: on-line trials, then a deterministic phase.
    Zcs,
    /// Wilson's XCS: explore and exploit trials alternate.
    Xcs,
}

impl GridSystem {
    /// `zcs` or `xcs`.
    pub fn name(self) -> &'static str {
        match self {
            GridSystem::Zcs => "zcs",
            GridSystem::Xcs => "xcs",
        }
    }

    /// What the reported trials are: the unit of `curve.csv` and of the time course.
    pub fn reported_unit(self) -> &'static str {
        match self {
            GridSystem::Zcs => "deterministic-phase trials",
            GridSystem::Xcs => "exploit trials",
        }
    }
}

/// Experiment-level keys (besides the system's lcs parameter names), one row each: name,
/// value type and range, and what the value sets. `params` (XCS's named parameter sets) is
/// handled apart, since it re-applies the preset's values after the set.
pub const EXPERIMENT_KEYS: &[Key<Settings>] = &[
    Key::int("trials", 1, 10_000_000, setter!(|n| trials = n as usize)),
    Key::real("scale", Interval::open_closed(0.0, 100.0), NUMBER, setter!(|x| scale = x)),
    Key::int("runs", 1, 10_000, setter!(|n| runs = n as usize)),
    Key::int("window", 1, 100_000, setter!(|n| window = n as usize)),
    Key::real("deterministic_fraction", Interval::closed(0.0, 10.0), NUMBER, setter!(|x| deterministic_fraction = x)),
    Key::text("problem", "a problem of gridworlds.md", problem),
    Key::text("map", "a built-in map's name or the path of a map file", map),
    Key::text("step_limit", STEP_LIMIT_ALLOWED, step_limit),
    Key::int("cell_bits", 2, 3, setter!(|n| cell_bits = Some(n as usize))),
    Key::real("move_cost", Interval::closed(0.0, 1.0), NUMBER, setter!(|x| move_cost = Some(x))),
    Key::choice("charge_order", &["after", "after-reward", "before", "before-reward"], charge_order),
    Key::choice("energy_draw", &["uniform", "alternate"], energy_draw),
    Key::flag("trial_csv", setter!(|b| trial_csv = b)),
];

fn charge_order(s: &mut Settings, v: &str) -> SetResult {
    s.charge_order = if v.starts_with("after") { ChargeOrder::AfterReward } else { ChargeOrder::BeforeReward };
    Ok(())
}

fn energy_draw(s: &mut Settings, v: &str) -> SetResult {
    s.energy_draw = if v == "uniform" { EnergyDraw::Uniform } else { EnergyDraw::Alternate };
    Ok(())
}

const NUMBER: &str = "a number";

/// `problem`: a problem's name.
fn problem(s: &mut Settings, v: &str) -> SetResult {
    s.problem = v.parse::<ProblemKind>().map_err(|e| e.to_string())?;
    Ok(())
}

/// `map`: read once, now, so a missing or malformed file is reported at the `--set`.
fn map(s: &mut Settings, v: &str) -> SetResult {
    s.map = Some((v.to_string(), load_map(v)?));
    Ok(())
}

const STEP_LIMIT_ALLOWED: &str = "an integer in 1..=100000 or `problem` (the problem's own limit)";

/// `step_limit`: a number of steps, or `problem` for the problem's own limit.
fn step_limit(s: &mut Settings, v: &str) -> SetResult {
    if v.eq_ignore_ascii_case("problem") {
        s.step_limit = None;
        return Ok(());
    }
    let max = gridworld::problem::MAX_STEP_LIMIT;
    match settings::parse_count(v) {
        Ok(n) if (1..=u64::from(max)).contains(&n) => s.step_limit = Some(n as u32),
        _ => return Err(format!("must be an integer in 1..={max} or `problem` (the problem's own limit)")),
    }
    Ok(())
}

/// One fully specified treatment.
#[derive(Clone, Debug, PartialEq)]
pub struct Settings {
    /// Which system runs.
    pub system: GridSystem,
    /// The problem.
    pub problem: ProblemKind,
    /// The map given to `map`: the value as given (a built-in map's name or a file's path)
    /// and the map read from it at the `--set`; `None`: the problem's own map.
    pub map: Option<(String, Map)>,
    /// ZCS parameters (used when `system` is ZCS).
    pub zcs: ZcsConfig,
    /// XCS parameters (used when `system` is XCS).
    pub xcs: XcsConfig,
    /// ZCS: on-line trials; XCS: exploit trials (before `scale`).
    pub trials: usize,
    /// Multiplies `trials`.
    pub scale: f64,
    /// Independent runs.
    pub runs: usize,
    /// Window of the curves and of the final figures.
    pub window: usize,
    /// ZCS deterministic phase as a fraction of the on-line trials (0.2 in the spec).
    pub deterministic_fraction: f64,
    /// Step limit (`None`: the problem's default).
    pub step_limit: Option<u32>,
    /// Bits per cell (`None`: the system's convention, 2 where possible for ZCS, 3 for XCS).
    pub cell_bits: Option<usize>,
    /// Move cost (`None`: the problem's default).
    pub move_cost: Option<f64>,
    /// When the move cost is charged.
    pub charge_order: ChargeOrder,
    /// How woods1e draws the starting energy.
    pub energy_draw: EnergyDraw,
    /// Whether to write the per-trial CSV.
    pub trial_csv: bool,
    /// The lcs parameters the preset table set (key, value), in order: applied again after a
    /// named parameter set so that the study's per-experiment values stand.
    pub preset_lcs: Vec<(String, String)>,
}

impl Settings {
    /// A ZCS treatment with Wilson's defaults and the spec's protocol (2000 on-line trials +
    /// 20% deterministic, 10 runs, window 50).
    pub fn zcs(problem: ProblemKind) -> Settings {
        Settings { system: GridSystem::Zcs, trials: 2000, ..Settings::base(problem) }
    }

    /// An XCS treatment with the lcs.md defaults, random explore, 10 runs, window 50,
    /// 2000 exploit trials, trials cut off at 50 steps (the XCS code's limit).
    pub fn xcs(problem: ProblemKind) -> Settings {
        Settings { system: GridSystem::Xcs, trials: 2000, step_limit: Some(XCS_STEP_LIMIT), ..Settings::base(problem) }
    }

    fn base(problem: ProblemKind) -> Settings {
        Settings {
            system: GridSystem::Xcs,
            problem,
            map: None,
            zcs: ZcsConfig::default(),
            xcs: XcsConfig::default(),
            trials: 2000,
            scale: 1.0,
            runs: 10,
            window: 50,
            deterministic_fraction: 0.2,
            step_limit: None,
            cell_bits: None,
            move_cost: None,
            charge_order: ChargeOrder::AfterReward,
            energy_draw: EnergyDraw::Uniform,
            trial_csv: true,
            preset_lcs: Vec::new(),
        }
    }

    /// [`Settings::set`] as a builder, for the preset table (lcs keys are remembered, see
    /// [`Settings::preset_lcs`]).
    pub fn with(mut self, key: &str, value: &str) -> Result<Settings, LabError> {
        self.set("preset", key, value)?;
        let k = key.trim().to_ascii_lowercase();
        if self.lcs_keys().contains(&k.as_str()) {
            self.preset_lcs.push((k, value.trim().to_string()));
        }
        Ok(self)
    }

    /// The lcs parameter keys of the system.
    pub fn lcs_keys(&self) -> &'static [&'static str] {
        match self.system {
            GridSystem::Zcs => ZcsConfig::KEYS,
            GridSystem::Xcs => XcsConfig::KEYS,
        }
    }

    /// Every key `--set` accepts for this treatment.
    pub fn valid_keys(&self) -> Vec<String> {
        settings::names(EXPERIMENT_KEYS).chain(self.lcs_keys().iter().copied()).map(String::from).collect()
    }

    /// Applies one `KEY=VALUE` (key case-insensitive). `experiment` names the experiment in
    /// an unknown-key error. Ranges of the lcs parameters are checked by [`Settings::check`].
    pub fn set(&mut self, experiment: &str, key: &str, value: &str) -> Result<(), LabError> {
        let key = key.trim().to_ascii_lowercase();
        let v = value.trim();
        if settings::is_named_set(&key) && self.system == GridSystem::Xcs {
            return self.apply_param_set(v);
        }
        if settings::apply(EXPERIMENT_KEYS, self, &key, v)? {
            return Ok(());
        }
        if self.lcs_keys().contains(&key.as_str()) {
            let r = match self.system {
                GridSystem::Zcs => self.zcs.set(&key, v),
                GridSystem::Xcs => self.xcs.set(&key, v),
            };
            return r.map_err(|e| KeyError::from_config(&key, v, e).into());
        }
        Err(LabError::Key(KeyError::UnknownKey { experiment: experiment.to_string(), key, valid: self.valid_keys() }))
    }

    /// `params = NAME` (XCS): the named set, then the preset's own lcs values again, so the
    /// study's per-experiment values stand over the set's; `xcs-c-1.1` also cuts trials at
    /// XCS's step limit.
    fn apply_param_set(&mut self, name: &str) -> Result<(), LabError> {
        self.xcs.apply_param_set(name).map_err(|e| KeyError::from_config(settings::NAMED_SET, name, e))?;
        if self.xcs.params == "xcs-c-1.1" {
            self.step_limit = Some(XCS_STEP_LIMIT);
        }
        for (k, pv) in &self.preset_lcs {
            self.xcs.set(k, pv).map_err(|e| KeyError::from_config(k, pv, e))?;
        }
        Ok(())
    }

    /// Checks the whole treatment: the system's config ranges and the problem's parameters.
    pub fn check(&self) -> Result<Problem, LabError> {
        match self.system {
            GridSystem::Zcs => self.zcs.validate(),
            GridSystem::Xcs => self.xcs.validate(),
        }
        .map_err(config_error)?;
        self.problem()
    }

    /// The problem with this treatment's parameters.
    pub fn problem(&self) -> Result<Problem, LabError> {
        fn perr(key: &'static str, value: String) -> impl FnOnce(gridworld::ProblemError) -> LabError {
            move |e| LabError::Key(crate::KeyError::BadValue { key: key.into(), value, reason: e.to_string() })
        }
        let mut p = match &self.map {
            None => Problem::new(self.problem),
            Some((source, map)) => Problem::with_map(self.problem, map.clone()).map_err(|e| {
                LabError::Key(crate::KeyError::BadValue {
                    key: "map".into(),
                    value: source.clone(),
                    reason: e.to_string(),
                })
            })?,
        }
        .with_charge_order(self.charge_order)
        .with_energy_draw(self.energy_draw);
        p = match (self.cell_bits, self.system) {
            (Some(2), _) => p.with_cell_width(CellWidth::Two).map_err(perr("cell_bits", "2".into()))?,
            (Some(_), _) | (None, GridSystem::Xcs) => p,
            (None, GridSystem::Zcs) => p.with_narrowest_cell_width(),
        };
        if let Some(l) = self.step_limit {
            p = p.with_step_limit(l).map_err(perr("step_limit", l.to_string()))?;
        }
        if let Some(c) = self.move_cost {
            p = p.with_move_cost(c).map_err(perr("move_cost", c.to_string()))?;
        }
        Ok(p)
    }

    /// Trials after scaling: ZCS on-line trials, XCS exploit trials (at least the window).
    pub fn scaled_trials(&self) -> usize {
        ((self.trials as f64 * self.scale).round() as usize).max(self.window.min(self.trials)).max(1)
    }

    /// ZCS deterministic-phase trials.
    pub fn deterministic_trials(&self) -> usize {
        (self.scaled_trials() as f64 * self.deterministic_fraction).round() as usize
    }

    /// The trials the figures are reported on: the deterministic phase (ZCS; the on-line
    /// trials when the phase is empty) or the exploit trials (XCS).
    pub fn reported_trials(&self) -> usize {
        match self.system {
            GridSystem::Zcs if self.deterministic_trials() > 0 => self.deterministic_trials(),
            _ => self.scaled_trials(),
        }
    }

    /// The window of the final figures: `window`, or every reported trial when there are fewer.
    pub fn final_window(&self) -> usize {
        self.window.min(self.reported_trials()).max(1)
    }

    /// Every trial of a run.
    pub fn total_trials(&self) -> usize {
        match self.system {
            GridSystem::Zcs => self.scaled_trials() + self.deterministic_trials(),
            GridSystem::Xcs => 2 * self.scaled_trials(),
        }
    }

    /// Every parameter actually used, as JSON (the `params` of `summary.json`).
    pub fn params_json(&self, problem: &Problem) -> Value {
        let lcs: Value = match self.system {
            GridSystem::Zcs => serde_json::to_value(&self.zcs),
            GridSystem::Xcs => serde_json::to_value(&self.xcs),
        }
        .unwrap_or(Value::Null);
        let mut problem_json = serde_json::to_value(problem.params()).unwrap_or(Value::Null);
        // Only when given, so the records of runs on the built-in maps stay as they were.
        if let (Some((source, _)), Some(o)) = (&self.map, problem_json.as_object_mut()) {
            o.insert("map_source".into(), Value::String(source.clone()));
        }
        json!({
            "system": self.system.name(),
            "lcs": lcs,
            "problem": problem_json,
            "protocol": {
                "trials": self.trials,
                "scale": self.scale,
                "scaled_trials": self.scaled_trials(),
                "deterministic_trials": if self.system == GridSystem::Zcs { self.deterministic_trials() } else { 0 },
                "total_trials": self.total_trials(),
                "reported_trials": self.reported_trials(),
                "window": self.window,
                "final_window": self.final_window(),
                "runs": self.runs,
            },
        })
    }
}

/// The map named by a `map` value: a built-in map's name, else the path of a map file.
fn load_map(v: &str) -> Result<Map, String> {
    match Map::builtin(v) {
        Some(m) => Ok(m),
        None => Map::load(v).map_err(|e| match e {
            gridworld::MapError::Io { .. } => {
                let names: Vec<&str> = gridworld::map::BUILTIN_MAPS.iter().map(|(n, _)| *n).collect();
                format!("{e} (give a map file's path, or one of the built-in maps: {})", names.join(", "))
            }
            e => e.to_string(),
        }),
    }
}

/// An lcs config error found by `validate` as a lab error naming the field, its value and
/// the allowed range.
fn config_error(e: ConfigError) -> LabError {
    match &e {
        ConfigError::OutOfRange { field, value, .. } | ConfigError::BadValue { field, value, .. } => {
            LabError::Key(KeyError::from_config(field, value, e.clone()))
        }
        _ => LabError::Other(e.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lengths_follow_the_protocol() {
        let z = Settings::zcs(ProblemKind::Woods1);
        assert_eq!(
            (z.scaled_trials(), z.deterministic_trials(), z.total_trials(), z.reported_trials()),
            (2000, 400, 2400, 400)
        );
        let mut x = Settings::xcs(ProblemKind::Woods1);
        x.set("t", "scale", "0.25").unwrap();
        assert_eq!((x.scaled_trials(), x.total_trials(), x.reported_trials()), (500, 1000, 500));
    }

    #[test]
    fn keys_and_ranges() {
        let mut s = Settings::xcs(ProblemKind::Woods1);
        s.set("t", "N", "3200").unwrap();
        s.set("t", "explore", "roulette").unwrap();
        s.set("t", "charge_order", "before").unwrap();
        assert_eq!((s.xcs.n, s.xcs.explore, s.charge_order), (3200, lcs::Explore::Roulette, ChargeOrder::BeforeReward));
        assert_eq!(s.energy_draw, EnergyDraw::Uniform);
        s.set("t", "energy_draw", "alternate").unwrap();
        assert_eq!(s.problem().unwrap().energy_draw(), EnergyDraw::Alternate);
        assert!(s.set("t", "energy_draw", "halves").is_err());
        match s.set("xcs-x", "rho", "0.1") {
            // rho is a ZCS parameter, not an XCS one.
            Err(LabError::Key(crate::KeyError::UnknownKey { key, valid, experiment })) => {
                assert_eq!((key.as_str(), experiment.as_str()), ("rho", "xcs-x"));
                assert!(valid.contains(&"theta_ga".to_string()) && valid.contains(&"trials".to_string()));
            }
            other => panic!("{other:?}"),
        }
        assert!(matches!(s.set("t", "cell_bits", "4"), Err(LabError::Key(crate::KeyError::BadValue { .. }))));
        s.set("t", "beta", "1.5").unwrap();
        let e = s.check().unwrap_err().to_string();
        assert!(e.contains("beta") && e.contains("(0, 1]"), "{e}");
        let mut m = Settings::zcs(ProblemKind::Woods1emType1);
        m.set("t", "cell_bits", "2").unwrap();
        assert!(m.check().unwrap_err().to_string().contains("cell_bits"));
    }

    #[test]
    fn a_map_file_replaces_the_problems_map() {
        let dir = std::env::temp_dir().join(format!("lcsbot-settings-map-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        // Woods1's rules on a 7x7 torus with the food in a corner of the trees: farther away
        // on average than in woods1 (27/16).
        let wide = dir.join("wide-woods.txt");
        std::fs::write(&wide, "topology = toroidal\n.......\n.OOOOO.\n.OOOOO.\n.OOOOF.\n.......\n.......\n.......\n")
            .unwrap();
        let mut s = Settings::xcs(ProblemKind::Woods1);
        s.set("t", "map", wide.to_str().unwrap()).unwrap();
        let p = s.check().unwrap();
        assert_eq!(p.map().name(), "wide-woods");
        let (own, theirs) =
            (gridworld::optimum(&p).steps_mean, gridworld::optimum(&Problem::new(ProblemKind::Woods1)).steps_mean);
        assert!(own > theirs && (theirs - 27.0 / 16.0).abs() < 1e-9, "{own} vs {theirs}");
        assert_eq!(s.params_json(&p)["problem"]["map_source"], wide.to_str().unwrap());
        assert!(Settings::xcs(ProblemKind::Woods1).params_json(&Problem::new(ProblemKind::Woods1))["problem"]
            .get("map_source")
            .is_none());

        // A built-in map by name.
        let mut b = Settings::xcs(ProblemKind::Woods1eType1);
        b.set("t", "map", "woods1e").unwrap();
        assert_eq!(b.check().unwrap().map().name(), "woods1e");

        // A malformed file: the key, the file, the line and the column; nothing is set.
        let broken = dir.join("broken.txt");
        std::fs::write(&broken, "topology = toroidal\n.....\n..Z..\n").unwrap();
        let mut t = Settings::xcs(ProblemKind::Woods1);
        let e = t.set("t", "map", broken.to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains("'map'") && e.contains(&format!("{}:3:3", broken.display())), "{e}");
        assert_eq!(t.map, None);
        let e = t.set("t", "map", dir.join("absent.txt").to_str().unwrap()).unwrap_err().to_string();
        assert!(e.contains("cannot read map file") && e.contains("woods1e"), "{e}");

        // A map without the tiles the problem's rules need is refused when the treatment is checked.
        let mut u = Settings::xcs(ProblemKind::Woods1eType1);
        u.set("t", "map", wide.to_str().unwrap()).unwrap();
        let e = u.check().unwrap_err().to_string();
        assert!(e.contains("'map'") && e.contains("wide-woods"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn zcs_uses_two_bit_cells_where_the_map_allows() {
        let z = Settings::zcs(ProblemKind::Woods1eType1).check().unwrap();
        assert_eq!(z.cell_width(), CellWidth::Two);
        let m = Settings::zcs(ProblemKind::Woods1emType1).check().unwrap();
        assert_eq!(m.cell_width(), CellWidth::Three);
        let x = Settings::xcs(ProblemKind::Woods1eType1).check().unwrap();
        assert_eq!(x.cell_width(), CellWidth::Three);
    }
}
