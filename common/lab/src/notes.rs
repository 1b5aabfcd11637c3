//! The hand-written notes of the report (`docs/reproduction-notes/*.md`) with every measured
//! figure filled in from the report's entries, so that a note cannot drift from the tables.
//!
//! A note writes a figure as a placeholder, never as a number:
//!
//! - `{{LABEL | CELL | PATH | FMT}}`: the figure at dotted `PATH` of the treatment `CELL`
//!   (`key=value,...`, or `-` for a single-treatment entry) of the report entry `LABEL`
//!   (`xcs-maze5em`, `xcs-maze5em@params=thesis-table`).
//! - `{{welch LABEL | CELL_A | CELL_B | PER_RUN | FIELD | FMT}}`: Welch's two-tailed test at
//!   95% between two treatments of one entry over the per-run key `PER_RUN`; `FIELD` is `t`,
//!   `p`, `df`, `mean_a` or `mean_b`.
//! - `{{finding ID | study}}`, `{{finding ID | lcsbot}}`, `{{finding ID | verdict}}`: a finding
//!   of `docs/study-findings.toml` as the section "The study beside lcsbot" gives it (the
//!   defaults reading; `verdict@thesis-table` and the like for another).
//!
//! `FMT` is `%.Nf` (N decimals) or `%.N%` (times 100, N decimals, a `%` after). A placeholder
//! naming an entry the report does not know, or a key the entry does not have, is an error
//! naming the note and the placeholder; an entry of a section left out of this report
//! (`--only`) reads `(not in this report)`.
//!
//! [`hand_typed`] finds the figures typed by hand outside placeholders (any decimal number or
//! percentage, except a parameter's value written beside its name, section and version
//! numbers); the lab's tests run it over the committed notes.
//!
//! ```
//! use lab::notes::hand_typed;
//! assert!(hand_typed("with nu = 0.1 and P# 0.33, beta=0.8").is_empty());
//! assert_eq!(hand_typed("it reaches 67% (4.45 steps)").len(), 2);
//! assert!(hand_typed("it reaches {{xtcs-one | - | final.success_pct_all | %.0f}}%").is_empty());
//! ```

use serde_json::Value;

use crate::experiment::LabError;
use crate::findings::{self, Finding, Judgement, Results};

/// What a note's placeholders read.
pub struct Context<'a> {
    /// The finished entries of this report.
    pub results: &'a Results,
    /// Whether a label is an entry of the full report (known, even if not run here).
    pub known: &'a dyn Fn(&str) -> bool,
    /// The findings file.
    pub findings: &'a [Finding],
    /// Their verdicts in this report.
    pub judged: &'a [Judgement],
}

/// `text` (from the note `origin`) with every placeholder filled.
pub fn fill(text: &str, origin: &str, cx: &Context<'_>) -> Result<String, LabError> {
    let mut out = String::with_capacity(text.len());
    let mut rest = text;
    while let Some(start) = rest.find("{{") {
        out.push_str(&rest[..start]);
        let after = &rest[start + 2..];
        let end = after.find("}}").ok_or_else(|| {
            LabError::Other(format!("{origin}: a placeholder opened with {{{{ is never closed: {:?}", clip(after)))
        })?;
        let inner = &after[..end];
        let bad = |why: String| LabError::Other(format!("{origin}: placeholder {{{{{inner}}}}}: {why}"));
        out.push_str(&one(inner, cx).map_err(bad)?);
        rest = &after[end + 2..];
    }
    out.push_str(rest);
    Ok(out)
}

fn clip(s: &str) -> String {
    s.chars().take(60).collect()
}

