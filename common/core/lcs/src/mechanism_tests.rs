//! Mechanism tests with hand-computed values (crate-internal access).

use rand::{Rng as _, SeedableRng};

use crate::api::{Decision, EndReason, Event, Learner, Mode, StepLearner, TemporalLearner};
use crate::condition::{BitInput, Condition, Interval, OperatorParams, Rng, Ternary};
use crate::config::{Explore, Greedy, TcsConfig, XcsConfig, XtcsConfig, ZcsConfig};
use crate::sets::Set;
use crate::system::Core as _;
use crate::xcs_core::{XClassifier, XcsCore, XcsParams};
use crate::zcs_core::ZClassifier;
use crate::{Tcs, Xcs, Xtcs, Zcs};

fn close(a: f64, b: f64) {
    assert!((a - b).abs() < 1e-9 * (1.0 + b.abs()), "{a} != {b}");
}

fn core(cfg: &XcsConfig, n_actions: usize) -> XcsCore<Ternary> {
    XcsCore::new(XcsParams::from_xcs(cfg, n_actions), n_actions, 4, Rng::seed_from_u64(3))
}

#[allow(clippy::too_many_arguments)] // test helper mirroring the classifier fields
fn xcl(cond: &str, action: u32, p: f64, eps: f64, f: f64, exp: u64, n: u32, as_size: f64) -> XClassifier<Ternary> {
    XClassifier { cond: Ternary::parse(cond).unwrap(), action, p, eps, f, exp, ts: 0, as_size, n }
}

fn push(c: &mut XcsCore<Ternary>, cl: XClassifier<Ternary>) -> u32 {
    c.micro += cl.n as u64;
    c.pop.push(cl);
    (c.pop.len() - 1) as u32
}

#[test]
fn mam_then_widrow_hoff() {
    // beta = 0.2: the running mean for exp < 5, Widrow-Hoff from exp = 5.
    let mut c = core(&XcsConfig::default(), 1);
    let i = push(&mut c, xcl("####", 0, 10.0, 0.0, 10.0, 0, 1, 1.0));
    c.sets.a = vec![i];
    for target in [100.0, 200.0, 300.0, 400.0] {
        c.update(Set::A, target);
    }
    let cl = &c.pop[0];
    // p: 100, 150, 200, 250. eps: 0, (|200-150|-0)/2=25, 25+(100-25)/3=50, 50+(150-50)/4=75.
    close(cl.p, 250.0);
    close(cl.eps, 75.0);
    close(cl.as_size, 1.0);
    assert_eq!(cl.exp, 4);
    c.update(Set::A, 500.0);
    let cl = &c.pop[0];
    close(cl.p, 250.0 + 0.2 * 250.0); // 300
    close(cl.eps, 75.0 + 0.2 * (200.0 - 75.0)); // |500 - 300| = 200 -> 100
    assert_eq!(cl.exp, 5);
}

#[test]
fn update_p_eps_as_accuracy_and_fitness() {
    let cfg = XcsConfig { nu: 1.0, eps0: 10.0, alpha: 0.1, ..Default::default() };
    let mut c = core(&cfg, 1);
    let a = push(&mut c, xcl("1###", 0, 10.0, 0.0, 10.0, 0, 1, 1.0));
    let b = push(&mut c, xcl("1#0#", 0, 500.0, 100.0, 0.5, 10, 3, 2.0));
    c.sets.a = vec![a, b];
    c.update(Set::A, 1000.0);
    let (ca, cb) = (&c.pop[0], &c.pop[1]);
    // a: MAM with exp 1 -> p = 1000, eps = 0, as = 4 (summed numerosity).
    close(ca.p, 1000.0);
    close(ca.eps, 0.0);
    close(ca.as_size, 4.0);
    // b: Widrow-Hoff: p = 500 + 0.2*500 = 600; eps = 100 + 0.2*(400-100) = 160; as = 2 + 0.2*2.
    close(cb.p, 600.0);
    close(cb.eps, 160.0);
    close(cb.as_size, 2.4);
    // k_a = 1 (eps < eps0); k_b = 0.1 * (160/10)^-1 = 0.00625.
    close(c.accuracy(160.0), 0.00625);
    close(c.accuracy(9.99), 1.0);
    // relative accuracy with numerosity: sum = 1*1 + 0.00625*3 = 1.01875.
    let ka = 1.0 / 1.01875;
    let kb = 0.01875 / 1.01875;
    close(ca.f, 10.0 + 0.2 * (ka - 10.0));
    close(cb.f, 0.5 + 0.2 * (kb - 0.5));
}

#[test]
fn gradient_scales_prediction_step_by_fitness_share() {
    let cfg = XcsConfig { gradient: true, ..Default::default() };
    let mut c = core(&cfg, 1);
    let a = push(&mut c, xcl("####", 0, 0.0, 0.0, 3.0, 10, 1, 1.0));
    let b = push(&mut c, xcl("###1", 0, 0.0, 0.0, 1.0, 10, 1, 1.0));
    c.sets.a = vec![a, b];
    c.update(Set::A, 100.0);
    close(c.pop[0].p, 0.2 * 0.75 * 100.0);
    close(c.pop[1].p, 0.2 * 0.25 * 100.0);
}

#[test]
fn deletion_vote_with_and_without_low_fitness_term() {
    let c = core(&XcsConfig::default(), 1); // theta_del 20, delta 0.1
    let mean_f = 0.1;
    // as 5 x n 2 = 10; micro fitness 0.005 < 0.01 and exp 25 > 20 -> 10 * 0.1/0.005 = 200.
    close(c.deletion_vote(&xcl("####", 0, 0.0, 0.0, 0.01, 25, 2, 5.0), mean_f), 200.0);
    // Inexperienced: no term.
    close(c.deletion_vote(&xcl("####", 0, 0.0, 0.0, 0.01, 20, 2, 5.0), mean_f), 10.0);
    // Fit enough (0.025 >= 0.01): no term.
    close(c.deletion_vote(&xcl("####", 0, 0.0, 0.0, 0.05, 25, 2, 5.0), mean_f), 10.0);
}

#[test]
fn deletion_keeps_numerosity_at_n() {
    let cfg = XcsConfig { n: 3, ..Default::default() };
    let mut c = core(&cfg, 1);
    push(&mut c, xcl("####", 0, 0.0, 0.0, 1.0, 0, 2, 1.0));
    push(&mut c, xcl("1###", 0, 0.0, 0.0, 1.0, 0, 2, 1.0));
    c.enforce_size();
    assert_eq!(c.micro, 3);
    assert_eq!(c.pop.iter().map(|c| c.n as u64).sum::<u64>(), 3);
    assert_eq!(c.rec.deletions, 1);
}

#[test]
fn ga_triggers_on_numerosity_weighted_mean_time_stamp() {
    let cfg = XcsConfig { theta_ga: 25, chi: 0.0, mu: 0.0, ga_subsumption: false, ..Default::default() };
    let mut c = core(&cfg, 1);
    let mut a = xcl("1###", 0, 10.0, 0.0, 1.0, 0, 1, 1.0);
    a.ts = 10;
    let mut b = xcl("11##", 0, 10.0, 0.0, 1.0, 0, 3, 1.0);
    b.ts = 40;
    let (ia, ib) = (push(&mut c, a), push(&mut c, b));
    c.sets.a = vec![ia, ib];
    let x = BitInput::parse("1111").unwrap();
    // mean ts = (10 + 3*40)/4 = 32.5; at time 57 the age is 24.5 <= 25.
    c.time = 57;
    c.ga(Set::A, &x, 0.0);
    assert_eq!(c.rec.ga_runs, 0);
    assert_eq!(c.pop[0].ts, 10);
    // At 58 the age is 25.5 > 25: GA runs and stamps the set.
    c.time = 58;
    c.ga(Set::A, &x, 0.0);
    assert_eq!(c.rec.ga_runs, 1);
    assert!(c.pop.iter().all(|cl| cl.ts == 58));
    // Two copies of parents merged into identical classifiers; offspring F x 0.1.
    assert_eq!(c.micro, 6);
    assert_eq!(c.pop.len(), 2);
}

