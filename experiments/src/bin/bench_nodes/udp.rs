//! The namespace's UDP counters (/proc/net/snmp, which is per network namespace, so inside
//! the benchmark's private one they count the episode's DDS traffic and nothing else). A
//! datagram the kernel drops because a socket's receive buffer is full is a sample DDS never
//! sees: under best effort the protocol's re-send repairs it, under reliable QoS the writer's
//! next heartbeat does. Counting them tells a lost sample from a slow process.

use std::ops::Sub;

/// The counters of the `Udp:` line that matter here.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Udp {
    pub received: u64,
    pub sent: u64,
    /// Dropped for a full receive buffer (RcvbufErrors).
    pub rcvbuf_drops: u64,
    /// All receive errors (InErrors, which includes RcvbufErrors).
    pub in_errors: u64,
}

impl Sub for Udp {
    type Output = Udp;
    fn sub(self, earlier: Udp) -> Udp {
        Udp {
            received: self.received.saturating_sub(earlier.received),
            sent: self.sent.saturating_sub(earlier.sent),
            rcvbuf_drops: self.rcvbuf_drops.saturating_sub(earlier.rcvbuf_drops),
            in_errors: self.in_errors.saturating_sub(earlier.in_errors),
        }
    }
}

/// The current counters, or None where /proc/net/snmp is missing or unreadable.
pub fn read() -> Option<Udp> {
    parse(&std::fs::read_to_string("/proc/net/snmp").ok()?)
}

/// Parses the two `Udp:` lines (names, then values) of /proc/net/snmp.
fn parse(text: &str) -> Option<Udp> {
    let mut lines = text.lines().filter(|l| l.starts_with("Udp:"));
    let names: Vec<&str> = lines.next()?.split_whitespace().skip(1).collect();
    let values: Vec<u64> = lines
        .next()?
        .split_whitespace()
        .skip(1)
        .map(|v| v.parse().ok())
        .collect::<Option<_>>()?;
    let get = |name: &str| {
        names
            .iter()
            .position(|n| *n == name)
            .and_then(|i| values.get(i).copied())
    };
    Some(Udp {
        received: get("InDatagrams")?,
        sent: get("OutDatagrams")?,
        rcvbuf_drops: get("RcvbufErrors")?,
        in_errors: get("InErrors")?,
    })
}

/// The change over `[from_ns, to_ns]` in samples taken at (epoch ns, counters): from the last
/// sample at or before `from_ns` to the first at or after `to_ns`, so the window is covered.
pub fn between(samples: &[(u64, Udp)], from_ns: u64, to_ns: u64) -> Option<Udp> {
    let start = samples.iter().rev().find(|(t, _)| *t <= from_ns)?.1;
    let end = samples.iter().find(|(t, _)| *t >= to_ns)?.1;
    Some(end - start)
}

#[cfg(test)]
mod tests {
    use super::*;

    const SNMP: &str = "Ip: Forwarding DefaultTTL\nIp: 1 64\n\
        Udp: InDatagrams NoPorts InErrors OutDatagrams RcvbufErrors SndbufErrors InCsumErrors IgnoredMulti MemErrors\n\
        Udp: 128 0 7 130 5 0 0 0 0\n\
        UdpLite: InDatagrams NoPorts InErrors OutDatagrams RcvbufErrors SndbufErrors InCsumErrors IgnoredMulti MemErrors\n\
        UdpLite: 0 0 0 0 0 0 0 0 0\n";

    #[test]
    fn parses_the_udp_line_by_name() {
        let u = parse(SNMP).unwrap();
        assert_eq!(
            u,
            Udp {
                received: 128,
                sent: 130,
                rcvbuf_drops: 5,
                in_errors: 7
            }
        );
        assert_eq!(parse("Ip: a\nIp: 1\n"), None);
        assert_eq!(parse("Udp: InDatagrams\nUdp: x\n"), None);
    }

    #[test]
    fn a_window_is_covered_by_the_samples_around_it() {
        let at = |n| Udp {
            received: n,
            ..Udp::default()
        };
        let s = [(10, at(1)), (20, at(5)), (30, at(9)), (40, at(20))];
        assert_eq!(between(&s, 25, 35).unwrap().received, 15);
        assert_eq!(between(&s, 20, 30).unwrap().received, 4);
        assert_eq!(between(&s, 5, 30), None);
        assert_eq!(between(&s, 10, 45), None);
    }
}