/// Formats `x` by `fmt` (`%.Nf` or `%.N%`).
pub fn format(x: f64, fmt: &str) -> Result<String, String> {
    let f = fmt.trim();
    let digits = |s: &str| s.parse::<usize>().map_err(|_| format!("bad format {fmt:?} (use %.Nf or %.N%)"));
    if let Some(n) = f.strip_prefix("%.").and_then(|r| r.strip_suffix('f')) {
        let d = digits(n)?;
        return Ok(format!("{x:.d$}"));
    }
    if let Some(n) = f.strip_prefix("%.").and_then(|r| r.strip_suffix('%')) {
        let d = digits(n)?;
        return Ok(format!("{:.d$}%", 100.0 * x));
    }
    Err(format!("bad format {fmt:?} (use %.Nf or %.N%)"))
}

fn one(inner: &str, cx: &Context<'_>) -> Result<String, String> {
    let parts: Vec<&str> = inner.split('|').map(str::trim).collect();
    let head: Vec<&str> = parts[0].splitn(2, ' ').collect();
    match (head[0], head.get(1)) {
        ("finding", Some(id)) => finding(id.trim(), &parts[1..], cx),
        ("welch", Some(label)) => welch(label.trim(), &parts[1..], cx),
        _ => figure(&parts, cx),
    }
}

/// The entry `label`, `Ok(None)` when the full report has it but this one left it out.
fn entry<'a>(label: &str, cx: &Context<'a>) -> Result<Option<&'a Value>, String> {
    match cx.results.get(label) {
        Some(v) => Ok(Some(v)),
        None if (cx.known)(label) => Ok(None),
        None => Err(format!("no report entry `{label}`")),
    }
}

const NOT_HERE: &str = "(not in this report)";

fn figure(parts: &[&str], cx: &Context<'_>) -> Result<String, String> {
    let [label, sel, key, fmt] = parts else {
        return Err("expected {{LABEL | CELL | PATH | FMT}}".into());
    };
    let Some(summary) = entry(label, cx)? else { return Ok(NOT_HERE.into()) };
    let sel = if *sel == "-" { None } else { Some(*sel) };
    let c = findings::cell(summary, sel)?;
    let x = findings::path(c, key).and_then(Value::as_f64).ok_or_else(|| format!("no figure `{key}`"))?;
    format(x, fmt)
}

fn welch(label: &str, parts: &[&str], cx: &Context<'_>) -> Result<String, String> {
    let [a, b, key, field, fmt] = parts else {
        return Err("expected {{welch LABEL | CELL_A | CELL_B | PER_RUN | FIELD | FMT}}".into());
    };
    let Some(summary) = entry(label, cx)? else { return Ok(NOT_HERE.into()) };
    let runs = |sel: &str| -> Result<Vec<f64>, String> {
        let c = findings::cell(summary, if sel == "-" { None } else { Some(sel) })?;
        let xs: Vec<f64> = c["per_run"]
            .as_array()
            .map(|r| r.iter().filter_map(|r| findings::path(r, key).and_then(Value::as_f64)).collect())
            .unwrap_or_default();
        if xs.is_empty() {
            return Err(format!("no per-run figure `{key}` in {sel}"));
        }
        Ok(xs)
    };
    let t = crate::stats::welch(&runs(a)?, &runs(b)?, findings::ALPHA).ok_or("no spread in either sample: no test")?;
    let x = match *field {
        "t" => t.t,
        "p" => t.p,
        "df" => t.df,
        "mean_a" => t.mean_a,
        "mean_b" => t.mean_b,
        other => return Err(format!("unknown field {other:?} (t, p, df, mean_a, mean_b)")),
    };
    format(x, fmt)
}

fn finding(id: &str, parts: &[&str], cx: &Context<'_>) -> Result<String, String> {
    let [what] = parts else { return Err("expected {{finding ID | study|lcsbot|verdict}}".into()) };
    if !cx.findings.iter().any(|f| f.id == id) {
        return Err(format!("no finding {id:?} in the findings file"));
    }
    let (what, reading) = what.split_once('@').unwrap_or((what, "defaults"));
    let j = cx
        .judged
        .iter()
        .find(|j| j.id == id && j.reading == reading)
        .ok_or_else(|| format!("finding {id:?} has no verdict in the {reading} reading"))?;
    match what {
        "study" => Ok(j.study.clone()),
        "lcsbot" => Ok(j.lcsbot.clone()),
        "verdict" => Ok(j.verdict.to_string()),
        other => Err(format!("unknown field {other:?} (study, lcsbot, verdict)")),
    }
}

