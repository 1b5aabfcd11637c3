//! Environment behaviour: perception, movement, rewards, energy, limits, determinism.

use gridworld::{
    CellWidth, ChargeOrder, EnergyDraw, EnvError, Environment, Goal, Map, Perception, Pos, Problem, ProblemKind, Tile,
    TrialSetup,
};
use rand::{Rng, SeedableRng};
use rand_pcg::Pcg64Mcg;

const N: usize = 0;
const NE: usize = 1;
const E: usize = 2;
const SE: usize = 3;
const S: usize = 4;
const SW: usize = 5;

fn env(kind: ProblemKind) -> Environment {
    Environment::new(Problem::new(kind))
}

fn at(env: &mut Environment, row: usize, col: usize, energy: f64, need: f64) -> Perception {
    env.reset_with(TrialSetup { start: Pos::new(row, col), energy, need }).unwrap()
}

fn check_packing(p: Perception) {
    assert_eq!(format!("{:0w$b}", p.bits(), w = p.len()), p.to_string());
}

#[test]
fn perception_3_bit_with_wrap() {
    // woods1 (0,2): N,NE wrap to row 4 (empty), E empty, SE = F, S,SW rock, W empty, NW row 4.
    let mut e = env(ProblemKind::Woods1);
    let p = at(&mut e, 0, 2, 0.0, 0.0);
    assert_eq!(p.to_string(), "000000000011010010000000");
    check_packing(p);
    // maze5 (1,1): bounded corner, rocks N, NE, SW, W, NW.
    let mut e = env(ProblemKind::Maze5);
    let p = at(&mut e, 1, 1, 0.0, 0.0);
    assert_eq!(p.to_string(), "010010000000000010010010");
    // woods1em (0,2) e=0.3, m=0.5: SE F, S M, SW E; then energy bit 0, maintenance bit 1.
    let mut e = env(ProblemKind::Woods1emType1);
    let p = at(&mut e, 0, 2, 0.3, 0.5);
    assert_eq!(p.to_string(), concat!("000000000011101001000000", "01"));
    check_packing(p);
}

#[test]
fn perception_2_bit_with_wrap() {
    let p2 = |kind: ProblemKind| Environment::new(Problem::new(kind).with_cell_width(CellWidth::Two).unwrap());
    let mut e = p2(ProblemKind::Woods1);
    assert_eq!(at(&mut e, 0, 2, 0.0, 0.0).to_string(), "0000001110100000");
    // woods1e (0,0): SE is E (01); every other neighbour empty, incl. the
    // wrapped N (4,0), SW (1,4), W (0,4), NW (4,4). e = 0.7 -> bit 1.
    let mut e = p2(ProblemKind::Woods1eType1);
    let p = at(&mut e, 0, 0, 0.7, 0.0);
    assert_eq!(p.to_string(), "00000001000000001");
    assert_eq!(p.len(), 17);
    assert_eq!(p.bits(), 0b0_0000_0010_0000_0001); // SE = 01, energy bit 1
                                                   // Same cell, 3 bits.
    let mut e = env(ProblemKind::Woods1eType1);
    assert_eq!(at(&mut e, 0, 0, 0.5, 0.0).to_string(), concat!("000000000001000000000000", "0"));
}

#[test]
fn key_bit_and_key_perception() {
    let mut e = env(ProblemKind::KeyDoor);
    assert_eq!(at(&mut e, 0, 0, 0.0, 0.0).to_string(), concat!("000000000110000000000000", "0"));
    let out = e.step(SE).unwrap();
    assert!(out.moved && !out.done && out.reward == 0.0);
    assert_eq!(e.position(), Pos::new(1, 1));
    // On K: E, SE, S rock; key bit now 1.
    assert_eq!(out.perception.to_string(), concat!("000000010010010000000000", "1"));
    let mut e2 = Environment::new(Problem::new(ProblemKind::KeyDoor).with_cell_width(CellWidth::Two).unwrap());
    assert_eq!(at(&mut e2, 0, 0, 0.0, 0.0).to_string(), concat!("0000000100000000", "0"));
}

