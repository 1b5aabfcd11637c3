//! A service in a thread over the in-process bus, for golden tests (given these inputs, it
//! publishes these outputs) and for running several services in one process.
//!
//! ```no_run
//! let text = service::golden::graph("golden-sensors", 11, &[("sensors", "sensors")]);
//! let (ctx, bus) = service::golden::context(&text, "sensors", std::env::temp_dir()).unwrap();
//! let mut acks = bus.subscriber::<msgs::LockstepAck>(msgs::topics::ack("sensors")).unwrap();
//! let svc = service::golden::Running::start(ctx, |ctx, stop| { let _ = (ctx, stop); Ok(()) });
//! let first = service::golden::next(&mut acks);
//! svc.stop().unwrap();
//! # let _ = first;
//! ```

use crate::{Context, Shutdown};
use anyhow::{Context as _, Result};
use std::path::PathBuf;
use std::time::Duration;

/// How long [`next`] waits for a message that must come.
pub const PATIENCE: Duration = Duration::from_secs(30);

/// The text of a lockstep graph running `xtcs-two` with `seed`: the arena first (participant
/// 0), then `processes` as (name, kind), participants 1, 2, ... in that order.
pub fn graph(name: &str, seed: u64, processes: &[(&str, &str)]) -> String {
    let mut s = format!(
        "[graph]\nname = \"{name}\"\nclock = \"lockstep\"\nseed = {seed}\n\n[run]\nexperiment = \"xtcs-two\"\n\n[[process]]\nname = \"arena\"\nkind = \"arena\"\n"
    );
    for (n, k) in processes {
        s.push_str(&format!("\n[[process]]\nname = \"{n}\"\nkind = \"{k}\"\n"));
    }
    s
}

/// The context of process `name` of the graph `text` over a new in-process bus, and the bus
/// (for the test's own ports).
pub fn context(text: &str, name: &str, run_dir: PathBuf) -> Result<(Context, bus::Bus)> {
    let g = graph::Graph::parse(text, "golden.toml").context("the golden graph")?;
    let bus = bus::Bus::new(bus::BusConfig::default()).context("in-process bus")?;
    let ctx = Context::with_bus(g, name, "golden.toml".into(), run_dir, bus.clone())?;
    Ok((ctx, bus))
}

/// The next message of `sub`, which must come within [`PATIENCE`] (panics otherwise: for
/// tests).
pub fn next<M: bus::Payload>(sub: &mut bus::Subscriber<M>) -> M {
    match sub.recv_timeout(PATIENCE) {
        Ok(Some(m)) => m,
        Ok(None) => panic!("no message within {PATIENCE:?}"),
        Err(e) => panic!("bus: {e}"),
    }
}

/// A service running in a thread until [`Running::stop`].
pub struct Running {
    stop: Shutdown,
    handle: std::thread::JoinHandle<Result<()>>,
}

impl Running {
    /// Starts `run(ctx, stop)` in a thread.
    pub fn start(ctx: Context, run: fn(&Context, &Shutdown) -> Result<()>) -> Running {
        let stop = Shutdown::never();
        let handle = {
            let stop = stop.clone();
            std::thread::spawn(move || run(&ctx, &stop))
        };
        Running { stop, handle }
    }

    /// Asks the service to stop and returns what its `run` returned.
    pub fn stop(self) -> Result<()> {
        self.stop.request();
        self.handle.join().map_err(|_| anyhow::anyhow!("the service's thread panicked"))?
    }
}
