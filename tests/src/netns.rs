//! Two network namespaces joined by a veth pair, standing in for two machines on one link.
//!
//! Made with `ip netns` / `ip link` (root only). Each namespace has its own loopback and one
//! end of the pair, addressed `10.231.N.1/30` and `10.231.N.2/30` (`N` from this process's
//! pid, so two test runs on one machine do not collide); nothing else is routed. Shared
//! memory is not namespaced here (the mount namespace is the host's), so processes in the two
//! namespaces could still meet over iceoryx2: a test puts them on different machines of a
//! graph, whose iceoryx2 prefixes differ. Dropping the pair deletes both namespaces (and with
//! them the veth pair and any process left inside loses its link).

use std::process::{Command, Stdio};

/// A pair of namespaces, `robot` listening on `robot_ip`, `other` at `other_ip`.
#[derive(Debug)]
pub struct NetnsPair {
    /// Name of the first namespace.
    pub robot: String,
    /// Name of the second namespace.
    pub other: String,
    /// Address of the first namespace's end of the link.
    pub robot_ip: String,
    /// Address of the second namespace's end of the link.
    pub other_ip: String,
    /// Name of the veth end inside the first namespace.
    pub robot_if: String,
}

fn ip(args: &[&str]) -> Result<(), String> {
    let out =
        Command::new("ip").args(args).stdin(Stdio::null()).output().map_err(|e| format!("cannot run `ip`: {e}"))?;
    if out.status.success() {
        Ok(())
    } else {
        Err(format!("`ip {}` failed: {}", args.join(" "), String::from_utf8_lossy(&out.stderr).trim()))
    }
}

impl NetnsPair {
    /// Makes the pair, or says why it cannot (not root, no `ip`, no namespace support); a
    /// half-made pair is removed before the error returns.
    pub fn new(tag: &str) -> Result<NetnsPair, String> {
        // SAFETY: geteuid has no preconditions.
        if unsafe { libc::geteuid() } != 0 {
            return Err("network namespaces need root (this test runs as another user)".into());
        }
        let pid = std::process::id();
        let n = pid % 250 + 1;
        let pair = NetnsPair {
            robot: format!("lcsbot-{tag}-{pid}-a"),
            other: format!("lcsbot-{tag}-{pid}-b"),
            robot_ip: format!("10.231.{n}.1"),
            other_ip: format!("10.231.{n}.2"),
            robot_if: format!("lb{}a", pid % 1_000_000),
        };
        let other_if = format!("lb{}b", pid % 1_000_000);
        let made = (|| {
            ip(&["netns", "add", &pair.robot])?;
            ip(&["netns", "add", &pair.other])?;
            ip(&["link", "add", &pair.robot_if, "type", "veth", "peer", "name", &other_if])?;
            ip(&["link", "set", &pair.robot_if, "netns", &pair.robot])?;
            ip(&["link", "set", &other_if, "netns", &pair.other])?;
            for (ns, dev, addr) in
                [(&pair.robot, &pair.robot_if, &pair.robot_ip), (&pair.other, &other_if, &pair.other_ip)]
            {
                ip(&["-n", ns, "addr", "add", &format!("{addr}/30"), "dev", dev])?;
                ip(&["-n", ns, "link", "set", dev, "up"])?;
                ip(&["-n", ns, "link", "set", "lo", "up"])?;
            }
            Ok::<(), String>(())
        })();
        match made {
            Ok(()) => Ok(pair),
            Err(e) => {
                drop(pair);
                Err(e)
            }
        }
    }

    /// A command that runs `program` inside namespace `ns` (one of the pair's names).
    pub fn command(&self, ns: &str, program: &std::path::Path) -> Command {
        let mut c = Command::new("ip");
        c.args(["netns", "exec", ns]).arg(program);
        c
    }

    /// Takes the first namespace's end of the link down (`up = false`) or up again.
    pub fn set_link(&self, up: bool) -> Result<(), String> {
        ip(&["-n", &self.robot, "link", "set", &self.robot_if, if up { "up" } else { "down" }])
    }
}

impl Drop for NetnsPair {
    fn drop(&mut self) {
        // Deleting a namespace deletes the veth end in it, and the pair goes with it.
        let _ = ip(&["netns", "del", &self.robot]);
        let _ = ip(&["netns", "del", &self.other]);
    }
}