#[test]
fn rock_blocks_and_the_step_counts() {
    let mut e = env(ProblemKind::Woods1);
    at(&mut e, 0, 1, 0.0, 0.0);
    let out = e.step(S).unwrap();
    assert!(!out.moved);
    assert_eq!(e.position(), Pos::new(0, 1));
    assert_eq!(out.steps, 1);
    assert_eq!(e.record().steps, 1);
    // Off a bounded edge is blocked too.
    let map = Map::parse("topology = bounded\n.F\n").unwrap();
    let mut e = Environment::new(Problem::with_map(ProblemKind::Woods1, map).unwrap());
    let p = at(&mut e, 0, 0, 0.0, 0.0);
    // Beyond the edge senses as rock: N NE rock, E food, SE..NW rock.
    assert_eq!(p.to_string(), "010010011010010010010010");
    assert!(!e.step(N).unwrap().moved);
    let out = e.step(E).unwrap();
    assert_eq!((out.goal, out.reward, out.done), (Some(Goal::Food), 1000.0, true));
}

#[test]
fn wrap_moves() {
    let mut e = env(ProblemKind::Woods1);
    at(&mut e, 0, 0, 0.0, 0.0);
    e.step(N).unwrap();
    assert_eq!(e.position(), Pos::new(4, 0));
    e.step(SW).unwrap();
    assert_eq!(e.position(), Pos::new(0, 4));
}

fn pay(kind: ProblemKind, row: usize, col: usize, action: usize, e0: f64, m: f64) -> (Option<Goal>, f64) {
    let mut e = env(kind);
    at(&mut e, row, col, e0, m);
    let out = e.step(action).unwrap();
    assert!(out.done);
    (out.goal, out.reward)
}

#[test]
fn woods1e_rewards_at_threshold() {
    // (0,2): SW is E (1,1), SE is F (1,3).
    for kind in [ProblemKind::Woods1eType1, ProblemKind::Woods1eType2] {
        assert_eq!(pay(kind, 0, 2, SW, 0.5, 0.0), (Some(Goal::Energy), 1000.0));
        assert_eq!(pay(kind, 0, 2, SE, 0.5, 0.0), (Some(Goal::Food), 1.0));
        let above = 0.5 + 1e-9;
        assert_eq!(pay(kind, 0, 2, SW, above, 0.0), (Some(Goal::Energy), 1.0));
        assert_eq!(pay(kind, 0, 2, SE, above, 0.0), (Some(Goal::Food), 1000.0));
    }
    let t3 = ProblemKind::Woods1eType3;
    assert_eq!(pay(t3, 0, 2, SW, 0.5, 0.0).1, 500.0);
    assert_eq!(pay(t3, 0, 2, SE, 0.5, 0.0).1, 500.0);
    assert!((pay(t3, 0, 2, SE, 0.8, 0.0).1 - 800.0).abs() < 1e-9);
    assert!((pay(t3, 0, 2, SW, 0.8, 0.0).1 - 200.0).abs() < 1e-9);
    // Energy bit is e > 0.5.
    let mut e = env(ProblemKind::Woods1eType1);
    assert_eq!(at(&mut e, 0, 2, 0.5, 0.0).bit(24), Some(false));
    assert_eq!(at(&mut e, 0, 2, 0.51, 0.0).bit(24), Some(true));
}

