//! Samples that do not decode, as the DDS pump hands them to the world's driver
//! (`Driver::reject_malformed`): counted one by one under their reason, logged at most a line a
//! second, and in the counters the world publishes on `/pursuit/rejections`.

use pursuit_msgs::Message;
use std::time::{Duration, Instant};
use world::driver::{reason, Driver, Output, Timeouts, WorldConfig, WorldDriver};
use world::plan::RunPlan;
use world::Scenario;

/// The driver's log lines about malformed samples, and the last counters it published.
fn drain(w: &mut WorldDriver) -> (Vec<String>, Option<pursuit_msgs::RejectionCounts>) {
    let mut lines = Vec::new();
    let mut counters = None;
    while let Some(o) = w.poll_output() {
        match o {
            Output::Log(_, text) if text.contains(reason::MALFORMED) => lines.push(text),
            Output::Publish(Message::Rejections(c)) => counters = Some(c),
            _ => {}
        }
    }
    (lines, counters)
}

#[test]
fn undecodable_samples_are_counted_logged_a_line_a_second_and_published() {
    let s = Scenario::from_toml(world::scenario::SMALL_TOML).unwrap();
    let t0 = Instant::now();
    let config = WorldConfig::new(Timeouts::DEFAULT);
    let mut w = WorldDriver::new(RunPlan::single(s), config, t0, t0);
    drain(&mut w);
    for i in 0..1000 {
        let at = t0 + Duration::from_micros(i);
        w.reject_malformed(at, "pursuit/moves", "deserialization failed");
    }
    let (lines, counters) = drain(&mut w);
    assert_eq!(lines.len(), 1, "{lines:?}");
    assert!(
        lines[0].contains("a sample on pursuit/moves rejected"),
        "{lines:?}"
    );
    assert_eq!(counters.expect("published at the first").total, 1);
    w.reject_malformed(t0 + Duration::from_secs(1), "pursuit/moves", "again");
    let (lines, counters) = drain(&mut w);
    assert_eq!(lines.len(), 1);
    assert!(lines[0].contains("999 more like it not shown"), "{lines:?}");
    let counters = counters.expect("published a second later");
    assert_eq!(counters.total, 1001);
    assert_eq!(counters.counts.len(), 1);
    assert_eq!(counters.counts[0].reason, reason::MALFORMED);
    assert_eq!(counters.counts[0].count, 1001);
}
