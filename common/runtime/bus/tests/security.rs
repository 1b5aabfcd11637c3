//! zenoh security options over loopback: user/password authentication and TLS.
//!
//! Every test runs two or more [`Bus`]es in this process, each with its own zenoh session
//! (sessions of one process share nothing, so a sample only crosses a real link). A
//! *listener* bus publishes `sensors`; *connector* buses subscribe. Each test has its own key
//! prefix and its own loopback port, a free one from the OS.
//!
//! What zenoh 1.10 does with a peer it must not accept, and so what the negative tests assert:
//! the connector's `zenoh::open` still succeeds (a peer's `connect` endpoints are retried in
//! the background, `connect/exit_on_failure` is false for peers), but the link is refused
//! during establishment, so no transport ever exists: the listener's publisher never sees a
//! matching subscriber and the connector receives nothing, however long the publisher keeps
//! sending. zenoh keeps retrying (1 s, then up to 4 s apart) and is refused each time.
//! - user/password: the listener (which has a `dictionary_file`) answers with a Close
//!   message in the session handshake and logs (debug) "Invalid user." (not in the
//!   dictionary), "Invalid password." (the HMAC of its nonce does not match) or "Expected
//!   extension." (no credentials presented); the connector logs an error ("Received a close
//!   message ... in response to an OpenSyn/InitSyn"). Both sides need `[zenoh.auth]`: a
//!   connector that presents credentials is refused by a listener without auth as well.
//! - TLS: the connector's rustls rejects the server certificate during the TLS handshake and
//!   sends a fatal alert, which the listener logs (warn): `UnknownCA` for a certificate not
//!   signed by a trusted CA, `BadCertificate` with `verify_name_on_connect = true` and an
//!   address not in the certificate's subjectAltName. Without `verify_name_on_connect` (our
//!   default) only the chain is checked, so `tls/127.0.0.1:PORT` needs no hostname.
//!
//! Each negative test then brings up a correctly configured connector against the same
//! listener and checks that it does receive, so "nothing arrived" cannot come from a broken
//! listener. The TLS fixtures and how they were made are in `tests/fixtures/tls/README.md`.

use bus::{AuthConfig, Bus, BusConfig, Subscriber, TlsConfig, Transport, WhenFull};
use msgs::{Header, SensorSample};
use std::path::PathBuf;
use std::time::{Duration, Instant};

/// Bound on every wait that should succeed (generous: CI machines are slow and shared).
const PATIENCE: Duration = Duration::from_secs(10);
/// How long a refused peer is watched while the listener keeps publishing.
const REFUSED_FOR: Duration = Duration::from_secs(3);
/// Samples sent once a link is up.
const COUNT: u64 = 20;