#[test]
fn woods1em_rewards_at_threshold() {
    // (0,2): S is M (1,2), SW E, SE F.
    for kind in [ProblemKind::Woods1emType1, ProblemKind::Woods1emType2] {
        assert_eq!(pay(kind, 0, 2, S, 0.3, 0.5), (Some(Goal::Maintenance), 1000.0));
        assert_eq!(pay(kind, 0, 2, S, 0.3, 0.4999), (Some(Goal::Maintenance), 1.0));
        // m >= 0.5: E and F pay 1 whatever e.
        assert_eq!(pay(kind, 0, 2, SW, 0.3, 0.5).1, 1.0);
        assert_eq!(pay(kind, 0, 2, SE, 0.8, 0.5).1, 1.0);
        // m < 0.5: the woods1e rule, e = 0.5 counts as low.
        assert_eq!(pay(kind, 0, 2, SW, 0.5, 0.2).1, 1000.0);
        assert_eq!(pay(kind, 0, 2, SE, 0.5, 0.2).1, 1.0);
        assert_eq!(pay(kind, 0, 2, SE, 0.6, 0.2).1, 1000.0);
        assert_eq!(pay(kind, 0, 2, SW, 0.6, 0.2).1, 1.0);
    }
    // Maze5em: M at (7,1) is S of (6,1); E at (1,1) is NW of (2,2).
    let k = ProblemKind::Maze5emType1;
    assert_eq!(pay(k, 6, 1, S, 0.9, 0.5), (Some(Goal::Maintenance), 1000.0));
    assert_eq!(pay(k, 2, 2, 7, 0.5, 0.0), (Some(Goal::Energy), 1000.0));
    assert_eq!(pay(k, 2, 2, 7, 0.5, 0.5), (Some(Goal::Energy), 1.0));
}

#[test]
fn key_door_and_carry_flag_rewards() {
    // key-door without the key: F is a rock.
    let mut e = env(ProblemKind::KeyDoor);
    at(&mut e, 0, 2, 0.0, 0.0);
    let out = e.step(SE).unwrap();
    assert!(!out.moved && !out.done && out.reward == 0.0 && out.goal.is_none());
    // With the key: (0,0) -SE-> K -NE-> (0,2) -SE-> F.
    at(&mut e, 0, 0, 0.0, 0.0);
    e.step(SE).unwrap();
    assert!(e.key());
    e.step(NE).unwrap();
    let out = e.step(SE).unwrap();
    assert_eq!((out.goal, out.reward, out.done, out.steps), (Some(Goal::Food), 1000.0, true, 3));
    assert_eq!(e.record().key, Some(true));
    // carry-flag: F always ends; 1 without key, 1000 with.
    assert_eq!(pay(ProblemKind::CarryFlag, 0, 2, SE, 0.0, 0.0), (Some(Goal::Food), 1.0));
    let mut e = env(ProblemKind::CarryFlag);
    at(&mut e, 0, 0, 0.0, 0.0);
    e.step(SE).unwrap();
    e.step(NE).unwrap();
    assert_eq!(e.step(SE).unwrap().reward, 1000.0);
    assert_eq!(pay(ProblemKind::Woods1, 0, 2, SE, 0.0, 0.0), (Some(Goal::Food), 1000.0));
    assert_eq!(pay(ProblemKind::Maze5, 1, 6, E, 0.0, 0.0), (Some(Goal::Food), 1000.0));
}

#[test]
fn charge_after_versus_before_at_threshold() {
    let p = Problem::new(ProblemKind::Woods1eType2);
    let mut after = Environment::new(p.clone());
    let mut before = Environment::new(p.with_charge_order(ChargeOrder::BeforeReward));
    for env in [&mut after, &mut before] {
        // e0 = 0.505: the animat sees bit 1 (go to F).
        assert_eq!(at(env, 0, 2, 0.505, 0.0).bit(24), Some(true));
    }
    // After: assessed at 0.505 -> F pays 1000. Before: at 0.495 -> F pays 1.
    assert_eq!(after.step(SE).unwrap().reward, 1000.0);
    assert_eq!(before.step(SE).unwrap().reward, 1.0);
    assert!((after.record().energy_at_goal.unwrap() - 0.505).abs() < 1e-12);
    assert!((before.record().energy_at_goal.unwrap() - 0.495).abs() < 1e-12);
    // And E the other way round.
    at(&mut after, 0, 2, 0.505, 0.0);
    at(&mut before, 0, 2, 0.505, 0.0);
    assert_eq!(after.step(SW).unwrap().reward, 1.0);
    assert_eq!(before.step(SW).unwrap().reward, 1000.0);
}