/// Words after which a number is a parameter's value, not a measurement (lower case).
const PARAMETERS: &[&str] = &[
    "n",
    "beta",
    "gamma",
    "nu",
    "mu",
    "chi",
    "tau",
    "rho",
    "phi",
    "eps0",
    "eps_0",
    "epsilon",
    "theta",
    "theta_ga",
    "theta_del",
    "theta_sub",
    "theta_mna",
    "sigma",
    "eta",
    "alpha",
    "delta",
    "p#",
    "p_hash",
    "f_i",
    "c_max",
    "s0",
    "lambda",
    "λ",
    "β",
    "γ",
    "μ",
    "ν",
    "p_explore",
    "k",
    "xcs-c",
    "xcsf",
    "version",
    "section",
    "sections",
    "table",
    "figure",
    "fig",
    "chapter",
    "§",
];

/// Names before `=` whose value is a measured statistic, not a parameter.
const STATISTICS: &[&str] = &["t", "p", "df", "sd", "se", "r", "mean"];

/// The figures typed by hand in `text` outside placeholders: decimal numbers and
/// percentages that are not a parameter's value beside its name (`nu = 0.1`, `P# 0.33`,
/// `beta=0.8`), a section or version number (`3.3.3`, `1.5.0`, `XCS-C 1.1`), or a table or
/// figure number. Each is returned as `line N: "snippet"`.
pub fn hand_typed(text: &str) -> Vec<String> {
    let mut found = vec![];
    let mut in_placeholder = false;
    for (ln, line) in text.lines().enumerate() {
        let chars: Vec<char> = line.chars().collect();
        let mut i = 0;
        while i < chars.len() {
            if !in_placeholder && chars[i] == '{' && chars.get(i + 1) == Some(&'{') {
                in_placeholder = true;
                i += 2;
                continue;
            }
            if in_placeholder {
                if chars[i] == '}' && chars.get(i + 1) == Some(&'}') {
                    in_placeholder = false;
                    i += 2;
                } else {
                    i += 1;
                }
                continue;
            }
            let starts_number =
                chars[i].is_ascii_digit() && (i == 0 || !(chars[i - 1].is_alphanumeric() || chars[i - 1] == '_'));
            if !starts_number {
                i += 1;
                continue;
            }
            let start = i;
            let mut dots = 0;
            while i < chars.len()
                && (chars[i].is_ascii_digit()
                    || (chars[i] == '.' && chars.get(i + 1).is_some_and(|c| c.is_ascii_digit()))
                    || (chars[i] == ',' && chars.get(i + 1).is_some_and(|c| c.is_ascii_digit()) && dots == 0))
            {
                if chars[i] == '.' {
                    dots += 1;
                }
                i += 1;
            }
            let mut j = i;
            while j < chars.len() && chars[j] == ' ' {
                j += 1;
            }
            let percent = chars.get(j) == Some(&'%');
            let decimal = dots == 1;
            if !(decimal || percent) || dots > 1 || exempt(&chars[..start]) {
                continue;
            }
            let snippet: String = chars[start.saturating_sub(20)..(i + 2).min(chars.len())].iter().collect();
            found.push(format!("line {}: {:?}", ln + 1, snippet));
        }
    }
    found
}

