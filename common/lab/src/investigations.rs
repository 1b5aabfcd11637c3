//! The report's investigations: one section per question of the study that lcsbot does not
//! yet reproduce (issue #25), each holding the entries its note measures with (every reading
//! a named option, run by label: `xtcs-two@bumper_reading=press`) and, at its end, the note
//! itself (`docs/reproduction-notes/<section slug>.md`: what the text says, each hypothesis,
//! the measurement, the conclusion). The entries render as one short line each; their whole
//! tables are in their run folders.

use crate::experiment::RunReport;
use crate::report::{Entry, Section};
use crate::summary::Summary;

/// One line of an entry's figures: the pen's success, actions and time to goal, or the grid's
/// steps and reward against the optimum (per treatment).
pub fn render_line(rep: &RunReport) -> String {
    let n = |x: Option<f64>, d: usize| {
        x.filter(|x| x.is_finite()).map(|x| format!("{x:.d$}")).unwrap_or_else(|| "-".into())
    };
    let pen = match &rep.summary {
        Summary::Pen(p) => Some(&p.final_figures.figures),
        _ => None,
    };
    if let Some(f) = pen.filter(|f| f.success_pct_all.is_some()) {
        return format!(
            "Last 20 trials, mean over runs: success {}%, actions {} ({} to the goal), time to goal {} s \
             (exploit) / {} s (explore).\n",
            n(f.success_pct_all, 0),
            n(f.actions_mean, 1),
            n(f.actions_to_goal_mean, 1),
            n(f.time_to_goal_exploit_s, 1),
            n(f.time_to_goal_explore_s, 1),
        );
    }
    let Some(grid) = rep.summary.grid() else {
        // Neither a grid summary nor a pen summary with figures: nothing measured to show.
        return format!("- steps {0} (optimum {0}), reward {0} (optimum {0}), specificity {0}\n", n(None, 0));
    };
    let mut out = String::new();
    for c in &grid.cells {
        let point = c.point.as_ref().map(|p| p.iter().map(|(k, v)| format!("{k}={v}")).collect::<Vec<_>>());
        let point = point.map(|p| p.join(", ")).unwrap_or_default();
        let point = if point.is_empty() { point } else { format!("{point}: ") };
        let (f, o) = (&c.final_figures, &c.optimum);
        out.push_str(&format!(
            "- {point}steps {} (optimum {}), reward {} (optimum {}), specificity {}\n",
            n(Some(f.steps_mean), 2),
            n(Some(o.steps), 3),
            n(Some(f.reward_mean), 1),
            n(Some(o.reward), 1),
            n(c.specificity.overall, 3),
        ));
    }
    out
}

fn section(title: &str, intro: &str, labels: &[String]) -> Section {
    Section {
        title: title.into(),
        intro: intro.into(),
        entries: labels
            .iter()
            .map(|l| Entry { experiment: l.clone(), note: String::new(), render: render_line })
            .collect(),
        comparisons: vec![],
    }
}

/// `name` with each of `variants` (`@key=value...`, `""` for the preset itself).
fn each(names: &[&str], variants: &[&str]) -> Vec<String> {
    names.iter().flat_map(|n| variants.iter().map(move |v| format!("{n}{v}"))).collect()
}

/// The investigation sections, in the order the report prints them.
pub fn report_sections() -> Vec<Section> {
    vec![
        section(
            "Investigation: specificity",
            "Why lcsbot's populations on Maze5em are equally general under random and roulette explore, where \
             the study's random ones are far more specific (Table 4-8): each reading of the measurement \
             (`specificity.overall`, `macro_unweighted`, `over_visits`, `action_sets`) on each mechanism \
             alternative, as a named option, at N = 6400 and 15,000 exploit trials.",
            &specificity_entries(),
        ),
        section(
            "Investigation: action length",
            "Why TCS and X-TCS take many short actions where the study's take a few long ones: each reading of \
             the bumpers and of X-TCS's drop decision as a named option, and the pen's factors, on the four pen \
             presets (`final.action_ends` in each summary counts why the actions ended).",
            &action_entries(),
        ),
        section(
            "Investigation: ZCS energy accounting",
            "Why the study's contrast between charging the move cost after and before the reward does not show, \
             and why type 3's set (a) stays below the optimal reward.",
            &zcs_entries(),
        ),
        section("Investigation: the woods1em optimum", "Which optimum the text defines for woods1em.", &[]),
    ]
}

