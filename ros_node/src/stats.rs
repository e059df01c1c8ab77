//! Timestamps of protocol events (a state published, an inquiry received, a move sent), kept
//! in memory and written as JSON lines when the node ends, for the node-system benchmark
//! (`bench_nodes`). Wall-clock time, not `Instant`: the stamps of different processes on one
//! machine are compared with each other, and they all read the same realtime clock. Nothing is
//! recorded unless `--stats FILE` was given, so a normal run pays one branch per event. A
//! process hosting several nodes writes one file; each line names its node.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use std::time::{SystemTime, UNIX_EPOCH};

/// One event: what happened, the tick or round it belongs to, what else identifies it (the
/// tick a round opened on, the sender of a response), nanoseconds since the epoch.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Stamp {
    /// Which of the process's nodes ([`Stamps::name_nodes`]); 0 for the process's own events.
    pub node: u16,
    pub event: &'static str,
    pub number: u64,
    pub of: Option<u64>,
    pub unix_ns: u64,
}

/// Enough for a long episode without growing during the ticks (a few events per tick).
const RESERVED: usize = 8 * 1024;

#[derive(Debug, Default)]
pub struct Stamps {
    path: Option<PathBuf>,
    stamps: Vec<Stamp>,
    /// The process's node names, by [`Stamp::node`]; empty: lines name no node.
    nodes: Vec<String>,
}

pub fn unix_ns() -> u64 {
    SystemTime::now()
        .duration_since(UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64)
}

impl Stamps {
    /// Records only when `path` is given; [`Self::write`] then writes there.
    pub fn new(path: Option<PathBuf>) -> Self {
        let stamps = if path.is_some() {
            Vec::with_capacity(RESERVED)
        } else {
            Vec::new()
        };
        Self {
            path,
            stamps,
            nodes: Vec::new(),
        }
    }

    /// Names the nodes the stamps' `node` numbers stand for; each line then says its node's.
    pub fn name_nodes(&mut self, names: Vec<String>) {
        self.nodes = names;
    }

    pub fn enabled(&self) -> bool {
        self.path.is_some()
    }

    pub fn mark(&mut self, event: &'static str, number: u64) {
        self.push(event, number, None);
    }

    /// An event with a second number (a round and the tick it opened on, a round and a sender).
    pub fn mark_of(&mut self, event: &'static str, number: u64, of: u64) {
        self.push(event, number, Some(of));
    }

    fn push(&mut self, event: &'static str, number: u64, of: Option<u64>) {
        if self.enabled() {
            self.record(event, number, of, unix_ns());
        }
    }

    /// An event that happened at `unix_ns` (taken with [`unix_ns`] before work whose outcome
    /// decides whether the event is worth keeping).
    pub fn record(&mut self, event: &'static str, number: u64, of: Option<u64>, unix_ns: u64) {
        self.record_of(0, event, number, of, unix_ns);
    }

    /// [`Self::record`] for the process's node number `node`.
    pub fn record_of(
        &mut self,
        node: u16,
        event: &'static str,
        number: u64,
        of: Option<u64>,
        unix_ns: u64,
    ) {
        if self.enabled() {
            self.stamps.push(Stamp {
                node,
                event,
                number,
                of,
                unix_ns,
            });
        }
    }

    pub fn stamps(&self) -> &[Stamp] {
        &self.stamps
    }

    /// Writes `{"node":..,"event":..,"n":..,"of":..,"ns":..}` lines (`node` when the nodes are
    /// named, `of` only when there is one); nothing when recording is off.
    pub fn write(&self) -> std::io::Result<()> {
        match &self.path {
            Some(p) => write_lines(p, &self.stamps, &self.nodes),
            None => Ok(()),
        }
    }
}

fn write_lines(path: &Path, stamps: &[Stamp], nodes: &[String]) -> std::io::Result<()> {
    let mut w = BufWriter::new(File::create(path)?);
    for s in stamps {
        write!(w, "{{")?;
        if let Some(name) = nodes.get(usize::from(s.node)) {
            write!(w, "\"node\":\"{name}\",")?;
        }
        write!(w, "\"event\":\"{}\",\"n\":{},", s.event, s.number)?;
        if let Some(of) = s.of {
            write!(w, "\"of\":{of},")?;
        }
        writeln!(w, "\"ns\":{}}}", s.unix_ns)?;
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_records_nothing() {
        let mut s = Stamps::new(None);
        s.mark("state", 1);
        assert!(s.stamps().is_empty());
        assert!(s.write().is_ok());
    }

    #[test]
    fn on_writes_one_json_line_per_event_in_order() {
        let path = std::env::temp_dir().join(format!("stamps-test-{}.jsonl", std::process::id()));
        let mut s = Stamps::new(Some(path.clone()));
        s.mark("state", 3);
        s.mark_of("inquiry", 1, 3);
        s.write().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 2);
        assert!(lines[0].starts_with("{\"event\":\"state\",\"n\":3,\"ns\":"));
        assert!(lines[1].starts_with("{\"event\":\"inquiry\",\"n\":1,\"of\":3,\"ns\":"));
        assert!(s.stamps()[0].unix_ns <= s.stamps()[1].unix_ns);
    }

    #[test]
    fn named_nodes_are_on_every_line() {
        let path = std::env::temp_dir().join(format!("stamps-nodes-{}.jsonl", std::process::id()));
        let mut s = Stamps::new(Some(path.clone()));
        s.name_nodes(vec!["pursuer_0".into(), "pursuer_1".into()]);
        s.record_of(1, "move_out", 4, None, 10);
        s.record("links", 0, None, 5);
        s.write().unwrap();
        let text = std::fs::read_to_string(&path).unwrap();
        let _ = std::fs::remove_file(&path);
        assert_eq!(
            text,
            "{\"node\":\"pursuer_1\",\"event\":\"move_out\",\"n\":4,\"ns\":10}\n\
             {\"node\":\"pursuer_0\",\"event\":\"links\",\"n\":0,\"ns\":5}\n"
        );
    }
}
