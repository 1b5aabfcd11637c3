//! Properties every `Condition` must hold, and matching edge cases.

use lcs::{BitInput, Condition, CrossoverKind, Interval, OperatorParams, Rng, Ternary};
use rand::{Rng as _, SeedableRng};

const OPS: OperatorParams = OperatorParams { p_hash: 0.33, c_max: 0.2, mu: 0.3, mutation_step: 0.005 };

fn bits(rng: &mut Rng, len: usize) -> BitInput {
    let mut x = BitInput::zeros(len);
    for i in 0..len {
        x.set(i, rng.random::<bool>());
    }
    x
}

fn reals(rng: &mut Rng, len: usize) -> Vec<f64> {
    (0..len).map(|_| rng.random::<f64>()).collect()
}

/// The shared property suite: cover matches, niche mutation keeps matching,
/// subsumers match all the subsumed match, crossover keeps the length.
fn suite<C: Condition>(mut input: impl FnMut(&mut Rng) -> C::Owned, len: usize, niche_keeps_match: bool) {
    let mut rng = Rng::seed_from_u64(42);
    for _ in 0..2000 {
        let x = input(&mut rng);
        let x: &C::Input = std::borrow::Borrow::borrow(&x);
        let mut c = C::cover(x, &OPS, &mut rng);
        assert!(c.matches(x), "cover({c}) must match");
        assert_eq!(c.len(), len);
        let s = c.specificity();
        assert!((0.0..=1.0).contains(&s));
        c.mutate(Some(x), &OPS, &mut rng);
        if niche_keeps_match {
            assert!(c.matches(x), "niche mutation must keep matching");
        }
        let mut d = C::random(len, &OPS, &mut rng);
        c.crossover(&mut d, CrossoverKind::TwoPoint, &mut rng);
        c.crossover(&mut d, CrossoverKind::OnePoint, &mut rng);
        assert_eq!((c.len(), d.len()), (len, len));
        // Subsumption implies matching superset, on random probes.
        let g = C::random(len, &OPS, &mut rng);
        if g.subsumes(&c) {
            for _ in 0..20 {
                let y = input(&mut rng);
                let y: &C::Input = std::borrow::Borrow::borrow(&y);
                if c.matches(y) {
                    assert!(g.matches(y), "{g} subsumes {c} but misses an input");
                }
            }
        }
        assert!(c.subsumes(&c) && !c.is_more_general(&c));
        assert!(c.is_valid() && d.is_valid() && g.is_valid());
    }
}

#[test]
fn ternary_properties_short_and_long() {
    suite::<Ternary>(|r| bits(r, 24), 24, true);
    suite::<Ternary>(|r| bits(r, 130), 130, true);
    suite::<Ternary>(|r| bits(r, 3), 3, true);
}

#[test]
fn interval_properties() {
    suite::<Interval>(|r| reals(r, 6), 6, false);
    suite::<Interval>(|r| reals(r, 1), 1, false);
}

#[test]
fn ternary_matching() {
    let c = Ternary::parse("1#0").unwrap();
    assert!(c.matches(&BitInput::parse("110").unwrap()));
    assert!(c.matches(&BitInput::parse("100").unwrap()));
    assert!(!c.matches(&BitInput::parse("111").unwrap()));
    assert!(!c.matches(&BitInput::parse("010").unwrap()));
    assert_eq!(c.to_string(), "1#0");
    assert_eq!(c.hash_count(), 1);
    assert!((c.specificity() - 2.0 / 3.0).abs() < 1e-12);
    // A difference in the third word of a 150-bit input.
    let mut s: String = "#".repeat(150);
    s.replace_range(140..141, "1");
    let c = Ternary::parse(&s).unwrap();
    let mut x = BitInput::zeros(150);
    assert!(!c.matches(&x));
    x.set(140, true);
    assert!(c.matches(&x));
    assert_eq!(c.to_string(), s);
    // Subsumption and generality.
    let g = Ternary::parse("1##").unwrap();
    let sp = Ternary::parse("1#0").unwrap();
    assert!(g.subsumes(&sp) && g.is_more_general(&sp) && !sp.subsumes(&g));
    assert!(!Ternary::parse("0##").unwrap().subsumes(&sp));
    assert!(Ternary::parse("1x0").is_err());
}