#[test]
fn ga_children_get_parent_means_and_reduced_fitness() {
    let cfg = XcsConfig { theta_ga: 0, chi: 1.0, mu: 0.0, ga_subsumption: false, ..Default::default() };
    let mut distinct_seen = false;
    for seed in 0..20 {
        let mut c = XcsCore::<Ternary>::new(XcsParams::from_xcs(&cfg, 1), 1, 4, Rng::seed_from_u64(seed));
        let a = push(&mut c, xcl("0000", 0, 100.0, 4.0, 0.6, 3, 1, 1.0));
        let b = push(&mut c, xcl("1111", 0, 300.0, 8.0, 0.2, 3, 1, 1.0));
        c.sets.a = vec![a, b];
        c.time = 5;
        c.ga(Set::A, &BitInput::parse("0101").unwrap(), 0.0);
        assert_eq!(c.micro, 4);
        for cl in &c.pop[2..] {
            assert_eq!((cl.exp, cl.ts), (0, 5));
            // Distinct parents: means (200, 6, 0.4), F x 0.1 and eps x 0.25; a parent
            // drawn twice: its own values, F x 0.1, eps x 0.25.
            let v = (cl.p, cl.eps, cl.f);
            let ok = [(200.0, 1.5, 0.04), (100.0, 1.0, 0.06), (300.0, 2.0, 0.02)]
                .iter()
                .any(|&(p, e, f)| (v.0 - p).abs() < 1e-9 && (v.1 - e).abs() < 1e-9 && (v.2 - f).abs() < 1e-12);
            assert!(ok, "child values {v:?}");
            distinct_seen |= (v.0 - 200.0).abs() < 1e-9;
        }
    }
    assert!(distinct_seen);
}

#[test]
fn ga_subsumption_by_accurate_experienced_general_parent() {
    // mu = 1 with niche mutation turns every `#` into the input bit: the
    // children are `1010`, subsumed by the parent `####` (exp 30 > 20, eps 1 < 10).
    let cfg = XcsConfig {
        theta_ga: 0,
        chi: 0.0,
        mu: 1.0,
        ga_subsumption: true,
        mutation: crate::config::Mutation::Niche,
        ..Default::default()
    };
    let x = BitInput::parse("1010").unwrap();
    let mut c = core(&cfg, 1);
    let i = push(&mut c, xcl("####", 0, 500.0, 1.0, 0.5, 30, 1, 1.0));
    c.sets.a = vec![i];
    c.time = 10;
    c.ga(Set::A, &x, 0.0);
    assert_eq!(c.pop.len(), 1);
    assert_eq!(c.pop[0].n, 3);
    assert_eq!(c.rec.ga_subsumed, 2);
    assert_eq!(c.micro, 3);
    // Inexperienced parent: children inserted (identical, so one macro of n 2).
    let mut c = core(&cfg, 1);
    let i = push(&mut c, xcl("####", 0, 500.0, 1.0, 0.5, 20, 1, 1.0));
    c.sets.a = vec![i];
    c.time = 10;
    c.ga(Set::A, &x, 0.0);
    assert_eq!(c.pop.len(), 2);
    assert_eq!(c.pop[1].cond.to_string(), "1010");
    assert_eq!(c.pop[1].n, 2);
    close(c.pop[1].f, 0.5 * 0.1);
    assert_eq!(c.pop[1].exp, 0);
    // Switched off: children inserted even under a good parent.
    let cfg = XcsConfig { ga_subsumption: false, ..cfg };
    let mut c = core(&cfg, 1);
    let i = push(&mut c, xcl("####", 0, 500.0, 1.0, 0.5, 30, 1, 1.0));
    c.sets.a = vec![i];
    c.time = 10;
    c.ga(Set::A, &x, 0.0);
    assert_eq!(c.pop.len(), 2);
}

#[test]
fn action_set_subsumption_absorbs_more_specific_members() {
    let cfg = XcsConfig { as_subsumption: true, ..Default::default() };
    let mut c = core(&cfg, 1);
    let a = push(&mut c, xcl("1###", 0, 0.0, 0.0, 1.0, 30, 2, 1.0));
    let b = push(&mut c, xcl("10##", 0, 0.0, 0.0, 1.0, 30, 3, 1.0));
    let d = push(&mut c, xcl("0#1#", 0, 0.0, 0.0, 1.0, 30, 1, 1.0));
    c.sets.a = vec![a, b, d];
    c.update(Set::A, 0.0);
    // `1###` is the most general; it subsumes `10##` (not `0#1#`): n 2 + 3.
    assert_eq!(c.pop.len(), 2);
    let g = c.pop.iter().find(|x| x.cond.to_string() == "1###").unwrap();
    assert_eq!(g.n, 5);
    assert_eq!(c.micro, 6);
    assert_eq!(c.sets.a.len(), 2);
}

#[test]
fn tournament_with_everyone_picks_best_micro_fitness() {
    let cfg = XcsConfig { selection: crate::config::Selection::Tournament, tournament_size: 1.0, ..Default::default() };
    let mut c = core(&cfg, 1);
    let a = push(&mut c, xcl("####", 0, 0.0, 0.0, 0.9, 0, 3, 1.0)); // F/n = 0.3
    let b = push(&mut c, xcl("1###", 0, 0.0, 0.0, 0.4, 0, 1, 1.0)); // 0.4: best
    let d = push(&mut c, xcl("11##", 0, 0.0, 0.0, 0.1, 0, 1, 1.0));
    c.sets.a = vec![a, b, d];
    for _ in 0..20 {
        assert_eq!(c.select_parent(Set::A, None), 1);
    }
}

#[test]
fn covering_until_theta_mna_actions() {
    let x = BitInput::parse("0110").unwrap();
    let mut c = core(&XcsConfig::default(), 4);
    c.match_set(&x);
    assert_eq!(c.rec.covers, 4);
    let mut actions: Vec<u32> = c.pop.iter().map(|c| c.action).collect();
    actions.sort();
    assert_eq!(actions, vec![0, 1, 2, 3]);
    for cl in &c.pop {
        assert!(cl.cond.matches(&x));
        assert_eq!((cl.p, cl.eps, cl.f, cl.exp, cl.n, cl.as_size), (10.0, 0.0, 0.01, 0, 1, 1.0));
    }
    // theta_mna = 2: exactly two covers.
    let mut c = core(&XcsConfig { theta_mna: 2, ..Default::default() }, 4);
    c.match_set(&x);
    assert_eq!(c.rec.covers, 2);
    assert_eq!(c.sets.m.len(), 2);
    assert_ne!(c.pop[0].action, c.pop[1].action);
    // An existing matching classifier for action 1: three covers.
    let mut c = core(&XcsConfig::default(), 4);
    push(&mut c, xcl("#1##", 1, 0.0, 0.0, 1.0, 0, 1, 1.0));
    c.match_set(&x);
    assert_eq!(c.rec.covers, 3);
    assert_eq!(c.sets.m.len(), 4);
}

#[test]
fn prediction_array_is_fitness_weighted() {
    let mut c = core(&XcsConfig::default(), 2);
    push(&mut c, xcl("####", 0, 100.0, 0.0, 3.0, 0, 1, 1.0));
    push(&mut c, xcl("1###", 0, 200.0, 0.0, 1.0, 0, 1, 1.0));
    push(&mut c, xcl("####", 1, 50.0, 0.0, 1.0, 0, 1, 1.0));
    c.match_set(&BitInput::parse("1000").unwrap());
    c.prediction_array();
    close(c.pa[0], (300.0 + 200.0) / 4.0);
    close(c.pa[1], 50.0);
    close(c.max_pa(), 125.0);
    assert_eq!(c.choose_action(Mode::Exploit), 0);
}

/// The counts of the actions `choose_action(Explore)` picks over 4000 decisions on a core
/// whose \[M\] advocates actions 0 (best, 125), 1 (50) and 3 (10); action 2 is absent.
fn epsilon_counts(p_explore: f64) -> [usize; 4] {
    let cfg = XcsConfig { explore: Explore::Epsilon, p_explore, theta_mna: 1, ..Default::default() };
    let mut c = core(&cfg, 4);
    push(&mut c, xcl("####", 0, 125.0, 0.0, 1.0, 0, 1, 1.0));
    push(&mut c, xcl("####", 1, 50.0, 0.0, 1.0, 0, 1, 1.0));
    push(&mut c, xcl("####", 3, 10.0, 0.0, 1.0, 0, 1, 1.0));
    c.match_set(&BitInput::parse("1000").unwrap());
    c.prediction_array();
    let mut counts = [0; 4];
    for _ in 0..4000 {
        counts[c.choose_action(Mode::Explore)] += 1;
    }
    counts
}

