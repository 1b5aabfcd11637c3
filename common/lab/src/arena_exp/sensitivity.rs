//! `arena-sensitivity`: how the robot results move with the modelling choices the study
//! leaves open (issue #12, arena.md): the turn model, the lamp-to-ambient ratio at the home
//! tile, the sensor sampling rate, exploit learning and an action time-out.
//!
//! One factor at a time from the defaults (arc turns, the stated lamp, 20 Hz, exploit
//! trials learning, no action time-out), each setting on xtcs-one, xtcs-two, tcs-one and
//! tcs-two with 5 runs (seeds 0..5) of the presets' own lengths. TCS has no exploit trials,
//! so the exploit-learning row is X-TCS's alone.
//!
//! *Choice*: the action time-out is 4 s, half a circle of the default arc (outer 0.30,
//! inner 0.10 m/s on a 0.26 m wheel base turn at 0.77 rad/s, so 4.1 s turn the robot round):
//! an arc held longer heads back the way it came. It also cuts a forward drive after 1.2 m,
//! under half the pen, so a drive across the pen is decided again on the way.
//!
//! The folder holds one sub-folder per setting and preset (`<setting>/<preset>/`, ordinary
//! arena run folders) and a `summary.json` whose `rows` carry each cell's figures; the
//! Markdown table is the report's.
use super::folder::{fmt_opt, write_run_folder};
use super::summary::{SensitivityRow, SensitivitySummary};
use super::{check_runs, ArenaExperiment};
use crate::experiment::{Experiment, LabError, Override, RunOptions, RunReport};

/// The presets every setting runs on.
pub const PRESETS: &[&str] = &["xtcs-one", "xtcs-two", "tcs-one", "tcs-two"];

/// The settings: a slug, what it is, its overrides, and whether TCS runs it.
pub const SETTINGS: &[(&str, &str, &[&str], bool)] = &[
    ("defaults", "defaults (arc, lamp ratio 5.1, 20 Hz, exploit learns, no action time-out)", &[], true),
    ("spin", "turns on the spot (spin)", &["sim.physics.turn=spin"], true),
    ("ratio-1", "lamp-to-ambient ratio 1 at home", &["lamp_ratio=1"], true),
    ("ratio-2.5", "lamp-to-ambient ratio 2.5", &["lamp_ratio=2.5"], true),
    ("ratio-10", "lamp-to-ambient ratio 10", &["lamp_ratio=10"], true),
    ("hz-5", "sampling at 5 Hz", &["sample_hz=5"], true),
    ("hz-10", "sampling at 10 Hz", &["sample_hz=10"], true),
    ("no-exploit-learning", "exploit trials without updates (Wilson 1995)", &["exploit_learns=false"], false),
    ("action-timeout-4s", "action time-out 4 s", &["action_timeout_s=4"], true),
];

/// `arena-sensitivity` (see the module docs).
#[derive(Debug, Clone, Default)]
pub struct SensitivityExperiment;