#[test]
fn interval_matching_edges_and_swapped_bounds() {
    for c in [Interval::from_pairs(&[(0.3, 0.5)]), Interval::from_pairs(&[(0.5, 0.3)])] {
        assert!(c.matches(&[0.3]));
        assert!(c.matches(&[0.5]));
        assert!(c.matches(&[0.4]));
        assert!(!c.matches(&[0.3 - 1e-12]));
        assert!(!c.matches(&[0.5 + 1e-12]));
    }
    let c = Interval::from_pairs(&[(0.3, 0.5)]);
    assert_eq!(c.to_string(), "[0.30,0.50]");
    assert_eq!(Interval::from_pairs(&[(0.52, 0.31)]).to_string(), "[0.52,0.31]");
    // Degenerate interval matches its point only.
    let p = Interval::from_pairs(&[(0.4, 0.4)]);
    assert!(p.matches(&[0.4]) && !p.matches(&[0.41]));
    // Two dimensions: both must hold.
    let c2 = Interval::from_pairs(&[(0.1, 0.2), (0.9, 0.7)]);
    assert!(c2.matches(&[0.15, 0.8]));
    assert!(!c2.matches(&[0.15, 0.6]));
    // Containment with swapped bounds.
    let big = Interval::from_pairs(&[(0.6, 0.2)]);
    assert!(big.subsumes(&c) && big.is_more_general(&c) && !c.subsumes(&big));
    assert!(
        Interval::from_pairs(&[(0.5, 0.3)]).subsumes(&c) && !Interval::from_pairs(&[(0.5, 0.3)]).is_more_general(&c)
    );
    assert!((c.generality() - 0.2).abs() < 1e-12);
}

#[test]
fn interval_cover_and_mutation_values() {
    let mut rng = Rng::seed_from_u64(1);
    for _ in 0..500 {
        let x = rng.random::<f64>() * 0.6 + 0.2;
        let c = Interval::cover(&[x], &OPS, &mut rng);
        let (a, b) = c.pair(0);
        let (lo, hi) = (a.min(b), a.max(b));
        assert!(x - lo <= 0.2 + 1e-12 && hi - x <= 0.2 + 1e-12);
        assert!((0.0..=1.0).contains(&lo) && (0.0..=1.0).contains(&hi));
    }
    // Mutation moves an allele by exactly +-m, clamped.
    let ops = OperatorParams { mu: 1.0, ..OPS };
    let mut c = Interval::from_pairs(&[(0.5, 0.999)]);
    c.mutate(None, &ops, &mut rng);
    let (a, b) = c.pair(0);
    assert!((a - 0.505).abs() < 1e-12 || (a - 0.495).abs() < 1e-12);
    assert!((b - 1.0).abs() < 1e-12 || (b - 0.994).abs() < 1e-12);
}

#[test]
fn ternary_crossover_shapes() {
    let mut rng = Rng::seed_from_u64(8);
    for _ in 0..200 {
        let mut a = Ternary::parse(&"0".repeat(70)).unwrap();
        let mut b = Ternary::parse(&"1".repeat(70)).unwrap();
        a.crossover(&mut b, CrossoverKind::OnePoint, &mut rng);
        let (sa, sb) = (a.to_string(), b.to_string());
        // One point p in 1..70: a = 0^p 1^(70-p), b its complement.
        let p = sa.find('1').expect("one point swaps a non-empty tail");
        assert!(p >= 1 && sa[p..].chars().all(|c| c == '1') && sa[..p].chars().all(|c| c == '0'));
        assert_eq!(sb, sa.chars().map(|c| if c == '0' { '1' } else { '0' }).collect::<String>());
        let mut a = Ternary::parse(&"0".repeat(70)).unwrap();
        let mut b = Ternary::parse(&"#".repeat(70)).unwrap();
        a.crossover(&mut b, CrossoverKind::TwoPoint, &mut rng);
        // Two points: a = 0^x #^(y-x) 0^(70-y).
        let s = a.to_string();
        let runs = s.as_bytes().windows(2).filter(|w| w[0] != w[1]).count();
        assert!(runs <= 2, "{s}");
        assert_eq!(a.hash_count() + b.hash_count(), 70);
    }
}

#[test]
fn ternary_mutation_kinds() {
    let mut rng = Rng::seed_from_u64(2);
    let all = OperatorParams { mu: 1.0, ..OPS };
    // Niche: `#` takes the input bit, a specified bit becomes `#`.
    let mut c = Ternary::parse("#1#0").unwrap();
    c.mutate(Some(&BitInput::parse("1010").unwrap()), &all, &mut rng);
    assert_eq!(c.to_string(), "1#1#");
    // Free: every symbol changes to one of the two others.
    for _ in 0..100 {
        let before = Ternary::parse("#10#10").unwrap();
        let mut c = before.clone();
        assert!(c.mutate(None, &all, &mut rng));
        for i in 0..6 {
            assert_ne!(c.get(i), before.get(i));
        }
    }
    let none = OperatorParams { mu: 0.0, ..OPS };
    let mut c = Ternary::parse("#10#").unwrap();
    assert!(!c.mutate(None, &none, &mut rng));
    assert_eq!(c.to_string(), "#10#");
}
