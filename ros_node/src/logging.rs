//! Logging: ROS-style lines on stderr and the same events on /rosout, so `ros2 topic echo
//! /rosout` and rqt_console show the nodes like any other ROS 2 node. Logging starts before the
//! node exists (bad flags and DDS failures must be reported too); the /rosout half attaches
//! once the node has its writer.
//!
//! Levels: `--log-level LEVEL` sets the node's level (and wins over `RUST_LOG`); without it
//! `RUST_LOG` is used as a tracing filter, else `info`. `--log-level NAME:=LEVEL` for the node's
//! own name is the same as the plain form; for any other name it is a tracing target directive
//! (`rustdds:=debug`). The DDS stack's own chatter stays at `warn` unless
//! `--enable-external-lib-logs` or `RUST_LOG` says otherwise (RustDDS at `error`: it warns
//! about every large discovery datagram), and never goes to /rosout.

use crate::ros_args::{LogLevel, RosArgs};
use ros2_client::builtin_interfaces::Time;
use ros2_client::log::Log;
use ros2_client::Publisher;
use std::cell::Cell;
use std::fmt::{self, Write as _};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{SystemTime, UNIX_EPOCH};
use tracing::field::{Field, Visit};
use tracing::{Event, Level, Subscriber};
use tracing_log::NormalizeEvent;
use tracing_subscriber::fmt::format::Writer;
use tracing_subscriber::fmt::{FmtContext, FormatEvent, FormatFields};
use tracing_subscriber::layer::{Context, SubscriberExt};
use tracing_subscriber::registry::LookupSpan;
use tracing_subscriber::util::SubscriberInitExt;
use tracing_subscriber::{EnvFilter, Layer};

/// Targets of the libraries under the node; their events are not the node's own.
const EXTERNAL: &[&str] = &[
    "rustdds",
    "ros2_client",
    "mio",
    "tokio",
    "polling",
    "async_io",
];

fn is_external(target: &str) -> bool {
    EXTERNAL
        .iter()
        .any(|p| target == *p || target.starts_with(&format!("{p}::")))
}

/// The logging choices of one process.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogConfig {
    /// The tracing filter for everything.
    pub filter: String,
    /// The least severe level that goes to /rosout.
    pub rosout_level: LogLevel,
    pub stderr: bool,
    pub rosout: bool,
}

fn tracing_level(l: LogLevel) -> &'static str {
    match l {
        LogLevel::Debug => "debug",
        LogLevel::Info => "info",
        LogLevel::Warn => "warn",
        LogLevel::Error | LogLevel::Fatal => "error",
    }
}

impl LogConfig {
    /// `names`: the node's built-in and final base names; `rust_log`: `RUST_LOG`'s value.
    pub fn new(ros: &RosArgs, names: &[&str], rust_log: Option<&str>) -> Self {
        let mut own_level = None;
        let mut targets = Vec::new();
        for l in &ros.log_levels {
            match &l.logger {
                None => own_level = Some(l.level),
                Some(n) if names.contains(&n.as_str()) => own_level = Some(l.level),
                Some(n) => targets.push(format!("{n}={}", tracing_level(l.level))),
            }
        }
        let externals = ros.external_lib_logs != Some(true);
        let mut parts: Vec<String> = Vec::new();
        match (own_level, rust_log.filter(|s| !s.trim().is_empty())) {
            (None, Some(env)) => parts.push(env.to_string()),
            (level, _) => {
                parts.push(tracing_level(level.unwrap_or(LogLevel::Info)).to_string());
                if externals {
                    // RustDDS warns about every discovery datagram above 1500 bytes, which
                    // is each one with 40 peers; its errors still show.
                    // The distribution check warns when ROS_DISTRO is unset, which it always
                    // is without a ROS installation. RustDDS's pub/sub module only ever
                    // complains that its busy event loop did not take an entity's removal in
                    // time, which happens at exit when forty peers leave at once.
                    parts.extend(
                        [
                            "rustdds=error",
                            "rustdds::dds::pubsub=off",
                            "ros2_client=warn",
                            "ros2_client::distributions=error",
                            "mio=warn",
                        ]
                        .map(String::from),
                    );
                }
            }
        }
        parts.extend(targets);
        Self {
            filter: parts.join(","),
            rosout_level: own_level.unwrap_or(LogLevel::Info),
            stderr: ros.stdout_logs != Some(false),
            rosout: ros.rosout_logs != Some(false),
        }
    }
}

/// Whether the process's nodes run with `use_sim_time`: their clock, and so their /rosout
/// stamps, then read [`SIM_TIME_NS`] instead of the system clock.
static USE_SIM_TIME: AtomicBool = AtomicBool::new(false);
/// The latest sim time heard on /clock (or, in the world, published on it), in nanoseconds;
/// zero before the first, as an rclcpp clock with `use_sim_time` reads before /clock speaks.
static SIM_TIME_NS: AtomicU64 = AtomicU64::new(0);

