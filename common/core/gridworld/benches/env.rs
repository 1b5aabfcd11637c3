//! Raw environment steps per second (random actions, single thread).
//!
//! Run: `cargo bench -p lcsbot-gridworld --bench env`.

use std::hint::black_box;
use std::time::Instant;

use gridworld::{CellWidth, Environment, Problem, ProblemKind};
use rand::{Rng, SeedableRng};

fn bench(name: &str, problem: Problem, steps: u64) {
    let mut env = Environment::new(problem);
    let mut rng = rand_pcg::Pcg64Mcg::seed_from_u64(1);
    let mut acc = 0u64;
    let mut trials = 0u64;
    env.reset(&mut rng);
    let t0 = Instant::now();
    for _ in 0..steps {
        let a = rng.random_range(0..8usize);
        // The problem is valid and the action in range, so step cannot fail.
        let Ok(out) = env.step(a) else { break };
        acc = acc.wrapping_add(out.perception.bits());
        if out.done {
            trials += 1;
            env.reset(&mut rng);
        }
    }
    let secs = t0.elapsed().as_secs_f64();
    black_box(acc);
    println!(
        "{name:<20} {:>6.1} M steps/s  {:>6.2} M trials/s  ({steps} steps, {trials} trials, {:.3} s)",
        steps as f64 / secs / 1e6,
        trials as f64 / secs / 1e6,
        secs
    );
}

fn main() {
    let steps = 20_000_000;
    println!("gridworld env bench: random actions, seeded, single thread");
    bench("woods1 (3-bit)", Problem::new(ProblemKind::Woods1), steps);
    if let Ok(p) = Problem::new(ProblemKind::Woods1).with_cell_width(CellWidth::Two) {
        bench("woods1 (2-bit)", p, steps);
    }
    bench("maze5 (3-bit)", Problem::new(ProblemKind::Maze5), steps);
    bench("key-door", Problem::new(ProblemKind::KeyDoor), steps);
    bench("woods1e-type3", Problem::new(ProblemKind::Woods1eType3), steps);
    bench("woods1em-type2", Problem::new(ProblemKind::Woods1emType2), steps);
    bench("maze5em-type1", Problem::new(ProblemKind::Maze5emType1), steps);

    let t0 = Instant::now();
    let mut total = 0.0;
    for kind in ProblemKind::ALL {
        total += gridworld::optimum(&Problem::new(kind)).steps_mean;
    }
    black_box(total);
    println!("optimum of all 10 problems: {:.1} ms", t0.elapsed().as_secs_f64() * 1e3);
}
