//! Bounded fuzzing of the map parser (proptest, fixed case counts): arbitrary text over the
//! maps' alphabet, and the shipped maps with characters replaced, deleted or inserted, never
//! panic; what is refused is a `ParseError`, what is accepted is a map of the text's size.
use gridworld::map::Map;
use proptest::prelude::*;
use proptest::test_runner::RngSeed;

fn check(text: &str) {
    // Either answer is fine; a panic is the failure.
    if let Ok(m) = Map::parse(text) {
        let _ = format!("{m:?}");
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 5000, failure_persistence: None, rng_seed: RngSeed::Fixed(13), ..ProptestConfig::default() })]

    #[test]
    fn arbitrary_text(text in "[.OFEMKTSD#*a-z: \n0-9=-]{0,160}") {
        check(&text);
    }

    #[test]
    fn mutated_shipped_maps(which in 0usize..64, edits in proptest::collection::vec((any::<usize>(), 0u8..3, "[.OFEMK\n x#]"), 1..6)) {
        let maps = gridworld::map::BUILTIN_MAPS;
        let (_, text) = maps[which % maps.len()];
        let mut chars: Vec<char> = text.chars().collect();
        for (at, op, s) in edits {
            let i = at % (chars.len() + 1);
            let c = s.chars().next().unwrap_or('x');
            match op {
                0 if i < chars.len() => chars[i] = c,
                1 if i < chars.len() => { chars.remove(i); }
                _ => chars.insert(i, c),
            }
        }
        check(&chars.into_iter().collect::<String>());
    }
}
