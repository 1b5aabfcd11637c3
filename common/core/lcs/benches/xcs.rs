//! XCS throughput on a 24-bit multistep maze (Woods-like grid, 8 actions,
//! perception = 8 neighbours x 3 bits). Prints steps/s for N = 1000, 1600,
//! 6400, 8000 (full step: match, prediction array, update, GA, deletion)
//! and the match-set formation time alone.

use std::hint::black_box;
use std::time::Instant;

use lcs::{BitInput, Learner, Mode, StepLearner, Xcs, XcsConfig};

const MAZE: &[&str] = &[
    "OOOOOOOOO",
    "O  O   FO",
    "O O  O  O",
    "O   O O O",
    "OO O    O",
    "O    OO O",
    "O O O   O",
    "O   O O O",
    "OOOOOOOOO",
];
const DIRS: [(i32, i32); 8] = [(-1, 0), (-1, 1), (0, 1), (1, 1), (1, 0), (1, -1), (0, -1), (-1, -1)];

struct Maze {
    cells: Vec<Vec<u8>>,
    pos: (i32, i32),
    rng: u64,
    free: Vec<(i32, i32)>,
}

impl Maze {
    fn new() -> Self {
        let cells: Vec<Vec<u8>> = MAZE.iter().map(|r| r.bytes().collect()).collect();
        let mut free = Vec::new();
        for (y, r) in cells.iter().enumerate() {
            for (x, &c) in r.iter().enumerate() {
                if c == b' ' {
                    free.push((y as i32, x as i32));
                }
            }
        }
        Maze { cells, pos: (1, 1), rng: 0x9e3779b97f4a7c15, free }
    }
    fn next(&mut self) -> u64 {
        // xorshift64*: the environment's own seeded generator.
        self.rng ^= self.rng >> 12;
        self.rng ^= self.rng << 25;
        self.rng ^= self.rng >> 27;
        self.rng.wrapping_mul(0x2545f4914f6cdd1d)
    }
    fn reset(&mut self) {
        let k = (self.next() % self.free.len() as u64) as usize;
        self.pos = self.free[k];
    }
    fn cell(&self, y: i32, x: i32) -> u8 {
        self.cells[y as usize][x as usize]
    }
    fn perceive(&self, into: &mut BitInput) {
        for (d, (dy, dx)) in DIRS.iter().enumerate() {
            let code = match self.cell(self.pos.0 + dy, self.pos.1 + dx) {
                b'O' => [0, 1, 0],
                b'F' => [1, 1, 0],
                _ => [0, 0, 0],
            };
            for (k, &b) in code.iter().enumerate() {
                into.set(3 * d + k, b == 1);
            }
        }
    }
    fn step(&mut self, a: usize) -> (f64, bool) {
        let (dy, dx) = DIRS[a];
        let (y, x) = (self.pos.0 + dy, self.pos.1 + dx);
        match self.cell(y, x) {
            b'O' => (0.0, false),
            b'F' => {
                self.pos = (y, x);
                (1000.0, true)
            }
            _ => {
                self.pos = (y, x);
                (0.0, false)
            }
        }
    }
}

/// CPU time of this thread in seconds (Linux schedstat), so the figures
/// hold up when other jobs share the cores; None elsewhere.
fn cpu_seconds() -> Option<f64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: f64 = s.split_whitespace().next()?.parse().ok()?;
    Some(ns * 1e-9)
}

fn run(xcs: &mut Xcs, maze: &mut Maze, x: &mut BitInput, steps: u64) -> u64 {
    let mut done_steps = 0;
    let mut trial = 0u64;
    while done_steps < steps {
        maze.reset();
        xcs.start_trial();
        let mode = if trial.is_multiple_of(2) { Mode::Explore } else { Mode::Exploit };
        trial += 1;
        for t in 0..50 {
            maze.perceive(x);
            let a = xcs.decide(x, mode).expect("valid input");
            let (r, food) = maze.step(a);
            let done = food || t == 49;
            xcs.reward(r, done).expect("pending decision");
            done_steps += 1;
            if done {
                break;
            }
        }
    }
    done_steps
}

fn main() {
    println!("XCS on a 24-bit multistep maze (8 actions); release build");
    for n in [1000usize, 1600, 6400, 8000] {
        let cfg = XcsConfig { n, ..XcsConfig::default() };
        let mut xcs: Xcs = Xcs::new(cfg, 8, 24, 1).expect("valid config");
        let mut maze = Maze::new();
        let mut x = BitInput::zeros(24);
        // Warm up until the population is near its working size.
        run(&mut xcs, &mut maze, &mut x, 30 * n as u64);
        let steps = 200_000;
        let t0 = Instant::now();
        let c0 = cpu_seconds();
        let done = run(&mut xcs, &mut maze, &mut x, steps);
        let dt = t0.elapsed().as_secs_f64();
        let dc = c0.and_then(|c0| Some(cpu_seconds()? - c0)).unwrap_or(dt);
        let st = xcs.stats();
        // Match-set formation alone over the maze's states.
        let mut inputs = Vec::new();
        for &p in &maze.free.clone() {
            maze.pos = p;
            let mut xi = BitInput::zeros(24);
            maze.perceive(&mut xi);
            inputs.push(xi);
        }
        let reps = 20_000;
        let c1 = cpu_seconds();
        let t1 = Instant::now();
        let mut total = 0usize;
        for k in 0..reps {
            total += xcs.match_only(black_box(&inputs[k % inputs.len()]));
        }
        let dm = t1.elapsed().as_secs_f64();
        let dmc = c1.and_then(|c1| Some(cpu_seconds()? - c1)).unwrap_or(dm);
        black_box(total);
        println!(
            "N={n:5}: {:8.0} steps/s per CPU second ({:8.0} wall), pop {} macro / {} micro; \
             match set alone {:.2} us per CPU ({:.2} wall) over {} classifiers",
            done as f64 / dc,
            done as f64 / dt,
            st.macro_size,
            st.micro_size,
            dmc / reps as f64 * 1e6,
            dm / reps as f64 * 1e6,
            st.macro_size
        );
    }
}