/// Whether the text before a number makes it a parameter value, a section or version number.
fn exempt(before: &[char]) -> bool {
    let s: String = before.iter().collect();
    let s = s.trim_end();
    // A minus sign, a range dash or an opening bracket belong to the number.
    let s = s.trim_end_matches(['-', '−', '(', '[']).trim_end();
    let (s, assigned) = match s.strip_suffix(['=', '≤', '≥', '<', '>']) {
        Some(rest) => (rest.trim_end(), true),
        None => (s, false),
    };
    let word: String = s
        .chars()
        .rev()
        .take_while(|c| c.is_alphanumeric() || matches!(c, '_' | '#' | '-' | '§'))
        .collect::<Vec<_>>()
        .into_iter()
        .rev()
        .collect();
    let word = word.trim_start_matches('`').to_lowercase();
    if word.is_empty() {
        return false;
    }
    if assigned {
        return !STATISTICS.contains(&word.as_str());
    }
    PARAMETERS.contains(&word.as_str())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::findings::Verdict;
    use serde_json::json;

    /// The action-length note (issue #25) writes every measured figure as a placeholder.
    #[test]
    fn the_action_length_note_types_no_figure_by_hand() {
        let note = include_str!(concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/reproduction-notes/action-length.md"));
        let typed = hand_typed(note);
        assert!(typed.is_empty(), "figures typed by hand: {typed:#?}");
    }

    #[test]
    fn measured_figures_are_found_and_parameter_values_are_not() {
        let typed = hand_typed(
            "X-TCS reaches 67% of its goals (t = -0.19) in 4.45 steps.\n\
             With nu = 0.1, F_I = 10, P# 0.33, `--set p_hash=0.1`, section 3.3.3 and XCS-C 1.1 nothing counts.\n\
             Integers count only as percentages: 5 runs, 200 trials, 1,250 sets; but 12 %.",
        );
        assert_eq!(typed.len(), 4, "{typed:?}");
        assert!(typed[0].starts_with("line 1") && typed[0].contains("67%"), "{typed:?}");
        assert!(typed[1].contains("0.19") && typed[2].contains("4.45"), "{typed:?}");
        assert!(typed[3].starts_with("line 3") && typed[3].contains("12 %"), "{typed:?}");
    }

    #[test]
    fn placeholders_are_filled_from_the_entries_and_bad_ones_named() {
        let mut r = Results::default();
        r.insert(
            "e",
            json!({"cells": [
                {"point": {"n": "800"}, "final": {"steps_mean": 1.7234}, "per_run": [{"s": 1.0}, {"s": 2.0}, {"s": 1.5}]},
                {"point": {"n": "1600"}, "final": {"steps_mean": 1.6}, "per_run": [{"s": 3.0}, {"s": 4.0}, {"s": 3.5}]},
            ]}),
        );
        let known = |l: &str| l == "e" || l == "other";
        let judged = vec![Judgement {
            id: "f".into(),
            reading: "defaults".into(),
            study: "1.7".into(),
            lcsbot: "1.72".into(),
            verdict: Verdict::Reproduced,
        }];
        let f = crate::findings::parse(
            "[[finding]]\nid = \"f\"\nchapter = 2\nplace = \"p\"\nline = 1\nclaim = \"c\"\nexperiment = \"e\"\nkind = \"optimum\"\nexpect = true\n",
            "t",
        )
        .unwrap();
        let cx = Context { results: &r, known: &known, findings: &f, judged: &judged };
        let text = "{{e | n=800 | final.steps_mean | %.2f}} steps, {{welch e | n=800 | n=1600 | s | t | %.1f}}, \
                    {{finding f | verdict}}, {{other | - | x | %.1f}}, {{e | n=1600 | final.steps_mean | %.0%}}";
        assert_eq!(fill(text, "n.md", &cx).unwrap(), "1.72 steps, -4.9, reproduced, (not in this report), 160%");
        for (bad, why) in [
            ("{{nope | - | x | %.1f}}", "no report entry `nope`"),
            ("{{e | n=800 | final.nothing | %.1f}}", "no figure `final.nothing`"),
            ("{{e | n=800 | final.steps_mean | %d}}", "bad format"),
            ("{{finding g | verdict}}", "no finding \"g\""),
            ("{{e | n=800 ", "never closed"),
        ] {
            let e = fill(bad, "n.md", &cx).unwrap_err().to_string();
            assert!(e.contains("n.md") && e.contains(why), "{bad}: {e}");
        }
    }
}