/// Makes the process's node clock the sim time (`use_sim_time:=true`).
pub fn use_sim_time(on: bool) {
    USE_SIM_TIME.store(on, Ordering::Relaxed);
}

/// Whether the node clock is the sim time.
pub fn uses_sim_time() -> bool {
    USE_SIM_TIME.load(Ordering::Relaxed)
}

/// The sim time moved to `ns` (a /clock sample). The clock never goes back: a late sample of
/// an earlier time is ignored.
pub fn set_sim_time(ns: u64) {
    SIM_TIME_NS.fetch_max(ns, Ordering::Relaxed);
}

/// The node clock's time now, as /rosout stamps it: the sim time with `use_sim_time`, else
/// the system clock.
pub fn node_time() -> Time {
    if uses_sim_time() {
        Time::from_nanos(SIM_TIME_NS.load(Ordering::Relaxed).min(i64::MAX as u64) as i64)
    } else {
        Time::now()
    }
}

/// Where the /rosout half of logging writes, once the node exists.
#[derive(Clone, Default)]
pub struct RosoutSink {
    target: Arc<OnceLock<RosoutTarget>>,
}

struct RosoutTarget {
    writer: Arc<Option<Publisher<Log>>>,
    logger: String,
}

impl RosoutSink {
    /// Starts sending events to `writer` under the logger name `logger`. Only the first call
    /// counts.
    pub fn attach(&self, writer: Arc<Option<Publisher<Log>>>, logger: String) {
        let _ = self.target.set(RosoutTarget { writer, logger });
    }
}

/// Installs the process's logging. `logger` names the node on stderr lines. Returns the sink
/// to attach the node's /rosout writer to. A second call keeps the first subscriber.
pub fn init(config: &LogConfig, logger: &str) -> RosoutSink {
    let sink = RosoutSink::default();
    let filter = EnvFilter::try_new(&config.filter).unwrap_or_else(|_| EnvFilter::new("info"));
    let stderr = config.stderr.then(|| {
        tracing_subscriber::fmt::layer()
            .with_writer(std::io::stderr)
            .with_ansi(false)
            .event_format(RosFormat {
                logger: logger.to_string(),
            })
    });
    let rosout = config.rosout.then(|| RosoutLayer {
        sink: sink.clone(),
        max_level: to_tracing(config.rosout_level),
    });
    let _ = tracing_subscriber::registry()
        .with(filter)
        .with(stderr)
        .with(rosout)
        .try_init();
    sink
}

fn to_tracing(l: LogLevel) -> Level {
    match l {
        LogLevel::Debug => Level::DEBUG,
        LogLevel::Info => Level::INFO,
        LogLevel::Warn => Level::WARN,
        LogLevel::Error | LogLevel::Fatal => Level::ERROR,
    }
}

fn ros_level_name(l: &Level) -> &'static str {
    match *l {
        Level::ERROR => "ERROR",
        Level::WARN => "WARN",
        Level::INFO => "INFO",
        _ => "DEBUG",
    }
}

/// `[INFO] [1712345678.123456789] [pursuer_0]: message`, as rclcpp prints.
struct RosFormat {
    logger: String,
}

impl<S, N> FormatEvent<S, N> for RosFormat
where
    S: Subscriber + for<'a> LookupSpan<'a>,
    N: for<'a> FormatFields<'a> + 'static,
{
    fn format_event(
        &self,
        ctx: &FmtContext<'_, S, N>,
        mut writer: Writer<'_>,
        event: &Event<'_>,
    ) -> fmt::Result {
        // Events bridged from the `log` crate (RustDDS) carry their real target here.
        let normalized = event.normalized_metadata();
        let meta = normalized.as_ref().unwrap_or_else(|| event.metadata());
        let now = SystemTime::now()
            .duration_since(UNIX_EPOCH)
            .unwrap_or_default();
        write!(
            writer,
            "[{}] [{}.{:09}] [{}]: ",
            ros_level_name(meta.level()),
            now.as_secs(),
            now.subsec_nanos(),
            self.logger
        )?;
        if is_external(meta.target()) {
            write!(writer, "{}: ", meta.target())?;
        }
        ctx.field_format().format_fields(writer.by_ref(), event)?;
        writeln!(writer)
    }
}

struct RosoutLayer {
    sink: RosoutSink,
    max_level: Level,
}

thread_local! {
    /// Set while this thread publishes a log record, so events raised by the publish itself
    /// are not logged again (and cannot recurse).
    static PUBLISHING: Cell<bool> = const { Cell::new(false) };
}

