//! `lcsbot topic list | echo | hz GRAPH ...`: look at a live graph's topics.
//!
//! Each tool joins the graph as a node of one machine (`--machine`, default the graph's
//! first; see [`crate::live`]): over iceoryx2 on the machine itself, over zenoh from another
//! machine of the graph, for the topics its bridge forwards there.
//!
//! - `list`: every topic with its type and this machine's transport, and how many messages
//!   came in a short window (`--wait`, default 1 s) with their rate.
//! - `echo TOPIC`: each message decoded, one line per message (`{:?}` of the wire type, or
//!   with `--json` one JSON object per line); `--count N` stops after N.
//! - `hz TOPIC`: per window (`--window`, default 1 s) the arrival rate, the mean period, the
//!   jitter (standard deviation of the periods), the shortest and longest period and the
//!   sequence gaps (messages lost); `--count N` stops after N messages; a last line sums up.
//!
//! All stop on SIGINT/SIGTERM. An unknown topic is an error listing the graph's topics.
use crate::live::{self, AnySubscriber, TopicInfo};
use anyhow::Context as _;
use std::io::Write;
use std::time::{Duration, Instant};

/// How long a tool sleeps when nothing came (it polls every subscriber in turn).
const IDLE: Duration = Duration::from_micros(500);

/// Where a tool looks.
#[derive(Debug, Clone)]
pub struct Target {
    /// The graph file.
    pub graph: std::path::PathBuf,
    /// The machine of the graph (default: the graph's first).
    pub machine: Option<String>,
}

struct Joined {
    topics: Vec<TopicInfo>,
    subs: Vec<Box<dyn AnySubscriber>>,
    _bus: bus::Bus,
}

fn join(t: &Target, node: &str, wanted: &[String]) -> anyhow::Result<Joined> {
    let file = t.graph.display().to_string();
    let g = graph::Graph::load(&t.graph)?;
    let machine = live::machine_of(&g, &file, t.machine.as_deref())?;
    let (bus, topics) = live::join(&g, &machine, node, wanted).with_context(|| file.clone())?;
    let subs = topics.iter().map(|ti| live::subscribe(&bus, ti)).collect::<Result<Vec<_>, _>>()?;
    Ok(Joined { topics, subs, _bus: bus })
}

fn short(ty: &str) -> &str {
    ty.rsplit("::").next().unwrap_or(ty)
}

/// `topic list`: the topics, and what came on each within `wait`.
pub fn list(t: &Target, wait: Duration, stop: &service::Shutdown, out: &mut dyn Write) -> anyhow::Result<()> {
    let mut j = join(t, "topic-list", &[])?;
    let mut counts = vec![0u64; j.subs.len()];
    let t0 = Instant::now();
    while t0.elapsed() < wait && !stop.requested() {
        let mut any = false;
        for (i, s) in j.subs.iter_mut().enumerate() {
            while s.try_next()?.is_some() {
                counts[i] += 1;
                any = true;
            }
        }
        if !any {
            std::thread::sleep(IDLE);
        }
    }
    let secs = t0.elapsed().as_secs_f64().max(1e-9);
    let w = j.topics.iter().map(|t| t.name.len()).max().unwrap_or(5).max(5);
    writeln!(out, "{:w$}  {:12}  {:9}  {:>8}  {:>10}", "TOPIC", "TYPE", "TRANSPORT", "MESSAGES", "RATE_HZ")?;
    for (ti, n) in j.topics.iter().zip(&counts) {
        writeln!(
            out,
            "{:w$}  {:12}  {:9}  {n:>8}  {:>10.1}",
            ti.name,
            short(ti.type_name),
            ti.transport.name(),
            *n as f64 / secs
        )?;
    }
    out.flush()?;
    Ok(())
}

/// `topic echo TOPIC`: each message, one line; stops after `count` messages if given.
pub fn echo(
    t: &Target,
    topic: &str,
    json: bool,
    count: Option<u64>,
    stop: &service::Shutdown,
    out: &mut dyn Write,
) -> anyhow::Result<u64> {
    let mut j = join(t, "topic-echo", &[topic.to_string()])?;
    let sub = &mut j.subs[0];
    let mut n = 0u64;
    while !stop.requested() && count.is_none_or(|c| n < c) {
        match sub.try_next()? {
            Some(m) => {
                if json {
                    writeln!(out, "{}", m.json())?;
                } else {
                    writeln!(out, "{m:?}")?;
                }
                out.flush()?;
                n += 1;
            }
            None => std::thread::sleep(IDLE),
        }
    }
    Ok(n)
}

