//! Waiting until the DDS links a node needs are matched, before it says hello (agents) or
//! publishes the first state (the world). A hello proves only that the hello link works; the
//! links between the organizer and each pursuer are discovered independently, and with forty
//! participants starting on two cores one of them can lag the hellos by seconds. Started
//! early, the first tick then waits for it through the re-send backoff, and may run into its
//! deadline (the pursuers stay in place, and the run no longer matches the in-process one).
//! Each node checks its own endpoints, so when the world has every hello and its own links,
//! every link of the lockstep is matched at both ends.
//!
//! The counts are DDS matches (ros2-client's bookkeeping of the participant's events), a
//! start-up optimisation only: extra peers (an `ros2 topic echo`) may satisfy a count early,
//! and after the limit the node goes on anyway; the protocol's re-sends cover both.

use futures::FutureExt;
use pursuit_msgs::topics::Topic;
use ros2_client::{Node, Publisher, Subscription};
use std::future::Future;
use std::pin::Pin;
use std::time::{Duration, Instant};

/// How often the counts are looked at while waiting. Each look at a link not matched yet
/// registers a short-lived status listener with ros2-client (see `matched_any`), which every
/// discovery event then visits once; discovery takes seconds, so a coarse look costs nothing.
const POLL: Duration = Duration::from_millis(20);

/// The least time the links may take; longer than any discovery measured here (3–10 s for
/// 45 processes), shorter than the join timeout so that a node that is truly missing is
/// still named by the world's join timeout rather than hidden behind everyone's wait.
pub const LINKS_LIMIT: Duration = Duration::from_secs(20);

/// How long to wait for links when the peers may take `join_timeout` to appear.
pub fn links_limit(join_timeout: Duration) -> Duration {
    LINKS_LIMIT.min(join_timeout / 2)
}

struct Link<'a> {
    what: String,
    expected: usize,
    /// Whether the endpoint has matched anyone yet. ros2-client logs a count query for an
    /// endpoint that has never matched as an error, so counting starts after this. A fresh
    /// `wait_for_*` future answers it from ros2-client's match table when created, with no
    /// log; a kept one would depend on a small event channel that drops events when
    /// discovery is busy (and then may never wake).
    matched_any: Box<dyn Fn() -> bool + 'a>,
    seen: bool,
    count: Box<dyn Fn() -> usize + 'a>,
    done: bool,
}

#[derive(Default)]
pub struct Links<'a> {
    links: Vec<Link<'a>>,
    /// The link matched last, for the log line that says what a long wait was waiting for.
    last: Option<String>,
}

impl<'a> Links<'a> {
    pub fn new() -> Self {
        Self::default()
    }

    /// `publisher` (on `topic`) needs at least `readers` matched subscriptions.
    pub fn writer<M: serde::Serialize>(
        &mut self,
        node: &'a Node,
        topic: &Topic,
        publisher: &'a Publisher<M>,
        readers: usize,
    ) -> &mut Self {
        self.writer_named(node, topic.name, publisher, readers)
    }

    /// As [`Self::writer`], for a topic the table does not name (`name` is what the log
    /// shows).
    pub fn writer_named<M: serde::Serialize>(
        &mut self,
        node: &'a Node,
        name: &str,
        publisher: &'a Publisher<M>,
        readers: usize,
    ) -> &mut Self {
        self.links.push(Link {
            what: format!("{name} writer"),
            expected: readers,
            matched_any: Box::new(move || {
                publisher
                    .wait_for_subscription(node)
                    .now_or_never()
                    .is_some()
            }),
            seen: false,
            count: Box::new(move || publisher.get_subscription_count(node)),
            done: false,
        });
        self
    }

    /// `subscription` (on `topic`) needs at least `writers` matched publishers.
    pub fn reader<M: 'static>(
        &mut self,
        node: &'a Node,
        topic: &Topic,
        subscription: &'a Subscription<M>,
        writers: usize,
    ) -> &mut Self {
        self.reader_named(node, topic.name, subscription, writers)
    }

    /// As [`Self::reader`], for a topic the table does not name.
    pub fn reader_named<M: 'static>(
        &mut self,
        node: &'a Node,
        name: &str,
        subscription: &'a Subscription<M>,
        writers: usize,
    ) -> &mut Self {
        self.links.push(Link {
            what: format!("{name} reader"),
            expected: writers,
            matched_any: Box::new(move || {
                subscription
                    .wait_for_publisher(node)
                    .now_or_never()
                    .is_some()
            }),
            seen: false,
            count: Box::new(move || subscription.get_publisher_count(node)),
            done: false,
        });
        self
    }

    /// The links not yet matched as often as needed, as `topic side (got/expected)`.
    pub fn short(&mut self) -> Vec<String> {
        let mut short = Vec::new();
        for l in &mut self.links {
            l.seen = l.seen || (l.matched_any)();
            let got = if l.seen { (l.count)() } else { 0 };
            if got < l.expected {
                short.push(format!("{} ({got}/{})", l.what, l.expected));
            } else if !l.done {
                l.done = true;
                self.last = Some(l.what.clone());
            }
        }
        short
    }

    /// Waits until every link is matched or `limit` has passed; returns what is still short
    /// (empty when all are matched).
    pub async fn wait(&mut self, limit: Duration) -> Vec<String> {
        let until = Instant::now() + limit;
        loop {
            let short = self.short();
            if short.is_empty() || Instant::now() >= until {
                return short;
            }
            tokio::time::sleep(POLL).await;
        }
    }
}

/// A wait for links longer than this is worth an info line (discovery is usually quicker).
const SLOW_LINKS_MS: f64 = 1000.0;

/// Waits for `links` (see [`Links::wait`]) unless the process is stopped first, and logs how
/// it went as `who`.
pub async fn settle<F: Future<Output = u8>>(
    links: &mut Links<'_>,
    limit: Duration,
    terminated: Pin<&mut F>,
    who: &str,
) -> Result<(), crate::Exit> {
    let since = Instant::now();
    let short = tokio::select! {
        code = terminated => {
            tracing::warn!("stopped by signal before the episode started");
            return Err(crate::Exit::quiet(code));
        }
        short = links.wait(limit) => short,
    };
    let ms = since.elapsed().as_secs_f64() * 1e3;
    let last = links.last.as_deref().unwrap_or("none");
    if short.is_empty() && ms < SLOW_LINKS_MS {
        tracing::debug!("{who}: every DDS link matched after {ms:.0} ms (the last: {last})");
    } else if short.is_empty() {
        tracing::info!("{who}: every DDS link matched after {ms:.0} ms (the last: {last})");
    } else {
        tracing::warn!(
            "{who}: after {ms:.0} ms still short of DDS matches: {}; going on (re-sends \
             repair what they can)",
            short.join(", ")
        );
    }
    Ok(())
}
