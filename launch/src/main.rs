//! `lcsbot`: run the study's experiments by name (`lab`) and the process graph (`run`),
//! record a live graph (`record`, MCAP, with the view channels Foxglove decodes), add those
//! to an older recording (`export-view`), serve them live to Foxglove (`view`) and look at
//! a graph's topics (`topic list | echo | hz`; all in the `lcsbot-rec` crate).
use anyhow::{Context, Result};
use clap::{Parser, Subcommand};
use lab::sweep::Axis;
use lab::{Experiment, Override, RunOptions};
use std::path::PathBuf;
use std::process::ExitCode;

mod calibrate;
mod supervise;

#[derive(Parser)]
#[command(name = "lcsbot", version, about = "Learning classifier systems for multi-objective robot control")]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Experiments of the study: grid worlds and the simulated robot arena.
    Lab {
        #[command(subcommand)]
        cmd: LabCmd,
    },
    /// Run a process graph: start this machine's processes, watch them, stop them cleanly.
    Run {
        /// The graph file (TOML), e.g. launch/graphs/sim.toml.
        graph: PathBuf,
        /// Which machine of the graph this launcher is (default: the graph's first).
        #[arg(long)]
        machine: Option<String>,
        /// Run folder (default: `runs/GRAPH-MACHINE-UNIXTIME`).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Folder holding the service binaries (default: beside this executable).
        #[arg(long)]
        bin_dir: Option<PathBuf>,
        /// Seconds between SIGTERM and SIGKILL when stopping.
        #[arg(long, default_value_t = 5.0)]
        grace_s: f64,
        /// Go on with the run in `--out` that stopped before its end (a full disk, a crash of
        /// the launcher, a power cut) from its newest complete group checkpoint: the graph
        /// must ask for `[run] group_recovery`, and be the one the run started with. The trial
        /// log comes out as the uninterrupted run's.
        #[arg(long, requires = "out")]
        resume: bool,
        /// Arguments handed to every process, after `--` (e.g. `-- --trials 20`).
        #[arg(last = true)]
        pass: Vec<String>,
    },
    /// Record every topic of a running graph into an MCAP file (start it before the graph).
    Record {
        /// The graph file of the running graph.
        graph: PathBuf,
        /// Which machine of the graph to record on (default: the graph's first).
        #[arg(long)]
        machine: Option<String>,
        /// The MCAP file to write.
        #[arg(long)]
        out: PathBuf,
        /// Only these topics (default: all of them).
        #[arg(long, num_args = 1..)]
        topics: Vec<String>,
        /// Without the view channels Foxglove decodes (the postcard channels only, as
        /// recordings were before them).
        #[arg(long)]
        no_view: bool,
    },
    /// Add the view channels (what Foxglove decodes) to a recording made without them.
    ExportView {
        /// The recording to read (`lcsbot record`, any version of this wire protocol).
        input: PathBuf,
        /// The recording to write: the input's channels unchanged, plus the view channels.
        output: PathBuf,
    },
    /// Serve a running graph's view channels to Foxglove over its WebSocket protocol.
    View {
        /// The graph file of the running graph.
        graph: PathBuf,
        /// Which machine of the graph to join (default: the graph's first).
        #[arg(long)]
        machine: Option<String>,
        /// Where to listen; Foxglove connects to ws://HOST:PORT. Loopback unless told.
        #[arg(long, default_value = "127.0.0.1:8765")]
        listen: String,
        /// Seconds to wait for the graph's first message before calling it not running.
        #[arg(long, default_value_t = 5.0)]
        wait: f64,
    },
    /// Look at a live graph's topics.
    Topic {
        #[command(subcommand)]
        cmd: TopicCmd,
    },
    /// Calibrate hardware: measure and save what its back-ends need (docs/hardware.md).
    Calibrate {
        #[command(subcommand)]
        cmd: CalibrateCmd,
    },
}

