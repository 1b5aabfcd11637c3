//! The hardware graph end to end, without hardware: `launch/graphs/pen.toml` with its ports
//! pointed at a simulated pen behind pseudo-terminals (`systest::pen`), calibrated with
//! `lcsbot calibrate tiles` and run with `lcsbot run` in real time — the serial back-ends of
//! the sensors, the tile monitor and the motor driver, and the learner on the monotonic clock.
use std::time::Duration;
use systest::pen::Pen;
use systest::*;

#[test]
fn the_hardware_graph_calibrates_and_runs_a_trial_on_a_simulated_pen() {
    let cfg = arena::experiment::preset("xtcs-two").expect("the xtcs-two preset");
    let pen = Pen::start(&cfg.sim, 3).expect("the pen's pseudo-terminals");
    let s = Scratch::new("pen");
    let ports = format!("ports = [{:?}, {:?}, {:?}]", pen.supplies[0], pen.supplies[1], pen.supplies[2]);
    let g = graph_copy(
        "pen.toml",
        &s.0,
        "pen.toml",
        &[
            ("iceoryx2_prefix = \"lcsbot_pen_\"", "iceoryx2_prefix = \"lcsbot_pent_\""),
            // One short trial: calibration next to the lamp, the wander home, the trial.
            ("experiment = \"xtcs-two\"", "experiment = \"xtcs-two\"\ntrials = 1\nset = [\"timeout_s=10\"]"),
            ("port = \"/dev/serial/by-id/usb-lcsbot-sensors-if00\"", &format!("port = {:?}", pen.sensors)),
            ("ports = [\"/dev/ttyUSB0\", \"/dev/ttyUSB1\", \"/dev/ttyUSB2\"]", &ports),
            ("port = \"/dev/serial/by-id/usb-lcsbot-motors-if00\"", &format!("port = {:?}", pen.motor)),
        ],
    );
    let gs = g.to_str().unwrap();

    // The supplies' idle levels, the robot off every tile (next to the lamp).
    let out = run_lcsbot(&["calibrate", "tiles", gs, "--samples", "5"], Duration::from_secs(60));
    assert!(out.status.success(), "calibration failed\n{}", text(&out));
    let cal = std::fs::read_to_string(s.0.join("pen.tiles.toml")).expect("the calibration beside the graph");
    assert_eq!(cal.matches("FAKE PSU").count(), 3, "each supply named by its *IDN?\n{cal}");

    pen.power_robot();
    let run_dir = s.0.join("r");
    // About a minute and a half; the wander home from the lamp has no bound of its own.
    let out = run_lcsbot(&["run", gs, "--out", run_dir.to_str().unwrap()], Duration::from_secs(600));
    let all = text(&out);
    assert!(out.status.success(), "{all}");
    let rows = csv_rows(&run_dir.join("trials.csv"));
    assert_eq!(rows.len(), 2, "a trial and a header\n{all}");
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(run_dir.join("summary.json")).expect("summary")).expect("json");
    // The robot time of the run, from its first sample (not the machine's uptime).
    let robot_s = summary["sim_time_s"].as_f64().unwrap_or(-1.0);
    assert!(robot_s > 10.0 && robot_s < 300.0, "sim_time_s {robot_s}\n{all}");
    // The learner drove the robot through the motor board, one command per sample at most
    // (commands repeated by the driver's heartbeat come on top).
    let c = pen.counts();
    let (frames, commands) =
        (c.frames.load(std::sync::atomic::Ordering::SeqCst), c.commands.load(std::sync::atomic::Ordering::SeqCst));
    assert!(frames > 100 && commands > 10, "frames {frames}, commands {commands}\n{all}");
    // The trial started from home: the robot got there from the lamp.
    let home_steps = c.steps_on[0].load(std::sync::atomic::Ordering::SeqCst);
    assert!(home_steps > 0, "the robot never reached the home tile\n{all}");
    assert!(all.contains("sensors: serial back-end"), "{all}");
    assert!(shm_files("lcsbot_pent_").is_empty(), "stale shared memory: {:?}", shm_files("lcsbot_pent_"));
}