impl<S: Subscriber> Layer<S> for RosoutLayer {
    fn on_event(&self, event: &Event<'_>, _ctx: Context<'_, S>) {
        let normalized = event.normalized_metadata();
        let meta = normalized.as_ref().unwrap_or_else(|| event.metadata());
        if *meta.level() > self.max_level || is_external(meta.target()) {
            return;
        }
        let Some(target) = self.sink.target.get() else {
            return;
        };
        let Some(publisher) = target.writer.as_ref() else {
            return;
        };
        if PUBLISHING.with(|p| p.replace(true)) {
            return;
        }
        let mut text = MessageText::default();
        event.record(&mut text);
        let level = match *meta.level() {
            Level::ERROR => Log::ERROR,
            Level::WARN => Log::WARN,
            Level::INFO => Log::INFO,
            _ => Log::DEBUG,
        };
        let _ = publisher.publish(Log {
            stamp: node_time(),
            level,
            name: target.logger.clone(),
            msg: text.0,
            file: meta.file().unwrap_or("").to_string(),
            function: meta.module_path().unwrap_or("").to_string(),
            line: meta.line().unwrap_or(0),
        });
        PUBLISHING.with(|p| p.set(false));
    }
}

/// The event's message followed by its other fields as `name=value`.
#[derive(Default)]
struct MessageText(String);

impl Visit for MessageText {
    fn record_str(&mut self, field: &Field, value: &str) {
        if field.name() == "message" {
            self.0.insert_str(0, value);
        } else {
            let _ = write!(self.0, " {}={value}", field.name());
        }
    }

    fn record_debug(&mut self, field: &Field, value: &dyn fmt::Debug) {
        if field.name() == "message" {
            self.0.insert_str(0, &format!("{value:?}"));
        } else {
            let _ = write!(self.0, " {}={value:?}", field.name());
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ros_args::LogLevelArg;

    fn ros(levels: &[(Option<&str>, LogLevel)]) -> RosArgs {
        RosArgs {
            log_levels: levels
                .iter()
                .map(|(l, level)| LogLevelArg {
                    logger: l.map(str::to_string),
                    level: *level,
                })
                .collect(),
            ..Default::default()
        }
    }

    #[test]
    fn default_is_info_with_quiet_dds() {
        let c = LogConfig::new(&RosArgs::default(), &["world"], None);
        assert_eq!(
            c.filter,
            "info,rustdds=error,rustdds::dds::pubsub=off,ros2_client=warn,\
             ros2_client::distributions=error,mio=warn"
        );
        assert_eq!(c.rosout_level, LogLevel::Info);
        assert!(c.stderr && c.rosout);
    }

    #[test]
    fn rust_log_is_used_unless_log_level_is_given() {
        let c = LogConfig::new(&RosArgs::default(), &["world"], Some("debug"));
        assert_eq!(c.filter, "debug");
        let c = LogConfig::new(&ros(&[(None, LogLevel::Warn)]), &["world"], Some("debug"));
        assert!(c.filter.starts_with("warn,"));
        assert_eq!(c.rosout_level, LogLevel::Warn);
    }

    #[test]
    fn named_levels() {
        let c = LogConfig::new(
            &ros(&[
                (Some("pursuer_0"), LogLevel::Debug),
                (Some("rustdds"), LogLevel::Info),
            ]),
            &["pursuer_0"],
            None,
        );
        assert!(c.filter.starts_with("debug,"), "{}", c.filter);
        assert!(c.filter.ends_with(",rustdds=info"), "{}", c.filter);
        assert_eq!(c.rosout_level, LogLevel::Debug);
        assert!(EnvFilter::try_new(&c.filter).is_ok());
    }

    #[test]
    fn fatal_maps_to_error() {
        let c = LogConfig::new(&ros(&[(None, LogLevel::Fatal)]), &["x"], None);
        assert!(c.filter.starts_with("error,"));
    }

    #[test]
    fn switches() {
        let r = RosArgs {
            rosout_logs: Some(false),
            stdout_logs: Some(false),
            external_lib_logs: Some(true),
            ..Default::default()
        };
        let c = LogConfig::new(&r, &["x"], None);
        assert!(!c.stderr && !c.rosout);
        assert_eq!(c.filter, "info");
    }

    #[test]
    fn the_sim_clock_follows_clock_forward_only() {
        use_sim_time(true);
        set_sim_time(2_500_000_000);
        set_sim_time(1_000_000_000);
        assert_eq!(node_time(), Time::new(2, 500_000_000));
        use_sim_time(false);
        assert!(node_time().to_nanos() > 1_600_000_000 * 1_000_000_000);
    }

    #[test]
    fn external_targets() {
        assert!(is_external("rustdds::rtps::writer"));
        assert!(is_external("ros2_client"));
        assert!(!is_external("world"));
        assert!(!is_external("rustdds_like"));
    }
}