#[derive(Subcommand)]
enum CalibrateCmd {
    /// The tile monitor's supplies: idle levels and thresholds, saved beside the graph as
    /// GRAPH-STEM.tiles.toml. Start with the robot off every monitored tile.
    Tiles {
        /// The graph file with a `serial` tile-monitor process.
        graph: PathBuf,
        /// The tile-monitor process (default: the graph's only serial one).
        #[arg(long)]
        process: Option<String>,
        /// Readings per supply and level.
        #[arg(long, default_value_t = 20)]
        samples: usize,
        /// Without --loaded: how far above the idle noise a reading counts as the robot, A.
        #[arg(long, default_value_t = 0.05)]
        margin_a: f64,
        /// Also measure each supply with the robot on its tile (asks you to place it, in
        /// turn); the threshold is then halfway between the two levels.
        #[arg(long)]
        loaded: bool,
    },
}

#[derive(Subcommand)]
enum TopicCmd {
    /// Every topic with its type and transport, and what came on it within --wait.
    List {
        /// The graph file.
        graph: PathBuf,
        /// Which machine of the graph to look from (default: the graph's first).
        #[arg(long)]
        machine: Option<String>,
        /// Seconds to listen.
        #[arg(long, default_value_t = 1.0)]
        wait: f64,
    },
    /// Print each message of a topic, decoded, one line per message.
    Echo {
        /// The graph file.
        graph: PathBuf,
        /// The topic (e.g. sensors, trial, clock/ack/learner).
        topic: String,
        /// Which machine of the graph to look from (default: the graph's first).
        #[arg(long)]
        machine: Option<String>,
        /// One JSON object per line.
        #[arg(long)]
        json: bool,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
    },
    /// A topic's rate, jitter and gaps, per window.
    Hz {
        /// The graph file.
        graph: PathBuf,
        /// The topic.
        topic: String,
        /// Which machine of the graph to look from (default: the graph's first).
        #[arg(long)]
        machine: Option<String>,
        /// Seconds per printed line.
        #[arg(long, default_value_t = 1.0)]
        window: f64,
        /// Stop after this many messages.
        #[arg(long)]
        count: Option<u64>,
    },
}

#[derive(Subcommand)]
enum LabCmd {
    /// List every experiment with its system and parameters.
    List,
    /// Run one experiment by name.
    Run {
        /// Experiment name (see `lcsbot lab list`).
        name: String,
        #[command(flatten)]
        common: Common,
    },
    /// Run an experiment over a grid of parameter values.
    Sweep {
        /// Base experiment name.
        name: String,
        /// An axis `KEY=v1,v2,...` or `KEY=start..end:step`; give one or more.
        #[arg(long = "vary", required = true)]
        vary: Vec<String>,
        /// Run only share I of N of the cells (`--shard 0/3`; cell i goes to shard i mod N),
        /// writing shard.json for `lcsbot lab merge` instead of sweep.json.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
        #[command(flatten)]
        common: Common,
    },
    /// Join the folders of every shard of a sharded sweep into OUT (the same sweep.json,
    /// heat-maps and summary as the unsharded sweep writes), or the cache folders of every
    /// shard of a sharded report (OUT becomes the whole cache, and OUT/report.md the report).
    Merge {
        /// The folder to write.
        out: PathBuf,
        /// The shards' folders (every shard once).
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
    },
    /// Run every experiment of the report's sections and write docs/reproduction.md.
    Report {
        /// The report file.
        #[arg(long, default_value = "docs/reproduction.md")]
        out: PathBuf,
        /// Runs per treatment (default: each preset's).
        #[arg(long)]
        runs: Option<usize>,
        /// Length multiplier for every experiment (1 = the default lengths).
        #[arg(long, default_value_t = 1.0)]
        scale: f64,
        /// Length multiplier for one experiment, `NAME=F` (repeatable; replaces --scale for it).
        /// NAME is a catalogue name or a report entry's label (`xcs-n-sweep@nu=5=0.1`), the
        /// label winning.
        #[arg(long = "scale-for", value_name = "NAME=F")]
        scale_for: Vec<String>,
        /// Folder for the experiments' run folders.
        #[arg(long, default_value = "out/report")]
        runs_dir: PathBuf,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar.
        #[arg(long)]
        quiet: bool,
        /// Only the sections whose title contains this text (e.g. `--only "Robot arena"`).
        #[arg(long)]
        only: Option<String>,
        /// Reuse experiments already run with the same request in the runs folder (a long
        /// report can be built over several sittings; after changing the code, start from an
        /// empty runs folder).
        #[arg(long)]
        resume: bool,
        /// Also keep every finished entry in this folder and, with --resume, look there
        /// first (docs/reproduction-cache for the committed report).
        #[arg(long)]
        cache: Option<PathBuf>,
        /// Hand-written notes kept across regenerations: `overview.md` after the overview,
        /// `<section-title-slug>.md` at the end of each section (docs/reproduction-notes).
        #[arg(long)]
        notes: Option<PathBuf>,
        /// The study's findings (docs/study-findings.toml): the report opens with the verdict
        /// rule and counts and holds the section "The study beside lcsbot".
        #[arg(long)]
        findings: Option<PathBuf>,
        /// Run only share I of N of the entries (`--shard 0/3`; entry k goes to shard k mod N)
        /// into --cache, for `lcsbot lab merge`; no report is written.
        #[arg(long, value_name = "I/N")]
        shard: Option<String>,
    },
}