fn fixture(name: &str) -> String {
    format!("{}/tests/fixtures/tls/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn sample(i: u64) -> SensorSample {
    SensorSample {
        header: Header::new(i, 5_000 + i),
        ldr_ohm: [i as f32, 100.0 + i as f32, 0.5],
        ir: [(i % 2) as u8, 1, 0],
        bumper: [0, (i % 2) as u8],
        _pad: [0; 3],
    }
}

/// A zenoh-only bus config under this test's key prefix.
fn config(test: &str, node: &str) -> BusConfig {
    let mut c = BusConfig::with_backend(Transport::Zenoh);
    c.node_name = node.to_string();
    c.zenoh.key_prefix = format!("lcsbot/sec{}{test}", std::process::id());
    // Lossless: the default (drop-oldest, zenoh congestion control "drop") may drop part of
    // a burst on a loaded machine, and these tests count every sample.
    c.when_full = WhenFull::Block;
    c
}

/// A directory of this test's own under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(test: &str) -> Self {
        let p = std::env::temp_dir().join(format!("lcsbot-security-{}-{test}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).expect("create temp dir");
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// A listener on `tcp/127.0.0.1:port` accepting only `robot:secret` (and presenting its own
/// credentials, which only matter for links it opens itself).
fn auth_listener(test: &str, port: u16, dir: &TempDir) -> Bus {
    let dict = dir.0.join("peers.txt");
    std::fs::write(&dict, "robot:secret\n").expect("write dictionary");
    let mut c = config(test, "listener");
    c.zenoh.listen = vec![format!("tcp/127.0.0.1:{port}")];
    c.zenoh.auth = Some(AuthConfig {
        user: "lab".into(),
        password: "lab-pass".into(),
        dictionary_file: Some(dict.to_string_lossy().into_owned()),
    });
    Bus::new(c).expect("listener config")
}

/// A connector to `tcp/127.0.0.1:port` presenting `credentials` (none: no `[zenoh.auth]`).
fn auth_connector(test: &str, node: &str, port: u16, credentials: Option<(&str, &str)>) -> Bus {
    let mut c = config(test, node);
    c.zenoh.connect = vec![format!("tcp/127.0.0.1:{port}")];
    c.zenoh.auth = credentials.map(|(user, password)| AuthConfig {
        user: user.into(),
        password: password.into(),
        dictionary_file: None,
    });
    Bus::new(c).expect("connector config")
}

/// A TLS listener on `tls/<ip>:port` with the test server key and certificate.
fn tls_listener(test: &str, ip: &str, port: u16) -> Bus {
    let mut c = config(test, "listener");
    c.zenoh.listen = vec![format!("tls/{ip}:{port}")];
    c.zenoh.tls = Some(TlsConfig {
        root_ca_certificate: fixture("ca.pem"),
        listen_private_key: Some(fixture("server-key.pem")),
        listen_certificate: Some(fixture("server.pem")),
        ..TlsConfig::default()
    });
    Bus::new(c).expect("listener config")
}

/// A TLS connector to `tls/<ip>:port` trusting the CA in fixture file `ca`.
fn tls_connector(test: &str, node: &str, ip: &str, port: u16, ca: &str, verify_name: bool) -> Bus {
    let mut c = config(test, node);
    c.zenoh.connect = vec![format!("tls/{ip}:{port}")];
    c.zenoh.tls = Some(TlsConfig {
        root_ca_certificate: fixture(ca),
        verify_name_on_connect: verify_name,
        ..TlsConfig::default()
    });
    Bus::new(c).expect("connector config")
}

/// Waits for `rx` to match, sends samples 0..COUNT from a fresh publisher on `listener`,
/// and checks that `rx` gets all of them, in order and equal.
fn delivers(listener: &Bus, rx: &mut Subscriber<SensorSample>) {
    let mut tx = listener.publisher::<SensorSample>("sensors").unwrap();
    assert!(tx.wait_for_subscribers(PATIENCE), "no subscriber matched within {PATIENCE:?}");
    for i in 0..COUNT {
        tx.send(&sample(i)).unwrap();
    }
    for i in 0..COUNT {
        assert_eq!(rx.recv_timeout(PATIENCE).unwrap(), Some(sample(i)), "sample {i}");
    }
    let st = rx.stats();
    assert_eq!((st.received, st.gaps, st.duplicates, st.decode_errors), (COUNT, 0, 0, 0));
}

/// Publishes from `listener` for [`REFUSED_FOR`] and checks that no subscriber ever matches
/// and none of `refused` receives anything.
fn delivers_nothing(listener: &Bus, refused: &mut [&mut Subscriber<SensorSample>]) {
    let mut tx = listener.publisher::<SensorSample>("sensors").unwrap();
    let end = Instant::now() + REFUSED_FOR;
    let mut i = 0;
    while Instant::now() < end {
        assert!(!tx.has_subscribers(), "a refused peer's subscriber matched");
        tx.send(&sample(i)).unwrap();
        i += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    for (k, rx) in refused.iter_mut().enumerate() {
        assert_eq!(rx.recv_timeout(Duration::from_millis(200)).unwrap(), None, "refused receiver {k} got a sample");
        assert_eq!(rx.stats().received, 0, "refused receiver {k}");
    }
    // The publisher really was sending the whole time.
    assert!(i >= 50, "only {i} samples sent in {REFUSED_FOR:?}");
}

#[test]
fn usrpwd_accepted_credentials_deliver() {
    let dir = TempDir::new("usrpwd_ok");
    let port = systest::free_port();
    let listener = auth_listener("usrpwd_ok", port, &dir);
    let robot = auth_connector("usrpwd_ok", "robot", port, Some(("robot", "secret")));
    let mut rx = robot.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
}

#[test]
fn usrpwd_wrong_unknown_or_missing_credentials_deliver_nothing() {
    let test = "usrpwd_bad";
    let dir = TempDir::new(test);
    let port = systest::free_port();
    let listener = auth_listener(test, port, &dir);
    let wrong_password = auth_connector(test, "wrongpwd", port, Some(("robot", "guess")));
    let unknown_user = auth_connector(test, "stranger", port, Some(("stranger", "secret")));
    // The listener's own credentials are what it presents, not what it accepts.
    let listener_creds = auth_connector(test, "mimic", port, Some(("lab", "lab-pass")));
    let anonymous = auth_connector(test, "anon", port, None);
    let mut refused: Vec<Subscriber<SensorSample>> = [&wrong_password, &unknown_user, &listener_creds, &anonymous]
        .iter()
        .map(|b| b.subscriber::<SensorSample>("sensors").unwrap())
        .collect();
    let mut refs: Vec<&mut Subscriber<SensorSample>> = refused.iter_mut().collect();
    delivers_nothing(&listener, &mut refs);

    // Control: the same listener accepts the right credentials, and still refuses the others
    // (their connectors have been retrying all along).
    let robot = auth_connector(test, "robot", port, Some(("robot", "secret")));
    let mut rx = robot.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
    for (k, bad) in refused.iter_mut().enumerate() {
        assert_eq!(bad.try_recv().unwrap(), None, "refused receiver {k} got a sample");
    }
}

#[test]
fn tls_with_the_test_ca_delivers_with_and_without_name_verification() {
    let test = "tls_ok";
    let port = systest::free_port();
    let listener = tls_listener(test, "127.0.0.1", port);
    let plain = tls_connector(test, "plain", "127.0.0.1", port, "ca.pem", false);
    let mut rx = plain.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
    // One connector at a time, so the publisher's match is this one's.
    drop((rx, plain));
    // 127.0.0.1 is in the certificate's subjectAltName, so checking the name passes too.
    let named = tls_connector(test, "named", "127.0.0.1", port, "ca.pem", true);
    let mut rx = named.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
}

#[test]
fn tls_with_an_untrusted_ca_delivers_nothing() {
    let test = "tls_untrusted";
    let port = systest::free_port();
    let listener = tls_listener(test, "127.0.0.1", port);
    // other-ca.pem is a valid CA, but not the one that signed the server certificate.
    let untrusted = tls_connector(test, "untrusted", "127.0.0.1", port, "other-ca.pem", false);
    let mut rx_bad = untrusted.subscriber::<SensorSample>("sensors").unwrap();
    delivers_nothing(&listener, &mut [&mut rx_bad]);

    let trusted = tls_connector(test, "trusted", "127.0.0.1", port, "ca.pem", false);
    let mut rx = trusted.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
    assert_eq!(rx_bad.try_recv().unwrap(), None);
}

#[test]
fn tls_name_verification_refuses_an_address_not_in_the_certificate() {
    let test = "tls_name";
    // 127.0.0.2 is loopback too, but the certificate names only localhost and 127.0.0.1.
    // A port free on 127.0.0.1 (what free_port checks); the name check is the test here.
    let port = systest::free_port();
    let listener = tls_listener(test, "127.0.0.2", port);
    let named = tls_connector(test, "named", "127.0.0.2", port, "ca.pem", true);
    let mut rx_bad = named.subscriber::<SensorSample>("sensors").unwrap();
    delivers_nothing(&listener, &mut [&mut rx_bad]);

    // Control: without the name check the same CA and address are accepted (the default,
    // meant for rigs addressed by IPs that their certificates do not list).
    let plain = tls_connector(test, "plain", "127.0.0.2", port, "ca.pem", false);
    let mut rx = plain.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
    assert_eq!(rx_bad.try_recv().unwrap(), None);
}

/// Publishes from each of `refused` for [`REFUSED_FOR`] and checks that `rx` (on the graph's
/// side) receives none of it and that no refused publisher ever sees a subscriber.
fn accepts_nothing_from(refused: &[&Bus], rx: &mut Subscriber<SensorSample>) {
    let mut txs: Vec<_> = refused.iter().map(|b| b.publisher::<SensorSample>("sensors").unwrap()).collect();
    let end = Instant::now() + REFUSED_FOR;
    let mut i = 0;
    while Instant::now() < end {
        for (k, tx) in txs.iter_mut().enumerate() {
            assert!(!tx.has_subscribers(), "refused publisher {k} matched a subscriber");
            tx.send(&sample(i)).unwrap();
        }
        i += 1;
        std::thread::sleep(Duration::from_millis(20));
    }
    assert_eq!(rx.recv_timeout(Duration::from_millis(200)).unwrap(), None, "a refused peer's sample arrived");
    assert_eq!(rx.stats().received, 0);
    assert!(i >= 50, "only {i} rounds sent in {REFUSED_FOR:?}");
}

/// A listener with TLS and user/password both on (as a graph's PC side would run).
fn tls_auth_listener(test: &str, port: u16, dir: &TempDir) -> Bus {
    let dict = dir.0.join("peers.txt");
    std::fs::write(&dict, "robot:secret\n").expect("write dictionary");
    let mut c = config(test, "listener");
    c.zenoh.listen = vec![format!("tls/127.0.0.1:{port}")];
    c.zenoh.tls = Some(TlsConfig {
        root_ca_certificate: fixture("ca.pem"),
        listen_private_key: Some(fixture("server-key.pem")),
        listen_certificate: Some(fixture("server.pem")),
        ..TlsConfig::default()
    });
    c.zenoh.auth = Some(AuthConfig {
        user: "lab".into(),
        password: "lab-pass".into(),
        dictionary_file: Some(dict.to_string_lossy().into_owned()),
    });
    Bus::new(c).expect("listener config")
}

/// A TLS connector trusting fixture `ca`, presenting `credentials`.
fn tls_auth_connector(test: &str, node: &str, port: u16, ca: &str, credentials: Option<(&str, &str)>) -> Bus {
    let mut c = config(test, node);
    c.zenoh.connect = vec![format!("tls/127.0.0.1:{port}")];
    c.zenoh.tls = Some(TlsConfig { root_ca_certificate: fixture(ca), ..TlsConfig::default() });
    c.zenoh.auth = credentials.map(|(user, password)| AuthConfig {
        user: user.into(),
        password: password.into(),
        dictionary_file: None,
    });
    Bus::new(c).expect("connector config")
}

#[test]
fn with_tls_and_usrpwd_on_a_peer_lacking_either_can_neither_read_nor_publish() {
    let test = "tls_usrpwd";
    let dir = TempDir::new(test);
    let port = systest::free_port();
    let listener = tls_auth_listener(test, port, &dir);
    let no_password = tls_auth_connector(test, "nopwd", port, "ca.pem", None);
    let wrong_password = tls_auth_connector(test, "wrongpwd", port, "ca.pem", Some(("robot", "guess")));
    let untrusted = tls_auth_connector(test, "untrusted", port, "other-ca.pem", Some(("robot", "secret")));
    let strangers = [&no_password, &wrong_password, &untrusted];

    // Reading: nothing the graph publishes reaches them.
    let mut refused: Vec<Subscriber<SensorSample>> =
        strangers.iter().map(|b| b.subscriber::<SensorSample>("sensors").unwrap()).collect();
    let mut refs: Vec<&mut Subscriber<SensorSample>> = refused.iter_mut().collect();
    delivers_nothing(&listener, &mut refs);
    // Their own subscribers would match their own publishers within the session.
    drop(refs);
    drop(refused);
    // Publishing: nothing they publish reaches the graph.
    let mut graph_rx = listener.subscriber::<SensorSample>("sensors").unwrap();
    accepts_nothing_from(&strangers, &mut graph_rx);
    // The listener's own subscriber would match the control publisher below at once, before
    // the robot's subscription arrives (and the first samples would go to it alone).
    drop(graph_rx);

    // Control: the right CA and credentials both ways.
    let robot = tls_auth_connector(test, "robot", port, "ca.pem", Some(("robot", "secret")));
    let mut rx = robot.subscriber::<SensorSample>("sensors").unwrap();
    delivers(&listener, &mut rx);
    // Only the graph's subscriber may match the robot's publisher now (a subscriber in the
    // same session would match locally).
    drop(rx);
    let mut graph_rx = listener.subscriber::<SensorSample>("sensors").unwrap();
    let mut tx = robot.publisher::<SensorSample>("sensors").unwrap();
    assert!(tx.wait_for_subscribers(PATIENCE), "the graph's subscriber did not match the robot");
    tx.send(&sample(7)).unwrap();
    // The publisher numbers its own samples: compare the payload.
    let got = graph_rx.recv_timeout(PATIENCE).unwrap().map(|m| (m.header.stamp_ns, m.ldr_ohm));
    assert_eq!(got, Some((sample(7).header.stamp_ns, sample(7).ldr_ohm)));
}
