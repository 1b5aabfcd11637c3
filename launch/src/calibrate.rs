//! `lcsbot calibrate tiles GRAPH`: measures each monitored supply's idle current (and, with
//! `--loaded`, its current with the robot on its tile) and writes the tile monitor's
//! calibration beside the graph (docs/hardware.md, "Calibration").
use anyhow::{bail, Context, Result};
use graph::{Graph, ProcessKind, SerialSettings};
use hw::calibration::{stats, threshold, Stats, SupplyCalibration, TileCalibration, VERSION};
use hw::port::{Backoff, Link, SerialOpener};
use hw::tiles::{Supply, TILES};
use std::io::{BufRead, Write};
use std::path::{Path, PathBuf};

/// What to measure.
pub struct Options {
    /// The graph file.
    pub graph: PathBuf,
    /// The tile-monitor process (default: the graph's only serial one).
    pub process: Option<String>,
    /// Readings per level.
    pub samples: usize,
    /// Above the idle noise when no loaded level is measured, A.
    pub margin_a: f64,
    /// Also measure each supply with the robot on its tile (asks the operator).
    pub loaded: bool,
}

/// `samples` good readings of a supply (a failed query is logged and retried, up to as many
/// failures as readings wanted).
fn readings(supply: &mut Supply, samples: usize, tile: &str) -> Result<Vec<f64>> {
    let (mut v, mut failed) = (Vec::with_capacity(samples), 0);
    while v.len() < samples {
        match supply.measure() {
            Ok(a) => v.push(a),
            Err(e) => {
                failed += 1;
                eprintln!("  {tile}: {e}");
                if failed > samples {
                    bail!("{tile} supply: {failed} failed queries for {} readings", v.len());
                }
            }
        }
    }
    Ok(v)
}

/// The tile-monitor process to calibrate: `--process`, or the graph's only serial one.
fn serial_monitor<'g>(g: &'g Graph, opts: &Options) -> Result<&'g graph::ProcessSpec> {
    let monitors: Vec<_> = g
        .processes
        .iter()
        .filter(|p| p.kind == ProcessKind::TileMonitor && p.backend == graph::Backend::Serial)
        .collect();
    Ok(match &opts.process {
        Some(name) => *monitors
            .iter()
            .find(|p| p.name.get_ref() == name)
            .with_context(|| format!("{}: no serial tile-monitor process named '{name}'", opts.graph.display()))?,
        None => match monitors.as_slice() {
            [p] => *p,
            [] => bail!("{}: no tile-monitor process with backend = \"serial\"", opts.graph.display()),
            _ => bail!("{}: several serial tile monitors: choose one with --process", opts.graph.display()),
        },
    })
}

/// Each supply's mean current with the robot on its tile, the operator moving the robot
/// when asked (a level not above the idle readings is reported; the margin decides then).
fn measure_loaded(
    supplies: &mut [Supply],
    idle: &[Stats],
    opts: &Options,
    input: &mut dyn BufRead,
    out: &mut dyn Write,
) -> Result<[Option<f64>; 3]> {
    let mut loaded = [None; 3];
    for (i, (s, tile)) in supplies.iter_mut().zip(TILES).enumerate() {
        writeln!(out, "Put the robot on the {} tile, then press Enter.", tile.name())?;
        out.flush()?;
        let mut line = String::new();
        if input.read_line(&mut line)? == 0 {
            bail!("no answer from the operator (end of input)");
        }
        let l = stats(&readings(s, opts.samples, tile.name())?);
        if l.mean <= idle[i].max {
            writeln!(
                out,
                "  {}: loaded {:.4} A is not above the idle readings (max {:.4} A); using the margin",
                tile.name(),
                l.mean,
                idle[i].max
            )?;
        }
        loaded[i] = Some(l.mean);
    }
    Ok(loaded)
}

/// Runs the calibration, asking the operator through `input` / `out`; returns the file written.
pub fn tiles(opts: &Options, input: &mut dyn BufRead, out: &mut dyn Write) -> Result<PathBuf> {
    let g = Graph::load(&opts.graph)?;
    let p = serial_monitor(&g, opts)?;
    anyhow::ensure!(opts.samples >= 2, "--samples must be at least 2");
    let set = p.serial_settings().context("serial settings")?;
    let mut supplies: Vec<Supply> = set
        .ports
        .iter()
        .map(|port| {
            let link = Link::new(port, Box::new(SerialOpener { baud: set.baud }), Backoff::default());
            Supply::new(link, set.timeout)
        })
        .collect();
    let mut idns = Vec::new();
    for (s, tile) in supplies.iter_mut().zip(TILES) {
        let idn = s.identify().with_context(|| format!("{} supply: *IDN?", tile.name()))?;
        writeln!(out, "{:5}  {}  {idn}", tile.name(), s.link().path())?;
        idns.push(idn);
    }
    writeln!(out, "Idle: the robot off every monitored tile; {} readings per supply.", opts.samples)?;
    let mut idle = Vec::new();
    for (s, tile) in supplies.iter_mut().zip(TILES) {
        idle.push(stats(&readings(s, opts.samples, tile.name())?));
    }
    let loaded = if opts.loaded { measure_loaded(&mut supplies, &idle, opts, input, out)? } else { [None; 3] };
    let supply = TILES
        .iter()
        .enumerate()
        .map(|(i, tile)| SupplyCalibration {
            tile: toml::Spanned::new(0..0, tile.name().to_string()),
            port: set.ports[i].clone(),
            idn: idns[i].clone(),
            samples: opts.samples as u32,
            idle_a: idle[i].mean,
            idle_sd_a: idle[i].sd,
            loaded_a: loaded[i],
            threshold_a: threshold(&idle[i], loaded[i], opts.margin_a),
        })
        .collect();
    let cal = TileCalibration { version: VERSION, supply };
    let path = SerialSettings::calibration_path(&opts.graph);
    let text = cal.to_text("lcsbot calibrate tiles").context("encoding the calibration")?;
    // Check what is written reads back, then write it atomically.
    TileCalibration::parse(&text, &path.display().to_string())?;
    write_atomic(&path, text.as_bytes())?;
    for s in &cal.supply {
        writeln!(
            out,
            "{:5}  idle {:.4} A (sd {:.4})  threshold {:.4} A",
            s.tile.get_ref(),
            s.idle_a,
            s.idle_sd_a,
            s.threshold_a
        )?;
    }
    writeln!(out, "wrote {}", path.display())?;
    Ok(path)
}

fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let tmp = path.with_extension("toml.tmp");
    let mut f = std::fs::File::create(&tmp).with_context(|| format!("writing {}", tmp.display()))?;
    f.write_all(bytes).and_then(|_| f.sync_all()).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("renaming {} to {}", tmp.display(), path.display()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use hw::pty::{FakeSupply, TempDir};

    #[test]
    fn calibrating_fake_supplies_writes_a_file_the_monitor_reads() {
        let dir = TempDir::new("calibrate").unwrap();
        let s: Vec<FakeSupply> = ["home", "black", "white"]
            .iter()
            .map(|n| FakeSupply::start(dir.path(), n, &format!("FAKE,{n},0,1"), 0.05).unwrap())
            .collect();
        let ports: Vec<String> = s.iter().map(|s| s.path().to_string()).collect();
        let graph = dir.path().join("pen.toml");
        std::fs::write(
            &graph,
            format!(
                "[graph]\nname = \"pen\"\nclock = \"monotonic\"\n\n[[process]]\nname = \"tiles\"\nkind = \"tile-monitor\"\nbackend = \"serial\"\nserial = {{ ports = {ports:?} }}\n"
            ),
        )
        .unwrap();
        // Idle only: idle + margin.
        let opts = Options { graph: graph.clone(), process: None, samples: 4, margin_a: 0.05, loaded: false };
        let mut out = Vec::new();
        let path = tiles(&opts, &mut std::io::empty(), &mut out).unwrap();
        assert_eq!(path, dir.path().join("pen.tiles.toml"));
        let cal = TileCalibration::load(&path).unwrap();
        for (tile, port) in TILES.iter().zip(&ports) {
            let c = cal.of(*tile).unwrap();
            assert_eq!(&c.port, port);
            assert!((c.idle_a - 0.05).abs() < 1e-9 && c.idle_sd_a < 1e-9, "{c:?}");
            assert!((c.threshold_a - 0.10).abs() < 1e-9, "idle + margin: {c:?}");
            assert_eq!(c.idn, format!("FAKE,{},0,1", tile.name()));
        }
        let text = String::from_utf8(out).unwrap();
        assert!(text.contains("wrote") && text.contains("FAKE,black,0,1"), "{text}");
        // With --loaded and no operator: a clear error, the file left as it was.
        let opts = Options { loaded: true, ..opts };
        let e = tiles(&opts, &mut std::io::empty(), &mut Vec::new()).unwrap_err();
        assert!(e.to_string().contains("end of input"), "{e}");
        assert_eq!(TileCalibration::load(&path).unwrap(), cal);
        // With an operator who puts the robot on each tile in turn when asked: the
        // thresholds lie halfway between the idle and the loaded level.
        struct Operator<'a>(&'a [FakeSupply], usize);
        impl std::io::Read for Operator<'_> {
            fn read(&mut self, buf: &mut [u8]) -> std::io::Result<usize> {
                for (i, f) in self.0.iter().enumerate() {
                    f.set_current(if i == self.1 { 0.45 } else { 0.05 });
                }
                self.1 += 1;
                buf[0] = b'\n';
                Ok(1)
            }
        }
        let mut operator = std::io::BufReader::new(Operator(&s, 0));
        tiles(&opts, &mut operator, &mut Vec::new()).unwrap();
        let cal = TileCalibration::load(&path).unwrap();
        for tile in TILES {
            let c = cal.of(tile).unwrap();
            assert_eq!(c.loaded_a, Some(0.45), "{c:?}");
            assert!((c.threshold_a - 0.25).abs() < 1e-9, "{c:?}");
        }
        let e =
            tiles(&Options { graph: dir.path().join("missing.toml"), ..opts }, &mut std::io::empty(), &mut Vec::new());
        assert!(e.unwrap_err().to_string().contains("missing.toml"));
    }
}