#[derive(clap::Args)]
struct Common {
    /// Number of independent runs (seeds 0..R-1); default: the preset's.
    #[arg(long)]
    runs: Option<usize>,
    /// Override a parameter: `--set beta=0.85 --set N=3200`.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    set: Vec<String>,
    /// Output folder (default: `out/NAME`).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    quiet: bool,
}

fn main() -> ExitCode {
    match real_main() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

fn real_main() -> Result<()> {
    let cli = Cli::parse();
    match cli.cmd {
        Cmd::Lab { cmd } => lab_cmd(cmd),
        Cmd::Run { graph, machine, out, bin_dir, grace_s, resume, pass } => {
            let code = supervise::run(supervise::LaunchOptions {
                graph,
                machine,
                out,
                bin_dir,
                pass,
                resume,
                grace: std::time::Duration::from_secs_f64(grace_s.max(0.0)),
            })?;
            if code != 0 {
                std::process::exit(code);
            }
            Ok(())
        }
        Cmd::Record { graph, machine, out, topics, no_view } => {
            let stop = service::Shutdown::install()?;
            let opts = rec::record::RecordOptions { graph, machine, out: out.clone(), topics, view: !no_view };
            let summary = rec::record::record(&opts, &stop, |topics| {
                eprintln!("recording {} topics to {}", topics.len(), out.display());
            })?;
            let how = if summary.run_ended { "the run ended" } else { "stopped" };
            eprintln!("{how}; wrote {}", out.display());
            summary.write_table(&mut std::io::stdout().lock())?;
            Ok(())
        }
        Cmd::ExportView { input, output } => {
            let s = rec::export::export_view(&input, &output, rec::view::ViewConfig::default())?;
            eprintln!("wrote {}", output.display());
            rec::write_counts(&mut std::io::stdout().lock(), s.copied.iter().chain(s.view.iter()))?;
            Ok(())
        }
        Cmd::View { graph, machine, listen, wait } => {
            anyhow::ensure!(wait.is_finite() && wait > 0.0, "--wait must be a positive number of seconds");
            // The server's own warnings (a client's garbage) go to stderr.
            service::init_tracing("lcsbot-view");
            let stop = service::Shutdown::install()?;
            let opts =
                rec::serve::ServeOptions { graph, machine, listen, wait: std::time::Duration::from_secs_f64(wait) };
            let summary = rec::serve::serve(&opts, &stop, |s| {
                eprintln!(
                    "serving {} view channels of {} topics on ws://{} (Foxglove: open connection, Foxglove WebSocket)",
                    s.channels.len(),
                    s.topics.len(),
                    s.addr
                );
            })?;
            let how = if summary.run_ended { "the run ended" } else { "stopped" };
            eprintln!("{how}");
            rec::write_counts(&mut std::io::stdout().lock(), &summary.sent)?;
            Ok(())
        }
        Cmd::Topic { cmd } => topic_cmd(cmd),
        Cmd::Calibrate { cmd: CalibrateCmd::Tiles { graph, process, samples, margin_a, loaded } } => {
            let opts = calibrate::Options { graph, process, samples, margin_a, loaded };
            calibrate::tiles(&opts, &mut std::io::stdin().lock(), &mut std::io::stdout().lock()).map(|_| ())
        }
    }
}

fn topic_cmd(cmd: TopicCmd) -> Result<()> {
    let stop = service::Shutdown::install()?;
    let out = &mut std::io::stdout().lock();
    let secs = |s: f64, what: &str| -> Result<std::time::Duration> {
        anyhow::ensure!(s.is_finite() && s > 0.0, "{what} must be a positive number of seconds");
        Ok(std::time::Duration::from_secs_f64(s))
    };
    match cmd {
        TopicCmd::List { graph, machine, wait } => {
            rec::tools::list(&rec::tools::Target { graph, machine }, secs(wait, "--wait")?, &stop, out)
        }
        TopicCmd::Echo { graph, topic, machine, json, count } => {
            rec::tools::echo(&rec::tools::Target { graph, machine }, &topic, json, count, &stop, out).map(|_| ())
        }
        TopicCmd::Hz { graph, topic, machine, window, count } => {
            let w = secs(window, "--window")?;
            rec::tools::hz(&rec::tools::Target { graph, machine }, &topic, w, count, &stop, out).map(|_| ())
        }
    }
}

fn lab_cmd(cmd: LabCmd) -> Result<()> {
    let cat = lab::catalogue::all();
    match cmd {
        LabCmd::List => {
            let w = cat.iter().map(|e| e.name().len()).max().unwrap_or(10);
            for e in &cat {
                println!("{:w$}  {:6}  {}", e.name(), e.system(), e.describe());
            }
            Ok(())
        }
        LabCmd::Run { name, common } => {
            let exp = lab::experiment::find(&cat, &name)?;
            let report = with_progress(&common, |opts| exp.run(opts), exp, &name)?;
            println!("{}", report.summary_md);
            println!("wrote {}", report.out_dir.display());
            Ok(())
        }
        LabCmd::Sweep { name, vary, shard, common } => {
            let exp = lab::experiment::find(&cat, &name)?;
            let axes = vary.iter().map(|v| v.parse::<Axis>()).collect::<Result<Vec<_>, _>>()?;
            let shard = shard.map(|s| s.parse::<lab::sweep::Shard>()).transpose()?;
            let run = |opts: &RunOptions<'_>| lab::sweep::run_sweep_shard(exp, &axes, opts, shard);
            let report = with_progress(&common, run, exp, &format!("{name}-sweep"))?;
            println!("{}", report.summary_md);
            println!("wrote {}", report.out_dir.display());
            Ok(())
        }
        LabCmd::Merge { out, dirs } => {
            // A report's shards leave report-shard.json in their cache folders; a sweep's
            // leave shard.json in their run folders.
            if dirs.first().is_some_and(|d| d.join(lab::report::REPORT_SHARD_FILE).exists()) {
                let args: Vec<String> = std::env::args().skip(1).collect();
                let command = format!("lcsbot {}", args.join(" "));
                let sections = lab::catalogue::report_sections();
                let md = lab::report::merge_report(&cat, &sections, &out, &dirs, command)?;
                let file = out.join("report.md");
                lab::out::write_atomic(&file, md.as_bytes())?;
                println!("wrote {}", file.display());
                return Ok(());
            }
            let report = lab::sweep::merge(&out, &dirs)?;
            println!("{}", report.summary_md);
            println!("wrote {}", report.out_dir.display());
            Ok(())
        }
        LabCmd::Report {
            out,
            runs,
            scale,
            scale_for,
            runs_dir,
            threads,
            quiet,
            only,
            resume,
            cache,
            notes,
            findings,
            shard,
        } => {
            let shard = shard.map(|s| s.parse::<lab::sweep::Shard>()).transpose()?;
            let files = (cache, notes, findings);
            report_cmd(&cat, out, runs, scale, &scale_for, runs_dir, threads, quiet, only, resume, files, shard)
        }
    }
}

#[allow(clippy::too_many_arguments)]
fn report_cmd(
    cat: &[Box<dyn Experiment>],
    out: PathBuf,
    runs: Option<usize>,
    scale: f64,
    scale_for: &[String],
    runs_dir: PathBuf,
    threads: Option<usize>,
    quiet: bool,
    only: Option<String>,
    resume: bool,
    (cache, notes, findings): (Option<PathBuf>, Option<PathBuf>, Option<PathBuf>),
    shard: Option<lab::sweep::Shard>,
) -> Result<()> {
    let mut sections = lab::catalogue::report_sections();
    if let Some(o) = &only {
        sections.retain(|s| s.title.contains(o.as_str()));
        anyhow::ensure!(!sections.is_empty(), "--only {o:?}: no report section has that in its title");
    }
    let parse = |s: &str| -> Result<(String, f64)> {
        // The last '=': a label may hold overrides (`xcs-n-sweep@nu=5=0.1`).
        let (n, f) = s.rsplit_once('=').with_context(|| format!("--scale-for {s:?}: expected NAME=F"))?;
        let f: f64 = f.trim().parse().with_context(|| format!("--scale-for {s:?}: F is not a number"))?;
        anyhow::ensure!(f > 0.0 && f <= 100.0, "--scale-for {s:?}: F must be in (0, 100]");
        Ok((n.trim().to_string(), f))
    };
    let scale_for = scale_for.iter().map(|s| parse(s)).collect::<Result<Vec<_>>>()?;
    anyhow::ensure!(scale > 0.0 && scale <= 100.0, "--scale must be in (0, 100]");
    // One bar per running entry (the report runs several at once, longest first), named with
    // its place in the queue and its expected time; a bar goes when its entry's runs are done.
    let bars = if quiet {
        indicatif::MultiProgress::with_draw_target(indicatif::ProgressDrawTarget::hidden())
    } else {
        indicatif::MultiProgress::new()
    };
    let style = indicatif::ProgressStyle::with_template("{prefix} [{elapsed_precise}] {bar:30} {pos}/{len} runs")
        .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar());
    let running = std::sync::Mutex::new(std::collections::HashMap::<String, indicatif::ProgressBar>::new());
    let progress = |name: &str, done: usize, total: usize| {
        let mut running = running.lock().unwrap_or_else(|e| e.into_inner());
        let bar = running.entry(name.to_string()).or_insert_with(|| {
            let b = bars.add(indicatif::ProgressBar::new(total as u64));
            b.set_style(style.clone());
            b.set_prefix(name.to_string());
            b
        });
        bar.set_length(total as u64);
        bar.set_position(done as u64);
        if done >= total {
            bar.finish_and_clear();
            running.remove(name);
        }
    };
    let args: Vec<String> = std::env::args().skip(1).collect();
    let opts = lab::report::ReportOptions {
        runs,
        scale,
        scale_for,
        runs_dir,
        threads: threads.unwrap_or_else(|| lab::runner::default_threads(usize::MAX)),
        progress: &progress,
        command: format!("lcsbot {}", args.join(" ")),
        resume,
        cache,
        notes,
        findings,
    };
    if let Some(sh) = shard {
        let md = lab::report::build_shard(cat, &sections, &opts, sh);
        let _ = bars.clear();
        print!("{}", md.context("report shard")?);
        return Ok(());
    }
    let md = lab::report::build(cat, &sections, &opts);
    let _ = bars.clear();
    let md = md.context("report")?;
    lab::out::write_atomic(&out, md.as_bytes())?;
    println!("wrote {}", out.display());
    Ok(())
}

fn with_progress<F>(common: &Common, f: F, exp: &dyn Experiment, default_dir: &str) -> Result<lab::RunReport>
where
    F: FnOnce(&RunOptions<'_>) -> Result<lab::RunReport, lab::LabError>,
{
    let overrides = common.set.iter().map(|s| s.parse::<Override>()).collect::<Result<Vec<_>, _>>()?;
    let bar = if common.quiet { indicatif::ProgressBar::hidden() } else { indicatif::ProgressBar::new(0) };
    bar.set_style(
        indicatif::ProgressStyle::with_template("{prefix} [{elapsed_precise}] {bar:40} {pos}/{len} runs")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    bar.set_prefix(exp.name().to_string());
    let progress = |done: usize, total: usize| {
        bar.set_length(total as u64);
        bar.set_position(done as u64);
    };
    let opts = RunOptions {
        runs: common.runs,
        overrides,
        out_dir: common.out.clone().unwrap_or_else(|| PathBuf::from("out").join(default_dir)),
        threads: common.threads.unwrap_or_else(|| lab::runner::default_threads(usize::MAX)),
        progress: &progress,
    };
    let r = f(&opts).with_context(|| format!("experiment {}", exp.name()));
    bar.finish_and_clear();
    r
}
