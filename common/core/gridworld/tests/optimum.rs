//! The optimum against hand-worked values.

use gridworld::{optimum, ChargeOrder, Goal, Map, Pos, Problem, ProblemKind};

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() < 1e-9
}

fn goal_mean(o: &gridworld::Optimum, goal: Goal) -> f64 {
    o.per_goal.iter().find(|g| g.goal == goal).map(|g| g.steps_mean).unwrap_or(f64::NAN)
}

#[test]
fn woods1_is_27_over_16() {
    // F at (1,3): (0,2),(0,3),(0,4),(1,4),(2,4) are 1 step away; the other
    // 11 empty cells 2 steps (row 4 and column 0 reach row 0 / column 4 by wrap).
    let o = optimum(&Problem::new(ProblemKind::Woods1));
    assert_eq!(o.per_start.len(), 16);
    assert!(close(o.steps_mean, 27.0 / 16.0), "{}", o.steps_mean);
    assert!(close(o.reward_mean, 1000.0));
    let ones: Vec<Pos> = o.per_start.iter().filter(|s| close(s.steps_mean, 1.0)).map(|s| s.start).collect();
    assert_eq!(ones, vec![Pos::new(0, 2), Pos::new(0, 3), Pos::new(0, 4), Pos::new(1, 4), Pos::new(2, 4)]);
    assert_eq!(o.cut_off_fraction, 0.0);
}

#[test]
fn woods1e_goals_and_mix() {
    // E at (1,1) mirrors F at (1,3): 5 cells at 1 step, 11 at 2, for each goal.
    for kind in [ProblemKind::Woods1eType1, ProblemKind::Woods1eType2] {
        let o = optimum(&Problem::new(kind));
        assert!(close(goal_mean(&o, Goal::Energy), 27.0 / 16.0));
        assert!(close(goal_mean(&o, Goal::Food), 27.0 / 16.0));
        // Half the trials to E, half to F. Type2: where e crosses 0.5 on the
        // way to F (e in (0.5, 0.51] from a cell 2 from F), E is reachable in
        // exactly 2 steps from every such cell, so the mean is unchanged.
        assert!(close(o.steps_mean, 27.0 / 16.0), "{kind}: {}", o.steps_mean);
        assert!(close(o.reward_mean, 1000.0), "{kind}: {}", o.reward_mean);
    }
}

#[test]
fn woods1e_type3_reward_by_hand() {
    // E pays 1000(1-e), F 1000e, e at arrival = max(0, e0 - 0.01(k-1)).
    // d=1 cells: each half integrates to 375 (1000 * int_0^0.5 (1-e)).
    // d=2 cells: E half 10 (e clamped to 0 for e0 < 0.01) + 1000 *
    // int_0.01^0.5 (1.01-e) = 10 + 369.95 = 379.95; F half 1000 *
    // int_0.51^1 (e-0.01) = 365.05, plus e0 in (0.5,0.51], which switches
    // to E at k=2 and pays 1000 * int_0.5^0.51 (1.01-e) = 5.05: 370.10. Mean = (10*375 + 11*(379.95+370.10))/16.
    let o = optimum(&Problem::new(ProblemKind::Woods1eType3));
    let hand = (10.0 * 375.0 + 11.0 * (379.95 + 370.10)) / 16.0;
    assert!((o.reward_mean - hand).abs() < 1e-6, "{} vs {hand}", o.reward_mean);
    assert!(close(o.steps_mean, 27.0 / 16.0));
    // The deceptive optimum: burn energy to 0 first, then enter E (~1000).
    assert!(o.reward_max.reward_mean > 995.0 && o.reward_max.reward_mean < 1000.0);
    assert!(o.reward_max.steps_mean > 40.0);
}

#[test]
fn key_door_and_carry_flag_go_through_the_key() {
    // K sits where woods1e has E: 27/16 steps to enter K, then K->(0,2)->F = 2.
    for kind in [ProblemKind::KeyDoor, ProblemKind::CarryFlag] {
        let o = optimum(&Problem::new(kind));
        assert!(close(o.steps_mean, 59.0 / 16.0), "{kind}: {}", o.steps_mean);
        assert!(close(o.reward_mean, 1000.0));
        assert!(o.per_goal[0].via_key);
        assert!(close(o.per_goal[0].steps_mean, 59.0 / 16.0));
    }
}