#[test]
fn epsilon_greedy_is_random_among_present_with_p_explore_else_best() {
    assert_eq!(epsilon_counts(0.0), [4000, 0, 0, 0], "p_explore 0: always the best");
    let all = epsilon_counts(1.0);
    assert_eq!(all[2], 0, "never an action absent from [M]");
    for k in [0, 1, 3] {
        assert!((1150..1520).contains(&all[k]), "p_explore 1: uniform over the three present: {all:?}");
    }
    // p_explore 0.5: the best 0.5 + 0.5/3 of the time, each other present action 0.5/3.
    let half = epsilon_counts(0.5);
    assert!((2500..2840).contains(&half[0]), "{half:?}");
    assert!((560..780).contains(&half[1]) && (560..780).contains(&half[3]) && half[2] == 0, "{half:?}");
    // Exploit decisions stay greedy whatever p_explore.
    let cfg = XcsConfig { explore: Explore::Epsilon, p_explore: 1.0, ..Default::default() };
    let mut c = core(&cfg, 2);
    push(&mut c, xcl("####", 1, 100.0, 0.0, 1.0, 0, 1, 1.0));
    push(&mut c, xcl("####", 0, 10.0, 0.0, 1.0, 0, 1, 1.0));
    c.match_set(&BitInput::parse("1000").unwrap());
    c.prediction_array();
    assert!((0..100).all(|_| c.choose_action(Mode::Exploit) == 1));
}

#[test]
fn epsilon_greedy_in_zcs_and_tcs_configs() {
    // ZCS's explore decisions under p_explore 0: the largest summed strength, every time.
    // (A fresh system per seed: rewards would move the strengths.)
    let cfg = ZcsConfig { n: 10, rho: 0.0, phi: 0.0, explore: Explore::Epsilon, p_explore: 0.0, ..Default::default() };
    let t = |s: &str| Ternary::parse(s).unwrap();
    let x = BitInput::parse("11").unwrap();
    for seed in 0..20 {
        let mut z: Zcs<Ternary> = Zcs::new(cfg.clone(), 2, 2, seed).unwrap();
        z.set_population(vec![zcl(t("1#"), 0, 10.0), zcl(t("11"), 0, 20.0), zcl(t("#1"), 1, 5.0)]);
        z.start_trial();
        assert_eq!(z.decide(&x, Mode::Explore).unwrap(), 0, "seed {seed}");
    }
    assert!(TcsConfig::from_toml_str("explore = \"epsilon\"\np_explore = 0.3").is_ok());
    assert!(XtcsConfig::from_toml_str("explore = \"epsilon\"").is_ok(), "X-TCS takes ε-greedy as an option");
    assert!(XcsConfig::from_toml_str("p_explore = 1.5").is_err());
}

// ---- ZCS ----

fn zcl<C: Condition>(cond: C, action: u32, s: f64) -> ZClassifier<C> {
    ZClassifier { cond, action, s }
}

fn zcs_hand() -> Zcs<Ternary> {
    let cfg = ZcsConfig { n: 10, rho: 0.0, phi: 0.0, explore: Explore::Deterministic, ..Default::default() };
    let mut z: Zcs<Ternary> = Zcs::new(cfg, 2, 2, 1).unwrap();
    let t = |s: &str| Ternary::parse(s).unwrap();
    z.set_population(vec![zcl(t("1#"), 0, 10.0), zcl(t("11"), 0, 20.0), zcl(t("#1"), 1, 5.0), zcl(t("00"), 1, 7.0)]);
    z
}

#[test]
fn zcs_bucket_reward_share_pass_back_and_tax() {
    let mut z = zcs_hand();
    let x = BitInput::parse("11").unwrap();
    let a = z.decide(&x, Mode::Explore).unwrap();
    assert_eq!(a, 0); // sums: a0 = 30, a1 = 5
    let s: Vec<f64> = z.population().iter().map(|c| c.s).collect();
    // bucket 0.2*10 + 0.2*20 = 6 leaves [A] (no [A]-1 yet); tax 10% on `#1`.
    close(s[0], 8.0);
    close(s[1], 16.0);
    close(s[2], 4.5);
    close(s[3], 7.0);
    z.reward(100.0, false).unwrap();
    // beta r / |A| = 0.2 * 100 / 2 = 10 each.
    close(z.population()[0].s, 18.0);
    close(z.population()[1].s, 26.0);
    assert_eq!(z.prev_action_set(), &[0, 1]);
    // Next step, "01": [M] = [A] = {`#1`}; its bucket 0.2*4.5 = 0.9 goes
    // to [A]-1 discounted: 0.71 * 0.9 / 2 each.
    let a = z.decide(&BitInput::parse("01").unwrap(), Mode::Explore).unwrap();
    assert_eq!(a, 1);
    let s: Vec<f64> = z.population().iter().map(|c| c.s).collect();
    close(s[2], 3.6);
    close(s[0], 18.0 + 0.71 * 0.9 / 2.0);
    close(s[1], 26.0 + 0.71 * 0.9 / 2.0);
    close(s[3], 7.0);
    let out = z.reward(0.0, true).unwrap();
    assert!(z.prev_action_set().is_empty());
    assert_eq!(out.trial.unwrap().steps, 2);
    close(out.trial.unwrap().total_reward, 100.0);
}

#[test]
fn zcs_covers_when_match_strength_below_phi_mean() {
    let cfg = ZcsConfig { n: 4, rho: 0.0, phi: 0.5, explore: Explore::Deterministic, ..Default::default() };
    let mut z: Zcs<Ternary> = Zcs::new(cfg, 2, 2, 1).unwrap();
    let t = |s: &str| Ternary::parse(s).unwrap();
    // mean strength (1 + 30 + 30 + 30)/4 = 22.75; [M] for "11" = {`11`} with 1 < 11.375.
    z.set_population(vec![zcl(t("11"), 0, 1.0), zcl(t("00"), 0, 30.0), zcl(t("00"), 1, 30.0), zcl(t("01"), 1, 30.0)]);
    z.decide(&BitInput::parse("11").unwrap(), Mode::Exploit).unwrap();
    assert_eq!(z.last_step().covers, 1);
    let pop = z.population();
    assert_eq!(pop.len(), 4); // full: one replaced by inverse-strength roulette
    let new = pop.last().unwrap();
    assert!(new.cond.matches(&BitInput::parse("11").unwrap()));
    close(new.s, 22.75);
}

#[test]
fn zcs_deterministic_mode_no_ga_but_reinforcement() {
    let cfg = ZcsConfig { n: 10, rho: 1.0, phi: 0.0, ..Default::default() };
    let mut z: Zcs<Ternary> = Zcs::new(cfg, 2, 4, 9).unwrap();
    let t = |s: &str| Ternary::parse(s).unwrap();
    z.set_population(vec![
        zcl(t("####"), 0, 10.0),
        zcl(t("1###"), 1, 12.0),
        zcl(t("0###"), 1, 8.0),
        zcl(t("##11"), 0, 5.0),
    ]);
    let conds: Vec<String> = z.population().iter().map(|c| format!("{}:{}", c.cond, c.action)).collect();
    // "1011": [M] sums a0 = 10 + 5 = 15, a1 = 12 -> a0 deterministically.
    z.start_trial();
    assert_eq!(z.decide(&BitInput::parse("1011").unwrap(), Mode::Deterministic).unwrap(), 0);
    z.reward(100.0, true).unwrap();
    // bucket 20% out, reward 0.2*100/2 in; tax 10% on the other action.
    close(z.population()[0].s, 8.0 + 10.0);
    close(z.population()[3].s, 4.0 + 10.0);
    close(z.population()[1].s, 12.0 * 0.9);
    // "0000": a0 = 18 vs a1 = 8 -> a0.
    z.start_trial();
    assert_eq!(z.decide(&BitInput::parse("0000").unwrap(), Mode::Deterministic).unwrap(), 0);
    z.reward(0.0, true).unwrap();
    for _ in 0..30 {
        z.start_trial();
        z.decide(&BitInput::parse("1100").unwrap(), Mode::Deterministic).unwrap();
        z.reward(1.0, true).unwrap();
        assert_eq!(z.last_step().ga_runs, 0);
    }
    let after: Vec<String> = z.population().iter().map(|c| format!("{}:{}", c.cond, c.action)).collect();
    assert_eq!(after, conds);
    // Explore with rho = 1 runs the GA every step.
    z.start_trial();
    z.decide(&BitInput::parse("0101").unwrap(), Mode::Explore).unwrap();
    z.reward(0.0, true).unwrap();
    assert_eq!(z.last_step().ga_runs, 1);
}

