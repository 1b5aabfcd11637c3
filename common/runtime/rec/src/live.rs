//! The topics of a graph as one machine sees them, and subscribers to them whose payload
//! type is chosen at run time (the recorder and the topic tools take every topic at once).
//!
//! A tool joins the graph as one more node on a machine: its bus is built as a process of
//! that machine would build it ([`service::bus_config_on`]), so it reads a topic over
//! iceoryx2 where the graph's processes there do, and over zenoh on a machine that gets the
//! topic through a bridge. Its subscribers count in the graph's iceoryx2 limits
//! (`[bus.iceoryx2] max_subscribers`, `max_nodes`) and, in lockstep, where publishers wait
//! for room rather than drop, a tool that stops reading holds the graph up: the tools read
//! continuously, and a stopped one (Ctrl-Z) should be resumed or killed.
use crate::RecError;
use bus::{Bus, BusConfig, ReceiverStats, Transport};
use graph::Graph;
use msgs::Header;

/// One topic of a graph on a machine.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TopicInfo {
    /// The name relative to the robot (`sensors`, `clock/ack/learner`).
    pub name: String,
    /// Its payload's type name (`lcsbot::SensorSample`).
    pub type_name: &'static str,
    /// How this machine reads it.
    pub transport: Transport,
}

/// Every topic of `g` for a node with bus config `cfg` (of one machine,
/// [`service::bus_config_on`]): each topic of `msgs::topics::ALL` (the acknowledgements as
/// one topic per process, `clock/ack/<name>`), with the back-end that node reads it over.
pub fn topics(g: &Graph, cfg: &BusConfig) -> Vec<TopicInfo> {
    let mut out = Vec::new();
    let mut add = |name: String, type_name: &'static str| {
        let transport = cfg.backend_for(&name);
        out.push(TopicInfo { name, type_name, transport });
    };
    for (t, ty) in msgs::topics::ALL {
        if *t == msgs::topics::LOCKSTEP_ACK.name() {
            for p in &g.processes {
                add(msgs::topics::ack(p.name.get_ref()).to_string(), ty);
            }
        } else {
            add(t.to_string(), ty);
        }
    }
    out
}

/// The topics of [`topics`] named in `wanted` (all of them when `wanted` is empty), in the
/// graph's order; an unknown name is an error listing the valid ones.
pub fn select(g: &Graph, cfg: &BusConfig, wanted: &[String]) -> Result<Vec<TopicInfo>, RecError> {
    let all = topics(g, cfg);
    if wanted.is_empty() {
        return Ok(all);
    }
    for w in wanted {
        if !all.iter().any(|t| &t.name == w) {
            let valid: Vec<&str> = all.iter().map(|t| t.name.as_str()).collect();
            return Err(RecError::UnknownTopic { topic: w.clone(), valid: valid.join(", ") });
        }
    }
    Ok(all.into_iter().filter(|t| wanted.contains(&t.name)).collect())
}

/// The machine a tool joins: the one named, or the graph's first; an unknown name is an error.
pub fn machine_of(g: &Graph, graph_file: &str, machine: Option<&str>) -> anyhow::Result<String> {
    let m = machine.map(str::to_string).unwrap_or_else(|| g.graph.machines[0].clone());
    anyhow::ensure!(
        g.graph.machines.contains(&m),
        "{graph_file}: machine '{m}' is not one of graph.machines ({})",
        g.graph.machines.join(", ")
    );
    Ok(m)
}

/// A tool's node on a machine of a graph: its bus and the topics it reads (all, or those
/// named in `wanted`).
pub fn join(g: &Graph, machine: &str, node: &str, wanted: &[String]) -> anyhow::Result<(Bus, Vec<TopicInfo>)> {
    let cfg = service::bus_config_on(g, machine, node)?;
    let topics = select(g, &cfg, wanted)?;
    Ok((Bus::new(cfg)?, topics))
}

/// A received message of any wire type.
pub trait AnyMessage: std::fmt::Debug + Send {
    /// Its header.
    fn header(&self) -> &Header;
    /// Its type name.
    fn type_name(&self) -> &'static str;
    /// Its postcard encoding (`msgs::encode`).
    fn postcard(&self) -> Result<Vec<u8>, msgs::EncodeError>;
    /// Its fields as JSON (the serde names of the type).
    fn json(&self) -> serde_json::Value;
    /// The message itself, to be downcast to its wire type (the view's conversions).
    fn as_any(&self) -> &dyn std::any::Any;
}

impl<M: msgs::Message> AnyMessage for M {
    fn header(&self) -> &Header {
        msgs::Message::header(self)
    }
    fn type_name(&self) -> &'static str {
        M::TYPE_NAME
    }
    fn postcard(&self) -> Result<Vec<u8>, msgs::EncodeError> {
        msgs::encode(self)
    }
    fn json(&self) -> serde_json::Value {
        serde_json::to_value(self).unwrap_or(serde_json::Value::Null)
    }
    fn as_any(&self) -> &dyn std::any::Any {
        self
    }
}