/// Arrival statistics of one topic over a window.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct HzStats {
    /// Messages.
    pub n: u64,
    /// Seconds from the first to the last arrival.
    pub span_s: f64,
    /// Mean period, s.
    pub mean_s: f64,
    /// Standard deviation of the periods, s.
    pub jitter_s: f64,
    /// Shortest period, s.
    pub min_s: f64,
    /// Longest period, s.
    pub max_s: f64,
    /// Sequence numbers skipped (messages lost).
    pub gaps: u64,
}

impl HzStats {
    /// The statistics of arrival times (seconds, rising) with `gaps` lost messages.
    pub fn of(arrivals: &[f64], gaps: u64) -> HzStats {
        let periods: Vec<f64> = arrivals.windows(2).map(|w| w[1] - w[0]).collect();
        let k = periods.len() as f64;
        let mean = if periods.is_empty() { 0.0 } else { periods.iter().sum::<f64>() / k };
        let var = if periods.is_empty() { 0.0 } else { periods.iter().map(|p| (p - mean).powi(2)).sum::<f64>() / k };
        HzStats {
            n: arrivals.len() as u64,
            span_s: arrivals.last().zip(arrivals.first()).map(|(l, f)| l - f).unwrap_or(0.0),
            mean_s: mean,
            jitter_s: var.sqrt(),
            min_s: if periods.is_empty() { 0.0 } else { periods.iter().copied().fold(f64::INFINITY, f64::min) },
            max_s: periods.iter().copied().fold(0.0, f64::max),
            gaps,
        }
    }

    /// The rate, Hz (from the mean period; 0 with fewer than two messages).
    pub fn rate_hz(&self) -> f64 {
        if self.mean_s > 0.0 {
            1.0 / self.mean_s
        } else {
            0.0
        }
    }

    /// One line: `rate 20.00 Hz  mean 50.000 ms  jitter 0.120 ms  min .. max ..  gaps 0  n 20`.
    pub fn line(&self) -> String {
        format!(
            "rate {:.2} Hz  mean {:.3} ms  jitter {:.3} ms  min {:.3} ms  max {:.3} ms  gaps {}  n {}",
            self.rate_hz(),
            self.mean_s * 1e3,
            self.jitter_s * 1e3,
            self.min_s * 1e3,
            self.max_s * 1e3,
            self.gaps,
            self.n
        )
    }
}

/// `topic hz TOPIC`: a line per `window`, and a last one over everything (returned).
pub fn hz(
    t: &Target,
    topic: &str,
    window: Duration,
    count: Option<u64>,
    stop: &service::Shutdown,
    out: &mut dyn Write,
) -> anyhow::Result<HzStats> {
    let mut j = join(t, "topic-hz", &[topic.to_string()])?;
    let sub = &mut j.subs[0];
    let t0 = Instant::now();
    let (mut all, mut win) = (Vec::new(), Vec::new());
    let mut win_start = Instant::now();
    let mut gaps_before = 0;
    while !stop.requested() && count.is_none_or(|c| (all.len() as u64) < c) {
        match sub.try_next()? {
            Some(_) => {
                let at = t0.elapsed().as_secs_f64();
                all.push(at);
                win.push(at);
            }
            None => std::thread::sleep(IDLE),
        }
        if win_start.elapsed() >= window {
            let gaps = sub.stats().gaps;
            writeln!(out, "{}", HzStats::of(&win, gaps - gaps_before).line())?;
            out.flush()?;
            gaps_before = gaps;
            win.clear();
            win_start = Instant::now();
        }
    }
    let total = HzStats::of(&all, sub.stats().gaps);
    writeln!(out, "total: {}", total.line())?;
    out.flush()?;
    Ok(total)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hz_of_a_steady_stream_with_one_late_message() {
        let arrivals = [0.0, 0.05, 0.10, 0.17, 0.20];
        let s = HzStats::of(&arrivals, 2);
        assert_eq!(s.n, 5);
        assert!((s.mean_s - 0.05).abs() < 1e-12, "{s:?}");
        assert!((s.rate_hz() - 20.0).abs() < 1e-9);
        assert!((s.min_s - 0.03).abs() < 1e-12 && (s.max_s - 0.07).abs() < 1e-12, "{s:?}");
        // Periods 50, 50, 70, 30 ms: deviations 0, 0, 20, 20 → sd = sqrt(800/4) = 14.14 ms.
        assert!((s.jitter_s - 0.014_142_135).abs() < 1e-6, "{s:?}");
        assert_eq!(s.gaps, 2);
        assert!(s.line().starts_with("rate 20.00 Hz  mean 50.000 ms"), "{}", s.line());
    }

    #[test]
    fn hz_of_nothing_or_one_is_zero() {
        for a in [&[][..], &[1.0][..]] {
            let s = HzStats::of(a, 0);
            assert_eq!((s.rate_hz(), s.min_s, s.max_s, s.jitter_s), (0.0, 0.0, 0.0, 0.0));
        }
    }
}