#[test]
fn zcs_greedy_strongest_takes_the_strongest_classifiers_action_not_the_largest_sum() {
    // "1011": sums a0 = 10 + 5 = 15 against a1 = 12, but the strongest classifier (12) is a1's.
    let t = |s: &str| Ternary::parse(s).unwrap();
    let pop = || vec![zcl(t("####"), 0, 10.0), zcl(t("1###"), 1, 12.0), zcl(t("0###"), 1, 8.0), zcl(t("##11"), 0, 5.0)];
    let x = BitInput::parse("1011").unwrap();
    for (greedy, want) in [(Greedy::Sum, 0), (Greedy::Strongest, 1)] {
        let cfg = ZcsConfig { n: 10, rho: 0.0, phi: 0.0, greedy, ..Default::default() };
        let mut z: Zcs<Ternary> = Zcs::new(cfg, 2, 4, 9).unwrap();
        z.set_population(pop());
        z.start_trial();
        assert_eq!(z.decide(&x, Mode::Deterministic).unwrap(), want, "{greedy:?}");
        z.reward(0.0, true).unwrap();
    }
    // The default is the sum (lcs.md), and on-line (roulette) decisions ignore the option.
    assert_eq!(ZcsConfig::default().greedy, Greedy::Sum);
    let mut c = ZcsConfig::default();
    c.set("greedy", "strongest").unwrap();
    assert_eq!(c.greedy, Greedy::Strongest);
    assert!(c.set("greedy", "mean").is_err());
    let cfg =
        ZcsConfig { n: 10, rho: 0.0, phi: 0.0, tau: 0.0, beta: 1e-9, greedy: Greedy::Strongest, ..Default::default() };
    let mut z: Zcs<Ternary> = Zcs::new(cfg, 2, 4, 3).unwrap();
    z.set_population(pop());
    let mut zeros = 0;
    for _ in 0..2000 {
        z.start_trial();
        zeros += usize::from(z.decide(&x, Mode::Explore).unwrap() == 0);
        z.reward(0.0, true).unwrap();
    }
    // Roulette on the sums: a0 with probability 15/27.
    assert!((1000..1230).contains(&zeros), "{zeros}");
}

// ---- TCS ----

fn iv(a: f64, b: f64) -> Interval {
    Interval::from_pairs(&[(a, b)])
}

fn tcs_hand(s0: f64, s1: f64) -> Tcs<Interval> {
    let cfg = TcsConfig { n: 10, tau: 0.0, rho: 0.0, phi: 0.0, explore: Explore::Deterministic, ..Default::default() };
    let mut t: Tcs<Interval> = Tcs::new(cfg, 2, 1, 1).unwrap();
    // Swapped bounds on purpose: (0.6, 0.2) is the interval [0.2, 0.6].
    t.set_population(vec![zcl(iv(0.6, 0.2), 0, s0), zcl(iv(0.2, 0.4), 0, s1), zcl(iv(0.5, 0.9), 1, 1.0)]);
    t.start_trial(0.0);
    assert_eq!(t.start_action(&[0.3], 0.0, Mode::Explore).unwrap(), 0);
    assert_eq!(t.action_set(), &[0, 1]);
    t
}

fn strengths(t: &Tcs<Interval>) -> Vec<f64> {
    t.population().iter().map(|c| c.s).collect()
}

#[test]
fn tcs_all_continue() {
    let mut t = tcs_hand(10.0, 20.0);
    assert_eq!(t.offer(&[0.35], 1.0).unwrap(), Decision::Continue);
    assert_eq!(t.action_set(), &[0, 1]);
    assert_eq!(strengths(&t), vec![10.0, 20.0, 1.0]);
    assert!(t.action_running());
}

#[test]
fn tcs_all_drop_ends_action_with_bucket() {
    let mut t = tcs_hand(10.0, 20.0);
    assert_eq!(t.offer(&[0.95], 2.0).unwrap(), Decision::End(EndReason::AllDropped));
    assert!(!t.action_running());
    assert_eq!(t.prev_action_set(), &[0, 1]);
    close(t.prev_duration(), 2.0);
    let s = strengths(&t);
    close(s[0], 8.0);
    close(s[1], 16.0);
}

#[test]
fn tcs_split_continue_wins() {
    let mut t = tcs_hand(30.0, 20.0);
    // 0.5: `[0.2,0.6]` continues, `[0.2,0.4]` drops; the strongest (30) continues.
    assert_eq!(t.offer(&[0.5], 1.0).unwrap(), Decision::Continue);
    assert_eq!(t.action_set(), &[0]);
    assert_eq!(t.last_drop_set(), &[1]);
    assert_eq!(strengths(&t), vec![30.0, 20.0, 1.0]); // drop gets no update
                                                      // Bumper with a last drop set: it is carried, pays its bucket.
    assert_eq!(t.event(Event::Bumper, 3.0).unwrap(), EndReason::Bumper);
    assert_eq!(t.prev_action_set(), &[1]);
    let s = strengths(&t);
    close(s[0], 30.0);
    close(s[1], 16.0);
    close(t.prev_duration(), 3.0);
}

#[test]
fn tcs_split_drop_wins() {
    let mut t = tcs_hand(10.0, 20.0);
    assert_eq!(t.offer(&[0.5], 1.0).unwrap(), Decision::End(EndReason::DropWon));
    assert_eq!(t.prev_action_set(), &[1]); // continue excluded
    let s = strengths(&t);
    close(s[0], 10.0);
    close(s[1], 16.0);
}

#[test]
fn tcs_bumper_without_drop_set_carries_nothing() {
    let mut t = tcs_hand(10.0, 20.0);
    assert_eq!(t.event(Event::Bumper, 1.0).unwrap(), EndReason::Bumper);
    assert!(t.prev_action_set().is_empty());
    assert_eq!(strengths(&t), vec![10.0, 20.0, 1.0]);
    assert!(!t.action_running());
}

#[test]
fn tcs_reward_with_temporal_discounts() {
    let mut t = tcs_hand(10.0, 20.0);
    t.offer(&[0.95], 2.0).unwrap(); // all drop at t = 2: t_i = 2
    assert_eq!(t.start_action(&[0.7], 2.0, Mode::Explore).unwrap(), 1);
    assert_eq!(t.event(Event::Reward { r: 100.0 }, 5.0).unwrap(), EndReason::Reward);
    let s = strengths(&t);
    // [A] = {c2}: bucket 0.2 * 1 = 0.2; [A]-1 gets exp(-0.7 * 2) * 0.2 / 2 each;
    // [A] gets beta exp(-sigma t') r = 0.2 * exp(-0.1 * 5) * 100.
    close(s[0], 8.0 + (-1.4f64).exp() * 0.1);
    close(s[1], 16.0 + (-1.4f64).exp() * 0.1);
    close(s[2], 0.8 + 0.2 * (-0.5f64).exp() * 100.0);
    let tr = t.last_trial().unwrap();
    assert_eq!((tr.end, tr.steps, tr.duration), (Some(EndReason::Reward), 2, 5.0));
    assert!(t.prev_action_set().is_empty());
    assert!(t.start_action(&[0.3], 6.0, Mode::Explore).is_err()); // trial over
}

#[test]
fn tcs_timeout_no_update() {
    let mut t = tcs_hand(10.0, 20.0);
    t.offer(&[0.95], 2.0).unwrap();
    t.start_action(&[0.7], 2.0, Mode::Explore).unwrap();
    let before = strengths(&t);
    assert_eq!(t.event(Event::Timeout, 4.0).unwrap(), EndReason::Timeout);
    assert_eq!(strengths(&t), before);
    assert!(t.prev_action_set().is_empty());
    assert_eq!(t.last_trial().unwrap().end, Some(EndReason::Timeout));
}

// ---- X-TCS ----

fn xt(cond: Interval, action: u32, p: f64) -> XClassifier<Interval> {
    XClassifier { cond, action, p, eps: 0.0, f: 1.0, exp: 10, ts: 0, as_size: 1.0, n: 1 }
}

fn xtcs_hand(p1: f64) -> Xtcs<Interval> {
    let cfg = XtcsConfig { theta_mna: 1, theta_ga: 1_000_000, explore: Explore::Deterministic, ..Default::default() };
    let mut x: Xtcs<Interval> = Xtcs::new(cfg, 2, 1, 1).unwrap();
    x.insert_classifier(xt(iv(0.2, 0.6), 0, 100.0));
    x.insert_classifier(xt(iv(0.4, 0.2), 0, p1));
    x.insert_classifier(xt(iv(0.5, 0.9), 1, 10.0));
    x.start_trial(0.0);
    assert_eq!(x.start_action(&[0.3], 0.0, Mode::Explore).unwrap(), 0);
    x
}

