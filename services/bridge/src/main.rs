//! `lcsbot-bridge`: forwards topics between iceoryx2 and zenoh (see the library docs).
fn main() -> std::process::ExitCode {
    // Started by `lcsbot run` (with `--graph`) it is a service like the others; by hand it
    // takes flags of its own.
    let in_graph = std::env::args_os().skip(1).any(|a| a == "--graph" || a.to_string_lossy().starts_with("--graph="));
    if in_graph {
        service::main(svc_bridge::run)
    } else {
        service::main_with(|_: &svc_bridge::Args| "bridge".to_string(), svc_bridge::run_standalone)
    }
}
