//! The grid-world sections of `docs/reproduction.md`: [`report_sections`] (one per system,
//! each experiment rendered by [`render`]: the summary's tables and a paragraph on how far
//! the measured figures are from the optimum, [`verdict`]). The arena's counterpart is
//! [`crate::arena_exp::report`].

use super::summary::{at_optimum, GridDoc, Summary};
use crate::experiment::RunReport;
use crate::report::{Comparison, Entry, Section};

/// The renderer of grid experiments: [`super::render`] of the summary plus a paragraph on how
/// far the measured figures are from the optimum.
pub fn render(rep: &RunReport) -> String {
    let Some(doc) = rep.summary.grid() else {
        return format!(
            "(the summary of {} is not a grid summary: it reads as `{}`)\n",
            rep.out_dir.display(),
            rep.summary.kind()
        );
    };
    let mut md = super::render(&doc);
    md.push('\n');
    md.push_str(&verdict(&doc));
    md.push('\n');
    md
}

fn point_label(c: &Summary) -> String {
    c.point
        .as_ref()
        .map(|p| p.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>().join(", "))
        .filter(|s| !s.is_empty())
        .unwrap_or_else(|| "the run".into())
}

/// How far one treatment is from the optimum, in words.
fn describe(c: &Summary) -> String {
    let (s, r, so, ro) = (c.final_figures.steps_mean, c.final_figures.reward_mean, c.optimum.steps, c.optimum.reward);
    format!(
        "{:.2} steps against the optimum's {:.3} ({:+.0}%) and reward {:.0}% of the optimal {:.1}",
        s,
        so,
        100.0 * (s - so) / so,
        100.0 * r / ro,
        ro
    )
}

/// Plain sentences on the distance to the optimum, computed from the figures.
pub fn verdict(doc: &GridDoc) -> String {
    let cs = &doc.cells;
    if cs.is_empty() {
        return String::new();
    }
    let perf = |c: &Summary| Some(c.final_figures.performance).filter(|p| p.is_finite()).unwrap_or(f64::NEG_INFINITY);
    let reached = cs.iter().filter(|c| at_optimum(c)).count();
    let mut out = String::new();
    if cs.len() == 1 {
        let c = &cs[0];
        out.push_str(&format!("Measured: {}. ", describe(c)));
        out.push_str(if at_optimum(c) {
            "That is at the optimum (steps within 5%, reward within 5%).\n"
        } else {
            "It does not reach the optimum (within 5% on both).\n"
        });
    } else {
        let best = cs.iter().max_by(|a, b| perf(a).total_cmp(&perf(b))).unwrap_or(&cs[0]);
        let worst = cs.iter().min_by(|a, b| perf(a).total_cmp(&perf(b))).unwrap_or(&cs[0]);
        out.push_str(&format!(
            "{reached} of {} treatments reach the optimum (steps within 5%, reward within 5%). \
             Best by performance: {} with {} (performance {:.3}). Worst: {} with {} (performance {:.3}).\n",
            cs.len(),
            point_label(best),
            describe(best),
            perf(best),
            point_label(worst),
            describe(worst),
            perf(worst)
        ));
    }
    if !doc.ttests.is_empty() {
        let mut by_metric: Vec<(String, usize, usize)> = vec![];
        for t in &doc.ttests {
            let sig = usize::from(t.test.significant);
            match by_metric.iter_mut().find(|e| e.0 == t.metric) {
                Some(e) => {
                    e.1 += sig;
                    e.2 += 1;
                }
                None => by_metric.push((t.metric.clone(), sig, 1)),
            }
        }
        let parts: Vec<String> = by_metric.iter().map(|(m, s, n)| format!("{m} {s} of {n}")).collect();
        out.push_str(&format!("\nSignificant differences (95%, two-tailed) per metric: {}.\n", parts.join("; ")));
    }
    out
}

pub(crate) fn entry(name: &str, note: &str) -> Entry {
    Entry { experiment: name.into(), note: note.into(), render }
}