#[test]
fn xtcs_drop_decision_branches() {
    let mut x = xtcs_hand(50.0);
    assert_eq!(x.offer(&[0.35], 1.0).unwrap(), Decision::Continue);
    assert_eq!(x.action_set(), &[0, 1]);
    // Split: continue predicts 100, drop 50: continue wins.
    assert_eq!(x.offer(&[0.5], 2.0).unwrap(), Decision::Continue);
    assert_eq!(x.action_set(), &[0]);
    assert_eq!(x.last_drop_set(), &[1]);
    assert_eq!(x.event(Event::Bumper, 3.0).unwrap(), EndReason::Bumper);
    assert_eq!(x.prev_action_set(), &[1]);
    // Split with drop predicting 200: drop wins.
    let mut x = xtcs_hand(200.0);
    assert_eq!(x.offer(&[0.5], 1.0).unwrap(), Decision::End(EndReason::DropWon));
    assert_eq!(x.prev_action_set(), &[1]);
    // All drop.
    let mut x = xtcs_hand(50.0);
    assert_eq!(x.offer(&[0.95], 1.0).unwrap(), Decision::End(EndReason::AllDropped));
    assert_eq!(x.prev_action_set(), &[0, 1]);
    // Bumper without drop set.
    let mut x = xtcs_hand(50.0);
    assert_eq!(x.event(Event::Bumper, 1.0).unwrap(), EndReason::Bumper);
    assert!(x.prev_action_set().is_empty());
    // Timeout: no update.
    let mut x = xtcs_hand(50.0);
    let before: Vec<f64> = x.population().iter().map(|c| c.p).collect();
    x.event(Event::Timeout, 1.0).unwrap();
    assert_eq!(x.population().iter().map(|c| c.p).collect::<Vec<_>>(), before);
}

/// `drop_decision = array`: a split is decided on the prediction array of the current
/// sample's match set, not on the two sets' predictions.
#[test]
fn xtcs_drop_decision_on_the_prediction_array() {
    use crate::config::DropDecision;
    let hand = |p1: f64, rival: Option<f64>| {
        let cfg = XtcsConfig {
            theta_mna: 1,
            theta_ga: 1_000_000,
            explore: Explore::Deterministic,
            drop_decision: DropDecision::Array,
            ..Default::default()
        };
        let mut x: Xtcs<Interval> = Xtcs::new(cfg, 2, 1, 1).unwrap();
        x.insert_classifier(xt(iv(0.2, 0.6), 0, 100.0));
        x.insert_classifier(xt(iv(0.4, 0.2), 0, p1));
        x.insert_classifier(xt(iv(0.5, 0.9), 1, 10.0));
        if let Some(p) = rival {
            x.insert_classifier(xt(iv(0.45, 0.55), 1, p));
        }
        x.start_trial(0.0);
        assert_eq!(x.start_action(&[0.3], 0.0, Mode::Explore).unwrap(), 0);
        x
    };
    // No split (every member of [A] still matches): the action goes on, whatever the array.
    let mut x = hand(50.0, Some(500.0));
    assert_eq!(x.offer(&[0.35], 1.0).unwrap(), Decision::Continue);
    assert_eq!(x.action_set(), &[0, 1]);
    // The drop set predicting 200 would win under `sets`; here the array at 0.5 holds
    // action 0 at 100 (c0) against action 1 at 10 (c2): the running action stays the best.
    let mut x = hand(200.0, None);
    assert_eq!(x.offer(&[0.5], 1.0).unwrap(), Decision::Continue);
    assert_eq!((x.action_set(), x.last_drop_set()), (&[0u32][..], &[1u32][..]));
    // A rival of action 1 matching 0.5 lifts its entry to (10 + 500) / 2 = 255 > 100: drop
    // wins, [A] = drop.
    let mut x = hand(50.0, Some(500.0));
    assert_eq!(x.offer(&[0.5], 1.0).unwrap(), Decision::End(EndReason::DropWon));
    assert_eq!(x.prev_action_set(), &[1]);
    // The array was read, not formed: [P] is unchanged (no covering).
    assert_eq!(x.population().len(), 4);
    // The same population under `sets`: continue (100) against drop (50): continue wins.
    let mut y = xtcs_hand(50.0);
    y.insert_classifier(xt(iv(0.45, 0.55), 1, 500.0));
    y.start_trial(0.0);
    assert_eq!(y.start_action(&[0.3], 0.0, Mode::Explore).unwrap(), 0);
    assert_eq!(y.offer(&[0.5], 1.0).unwrap(), Decision::Continue);
}

#[test]
fn xtcs_temporal_targets() {
    let mut x = xtcs_hand(50.0);
    x.offer(&[0.95], 2.0).unwrap(); // [A]-1 = {c0, c1}, t_i = 2
    assert_eq!(x.start_action(&[0.7], 2.0, Mode::Explore).unwrap(), 1);
    // Target exp(-eta t_i) max PA = exp(-0.1 * 2) * 10; Widrow-Hoff (exp 11).
    let target = (-0.2f64).exp() * 10.0;
    let p = x.population();
    close(p[0].p, 100.0 + 0.2 * (target - 100.0));
    close(p[1].p, 50.0 + 0.2 * (target - 50.0));
    assert_eq!(p[0].exp, 11);
    // Reward 1000 at t = 5: target exp(-sigma t') r = exp(-0.05 * 5) * 1000.
    x.event(Event::Reward { r: 1000.0 }, 5.0).unwrap();
    close(x.population()[2].p, 10.0 + 0.2 * ((-0.25f64).exp() * 1000.0 - 10.0));
    assert_eq!(x.last_trial().unwrap().end, Some(EndReason::Reward));
}

#[test]
fn population_smaller_than_theta_mna_is_a_config_error() {
    // Covering needs theta_mna classifiers in [M] at once; with N below that,
    // deletion always removes one of them and the cover loop never ends (a
    // hang in decide/start_action), so the constructors refuse it.
    use crate::config::ConfigError;
    use crate::Xcs;
    let small = XcsConfig { n: 2, ..Default::default() };
    assert!(matches!(Xcs::<Ternary>::new(small.clone(), 3, 3, 1), Err(ConfigError::OutOfRange { field: "n", .. })));
    // theta_mna = 2 < 3 actions: N = 2 suffices.
    assert!(Xcs::<Ternary>::new(XcsConfig { theta_mna: 2, ..small.clone() }, 3, 3, 1).is_ok());
    assert!(Xcs::<Ternary>::new(XcsConfig { n: 3, ..small }, 3, 3, 1).is_ok());
    let small_t = XtcsConfig { n: 2, ..Default::default() };
    assert!(matches!(Xtcs::<Interval>::new(small_t.clone(), 3, 4, 1), Err(ConfigError::OutOfRange { field: "n", .. })));
    assert!(Xtcs::<Interval>::new(XtcsConfig { n: 3, ..small_t }, 3, 4, 1).is_ok());
    // A loaded core is checked the same way.
    let mut c = core(&XcsConfig { n: 2, theta_mna: 2, ..Default::default() }, 3);
    assert!(c.is_valid());
    c.p.theta_mna = 3;
    assert!(!c.is_valid());
}

#[test]
fn a_ternary_key_decides_exactly_the_matches_of_short_inputs_and_never_rejects_a_match() {
    let ops = OperatorParams { p_hash: 0.5, c_max: 0.1, mu: 0.04, mutation_step: 0.1 };
    let mut rng = Rng::seed_from_u64(11);
    for len in [1usize, 4, 24, 63, 64, 65, 130] {
        for _ in 0..400 {
            let t = Ternary::random(len, &ops, &mut rng);
            let bits: Vec<bool> = (0..len).map(|_| rng.random::<bool>()).collect();
            // Half the inputs are made to match, or nearly every long one would miss.
            let x = if rng.random::<bool>() {
                BitInput::from_bools(&bits)
            } else {
                let b: Vec<bool> = (0..len).map(|i| t.get(i).unwrap_or(bits[i])).collect();
                BitInput::from_bools(&b)
            };
            let key = t.key();
            assert_eq!(Ternary::key_decides(&key), len <= 64, "len {len}");
            let (may, is) = (Ternary::key_may_match(&key, &x), t.matches(&x));
            if Ternary::key_decides(&key) {
                assert_eq!(may, is, "{t} on {x:?}");
            } else {
                assert!(may || !is, "the key rejected a match: {t} on {x:?}");
            }
        }
    }
}

/// [M] by the definition: every classifier whose condition matches.
fn brute_match(c: &XcsCore<Ternary>, x: &BitInput) -> Vec<u32> {
    (0..c.pop.len() as u32).filter(|&i| c.pop[i as usize].cond.matches(x)).collect()
}

