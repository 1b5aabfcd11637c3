//! `[access]`: who may publish and who may subscribe each topic on the graph's zenoh links.
//!
//! A *role* is a machine of the graph (`[access.role.robot]`) or a kind of outside peer
//! (`[access.role.viewer]`: `lcsbot view` or `record` on a laptop). Each names how its peers
//! prove who they are (`user`: the zenoh user name of `[machine.NAME.bus.zenoh.auth]`;
//! `cert_common_name`: the common name of its TLS certificate) and lists the topics it
//! `publish`es (exact topic names) and `subscribe`s to (topic names, or zenoh patterns with
//! `*` and `**`). From it every machine's zenoh session gets access-control rules
//! (`service::bus_config_on`, zenoh's `access_control`): a peer may publish only what its
//! role publishes and hears only what its role subscribes to.
//!
//! Checked when the graph is parsed, each error at its line: every topic is known; every
//! topic a role subscribes to by name has a role that publishes it; every machine with zenoh
//! endpoints has a role; a role with a machine's name authenticates as that machine's
//! `auth.user`; a bridge forwards out only what its machine's role publishes, and in only
//! what another role publishes.
//!
//! ```
//! let text = r#"
//! [graph]
//! name = "demo"
//! machines = ["local"]
//! [access.role.robot]
//! user = "robot"
//! publish = ["sensors"]
//! [access.role.viewer]
//! user = "viewer"
//! subscribe = ["sensors", "motor/cmd"]
//! "#;
//! let err = graph::Graph::parse(text, "demo.toml").unwrap_err().to_string();
//! assert!(err.contains("demo.toml:10") && err.contains("motor/cmd") && err.contains("no role publishes"), "{err}");
//! ```
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use toml::Spanned;

/// The `[access]` section.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AccessSection {
    /// `[access.role.NAME]`, by name.
    #[serde(default)]
    pub role: BTreeMap<String, RoleSpec>,
}

/// One role: how its peers are known and what they may publish and subscribe to.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RoleSpec {
    /// The zenoh user name its peers authenticate with (user/password auth).
    #[serde(default)]
    pub user: Option<String>,
    /// The common name of its peers' TLS certificates (mutual TLS).
    #[serde(default)]
    pub cert_common_name: Option<String>,
    /// Topics it publishes (exact names, e.g. `motor/cmd`, `clock/ack/learner`).
    #[serde(default)]
    pub publish: Vec<Spanned<String>>,
    /// Topics it subscribes to (names, or zenoh patterns such as `clock/ack/*`, `**`).
    #[serde(default)]
    pub subscribe: Vec<Spanned<String>>,
}

impl RoleSpec {
    /// Whether the role publishes `topic`.
    pub fn publishes(&self, topic: &str) -> bool {
        self.publish.iter().any(|t| t.get_ref() == topic)
    }

    /// The topics it publishes, as written.
    pub fn publish_names(&self) -> Vec<String> {
        self.publish.iter().map(|t| t.get_ref().clone()).collect()
    }

    /// The topics and patterns it subscribes to, as written.
    pub fn subscribe_names(&self) -> Vec<String> {
        self.subscribe.iter().map(|t| t.get_ref().clone()).collect()
    }
}

/// Whether `pattern` is a zenoh pattern (has a `*` or `**` chunk) rather than a topic name.
pub fn is_pattern(pattern: &str) -> bool {
    pattern.split('/').any(|c| c == "*" || c == "**")
}

/// Why a topic name or pattern of a role is not acceptable, if it is not.
pub(crate) fn topic_fault(topic: &str, may_be_pattern: bool) -> Option<String> {
    if is_pattern(topic) {
        if !may_be_pattern {
            return Some("a role publishes topics by name, not by pattern".into());
        }
        let bad = topic.split('/').any(|c| c.is_empty() || (c.contains('*') && c != "*" && c != "**"));
        return bad.then(|| "a pattern's chunks are names, `*` or `**`".into());
    }
    msgs::topics::type_of(topic).is_none().then(|| {
        let known: Vec<&str> = msgs::topics::ALL.iter().map(|(t, _)| *t).collect();
        format!("not a topic (known: {}, clock/ack/<process>)", known.join(", "))
    })
}

#[cfg(test)]
mod tests {
    use crate::Graph;

    /// A robot that listens and a PC that connects, each authenticated, a bridge, the rules.
    const GOOD: &str = r#"
[graph]
name = "acl"
machines = ["robot", "pc"]

[machine.robot.bus.zenoh]
listen = ["tcp/127.0.0.1:7448"]
[machine.robot.bus.zenoh.auth]
user = "robot"
password = "p"
dictionary_file = "users.txt"

[machine.pc.bus.zenoh]
connect = ["tcp/127.0.0.1:7448"]
[machine.pc.bus.zenoh.auth]
user = "learner"
password = "q"

[[process]]
name = "bridge"
kind = "bridge"
machine = "robot"
params = { out = ["sensors"], in = ["motor/cmd"] }

[access.role.robot]
user = "robot"
publish = ["sensors"]
subscribe = ["motor/cmd"]

[access.role.pc]
user = "learner"
publish = ["motor/cmd"]
subscribe = ["sensors", "clock/ack/*"]
"#;

    fn refused(edit: (&str, &str), says: &[&str]) {
        assert!(GOOD.contains(edit.0), "no {:?}", edit.0);
        let text = GOOD.replacen(edit.0, edit.1, 1);
        let e = Graph::parse(&text, "acl.toml").expect_err("refused").to_string();
        for s in says {
            assert!(e.contains(s), "want {s:?} in: {e}");
        }
    }

    #[test]
    fn the_good_graph_parses_and_names_its_credentials_file() {
        let g = Graph::parse(GOOD, "acl.toml").unwrap();
        assert!(g.access.as_ref().unwrap().role["pc"].publishes("motor/cmd"));
        assert_eq!(g.relative_files(), [std::path::PathBuf::from("users.txt")]);
    }

    #[test]
    fn each_fault_is_refused_at_its_line_naming_it() {
        refused(
            ("publish = [\"motor/cmd\"]", "publish = [\"motor/cmd\", \"motor/*\"]"),
            &["acl.toml:32", "not by pattern"],
        );
        refused(("subscribe = [\"sensors\",", "subscribe = [\"sensor\","), &["acl.toml:33", "\"sensor\": not a topic"]);
        refused(
            ("subscribe = [\"motor/cmd\"]", "subscribe = [\"trial\"]"),
            &["acl.toml:28", "\"trial\": no role publishes it"],
        );
        refused(
            ("user = \"learner\"\npublish", "user = \"pc\"\npublish"),
            &["access.role.pc.user", "authenticates as \"learner\""],
        );
        refused(
            ("[access.role.pc]\nuser = \"learner\"\n", "[access.role.pc]\n"),
            &["access.role.pc", "neither a user"],
        );
        refused(("out = [\"sensors\"]", "out = [\"sensors\", \"tile\"]"), &["params.out", "\"tile\""]);
        refused(("in = [\"motor/cmd\"]", "in = [\"motor/cmd\", \"trial\"]"), &["params.in", "\"trial\""]);
        let no_role = GOOD.replace("[access.role.pc]\nuser = \"learner\"\npublish = [\"motor/cmd\"]\nsubscribe = [\"sensors\", \"clock/ack/*\"]\n", "");
        let e = Graph::parse(&no_role, "acl.toml").unwrap_err().to_string();
        assert!(e.contains("machine pc has zenoh endpoints but no [access.role.pc]"), "{e}");
    }
}