#[test]
fn energy_draw_alternate_halves_and_uniform_default_unchanged() {
    // Alternate (thesis line 504): even trials e in [0, 0.5], odd trials in (0.5, 1].
    let p = Problem::new(ProblemKind::Woods1eType1).with_energy_draw(EnergyDraw::Alternate);
    assert_eq!(p.params().energy_draw, EnergyDraw::Alternate);
    let mut alt = Environment::new(p);
    let mut rng = Pcg64Mcg::seed_from_u64(3);
    for t in 0..200 {
        let bit = alt.reset(&mut rng).bit(alt.problem().perception_len() - 1).unwrap();
        let e = alt.record().energy_start.unwrap();
        if t % 2 == 0 {
            assert!((0.0..=0.5).contains(&e) && !bit, "trial {t}: e = {e}");
        } else {
            assert!(e > 0.5 && e <= 1.0 && bit, "trial {t}: e = {e}");
        }
    }
    // The default is the uniform draw, one random number per reset either way: the same
    // seed gives the same start cells under both draws.
    let uni = Problem::new(ProblemKind::Woods1eType1);
    assert_eq!(uni.energy_draw(), EnergyDraw::Uniform);
    let (mut a, mut b) = (Environment::new(uni.clone()), Environment::new(uni.with_energy_draw(EnergyDraw::Alternate)));
    let (mut ra, mut rb) = (Pcg64Mcg::seed_from_u64(9), Pcg64Mcg::seed_from_u64(9));
    let mut low = 0;
    for _ in 0..400 {
        a.reset(&mut ra);
        b.reset(&mut rb);
        assert_eq!(a.record().start, b.record().start);
        low += usize::from(a.record().energy_start.unwrap() <= 0.5);
    }
    assert!((150..250).contains(&low), "uniform draw: {low} of 400 low");
}

#[test]
fn energy_never_below_zero_and_bit_flips() {
    let mut e = env(ProblemKind::Woods1eType2);
    at(&mut e, 0, 2, 0.015, 0.0);
    e.step(S).unwrap(); // (1,2) is rock: the bump still costs
    assert!((e.energy() - 0.005).abs() < 1e-12);
    e.step(S).unwrap();
    assert_eq!(e.energy(), 0.0);
    e.step(S).unwrap();
    assert_eq!(e.energy(), 0.0);
    assert_eq!(e.record().energy_end, Some(0.0));
    // Bit flips as e falls through 0.5.
    at(&mut e, 0, 2, 0.515, 0.0);
    assert_eq!(e.perception().bit(24), Some(true));
    e.step(S).unwrap();
    assert_eq!(e.step(S).unwrap().perception.bit(24), Some(false));
    // Type1 has no cost.
    let mut e = env(ProblemKind::Woods1eType1);
    at(&mut e, 0, 2, 0.7, 0.0);
    e.step(S).unwrap();
    assert_eq!(e.energy(), 0.7);
}

#[test]
fn step_limit_cuts_off_and_records_it() {
    let p = Problem::new(ProblemKind::Woods1).with_step_limit(3).unwrap();
    let mut e = Environment::new(p);
    at(&mut e, 0, 1, 0.0, 0.0);
    assert!(!e.step(S).unwrap().done);
    assert!(!e.step(S).unwrap().done);
    let out = e.step(S).unwrap();
    assert!(out.done && out.cut_off && out.goal.is_none() && out.reward == 0.0);
    let r = e.record();
    assert!(r.cut_off && r.done && r.goal.is_none());
    assert_eq!(r.steps, 3);
    assert_eq!(e.step(N), Err(EnvError::TrialOver));
    // Entering a goal on the last allowed step is not a cut-off.
    at(&mut e, 0, 1, 0.0, 0.0);
    e.step(S).unwrap();
    e.step(E).unwrap();
    let out = e.step(SE).unwrap();
    assert!(out.done && !out.cut_off && out.reward == 1000.0);
    assert_eq!(Problem::new(ProblemKind::Woods1).step_limit(), 100);
    assert_eq!(Problem::new(ProblemKind::Maze5emType1).step_limit(), 200);
}