/// The grid-world sections of the report, one per system: ZCS, XCS, and XCS again with each
/// of the two other parameter sets.
pub fn report_sections() -> Vec<Section> {
    let xcs = xcs_section();
    let thesis = rerun(
        &xcs,
        "thesis-table",
        "XCS in the grid worlds with the study's printed table (params = thesis-table)",
        "The same experiments with the parameter table as the study prints it: nu = 0.1 and F_I = 10 \
         (lcs.md: values the XCS code the study ran does not use). Everything else as the defaults above, \
         exploit trials learning.",
    );
    let code = rerun(
        &xcs,
        "xcs-c-1.1",
        "XCS in the grid worlds with XCS-C 1.1's own defaults (params = xcs-c-1.1)",
        "The same experiments with every default of the constants header of Butz's XCS-C 1.1 (gamma 0.95, mu 0.04, \
         P# 0.6, tournament selection, gradient update, action-set subsumption, children initialised as its mode 3); \
         the values each experiment of the study states (N, P#, explore policy, ...) stand over the set's.",
    );
    // Run in the defaults reading only: the arm the study also ran, beside the random one.
    let mut xcs = xcs;
    xcs.entries.push(entry(
        "xcs-no-offspring-penalty@explore=roulette",
        "The N sweep without and with the offspring fitness reduction, roulette explore (the study's other arm).",
    ));
    vec![zcs_section(), xcs, thesis, code]
}

/// lcs.md: the defaults are the XCS code's where the printed table is garbled; the printed
/// table (`thesis-table`) and that code's own header (`xcs-c-1.1`) are reported beside them:
/// the XCS section's entries again with the named parameter set `set`.
fn rerun(xcs: &Section, set: &str, title: &str, intro: &str) -> Section {
    Section {
        title: title.into(),
        intro: intro.into(),
        entries: xcs
            .entries
            .iter()
            .map(|e| Entry { experiment: format!("{}@params={set}", e.experiment), ..e.clone() })
            .collect(),
        comparisons: vec![],
    }
}

/// The ZCS section.
fn zcs_section() -> Section {
    Section {
        title: "ZCS in the grid worlds".into(),
        intro: "ZCS runs its on-line trials (roulette action choice, GA on), then a deterministic phase of 20% more \
                trials (greedy, GA off, reinforcement on); the figures below are over the last window of that phase. \
                Cells are 2 bits wide where the map allows it (3 for woods1em), as in the original ZCS runs."
            .into(),
        entries: vec![
            entry("zcs-woods1-wilson", "Wilson's 1994 parameters on Woods1."),
            entry("zcs-woods1-bull", "Bull's high learning rate and low discount on Woods1."),
            entry("zcs-key-door", "Fetch the key, then the food; without the key the food is a rock."),
            entry("zcs-carry-flag", "As key-door, but food without the key ends the trial with reward 1."),
            entry("zcs-woods1e-t1", "Two goals chosen by the energy bit; no movement cost."),
            entry("zcs-woods1e-t2", "Two goals, 0.01 energy per move, charged after the reward is assessed."),
            entry(
                "zcs-woods1e-t2-chargefirst",
                "As above with the cost charged before the reward (non-Markov near e = 0.5).",
            ),
            entry("zcs-woods1e-t3-a", "Payoff proportional to the energy at the goal; the deceptive type."),
            entry("zcs-woods1e-t3-b", "Type 3 with the second parameter set."),
            entry(
                "zcs-woods1e-t3-search",
                "The search for a type-3 set optimal in both steps and reward (the study: about 1,250 sets, none).",
            ),
            entry("zcs-woods1em-t1", "Three goals (energy, maintenance, food) at three population sizes."),
            entry("zcs-sweep-beta-gamma", "Learning rate against discount on woods1e-type1."),
            entry("zcs-sweep-n-mu", "Population size against mutation rate on woods1e-type1."),
        ],
        comparisons: vec![
            Comparison {
                a: "zcs-woods1e-t2".into(),
                b: "zcs-woods1e-t2-chargefirst".into(),
                what: "charge after the reward (Markov) against charge first (non-Markov near the threshold)".into(),
            },
            Comparison {
                a: "zcs-woods1e-t3-a".into(),
                b: "zcs-woods1e-t3-b".into(),
                what: "the two type-3 parameter sets".into(),
            },
            Comparison {
                a: "zcs-woods1-wilson".into(),
                b: "zcs-woods1-bull".into(),
                what: "Wilson's against Bull's parameters".into(),
            },
        ],
    }
}

