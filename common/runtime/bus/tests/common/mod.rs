//! Test hygiene shared by the integration tests.

/// Removes every iceoryx2 file and shared-memory segment whose name starts with `prefix`
/// (unique per test), after the dead-node cleanup: iceoryx2 keeps a small global management
/// segment per prefix alive by design, which a test's unique prefix would otherwise leave.
pub fn purge_prefix(prefix: &str) {
    let _ = bus::cleanup(prefix);
    for dir in ["/dev/shm", "/tmp/iceoryx2", "/tmp/iceoryx2/services", "/tmp/iceoryx2/nodes"] {
        let Ok(entries) = std::fs::read_dir(dir) else {
            continue;
        };
        for e in entries.flatten() {
            if e.file_name().to_string_lossy().starts_with(prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}
