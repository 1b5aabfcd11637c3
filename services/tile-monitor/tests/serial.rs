//! The `serial` back-end is selected by the graph, reads its calibration beside the graph,
//! publishes the supplies' reports on the in-process bus and stops at the run's end.
use hw::pty::{FakeSupply, TempDir};
use msgs::{topics, Header, Tile, TileReport, TrialEvent, TrialEventKind};
use service::{Context, Shutdown};
use std::time::{Duration, Instant};

fn context(dir: &std::path::Path, ports: &[String], bus: &bus::Bus) -> Context {
    let text = format!(
        "[graph]\nname = \"hw\"\nclock = \"monotonic\"\n\n[[process]]\nname = \"tiles\"\nkind = \"tile-monitor\"\nbackend = \"serial\"\nserial = {{ ports = {ports:?}, poll_ms = 20, reopen_ms = 20, reopen_max_ms = 200 }}\n"
    );
    let graph = graph::Graph::parse(&text, "hw.toml").unwrap();
    Context::with_bus(graph, "tiles", dir.join("hw.toml"), dir.to_path_buf(), bus.clone()).unwrap()
}

fn calibration(ports: &[String]) -> String {
    let mut t = String::from("version = 1\n");
    for (tile, port) in ["home", "black", "white"].iter().zip(ports) {
        t += &format!(
            "\n[[supply]]\ntile = \"{tile}\"\nport = \"{port}\"\nsamples = 10\nidle_a = 0.05\nidle_sd_a = 0.001\nthreshold_a = 0.25\n"
        );
    }
    t
}

#[test]
fn the_serial_back_end_reports_the_supplies_and_stops_at_the_runs_end() {
    let dir = TempDir::new("svc-tiles").unwrap();
    let s: Vec<FakeSupply> = ["home", "black", "white"]
        .iter()
        .map(|n| FakeSupply::start(dir.path(), n, "FAKE,PSU,0,1", 0.05).unwrap())
        .collect();
    let ports: Vec<String> = s.iter().map(|s| s.path().to_string()).collect();
    let bus = bus::Bus::in_process();
    // Without a calibration the back-end refuses to start, saying how to make one.
    let e = svc_tile_monitor::run(&context(dir.path(), &ports, &bus), &Shutdown::never()).unwrap_err();
    assert!(format!("{e:#}").contains("lcsbot calibrate tiles"), "{e:#}");
    // Calibrated on other ports: refused too.
    let moved: Vec<String> = ports.iter().rev().cloned().collect();
    std::fs::write(dir.path().join("hw.tiles.toml"), calibration(&moved)).unwrap();
    let e = svc_tile_monitor::run(&context(dir.path(), &ports, &bus), &Shutdown::never()).unwrap_err();
    assert!(format!("{e:#}").contains("calibrated on"), "{e:#}");

    std::fs::write(dir.path().join("hw.tiles.toml"), calibration(&ports)).unwrap();
    let mut rx = bus.subscriber(topics::TILE).unwrap();
    let mut trial = bus.publisher(topics::TRIAL).unwrap();
    let mut acks = bus.subscriber(topics::ack("tiles")).unwrap();
    let ctx = context(dir.path(), &ports, &bus);
    let stop = Shutdown::never();
    let svc = {
        let stop = stop.clone();
        std::thread::spawn(move || svc_tile_monitor::run(&ctx, &stop))
    };
    let until = |rx: &mut bus::Subscriber<TileReport>, want: &dyn Fn(&TileReport) -> bool| {
        let deadline = Instant::now() + Duration::from_secs(30);
        while Instant::now() < deadline {
            if let Some(r) = rx.recv_timeout(Duration::from_millis(200)).unwrap() {
                if want(&r) {
                    return r;
                }
            }
        }
        panic!("no such report by the deadline");
    };
    until(&mut rx, &|r| r.stale == 0 && r.tile() == Tile::None);
    s[1].set_current(0.45);
    let r = until(&mut rx, &|r| r.tile() == Tile::Black);
    assert!((r.current_a[1] - 0.45).abs() < 1e-6);
    s[0].unplug();
    let r = until(&mut rx, &|r| r.is_stale(0));
    assert_eq!(r.tile(), Tile::Black);
    // The run's end stops the monitor by itself, once it has acknowledged it: the end is
    // sent (again, as the learner does, until the answer comes), then nothing more.
    let end = TrialEvent { header: Header::new(0, 0), kind: TrialEventKind::RunFinished as u8, ..Default::default() };
    let deadline = Instant::now() + Duration::from_secs(30);
    loop {
        assert!(Instant::now() < deadline, "the monitor did not acknowledge the run's end");
        trial.send(&end).unwrap();
        let a = acks.recv_timeout(Duration::from_millis(200)).unwrap();
        if a.is_some_and(|a| a.tick == service::run_end::RUN_END) {
            break;
        }
    }
    while !svc.is_finished() {
        assert!(Instant::now() < deadline, "the monitor did not stop at the run's end");
        let _ = rx.recv_timeout(Duration::from_millis(100)).unwrap();
    }
    svc.join().unwrap().unwrap();
    assert!(stop.requested());
}