#[test]
fn the_match_set_follows_every_change_of_the_population() {
    // Inputs longer than one word exercise the keys that do not decide alone.
    for len in [6usize, 70] {
        let cfg = XcsConfig { n: 60, theta_mna: 1, ..Default::default() };
        let mut c = XcsCore::new(XcsParams::from_xcs(&cfg, 2), 2, len, Rng::seed_from_u64(5));
        let mut rng = Rng::seed_from_u64(6);
        let ops = OperatorParams { p_hash: 0.6, c_max: 0.1, mu: 0.04, mutation_step: 0.1 };
        for step in 0..300 {
            let bits: Vec<bool> = (0..len).map(|_| rng.random::<bool>()).collect();
            let x = BitInput::from_bools(&bits);
            c.match_set(&x);
            let mut got = c.sets.m.clone();
            got.sort_unstable();
            assert_eq!(got, brute_match(&c, &x), "len {len}, step {step}");
            for a in 0..2 {
                let advocated = got.iter().any(|&i| c.pop[i as usize].action == a as u32);
                assert_eq!(c.present[a], advocated, "present[{a}] at step {step}");
            }
            // Grow and shrink the population the way the GA does: insert (merging into an
            // identical classifier) and delete down to N.
            let cond = Ternary::random(len, &ops, &mut rng);
            let action = rng.random_range(0..2u32);
            c.micro += 1;
            c.insert(XClassifier { cond, action, p: 10.0, eps: 0.0, f: 0.01, exp: 0, ts: 0, as_size: 1.0, n: 1 });
            c.enforce_size();
            assert!(c.is_valid());
        }
    }
}

#[test]
fn a_condition_edited_through_the_test_hook_is_matched_as_edited() {
    let mut x: Xcs = Xcs::new(XcsConfig { n: 10, theta_mna: 1, ..Default::default() }, 1, 4, 1).unwrap();
    x.insert_classifier(xcl("1111", 0, 10.0, 0.0, 0.1, 0, 1, 1.0));
    let input = BitInput::parse("0000").unwrap();
    assert_eq!(x.match_only(&input), 0);
    x.population_mut()[0].cond = Ternary::parse("0###").unwrap();
    assert_eq!(x.match_only(&input), 1, "a stale match key hid the edited condition");
}

#[test]
fn a_cut_off_updates_the_last_action_set_only_when_terminal() {
    use crate::config::CutOff;
    let input = BitInput::parse("0000").unwrap();
    let run = |cutoff: CutOff| {
        let cfg = XcsConfig { n: 10, theta_mna: 1, theta_ga: 1_000_000, cutoff, ..Default::default() };
        let mut x: Xcs = Xcs::new(cfg, 1, 4, 1).unwrap();
        x.insert_classifier(xcl("####", 0, 10.0, 0.0, 10.0, 0, 1, 1.0));
        x.start_trial();
        x.decide(&input, Mode::Explore).unwrap();
        assert!(x.reward(0.0, false).unwrap().trial.is_none());
        // This decision reinforces [A]-1 (exp 1); the cut-off then ends the trial.
        x.decide(&input, Mode::Explore).unwrap();
        let out = x.cut_off(0.0).unwrap();
        let t = out.trial.expect("a cut-off closes the trial");
        assert_eq!((t.steps, x.last_trial().map(|t| t.steps)), (2, Some(2)));
        let after_cut = x.population()[0].exp;
        // The next trial starts afresh: nothing carried from the cut-off trial.
        x.start_trial();
        x.decide(&input, Mode::Explore).unwrap();
        x.reward(1000.0, true).unwrap();
        (after_cut, x.population()[0].exp, x.population()[0].p)
    };
    let (term_cut, term_end, _) = run(CutOff::Terminal);
    let (drop_cut, drop_end, drop_p) = run(CutOff::Drop);
    assert_eq!((term_cut, drop_cut), (2, 1), "terminal updates [A] at the cut-off, drop does not");
    assert_eq!((term_end, drop_end), (3, 2), "only the goal step of the next trial updates");
    // drop: p = 10 -> running mean toward 0 + 0.71 x 10 (exp 1) -> toward 1000 (exp 2).
    close(drop_p, (0.71 * 10.0 + 1000.0) / 2.0);
}

#[test]
fn free_mutation_gives_each_other_symbol_with_equal_chance() {
    // mu = 1: every allele mutates. From `0`: `1` or `#`; from `#`: `0` or `1`; never the
    // same symbol; about half each, on a fixed seed.
    let ops = OperatorParams { p_hash: 0.33, c_max: 0.2, mu: 1.0, mutation_step: 0.005 };
    let mut rng = Rng::seed_from_u64(11);
    let (mut zero_to_one, mut zero_to_hash, mut hash_to_zero, mut hash_to_one) = (0, 0, 0, 0);
    let trials = 4000;
    for _ in 0..trials {
        let mut c = Ternary::parse("0#").unwrap();
        assert!(c.mutate(None, &ops, &mut rng));
        match c.to_string().as_str() {
            "10" => (zero_to_one, hash_to_zero) = (zero_to_one + 1, hash_to_zero + 1),
            "11" => (zero_to_one, hash_to_one) = (zero_to_one + 1, hash_to_one + 1),
            "#0" => (zero_to_hash, hash_to_zero) = (zero_to_hash + 1, hash_to_zero + 1),
            "#1" => (zero_to_hash, hash_to_one) = (zero_to_hash + 1, hash_to_one + 1),
            other => panic!("mutation kept a symbol: 0# -> {other}"),
        }
    }
    for (what, k) in [("0->1", zero_to_one), ("0->#", zero_to_hash), ("#->0", hash_to_zero), ("#->1", hash_to_one)] {
        let f = k as f64 / trials as f64;
        assert!((0.47..0.53).contains(&f), "{what}: {f}");
    }
    // In the GA, free mutation (the default) need not keep the child matching the input;
    // niche mutation always does.
    let x = BitInput::parse("1010").unwrap();
    let children = |mutation| {
        let cfg = XcsConfig { theta_ga: 0, chi: 0.0, mu: 0.5, ga_subsumption: false, mutation, ..Default::default() };
        let mut c = core(&cfg, 1);
        let i = push(&mut c, xcl("1#1#", 0, 500.0, 1.0, 0.5, 30, 1, 1.0));
        c.sets.a = vec![i];
        let mut conds = Vec::new();
        for t in 1..40 {
            c.time = 1000 * t;
            c.sets.a = vec![0];
            c.ga(Set::A, &x, 0.0);
            conds.extend(c.pop[1..].iter().map(|k| k.cond.clone()));
            c.pop.truncate(1);
            c.micro = 1;
            c.population_edited();
        }
        conds
    };
    let free = children(crate::config::Mutation::Free);
    assert!(free.iter().any(|k| !k.matches(&x)), "free mutation never left the niche");
    assert!(children(crate::config::Mutation::Niche).iter().all(|k| k.matches(&x)));
}

#[test]
fn offspring_init_from_reward_and_distinct_parents() {
    use crate::config::{OffspringInit, Selection};
    let cfg = XcsConfig {
        theta_ga: 0,
        chi: 0.0,
        mu: 0.0,
        ga_subsumption: false,
        offspring_init: OffspringInit::Reward,
        offspring_micro_fitness: true,
        offspring_fitness_factor: 1.0,
        selection: Selection::Tournament,
        tournament_size: 0.4,
        distinct_parents: true,
        ..Default::default()
    };
    for seed in 0..20 {
        let mut c = XcsCore::<Ternary>::new(XcsParams::from_xcs(&cfg, 1), 1, 4, Rng::seed_from_u64(seed));
        // A dominant member (best micro fitness, numerosity 4) and a weak one.
        let a = push(&mut c, xcl("0###", 0, 100.0, 4.0, 0.8, 3, 4, 1.0));
        let b = push(&mut c, xcl("00##", 0, 300.0, 9.0, 0.1, 3, 1, 1.0));
        c.sets.a = vec![a, b];
        c.time = 5;
        c.ga(Set::A, &BitInput::parse("0000").unwrap(), 640.0);
        // Both conditions among the children: the second parent differs from the first.
        let conds: Vec<String> = c.pop[2..].iter().map(|k| k.cond.to_string()).collect();
        let ns: u32 = c.pop.iter().map(|k| k.n).sum();
        assert_eq!(ns, 7, "two children added, seed {seed}");
        let all: Vec<String> =
            c.pop.iter().flat_map(|k| std::iter::repeat_n(k.cond.to_string(), k.n as usize)).collect();
        assert_eq!(all.iter().filter(|s| *s == "0###").count(), 5, "{conds:?}");
        assert_eq!(all.iter().filter(|s| *s == "00##").count(), 2, "{conds:?}");
        // Mode 3: p = the reward given, eps = the set's numerosity-weighted mean error
        // (4 x 4 + 9) / 5 = 5; fitness = the parent's micro fitness.
        for k in c.pop.iter().filter(|k| k.exp == 0) {
            close(k.p, 640.0);
            close(k.eps, 5.0);
            let micro = if k.cond.to_string() == "0###" { 0.2 } else { 0.1 };
            close(k.f, micro);
        }
    }
}

