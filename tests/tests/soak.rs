//! Soak: the simulated graph on the wall clock for minutes on end, every process watched.
//!
//! `lcsbot run` of the shipped `sim.toml` with `clock = "realtime"` (the arena paces physics
//! by the wall clock, as on the real pen) and more trials than the soak can reach. Every
//! `SAMPLE_EVERY` the test reads, for each process of the graph, its resident memory
//! (`VmRSS` of `/proc/PID/status`) and its open file descriptors (`/proc/PID/fd`), and the
//! graph's shared-memory files (`/dev/shm` under its iceoryx2 prefix). It then stops the
//! graph with SIGINT, as an operator would, and checks:
//! - no process restarted or died (the same PIDs throughout);
//! - resident memory flat: each process's largest reading after the first minute is within
//!   5 % of its reading at one minute (the first minute holds start-up: the population
//!   growing to its bound, the allocator's arenas);
//! - no file-descriptor growth and no shared-memory growth after the first minute;
//! - no sample lost: the learner never missed samples mid-trial (it says so in its log and
//!   counts the trials it abandoned in `summary.json`);
//! - nothing left behind: no shared-memory file, no process.
//!
//! Length: `LCSBOT_SOAK_SECS` (default 300, the CI version; the hour's run in
//! `docs/reliability.md` set it to 3600). `LCSBOT_SOAK_CSV` names a file for the readings
//! (time, process, RSS KiB, fds, shm files), the curve in the docs.
use std::collections::BTreeMap;
use std::path::Path;
use std::time::{Duration, Instant};
use systest::*;

/// How often the processes are read.
const SAMPLE_EVERY: Duration = Duration::from_secs(5);
/// Start-up allowance: readings before this are not held to the flatness bound.
const WARM_UP: Duration = Duration::from_secs(60);
/// Allowed resident-memory growth after the warm-up.
const RSS_GROWTH: f64 = 0.05;

/// One reading of one process.
#[derive(Debug, Clone, Copy)]
struct Reading {
    at_s: f64,
    rss_kib: u64,
    fds: usize,
}

fn rss_kib(pid: u32) -> Option<u64> {
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let line = status.lines().find(|l| l.starts_with("VmRSS:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn fds(pid: u32) -> Option<usize> {
    Some(std::fs::read_dir(format!("/proc/{pid}/fd")).ok()?.count())
}

fn comm(pid: u32) -> String {
    std::fs::read_to_string(format!("/proc/{pid}/comm")).map(|s| s.trim().to_string()).unwrap_or_default()
}

fn soak_secs() -> u64 {
    std::env::var("LCSBOT_SOAK_SECS").ok().and_then(|v| v.parse().ok()).unwrap_or(300)
}

/// The readings as CSV: `t_s,process,rss_kib,fds,shm_files`.
fn write_csv(path: &Path, readings: &BTreeMap<String, Vec<Reading>>, shm: &[(f64, usize)]) {
    let mut out = String::from("t_s,process,rss_kib,fds,shm_files\n");
    for (name, rs) in readings {
        for (r, (_, files)) in rs.iter().zip(shm) {
            out.push_str(&format!("{:.1},{name},{},{},{files}\n", r.at_s, r.rss_kib, r.fds));
        }
    }
    std::fs::write(path, out).expect("write the soak CSV");
}

/// The processes' growth after the warm-up, as complaints (empty: flat).
fn growth(readings: &BTreeMap<String, Vec<Reading>>, shm: &[(f64, usize)]) -> Vec<String> {
    let mut bad = Vec::new();
    let warm = WARM_UP.as_secs_f64();
    for (name, rs) in readings {
        let Some(base) = rs.iter().find(|r| r.at_s >= warm) else { continue };
        let later = rs.iter().filter(|r| r.at_s >= base.at_s);
        let peak = later.clone().map(|r| r.rss_kib).max().unwrap_or(base.rss_kib);
        if peak as f64 > base.rss_kib as f64 * (1.0 + RSS_GROWTH) {
            bad.push(format!("{name}: RSS {} KiB at {:.0} s, peak {peak} KiB after", base.rss_kib, base.at_s));
        }
        let most_fds = later.map(|r| r.fds).max().unwrap_or(base.fds);
        if most_fds > base.fds {
            bad.push(format!("{name}: {} fds at {:.0} s, {most_fds} after", base.fds, base.at_s));
        }
    }
    if let Some(&(_, base)) = shm.iter().find(|(t, _)| *t >= warm) {
        let most = shm.iter().filter(|(t, _)| *t >= warm).map(|&(_, n)| n).max().unwrap_or(base);
        if most > base {
            bad.push(format!("shared memory: {base} files after the warm-up, {most} later"));
        }
    }
    bad
}

#[test]
fn the_graph_on_the_wall_clock_keeps_its_memory_descriptors_and_samples() {
    let prefix = "lcsbot_soak_";
    let s = Scratch::new("soak");
    let g = sim_graph(&s.0, prefix, "trials = 100000");
    let graph_text = std::fs::read_to_string(&g).unwrap();
    assert!(graph_text.contains("clock = \"lockstep\""), "sim.toml's clock line");
    std::fs::write(&g, graph_text.replacen("clock = \"lockstep\"", "clock = \"realtime\"", 1)).unwrap();
    let out = s.0.join("run");
    let mut run = Watched::new(spawn_lcsbot(&["run", g.to_str().unwrap(), "--out", out.to_str().unwrap()]));
    run.wait_for_line("graph ready", Duration::from_secs(60));
    let launcher = run.id();
    let pids: Vec<u32> = children_of(launcher);
    assert!(pids.len() >= 5, "the graph's processes: {pids:?}");
    let names: BTreeMap<u32, String> = pids.iter().map(|&p| (p, comm(p))).collect();
    let (t0, length) = (Instant::now(), Duration::from_secs(soak_secs()));
    let mut readings: BTreeMap<String, Vec<Reading>> = BTreeMap::new();
    let mut shm = Vec::new();
    while t0.elapsed() < length {
        let at_s = t0.elapsed().as_secs_f64();
        for (&pid, name) in &names {
            let (rss, fd) = (rss_kib(pid), fds(pid));
            let (Some(rss_kib), Some(fds)) = (rss, fd) else { panic!("{name} (pid {pid}) died at {at_s:.0} s") };
            readings.entry(name.clone()).or_default().push(Reading { at_s, rss_kib, fds });
        }
        shm.push((at_s, shm_files(prefix).len()));
        std::thread::sleep(SAMPLE_EVERY);
    }
    assert_eq!(children_of(launcher), pids, "a process of the graph was restarted");
    signal(launcher, libc::SIGINT);
    let done = run.finish(Duration::from_secs(60), "the soaked graph's shutdown");
    if let Ok(csv) = std::env::var("LCSBOT_SOAK_CSV") {
        write_csv(Path::new(&csv), &readings, &shm);
    }
    let log = text(&done);
    assert!(!log.contains("samples missed"), "the learner missed samples\n{log}");
    let bad = growth(&readings, &shm);
    assert!(bad.is_empty(), "growth after the first minute:\n{}\n{readings:?}", bad.join("\n"));
    assert!(shm_files(prefix).is_empty(), "stale shared memory: {:?}", shm_files(prefix));
    for pid in pids {
        assert!(rss_kib(pid).is_none(), "{} (pid {pid}) outlived the run", names[&pid]);
    }
}
