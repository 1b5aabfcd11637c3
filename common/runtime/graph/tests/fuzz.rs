//! Bounded fuzzing of the graph parser (proptest, fixed case counts): arbitrary text, and the
//! shipped graphs with characters replaced, deleted or inserted, never panic, and every
//! rejection is a `GraphError` naming the file (and, for a parse or semantic error, a line
//! within the text).
use graph::{Graph, GraphError};
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

const SHIPPED: [&str; 4] = [
    include_str!("../../../../launch/graphs/sim.toml"),
    include_str!("../../../../launch/graphs/remote-learner.toml"),
    include_str!("../../../../launch/graphs/robot.toml"),
    include_str!("../../../../launch/graphs/pc.toml"),
];

fn check(text: &str) -> Result<(), TestCaseError> {
    match Graph::parse(text, "f.toml") {
        Ok(_) => {}
        Err(e) => {
            prop_assert!(e.to_string().starts_with("f.toml:"), "{}", e);
            let lines = text.lines().count().max(1);
            match e {
                GraphError::Parse { line, .. } | GraphError::Invalid { line, .. } => {
                    prop_assert!(line <= lines + 1, "line {} of {}", line, lines)
                }
                GraphError::Read { .. } => prop_assert!(false, "a read error from parse"),
            }
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 4000, failure_persistence: None, rng_seed: RngSeed::Fixed(13), ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text(text in "[\\[\\]a-z_.=\" \n0-9{}:,#/-]{0,200}") {
        check(&text)?;
    }

    #[test]
    fn mutated_shipped_graphs(which in 0usize..4, edits in proptest::collection::vec((any::<usize>(), 0u8..3, "[\\[\\]a-z=\"\n0-9{},.-]"), 1..6)) {
        let mut chars: Vec<char> = SHIPPED[which].chars().collect();
        for (at, op, s) in edits {
            let i = at % (chars.len() + 1);
            let c = s.chars().next().unwrap_or('x');
            match op {
                0 if i < chars.len() => chars[i] = c,
                1 if i < chars.len() => { chars.remove(i); }
                _ => chars.insert(i, c),
            }
        }
        check(&chars.into_iter().collect::<String>())?;
    }
}

#[test]
fn the_shipped_graphs_parse() {
    for g in SHIPPED {
        Graph::parse(g, "f.toml").unwrap();
    }
}