impl Experiment for SensitivityExperiment {
    fn name(&self) -> &str {
        "arena-sensitivity"
    }
    fn system(&self) -> &str {
        "tcs,xtcs"
    }
    fn results_version(&self) -> u32 {
        crate::report::PEN_RESULTS_VERSION
    }
    fn describe(&self) -> String {
        format!(
            "the robot results across turn model, lamp ratio, sampling rate, exploit learning and action time-out: {} settings x {} on 5 runs",
            SETTINGS.len(),
            PRESETS.join(", ")
        )
    }
    /// Overrides apply to every cell (after the setting's own keys; `params`, X-TCS's named
    /// sets, to the X-TCS cells alone).
    fn run(&self, opts: &RunOptions<'_>) -> Result<RunReport, LabError> {
        let runs = check_runs(opts.runs.unwrap_or(5))?;
        let mut cells = Vec::new();
        for (slug, what, keys, tcs_too) in SETTINGS {
            for preset in PRESETS {
                if preset.starts_with("tcs") && !tcs_too {
                    continue;
                }
                let e = ArenaExperiment::new(preset)
                    .ok_or_else(|| LabError::Other(format!("arena preset {preset} is missing")))?;
                let mut o: Vec<Override> = keys.iter().map(|k| k.parse()).collect::<Result<_, _>>()?;
                // `params` (a named set of X-TCS; TCS has none) applies to X-TCS alone.
                o.extend(opts.overrides.iter().filter(|x| x.key != "params" || !preset.starts_with("tcs")).cloned());
                cells.push((*slug, *what, *preset, e.configured(&o)?));
            }
        }
        let total = cells.len() * runs;
        let t0 = std::time::Instant::now();
        let results = crate::runner::run_indexed(
            total,
            opts.threads,
            |i| arena::run(&cells[i / runs].3, (i % runs) as u64),
            opts.progress,
        );
        let wall_s = t0.elapsed().as_secs_f64();
        let mut all = Vec::with_capacity(total);
        for (i, r) in results.into_iter().enumerate() {
            all.push(r.map_err(|e| LabError::Other(format!("arena-sensitivity job {i}: {e}")))?);
        }
        let mut rows = Vec::new();
        for (k, (slug, what, preset, cfg)) in cells.iter().enumerate() {
            let dir = opts.out_dir.join(slug).join(preset);
            let s = write_run_folder(&dir, preset, cfg, &all[k * runs..(k + 1) * runs], wall_s)?;
            rows.push(SensitivityRow {
                setting: slug.to_string(),
                what: what.to_string(),
                preset: preset.to_string(),
                pen: s.pen,
                final_figures: s.final_figures,
                runs,
            });
        }
        let md = table(&rows);
        let summary = SensitivitySummary {
            experiment: self.name().to_string(),
            runs,
            seeds: (0..runs as u64).collect(),
            wall_s,
            rows,
        };
        let md = format!("# arena-sensitivity\n\n{runs} runs per cell (seeds 0..{runs}), {wall_s:.1} s wall.\n\n{md}");
        crate::out::write_summary(&opts.out_dir, "summary.json", &summary, true, &md)?;
        let summary = crate::summary::Summary::Sensitivity(Box::new(summary));
        Ok(RunReport { out_dir: opts.out_dir.clone(), summary_md: md, summary })
    }
}

/// The one table of the report: a row per setting and preset.
pub fn table(rows: &[SensitivityRow]) -> String {
    let mut s = String::from(
        "| setting | preset | success % all / exploit / explore | failures per success (run mean ± se) | actions to goal | time to goal exploit / explore, s | optimal band, s |\n|---|---|---|---|---|---|---|\n",
    );
    for r in rows {
        let f = &r.final_figures.figures;
        let band = format!("{}–{}", fmt_opt(Some(f.optimal_band_s[0]), 1), fmt_opt(Some(f.optimal_band_s[1]), 1));
        let none = f.failure_success_ratio_runs_without_success;
        let ratio = format!(
            "{} ± {}{}",
            fmt_opt(f.failure_success_ratio_run_mean, 2),
            fmt_opt(f.failure_success_ratio_run_se, 2),
            if none > 0 { format!(" ({none} runs without a success)") } else { String::new() }
        );
        s.push_str(&format!(
            "| {} | {} | {} / {} / {} | {} | {} | {} / {} | {} |\n",
            r.what,
            r.preset,
            fmt_opt(f.success_pct_all, 1),
            fmt_opt(f.success_pct_exploit, 1),
            fmt_opt(f.success_pct_explore, 1),
            ratio,
            fmt_opt(f.actions_to_goal_mean, 1),
            fmt_opt(f.time_to_goal_exploit_s, 2),
            fmt_opt(f.time_to_goal_explore_s, 2),
            band,
        ));
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_setting_is_valid_on_its_presets() {
        for (slug, _, keys, tcs_too) in SETTINGS {
            for preset in PRESETS {
                if preset.starts_with("tcs") && !tcs_too {
                    continue;
                }
                let e = ArenaExperiment::new(preset).unwrap();
                let o: Vec<Override> = keys.iter().map(|k| k.parse().unwrap()).collect();
                let cfg = e.configured(&o).unwrap_or_else(|err| panic!("{slug} on {preset}: {err}"));
                if *slug == "action-timeout-4s" {
                    let t =
                        if preset.starts_with("tcs") { cfg.tcs.action_timeout_s } else { cfg.xtcs.action_timeout_s };
                    assert_eq!(t, 4.0);
                }
            }
        }
    }
}
