//! The hello handshake: a node repeats its Hello until it has seen the world's first state.
//! DDS matched counts are not a reliable start signal (they lag, and are wrong for nodes that
//! share a participant), and with volatile durability a late-matched reader misses what was
//! sent before; a repeated Hello gets through as soon as the link exists, whenever that is.
//!
//! Stopping ends the repeats but keeps the writer until the heartbeat itself is dropped (at
//! the node's end): deleting a DDS writer is announced to every participant, and ros2-client
//! re-publishes the node's entity list to all of them too, so forty agents dropping their
//! hello writers on the first state would flood discovery just as tick 0 runs.

use pursuit_msgs::Hello;
use ros2_client::Publisher;
use std::sync::Arc;
use std::time::Duration;
use tokio::sync::oneshot;
use tokio::task::JoinHandle;

/// How often a node says hello while waiting.
pub const HELLO_PERIOD: Duration = Duration::from_millis(100);

/// A running hello loop; stopped by [`Heartbeat::stop`] or by dropping it.
pub struct Heartbeat {
    stop: Option<oneshot::Sender<()>>,
    task: Option<JoinHandle<()>>,
    /// Keeps the writer alive after the repeats stop.
    _publisher: Arc<Publisher<Hello>>,
}

impl Heartbeat {
    /// Publishes `hello` at once and then every `period` on the current tokio runtime.
    pub fn start(publisher: Publisher<Hello>, hello: Hello, period: Duration) -> Self {
        let (stop, mut stopped) = oneshot::channel::<()>();
        let publisher = Arc::new(publisher);
        let kept = Arc::clone(&publisher);
        let task = tokio::spawn(async move {
            let mut interval = tokio::time::interval(period);
            interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
            loop {
                tokio::select! {
                    _ = &mut stopped => break,
                    _ = interval.tick() => {
                        if let Err(e) = publisher.publish(hello.clone()) {
                            tracing::debug!("hello not sent: {e}");
                        }
                    }
                }
            }
        });
        Self {
            stop: Some(stop),
            task: Some(task),
            _publisher: kept,
        }
    }

    /// Stops the loop; idempotent.
    pub fn stop(&mut self) {
        if let Some(s) = self.stop.take() {
            let _ = s.send(());
        }
        self.task.take();
    }

    pub fn is_running(&self) -> bool {
        self.stop.is_some()
    }
}

impl Drop for Heartbeat {
    fn drop(&mut self) {
        self.stop();
    }
}