/// The action-length investigation's entries: each bumper reading on the four pen presets,
/// then the pen's factors.
fn action_entries() -> Vec<String> {
    let bumpers = [
        "",
        "@bumper_reading=press_or_forward",
        "@bumper_reading=press",
        "@bumper_source=ir",
        "@bumper_source=any",
        "@bumper_reading=press_or_forward@bumper_source=any",
        "@sim.sensors.ldr_noise=0",
        "@sample_hz=5",
    ];
    let mut actions = each(&["xtcs-one", "xtcs-two", "tcs-one", "tcs-two"], &bumpers);
    actions.extend(
        [
            "xtcs-one@drop_decision=array",
            "xtcs-two@drop_decision=array",
            "xtcs-two@sim.physics.turn=spin",
            "xtcs-two@bumper_reading=press_or_forward@sim.physics.turn=spin",
            "tcs-one@sim.physics.turn=spin",
            "tcs-one@bumper_reading=press_or_forward@sim.physics.turn=spin",
            "xtcs-two@lamp_ratio=1",
            "xtcs-two@lamp_ratio=20",
            "tcs-one@lamp_ratio=1",
            "tcs-one@lamp_ratio=20",
            "xtcs-two@c_max=0.1",
            "xtcs-two@c_max=0.4",
        ]
        .map(String::from),
    );
    actions
}

/// The ZCS energy-accounting investigation's entries.
fn zcs_entries() -> Vec<String> {
    [
        "zcs-woods1e-t2@runs=100",
        "zcs-woods1e-t2@runs=100@charge_order=before",
        "zcs-woods1e-t2@move_cost=0.05",
        "zcs-woods1e-t2@move_cost=0.05@charge_order=before",
        "zcs-woods1e-t2@move_cost=0.1",
        "zcs-woods1e-t2@move_cost=0.1@charge_order=before",
        "zcs-woods1e-t2@runs=1000@trial_csv=false",
        "zcs-woods1e-t2@runs=1000@charge_order=before@trial_csv=false",
        "zcs-woods1e-t1@runs=100",
        "zcs-woods1e-t1@runs=100@energy_draw=alternate",
        "zcs-woods1e-t1@runs=100@greedy=strongest",
        "zcs-woods1e-t3-a@runs=100",
        "zcs-woods1e-t3-a@runs=100@energy_draw=alternate",
        "zcs-woods1e-t3-a@runs=100@greedy=strongest",
        "zcs-woods1e-t3-b@runs=100",
    ]
    .map(String::from)
    .to_vec()
}

/// The specificity investigation's entries: each reading on each mechanism alternative.
fn specificity_entries() -> Vec<String> {
    [
        "xcs-specificity",
        "xcs-specificity@p_hash=0.1",
        "xcs-specificity@ga_subsumption=false",
        "xcs-specificity@p_hash=0.1@ga_subsumption=false",
        "xcs-specificity@mutation=niche",
        "xcs-specificity@p_hash=0.1@mutation=niche",
        "xcs-specificity@ga_set=match",
        "xcs-specificity@p_hash=0.1@ga_set=match",
        "xcs-specificity@eps0=0.01",
        "xcs-specificity@p_hash=0.1@eps0=0.01",
        "xcs-specificity@ga_set=match@ga_subsumption=false",
    ]
    .map(String::from)
    .to_vec()
}