/// The XCS section (defaults reading).
fn xcs_section() -> Section {
    Section {
        title: "XCS in the grid worlds".into(),
        intro: "Explore and exploit trials alternate; the figures are over the last window of exploit trials (greedy, \
                updates on, GA off, as the study's XCS code runs them). Defaults of lcs.md: nu = 5, F_I = 0.01, \
                children's error x 0.25, free mutation, trials cut off at 50 steps without updating the last [A]. \
                Cells are 3 bits wide."
            .into(),
        entries: vec![
            entry("xcs-woods1", "The single-goal baseline."),
            entry("xcs-maze5", "Lanzi's Maze5, with and without the gradient update."),
            entry("xcs-key-door", "Key and door at two population sizes, random against roulette explore."),
            entry("xcs-carry-flag", "Carry the flag, same treatments."),
            entry("xcs-woods1e-t1", "Two goals, stepwise reward, no cost."),
            entry("xcs-woods1e-t2", "Two goals, stepwise reward, 0.01 per move."),
            entry("xcs-woods1e-t3", "Two goals, payoff proportional to the energy (deceptive)."),
            entry("xcs-woods1em-t1", "Three goals, no cost, three population sizes."),
            entry("xcs-woods1em-t2", "Three goals, 0.01 per move."),
            entry("xcs-maze5em", "Three goals in Maze5em: population size, P# and the explore policy."),
            entry("xcs-sweep-beta-gamma", "Learning rate against discount on woods1e-type1."),
            entry("xcs-n-sweep", "How the population size needed depends on the explore policy, type 1 and type 3."),
            entry("xcs-no-offspring-penalty", "The N sweep with the offspring fitness reduction off (factor 1) and on (0.1)."),
            entry("xcs-specificity", "How specific the matching classifiers are at the end, per explore policy (table per state in the run folder)."),
        ],
        comparisons: vec![],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::experiment::find;

    #[test]
    fn verdict_says_whether_the_optimum_is_reached() {
        // The committed cache's xcs-woods1, its figures set by hand.
        let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/reproduction-cache/xcs-woods1.json");
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(p).unwrap()).unwrap();
        let base = GridDoc::read(&v["summary"]).unwrap();
        let c = |s: f64, r: f64| {
            let mut d = base.clone();
            let cell = &mut d.cells[0];
            (cell.final_figures.steps_mean, cell.final_figures.reward_mean, cell.final_figures.performance) =
                (s, r, 0.9);
            (cell.optimum.steps, cell.optimum.reward) = (2.0, 1000.0);
            d
        };
        assert!(at_optimum(&c(2.09, 960.0).cells[0]));
        assert!(!at_optimum(&c(2.2, 1000.0).cells[0]));
        assert!(!at_optimum(&c(2.0, 900.0).cells[0]));
        let v = verdict(&c(3.0, 1000.0));
        assert!(v.contains("+50%") && v.contains("does not reach"), "{v}");
    }

    #[test]
    fn every_grid_section_entry_is_in_the_catalogue() {
        let cat = super::super::catalogue();
        for s in report_sections() {
            for e in s.entries {
                find(&cat, e.name()).unwrap();
            }
        }
        // Every grid experiment appears in the report.
        let listed: Vec<String> =
            report_sections().into_iter().flat_map(|s| s.entries).map(|e| e.name().to_string()).collect();
        for e in &cat {
            assert!(listed.iter().any(|n| n == e.name()), "{} missing from the report", e.name());
        }
    }
}