#[test]
fn exploit_trials_learn_without_ga_or_time() {
    let input = BitInput::parse("0000").unwrap();
    let run = |exploit_learns: bool| {
        let cfg = XcsConfig { n: 10, theta_mna: 1, theta_ga: 0, exploit_learns, ..Default::default() };
        let mut x: Xcs = Xcs::new(cfg, 1, 4, 1).unwrap();
        x.insert_classifier(xcl("####", 0, 10.0, 0.0, 0.5, 0, 1, 1.0));
        x.start_trial();
        x.decide(&input, Mode::Exploit).unwrap();
        x.reward(0.0, false).unwrap();
        // This decision reinforces [A]-1 toward 0 + 0.71 x 10; the reward then [A] toward 1000.
        x.decide(&input, Mode::Exploit).unwrap();
        let out = x.reward(1000.0, true).unwrap();
        let p = &x.population()[0];
        (p.exp, p.p, out.step.ga_runs, x.time(), x.population().len())
    };
    let (exp, p, ga, time, size) = run(true);
    assert_eq!((exp, ga, time, size), (2, 0, 0, 1), "updates, no GA, no learning time");
    close(p, (0.71 * 10.0 + 1000.0) / 2.0);
    let (exp, p, ga, time, size) = run(false);
    assert_eq!((exp, ga, time, size), (0, 0, 0, 1), "Wilson 1995: nothing learns");
    close(p, 10.0);
}

#[test]
fn an_action_time_out_ends_the_action_without_carrying_its_set() {
    // X-TCS: an action that has run action_timeout_s ends on the next offer; [A]-1 is empty
    // so the next start_action updates nothing.
    let cfg = XtcsConfig { n: 50, action_timeout_s: 2.0, ..Default::default() };
    let mut x: Xtcs = Xtcs::new(cfg, 3, 2, 4).unwrap();
    x.start_trial(0.0);
    x.start_action(&[0.5, 0.5], 0.0, Mode::Explore).unwrap();
    assert_eq!(x.offer(&[0.5, 0.5], 1.9).unwrap(), Decision::Continue);
    assert_eq!(x.offer(&[0.5, 0.5], 2.0).unwrap(), Decision::End(EndReason::ActionTimeout));
    assert!(x.prev_action_set().is_empty());
    assert_eq!(x.last_step().end, Some(EndReason::ActionTimeout));
    let exps: Vec<u64> = x.population().iter().map(|c| c.exp).collect();
    x.start_action(&[0.5, 0.5], 2.0, Mode::Explore).unwrap();
    assert_eq!(x.population().iter().map(|c| c.exp).collect::<Vec<_>>()[..exps.len()], exps[..]);
    // Off (0, the default): the same action runs on.
    let mut y: Xtcs = Xtcs::new(XtcsConfig { n: 50, ..Default::default() }, 3, 2, 4).unwrap();
    y.start_trial(0.0);
    y.start_action(&[0.5, 0.5], 0.0, Mode::Explore).unwrap();
    assert_eq!(y.offer(&[0.5, 0.5], 29.0).unwrap(), Decision::Continue);
    // TCS: the same rule, and no bucket is paid.
    let mut t: Tcs = Tcs::new(TcsConfig { n: 50, action_timeout_s: 1.0, ..Default::default() }, 3, 2, 4).unwrap();
    t.start_trial(0.0);
    t.start_action(&[0.5, 0.5], 0.0, Mode::Explore).unwrap();
    let before: f64 = t.population().iter().map(|c| c.s).sum();
    assert_eq!(t.offer(&[0.5, 0.5], 1.0).unwrap(), Decision::End(EndReason::ActionTimeout));
    let after: f64 = t.population().iter().map(|c| c.s).sum();
    close(after, before);
    assert!(t.prev_action_set().is_empty());
}

#[test]
fn the_one_pass_deletion_draws_the_roulette_of_the_vote_formula() {
    // theta_del 20, delta 0.1. Summed F = 1 over 5 micro-classifiers: mean micro F 0.2, so
    // the low-fitness term applies below 0.02 for the experienced.
    //   A: as 5 x n 2 = 10; F/n 0.01 < 0.02, exp 25 -> 10 x 0.2 / 0.01 = 200.
    //   B: as 4; F 0.5: no term -> 4.
    //   C: as 10; F 0.003 < 0.02 but exp 5 (inexperienced) -> 10.
    //   D: as 20; F 0.477: no term -> 20.
    // Total 234; the roulette's intervals end at 200, 204, 214, 234.
    let members = [
        ("0###", 0.02, 25, 2, 5.0),
        ("1###", 0.5, 25, 1, 4.0),
        ("#0##", 0.003, 5, 1, 10.0),
        ("#1##", 0.477, 30, 1, 20.0),
    ];
    let votes = [200.0, 4.0, 10.0, 20.0];
    let ends = [200.0, 204.0, 214.0, 234.0];
    let cfg = XcsConfig { n: 4, ..Default::default() };
    let mut hits = [0; 4];
    for seed in 0..400 {
        let mut c = XcsCore::<Ternary>::new(XcsParams::from_xcs(&cfg, 1), 1, 4, Rng::seed_from_u64(seed));
        for &(cond, f, exp, n, as_size) in &members {
            push(&mut c, xcl(cond, 0, 0.0, 0.0, f, exp, n, as_size));
        }
        let mean_f = c.pop.iter().map(|k| k.f).sum::<f64>() / c.micro as f64;
        for (k, &v) in c.pop.iter().zip(&votes) {
            close(c.deletion_vote(k, mean_f), v);
        }
        // The one draw the deletion makes, taken from a copy of the generator.
        let r = c.rng.clone().random::<f64>() * 234.0;
        if ends.iter().any(|e| (r - e).abs() < 1e-6) {
            continue;
        }
        let expected = ends.iter().position(|&e| r < e).unwrap();
        c.enforce_size();
        assert_eq!((c.micro, c.rec.deletions), (4, 1));
        let lost: Vec<usize> = (0..4)
            .filter(|&i| {
                let (cond, _, _, n, _) = members[i];
                c.pop.iter().find(|k| k.cond.to_string() == cond).map_or(0, |k| k.n) != n
            })
            .collect();
        assert_eq!(lost, [expected], "seed {seed}: draw {r} of 234");
        hits[expected] += 1;
    }
    // Every interval was drawn at least once on these seeds (A about 85% of the time).
    assert!(hits.iter().all(|&h| h > 0) && hits[0] > 300, "{hits:?}");
}

#[test]
fn ga_action_mutation_picks_another_action_uniformly() {
    // mu = 1, niche mutation: every child's condition is the input and its action is not the
    // parent's; with three actions the other two come about equally often.
    let x = BitInput::parse("1010").unwrap();
    let run = |mu: f64| {
        let cfg = XcsConfig {
            theta_ga: 0,
            chi: 0.0,
            mu,
            ga_subsumption: false,
            mutation: crate::config::Mutation::Niche,
            ..Default::default()
        };
        let mut c = core(&cfg, 3);
        push(&mut c, xcl("####", 0, 500.0, 1.0, 0.5, 30, 1, 1.0));
        let mut actions = [0; 3];
        for t in 1..=300 {
            c.time = 1000 * t;
            c.sets.a = vec![0];
            c.ga(Set::A, &x, 0.0);
            // Children identical to the parent merge into it: count numerosity, less the parent's.
            for k in &c.pop {
                actions[k.action as usize] += k.n;
            }
            actions[0] -= 1;
            c.pop.truncate(1);
            c.pop[0].n = 1;
            c.micro = 1;
            c.population_edited();
        }
        actions
    };
    let [same, one, two] = run(1.0);
    assert_eq!(same, 0, "action mutation kept the parent's action");
    assert_eq!(one + two, 600);
    assert!((260..340).contains(&one), "action 1 {one} of 600");
    // mu = 0: the children keep the parent's action.
    assert_eq!(run(0.0), [600, 0, 0]);
}

#[test]
fn ga_subsumption_needs_the_parents_action() {
    // As ga_subsumption_by_accurate_experienced_general_parent, with two actions: mu = 1
    // also mutates the children's action to 1, so the parent `####`:0 (experienced,
    // accurate, more general) must not subsume `1010`:1.
    let cfg = XcsConfig {
        theta_ga: 0,
        chi: 0.0,
        mu: 1.0,
        ga_subsumption: true,
        mutation: crate::config::Mutation::Niche,
        ..Default::default()
    };
    let mut c = core(&cfg, 2);
    let i = push(&mut c, xcl("####", 0, 500.0, 1.0, 0.5, 30, 1, 1.0));
    c.sets.a = vec![i];
    c.time = 10;
    c.ga(Set::A, &BitInput::parse("1010").unwrap(), 0.0);
    assert_eq!(c.rec.ga_subsumed, 0);
    assert_eq!(c.pop.len(), 2);
    assert_eq!((c.pop[0].n, c.pop[1].cond.to_string(), c.pop[1].action, c.pop[1].n), (1, "1010".into(), 1, 2));
    assert_eq!(c.micro, 3);
}