/// A subscriber whose payload type was chosen at run time.
pub trait AnySubscriber: Send {
    /// The next message, if one is waiting.
    fn try_next(&mut self) -> Result<Option<Box<dyn AnyMessage>>, RecError>;
    /// What it has seen (sequence gaps, duplicates, undecodable payloads).
    fn stats(&self) -> ReceiverStats;
}

struct Typed<M: bus::Payload>(bus::Subscriber<M>);

impl<M: bus::Payload> AnySubscriber for Typed<M> {
    fn try_next(&mut self) -> Result<Option<Box<dyn AnyMessage>>, RecError> {
        match self.0.try_recv() {
            Ok(m) => Ok(m.map(|m| Box::new(m) as Box<dyn AnyMessage>)),
            Err(source) => Err(RecError::Bus { topic: self.0.topic().to_string(), source }),
        }
    }
    fn stats(&self) -> ReceiverStats {
        self.0.stats()
    }
}

/// What [`drain`] hands the messages to: the recorder's file, the viewer's server.
pub trait Drain {
    /// Takes message `m` of subscriber `i`, received at unix time `t` (ns).
    fn take(&mut self, i: usize, m: &dyn AnyMessage, t: u64) -> anyhow::Result<()>;
    /// A pass over every subscriber found nothing (e.g. flush what is buffered).
    fn idle(&mut self) {}
    /// When the run's end was seen, if it was.
    fn ended(&self) -> Option<std::time::Instant>;
}

/// The longest burst taken from one subscriber before the next is looked at, so one busy
/// topic cannot starve the others' queues.
const BURST: usize = 256;
/// The pause when a pass over every subscriber found nothing (a lockstep graph's queues of
/// 256 take well over a millisecond to fill).
const IDLE: std::time::Duration = std::time::Duration::from_micros(500);

/// Hands every message of `subs` to `to` until a stop is asked for, or the run has ended and
/// the graph has been quiet for `quiet`; the first error ends it.
pub fn drain(
    subs: &mut [Box<dyn AnySubscriber>],
    to: &mut dyn Drain,
    stop: &service::Shutdown,
    quiet: std::time::Duration,
) -> anyhow::Result<()> {
    let mut last_msg = std::time::Instant::now();
    loop {
        let stopping = stop.requested();
        let mut any = false;
        for (i, sub) in subs.iter_mut().enumerate() {
            for _ in 0..BURST {
                let Some(m) = sub.try_next()? else { break };
                any = true;
                to.take(i, m.as_ref(), unix_ns())?;
            }
        }
        if any {
            last_msg = std::time::Instant::now();
            continue;
        }
        to.idle();
        if stopping || to.ended().is_some_and(|_| last_msg.elapsed() >= quiet) {
            return Ok(());
        }
        std::thread::sleep(IDLE);
    }
}

/// Opens a subscriber to `topic` on `bus` (the transport the bus's config gives it).
pub fn subscribe(bus: &Bus, topic: &TopicInfo) -> Result<Box<dyn AnySubscriber>, RecError> {
    let bus_err = |source| RecError::Bus { topic: topic.name.clone(), source };
    msgs::with_type!(topic.type_name,
        M => Ok(Box::new(Typed(bus.subscriber::<M>(&topic.name).map_err(bus_err)?)) as Box<dyn AnySubscriber>),
        else Err(RecError::UnknownTopic { topic: topic.name.clone(), valid: format!("no wire type {}", topic.type_name) }))
}

/// Wall-clock nanoseconds since the Unix epoch (a recording's `log_time`).
pub fn unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map(|d| u64::try_from(d.as_nanos()).unwrap_or(u64::MAX))
        .unwrap_or(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: &str = "[graph]\nname = \"t\"\n[[process]]\nname = \"arena\"\nkind = \"arena\"\n[[process]]\nname = \"learner\"\nkind = \"learner\"\n";

    #[test]
    fn every_topic_once_with_an_ack_topic_per_process() {
        let g = Graph::parse(G, "t.toml").unwrap();
        let cfg = service::bus_config_on(&g, "local", "t").unwrap();
        let names: Vec<String> = topics(&g, &cfg).into_iter().map(|t| t.name).collect();
        assert!(names.contains(&"clock/ack/arena".to_string()) && names.contains(&"clock/ack/learner".to_string()));
        assert!(!names.contains(&"clock/ack".to_string()));
        assert_eq!(names.len(), msgs::topics::ALL.len() - 1 + 2);
    }

    #[test]
    fn an_unknown_topic_is_named_with_the_valid_ones() {
        let g = Graph::parse(G, "t.toml").unwrap();
        let cfg = service::bus_config_on(&g, "local", "t").unwrap();
        let e = select(&g, &cfg, &["sensor".into()]).unwrap_err().to_string();
        assert!(e.starts_with("unknown topic 'sensor'") && e.contains("sensors"), "{e}");
        assert_eq!(select(&g, &cfg, &["trial".into()]).unwrap().len(), 1);
    }
}
