//! Every summary in the committed cache (`docs/reproduction-cache`, the `summary` of each
//! entry: a `summary.json` or `sweep.json` document) reads back into the lab's typed
//! summaries, and writes out again as it was: byte for byte (as compact JSON, keys sorted,
//! the way the cache was written) for the entries of today's format; for entries written
//! before a field existed, equal to the original once the fields it lacks (null or empty
//! when read back) are left out.

use std::path::Path;

use lab::summary::Summary;
use serde_json::Value;

/// `typed` with every key that `original` lacks and `typed` holds as null, `[]` or `{}`
/// removed (recursively): what an older entry reads back as.
fn without_added(typed: &Value, original: &Value) -> Value {
    match (typed, original) {
        (Value::Object(t), Value::Object(o)) => Value::Object(
            t.iter()
                .filter_map(|(k, v)| match o.get(k) {
                    Some(ov) => Some((k.clone(), without_added(v, ov))),
                    None => {
                        let empty = v.is_null()
                            || v.as_array().is_some_and(|a| a.is_empty())
                            || v.as_object().is_some_and(|m| m.is_empty());
                        (!empty).then(|| (k.clone(), v.clone()))
                    }
                })
                .collect(),
        ),
        (Value::Array(t), Value::Array(o)) if t.len() == o.len() => {
            Value::Array(t.iter().zip(o).map(|(a, b)| without_added(a, b)).collect())
        }
        _ => typed.clone(),
    }
}

#[test]
fn every_committed_summary_reads_back_into_the_types_and_writes_out_as_it_was() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../docs/reproduction-cache");
    let (mut exact, mut older, mut kinds) = (0, 0, std::collections::BTreeMap::<&str, usize>::new());
    let mut older_kinds = std::collections::BTreeMap::<&str, usize>::new();
    for e in std::fs::read_dir(&dir).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_none_or(|x| x != "json") {
            continue;
        }
        let v: Value = serde_json::from_slice(&std::fs::read(&p).unwrap()).unwrap();
        let Some(original) = v.get("summary") else { continue };
        let s = Summary::read(original).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
        *kinds.entry(s.kind()).or_default() += 1;
        let typed = s.to_value();
        if serde_json::to_string(&typed).unwrap() == serde_json::to_string(original).unwrap() {
            exact += 1;
        } else {
            assert_eq!(&without_added(&typed, original), original, "{}", p.display());
            *older_kinds.entry(s.kind()).or_default() += 1;
            older += 1;
        }
    }
    eprintln!("{exact} byte-identical, {older} equal but for the fields they predate ({older_kinds:?}); {kinds:?}");
    assert!(exact > 0 && kinds.len() == 5, "{kinds:?}");
}