#[test]
fn action_set_subsumption_needs_an_experienced_accurate_subsumer() {
    // The set of action_set_subsumption_absorbs_more_specific_members, target 0: the update
    // adds one to exp and takes eps to 0.8 eps (Widrow-Hoff, beta 0.2, |0 - p| = 0) before
    // the check exp > theta_sub = 20 and eps < eps0 = 10. `10##` is experienced and accurate
    // but subsumes neither other member, so only `1###` can subsume.
    let run = |exp: u64, eps: f64| {
        let cfg = XcsConfig { as_subsumption: true, ..Default::default() };
        let mut c = core(&cfg, 1);
        let a = push(&mut c, xcl("1###", 0, 0.0, eps, 1.0, exp, 2, 1.0));
        let b = push(&mut c, xcl("10##", 0, 0.0, 0.0, 1.0, 30, 3, 1.0));
        let d = push(&mut c, xcl("0#1#", 0, 0.0, 0.0, 1.0, 30, 1, 1.0));
        c.sets.a = vec![a, b, d];
        c.update(Set::A, 0.0);
        assert_eq!(c.micro, 6);
        (c.pop.len(), c.rec.as_subsumed)
    };
    assert_eq!(run(20, 0.0), (2, 3), "exp 21 > 20, eps 0: subsumes `10##`");
    assert_eq!(run(19, 0.0), (3, 0), "exp 20 is not above theta_sub: inexperienced");
    assert_eq!(run(30, 12.4), (2, 3), "eps 12.4 -> 9.92 < 10: accurate");
    assert_eq!(run(30, 12.5), (3, 0), "eps 12.5 -> 10, not below eps0: inaccurate");
    assert_eq!(run(30, 400.0), (3, 0), "eps 320: inaccurate");
}

#[test]
fn ga_set_match_runs_the_ga_in_the_match_set() {
    use crate::config::GaSet;
    // Two actions, one all-# classifier each: [M] holds both, [A] the chosen one. The GA stamps
    // the set it runs in with the time; chi = mu = 0 children merge into their parents.
    let input = BitInput::parse("0000").unwrap();
    let run = |ga_set: GaSet, steps: usize| {
        let cfg = XcsConfig {
            n: 100,
            theta_mna: 2,
            theta_ga: 0,
            chi: 0.0,
            mu: 0.0,
            ga_subsumption: false,
            ga_set,
            ..Default::default()
        };
        let mut x: Xcs = Xcs::new(cfg, 2, 4, 1).unwrap();
        x.insert_classifier(xcl("####", 0, 10.0, 0.0, 0.5, 0, 10, 1.0));
        x.insert_classifier(xcl("####", 1, 10.0, 0.0, 0.5, 0, 10, 1.0));
        x.start_trial();
        let mut first = None;
        for k in 0..steps {
            let a = x.decide(&input, Mode::Explore).unwrap();
            first.get_or_insert(a);
            if k + 1 < steps {
                x.reward(0.0, false).unwrap();
            }
        }
        // Before the last reward: a multi-step trial's GA in [A]-1 (or [M]-1) has run.
        let ts_at_last_decision: Vec<u64> = x.population().iter().map(|c| c.ts).collect();
        x.reward(1000.0, true).unwrap();
        let ts_at_end: Vec<u64> = x.population().iter().map(|c| c.ts).collect();
        assert_eq!(x.population().len(), 2, "children merge into their parents");
        (first.unwrap(), ts_at_last_decision, ts_at_end)
    };
    // One step: the GA runs at the end of the trial in [A] (the chosen action's classifier
    // only) or in [M] (both).
    let (a, _, ts) = run(GaSet::Action, 1);
    assert_eq!((ts[a], ts[1 - a]), (1, 0));
    let (_, _, ts) = run(GaSet::Match, 1);
    assert_eq!(ts, [1, 1]);
    // Two steps: the second decision runs the GA in [A]-1 or [M]-1 (time 2).
    let (a, ts, _) = run(GaSet::Action, 2);
    assert_eq!((ts[a], ts[1 - a]), (2, 0));
    let (_, ts, _) = run(GaSet::Match, 2);
    assert_eq!(ts, [2, 2]);
}

#[test]
fn the_deletion_vote_parts_stay_in_step_with_the_classifiers() {
    // Deletion reads F, as x n, F/n and experience from the key cache, not the classifiers:
    // every update, fitness change, subsumption, GA insertion and deletion must refresh them.
    // A small population on random inputs runs every one of those paths often (the reward,
    // 1000 for the action that is the input's last bit, lets general classifiers become
    // accurate and subsume); after every step the cache must equal what the classifiers give
    // now, bit for bit.
    use crate::system::System as _;
    let (mut as_subsumed_all, mut ga_subsumed_all) = (0, 0);
    for (seed, as_subsumption) in [(1, true), (2, false), (3, true), (4, false)] {
        let cfg = XcsConfig {
            n: 60,
            theta_ga: 5,
            theta_del: 5,
            theta_sub: 5,
            as_subsumption,
            ga_subsumption: true,
            ..Default::default()
        };
        let mut x: Xcs = Xcs::new(cfg, 2, 6, seed).unwrap();
        let mut gen = Rng::seed_from_u64(seed);
        let (mut deletions, mut as_subsumed, mut ga_subsumed) = (0, 0, 0);
        for _ in 0..2000 {
            x.start_trial();
            // Mostly one-step trials (the reward decides the prediction), some longer.
            let steps = if gen.random::<f64>() < 0.8 { 1 } else { gen.random_range(2..5) };
            for k in 0..steps {
                let bits = gen.random_range(0..64u64);
                let input = BitInput::from_u64(bits, 6);
                let a = x.decide(&input, Mode::Explore).unwrap();
                assert!(x.core().cache_agrees(), "seed {seed}: after a decision");
                let rec = x.core().rec;
                (deletions, as_subsumed, ga_subsumed) =
                    (deletions + rec.deletions, as_subsumed + rec.as_subsumed, ga_subsumed + rec.ga_subsumed);
                let end = k + 1 == steps;
                x.reward(if a as u64 == bits & 1 { 1000.0 } else { 0.0 }, end).unwrap();
                assert!(x.core().cache_agrees(), "seed {seed}: after a reward");
                let rec = x.core().rec;
                (deletions, as_subsumed, ga_subsumed) =
                    (deletions + rec.deletions, as_subsumed + rec.as_subsumed, ga_subsumed + rec.ga_subsumed);
            }
        }
        // The paths ran (a step's record may be counted twice: only "some" matters):
        // deletion held the population at N; both subsumptions merged on some seeds.
        assert!(x.core().micro <= 60 && deletions > 100, "seed {seed}: {deletions} deletions");
        assert!(as_subsumption || as_subsumed == 0);
        (as_subsumed_all, ga_subsumed_all) = (as_subsumed_all + as_subsumed, ga_subsumed_all + ga_subsumed);
    }
    assert!(as_subsumed_all > 0 && ga_subsumed_all > 0, "{as_subsumed_all} in [A], {ga_subsumed_all} in the GA");
}

#[test]
fn remembered_match_sets_stay_in_step_past_the_memos_capacity() {
    // [M] of an input seen before comes from a bitset kept in step with every push, removal
    // and rebuild of the keys. On 10-bit inputs (1024 of them, twice the memo's capacity, so
    // the oldest are forgotten and their slots reused) with a population held at N by
    // deletion, every remembered bitset must equal testing every key, after every step; and
    // the memo must have filled.
    use crate::system::System as _;
    let cfg = XcsConfig { n: 100, theta_ga: 5, theta_del: 5, theta_sub: 5, ..Default::default() };
    let mut x: Xcs = Xcs::new(cfg, 2, 10, 7).unwrap();
    let mut gen = Rng::seed_from_u64(7);
    let mut deletions = 0;
    for step in 0..3000 {
        x.start_trial();
        // Inputs drawn from a window that moves, so some recur while they are remembered.
        let bits = (gen.random_range(0..300u64) + step / 3) % 1024;
        let a = x.decide(&BitInput::from_u64(bits, 10), Mode::Explore).unwrap();
        deletions += x.core().rec.deletions;
        assert!(x.core().cache_agrees(), "step {step}: after a decision");
        x.reward(if a as u64 == bits & 1 { 1000.0 } else { 0.0 }, true).unwrap();
        deletions += x.core().rec.deletions;
        assert!(x.core().cache_agrees(), "step {step}: after a reward");
    }
    assert!(deletions > 100, "{deletions} deletions");
    assert_eq!(x.core().remembered_inputs(), crate::memo::CAPACITY);
}
