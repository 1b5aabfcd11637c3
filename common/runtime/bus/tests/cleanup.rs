//! `bus::cleanup` against what a process killed at the wrong moment leaves behind: services it
//! was creating (iceoryx2 writes a new service's file owner-read-write and makes it read-only
//! once filled in). Left there, the topic can never be opened again.
use bus::{Bus, BusConfig, Transport};
use msgs::SensorSample;
use std::os::unix::fs::PermissionsExt;
use std::path::PathBuf;

mod common;

/// Where iceoryx2 (default configuration) keeps the services' static configurations.
const SERVICES: &str = "/tmp/iceoryx2/services";

fn service_files(prefix: &str) -> Vec<PathBuf> {
    let Ok(dir) = std::fs::read_dir(SERVICES) else { return Vec::new() };
    let mut v: Vec<PathBuf> = dir
        .flatten()
        .map(|e| e.path())
        .filter(|p| {
            let n = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
            n.starts_with(prefix) && n.ends_with(".service")
        })
        .collect();
    v.sort();
    v
}

fn set_mode(files: &[PathBuf], mode: u32) {
    for f in files {
        if !f.exists() {
            std::fs::write(f, b"").expect("write a half-created service file");
        }
        std::fs::set_permissions(f, std::fs::Permissions::from_mode(mode)).expect("chmod");
    }
}

#[test]
fn a_service_a_dead_process_left_half_created_is_removed_and_the_topic_opens_again() {
    let prefix = format!("cln{}_", std::process::id());
    let mut cfg = BusConfig::with_backend(Transport::Iceoryx2);
    cfg.node_name = "cleanup".into();
    cfg.iceoryx2.prefix = prefix.clone();
    cfg.iceoryx2.cleanup_at_start = false;
    cfg.zenoh.key_prefix = format!("lcsbot/cln{}", std::process::id());

    // The topic's two services (payload and wake-up) as a creator makes them.
    let files = {
        let bus = Bus::new(cfg.clone()).expect("bus");
        let _p = bus.publisher::<SensorSample>("sensors").expect("publisher");
        let files = service_files(&prefix);
        assert_eq!(files.len(), 2, "{files:?}");
        // Half-created by a live process (its node tags them): left alone.
        set_mode(&files, 0o600);
        assert_eq!(bus::cleanup(&prefix).expect("cleanup").orphans, 0);
        assert_eq!(service_files(&prefix), files);
        set_mode(&files, 0o400);
        files
    };

    // Its creator killed between writing each file and finishing it.
    set_mode(&files, 0o600);
    let bus = Bus::new(cfg.clone()).expect("bus");
    let e = bus.publisher::<SensorSample>("sensors").expect_err("opened a service still in creation").to_string();
    assert!(e.contains("HangsInCreation"), "{e}");
    drop(bus);

    let report = bus::cleanup(&prefix).expect("cleanup");
    assert_eq!(report.orphans, 2, "{report:?}");
    let bus = Bus::new(cfg.clone()).expect("bus");
    let mut rx = bus.subscriber::<SensorSample>("sensors").expect("the topic opens again");
    let mut tx = bus.publisher::<SensorSample>("sensors").expect("the topic opens again");
    tx.send(&SensorSample::default()).expect("send");
    let got = rx.recv_timeout(std::time::Duration::from_secs(10)).expect("receive");
    assert!(got.is_some(), "nothing came on the reopened topic");
    drop((tx, rx, bus));
    common::purge_prefix(&prefix);
}