#[test]
fn misuse_is_an_error_not_a_panic() {
    let mut e = env(ProblemKind::Woods1);
    assert_eq!(e.step(0), Err(EnvError::NotStarted));
    at(&mut e, 0, 0, 0.0, 0.0);
    assert_eq!(e.step(8), Err(EnvError::BadAction(8)));
    let bad = |r, c, en, nd| TrialSetup { start: Pos::new(r, c), energy: en, need: nd };
    assert_eq!(e.reset_with(bad(1, 1, 0.0, 0.0)), Err(EnvError::BadStart(Pos::new(1, 1))));
    assert_eq!(e.reset_with(bad(9, 9, 0.0, 0.0)), Err(EnvError::BadStart(Pos::new(9, 9))));
    assert!(matches!(e.reset_with(bad(0, 0, 1.5, 0.0)), Err(EnvError::BadLevel { name: "energy", .. })));
    assert!(matches!(e.reset_with(bad(0, 0, 0.0, f64::NAN)), Err(EnvError::BadLevel { name: "need", .. })));
}

fn run_trials(kind: ProblemKind, seed: u64, trials: usize) -> Vec<gridworld::GridTrial> {
    let mut e = env(kind);
    let mut rng = Pcg64Mcg::seed_from_u64(seed);
    let mut out = Vec::new();
    for _ in 0..trials {
        e.reset(&mut rng);
        while !e.step(rng.random_range(0..8)).unwrap().done {}
        out.push(e.record());
    }
    out
}

#[test]
fn same_seed_same_trials() {
    for kind in [ProblemKind::Woods1emType2, ProblemKind::Woods1eType3, ProblemKind::Maze5] {
        let a = run_trials(kind, 42, 50);
        assert_eq!(a, run_trials(kind, 42, 50));
        assert_ne!(a, run_trials(kind, 43, 50));
    }
}

#[test]
fn starts_are_empty_cells_and_all_occur() {
    let recs = run_trials(ProblemKind::Woods1, 3, 400);
    let map = Map::builtin("woods1").unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for r in &recs {
        assert_eq!(map.tile(r.start), Some(Tile::Empty));
        seen.insert(r.start);
        assert!(r.cut_off || r.reward == 1000.0);
    }
    assert_eq!(seen.len(), 16);
}

#[test]
fn woods1em_combinations_in_equal_numbers() {
    let mut e = env(ProblemKind::Woods1emType1);
    let mut rng = Pcg64Mcg::seed_from_u64(5);
    let mut counts = [0usize; 4];
    for block in 0..100 {
        let mut in_block = [false; 4];
        for _ in 0..4 {
            let p = e.reset(&mut rng);
            let (en, m) = (e.energy(), e.need());
            assert!((0.0..=1.0).contains(&en) && (0.0..=1.0).contains(&m));
            let combo = usize::from(en > 0.5) + 2 * usize::from(m >= 0.5);
            // The bits shown match the drawn values.
            assert_eq!(p.bit(24), Some(en > 0.5));
            assert_eq!(p.bit(25), Some(m >= 0.5));
            assert!(!in_block[combo], "block {block} repeats a combination");
            in_block[combo] = true;
            counts[combo] += 1;
        }
    }
    assert_eq!(counts, [100; 4]);
}

#[test]
fn woods1e_energy_is_uniform_ish() {
    let mut e = env(ProblemKind::Woods1eType1);
    let mut rng = Pcg64Mcg::seed_from_u64(9);
    let high = (0..2000).filter(|_| e.reset(&mut rng).bit(24) == Some(true)).count();
    assert!((900..1100).contains(&high), "{high}");
}
