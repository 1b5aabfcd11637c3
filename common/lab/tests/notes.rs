//! The committed report's notes and findings against the committed cache: no measured figure
//! typed by hand in `docs/reproduction-notes/*.md`, every placeholder there resolving, every
//! finding of `docs/study-findings.toml` parsing and naming an entry of the report.

use std::path::{Path, PathBuf};

use lab::findings::{self, Results};
use lab::notes::{self, Context};

fn docs() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs")
}

/// The committed cache's full-length entries, by label.
fn cache() -> Results {
    let mut r = Results::default();
    for e in std::fs::read_dir(docs().join("reproduction-cache")).unwrap() {
        let p = e.unwrap().path();
        let name = p.file_stem().unwrap().to_string_lossy().into_owned();
        if p.extension().is_some_and(|x| x == "json") && !name.contains("@scale=") {
            let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
            r.insert(&name, v["summary"].clone());
        }
    }
    r
}

fn labels() -> Vec<String> {
    lab::catalogue::report_sections().iter().flat_map(|s| s.entries.iter().map(|e| e.label())).collect()
}

fn note_files() -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(docs().join("reproduction-notes"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "md"))
        .collect();
    v.sort();
    v
}

#[test]
fn the_notes_type_no_measured_figure_by_hand() {
    let files = note_files();
    assert!(files.len() >= 2, "{files:?}");
    let mut typed = vec![];
    for f in &files {
        for hit in notes::hand_typed(&std::fs::read_to_string(f).unwrap()) {
            typed.push(format!("{}: {hit}", f.display()));
        }
    }
    assert!(typed.is_empty(), "figures typed by hand (write them as placeholders):\n{}", typed.join("\n"));
}

#[test]
fn every_placeholder_of_the_notes_resolves_against_the_committed_cache() {
    let results = cache();
    // Every entry a note names must be in the committed cache: a missing one is an error here,
    // not "(not in this report)".
    let known = |_: &str| false;
    let found = findings::load(&docs().join("study-findings.toml")).unwrap();
    let judged = findings::judge(&found, &results);
    let cx = Context { results: &results, known: &known, findings: &found, judged: &judged };
    for f in note_files() {
        let text = std::fs::read_to_string(&f).unwrap();
        let filled = notes::fill(&text, &f.display().to_string(), &cx).unwrap();
        assert!(!filled.contains("{{"), "{}", f.display());
    }
}

#[test]
fn every_finding_names_an_entry_of_the_report() {
    let found = findings::load(&docs().join("study-findings.toml")).unwrap();
    assert!(found.len() >= 40, "{}", found.len());
    let all = labels();
    for f in &found {
        let sides = [f.a.as_ref(), f.b.as_ref()];
        let mut names = vec![f.experiment.clone()];
        names.extend(sides.iter().flatten().filter_map(|s| s.experiment.clone()));
        for n in names {
            assert!(all.contains(&n), "finding {}: no report entry {n}", f.id);
        }
        assert!((2..=5).contains(&f.chapter) && f.line > 0 && f.line <= 2512, "finding {}", f.id);
    }
}