#[test]
fn maze5_matches_the_literature() {
    // 36 empty cells, 166 steps in total: 4.611..., the published 4.61.
    let o = optimum(&Problem::new(ProblemKind::Maze5));
    assert_eq!(o.per_start.len(), 36);
    assert!(close(o.steps_mean, 166.0 / 36.0), "{}", o.steps_mean);
    assert_eq!(format!("{:.2}", o.steps_mean), "4.61");
    // Cells next to F at (1,7): (1,6) and (2,7).
    let g = &o.per_goal[0];
    let ones = g.steps.iter().filter(|s| **s == Some(1)).count();
    assert_eq!(ones, 2);
}

#[test]
fn woods1em_and_maze5em_mixes() {
    // M at (1,2): 3 cells 1 away, 9 at 2, 4 at 3 = 33/16. Mix: half the trials
    // (m high) to M, a quarter each to E and F.
    for kind in [ProblemKind::Woods1emType1, ProblemKind::Woods1emType2] {
        let o = optimum(&Problem::new(kind));
        assert!(close(goal_mean(&o, Goal::Maintenance), 33.0 / 16.0));
        assert!(close(goal_mean(&o, Goal::Energy), 27.0 / 16.0));
        assert!(close(o.steps_mean, 30.0 / 16.0), "{kind}: {}", o.steps_mean);
        assert!(close(o.reward_mean, 1000.0));
    }
    let o = optimum(&Problem::new(ProblemKind::Maze5emType1));
    assert!(close(goal_mean(&o, Goal::Energy), 149.0 / 34.0));
    assert!(close(goal_mean(&o, Goal::Maintenance), 152.0 / 34.0));
    assert!(close(goal_mean(&o, Goal::Food), 152.0 / 34.0));
    assert!(close(o.steps_mean, (0.5 * 152.0 + 0.25 * 149.0 + 0.25 * 152.0) / 34.0));
}

fn corridor(cost: f64, charge: ChargeOrder) -> gridworld::Optimum {
    let map = Map::parse("topology = bounded\nE...F\n").unwrap();
    let p = Problem::with_map(ProblemKind::Woods1eType2, map)
        .unwrap()
        .with_move_cost(cost)
        .unwrap()
        .with_charge_order(charge);
    optimum(&p)
}

#[test]
fn move_cost_and_charge_order_shift_the_optimum() {
    // Corridor E...F, starts at columns 1..3, cost 0.1 per move.
    // Charge after, from column 1 (E 1 away, F 3): e0<=0.5 -> 1 step;
    // (0.5,0.6] -> E in 2; (0.6,0.7] -> E in 3; (0.7,1] -> F in 3: mean 1.9.
    // Column 3: 0.5*3 + 0.5*1 = 2.
    let o = corridor(0.1, ChargeOrder::AfterReward);
    assert!(close(o.per_start[0].steps_mean, 1.9), "{}", o.per_start[0].steps_mean);
    assert!(close(o.per_start[1].steps_mean, 2.0));
    assert!(close(o.per_start[2].steps_mean, 2.0));
    // Charge before: column 1 -> 0.6*1 + 0.1*2 + 0.3*3 = 1.7; column 3 ->
    // F only when e0 > 0.6: 0.6*3 + 0.4*1 = 2.2.
    let o = corridor(0.1, ChargeOrder::BeforeReward);
    assert!(close(o.per_start[0].steps_mean, 1.7), "{}", o.per_start[0].steps_mean);
    assert!(close(o.per_start[2].steps_mean, 2.2), "{}", o.per_start[2].steps_mean);
    // No cost: 2 from everywhere.
    let o = corridor(0.0, ChargeOrder::AfterReward);
    assert!(close(o.steps_mean, 2.0));
    assert!(close(o.reward_mean, 1000.0));
}

#[test]
fn unreachable_goal_counts_as_cut_off() {
    // The right-hand cell is walled off from F.
    let map = Map::parse("topology = bounded\n.F.O.\n").unwrap();
    let o = optimum(&Problem::with_map(ProblemKind::Woods1, map).unwrap().with_step_limit(10).unwrap());
    assert!(close(o.cut_off_fraction, 1.0 / 3.0));
    assert!(close(o.steps_mean, (1.0 + 1.0 + 10.0) / 3.0));
    assert!(close(o.reward_mean, 2000.0 / 3.0));
    assert_eq!(o.per_goal[0].reachable, 2);
}

#[test]
fn performance_score() {
    let o = optimum(&Problem::new(ProblemKind::Woods1));
    assert!(close(o.performance(1000.0, 27.0 / 16.0), 1.0));
    // Half the reward, twice the steps: (0.5 + 0) / 2.
    assert!(close(o.performance(500.0, 27.0 / 8.0), 0.25));
}
