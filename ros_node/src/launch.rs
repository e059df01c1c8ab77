//! The start of every node binary after its flags are parsed: logging, the DDS environment, the
//! parameters supplied for this node, and then the node itself with its /rosout bridge and its
//! spinner. Each step's failure is a one-line exit (2 for bad input, 1 for DDS trouble).

use crate::cli::Exit;
use crate::env::DdsEnv;
use crate::logging::{self, LogConfig, RosoutSink};
use crate::node::{NodeError, NodeSpec, RosNode};
use crate::params::{Overrides, ParamTable};
use crate::ros_args::{NodeArgs, RosArgs};
use crate::security::{self, SecurityEnv};
use crate::startup::{Stage, StartupWatch, PER_NODE, STARTUP_DEADLINE};
use futures::StreamExt;
use ros2_client::ParameterValue;
use ros_std_msgs::rosgraph_msgs::Clock as SimClock;

/// The gap between the nodes of one process as they are made, and between their endpoints as
/// the pump makes them (see [`Launch::start_nodes`]).
pub const NODE_PACING: std::time::Duration = std::time::Duration::from_millis(15);

pub struct Launch {
    pub ros: RosArgs,
    pub node_args: NodeArgs,
    pub overrides: Overrides,
    pub dds: DdsEnv,
    /// `use_sim_time:=true`: the nodes' clock (their /rosout stamps, the world's state stamps)
    /// is the sim time of /clock.
    pub use_sim_time: bool,
    /// Whether this process publishes /clock itself (the world): it then sets the sim time as
    /// it publishes it instead of listening to /clock.
    clock_source: bool,
    log: LogConfig,
    rosout: RosoutSink,
    startup: StartupWatch,
}

/// What `ros2 param describe` says of `use_sim_time`, which every node declares.
pub const USE_SIM_TIME: &str = "Whether the node's clock (its /rosout stamps; the world's state \
    stamps) is the sim time of /clock instead of the system time; set at the start with \
    --ros-args -p use_sim_time:=true.";

/// `/ns/name` for a namespace and a base name.
pub fn fully_qualified(namespace: &str, name: &str) -> String {
    format!("{}/{name}", namespace.trim_end_matches('/'))
}

impl Launch {
    /// Sets up logging and reads the environment and parameters for the node whose built-in
    /// name is `default_name`.
    pub fn new(default_name: &str, ros: RosArgs) -> Result<Self, Exit> {
        let node_args = ros.for_node(default_name);
        let startup = StartupWatch::arm(&node_args.node_name, STARTUP_DEADLINE);
        let names = [default_name, node_args.node_name.as_str()];
        let log = LogConfig::new(&ros, &names, std::env::var("RUST_LOG").ok().as_deref());
        let rosout = logging::init(&log, &node_args.node_name);
        let mut dds = DdsEnv::from_env().map_err(|e| Exit::usage(e.to_string()))?;
        let security = SecurityEnv::from_lookup(
            |name| std::env::var(name).ok(),
            ros.enclave.as_deref(),
            security::COMPILED,
        )
        .map_err(|e| Exit::usage(e.to_string()))?;
        dds.security = security.enclave;
        for note in dds.notes.iter().chain(&security.notes) {
            tracing::warn!("{note}");
        }
        if let Some(enclave) = &dds.security {
            tracing::info!(
                "DDS Security: enclave {} ({})",
                enclave.name,
                enclave.dir.display()
            );
        }
        let fqn = fully_qualified(&node_args.namespace, &node_args.node_name);
        let overrides =
            Overrides::collect(&ros, &fqn, &names).map_err(|e| Exit::usage(e.to_string()))?;
        let use_sim_time = overrides
            .use_sim_time()
            .map_err(|e| Exit::usage(e.to_string()))?;
        logging::use_sim_time(use_sim_time);
        Ok(Self {
            ros,
            node_args,
            overrides,
            dds,
            use_sim_time,
            clock_source: false,
            log,
            rosout,
            startup,
        })
    }

    /// The DDS participant every node of the process lives on (the start-up watch sees it
    /// being made).
    fn participant(&self) -> Result<ros2_client::Context, Exit> {
        self.startup.stage(Stage::Participant);
        let context = crate::node::participant(&self.dds).map_err(node_exit)?;
        self.startup.stage(Stage::Nodes);
        Ok(context)
    }

    /// Marks the process as the one that publishes /clock (the world's pump sets the sim time
    /// as it publishes it), so its nodes do not subscribe to /clock.
    pub fn publishes_clock(&mut self) -> &mut Self {
        self.clock_source = true;
        self
    }

    /// With `use_sim_time`, follows /clock on `node` (a reader of `rosgraph_msgs/msg/Clock`
    /// with the clock QoS, as rclcpp makes one for such a node) until the process ends; the
    /// clock source and a node without `use_sim_time` have none.
    fn follow_clock(&self, node: &mut RosNode) -> Result<(), Exit> {
        if !self.use_sim_time || self.clock_source {
            return Ok(());
        }
        let reader = node
            .subscription::<SimClock>(&pursuit_msgs::topics::CLOCK)
            .map_err(|e| Exit::failure(e.to_string()))?;
        tokio::spawn(async move {
            let samples = reader.async_stream();
            tokio::pin!(samples);
            while let Some(sample) = samples.next().await {
                match sample {
                    Ok((c, _)) => logging::set_sim_time(c.clock.as_nanos() as u64),
                    Err(e) => tracing::debug!("/clock sample not read: {e}"),
                }
            }
        });
        Ok(())
    }

    /// Creates the node with `params` declared, attaches /rosout and starts the spinner. Must
    /// run inside the tokio runtime. The caller ends the start-up watch (`self.startup().up()`)
    /// once it has made the node's readers and writers.
    pub fn start_node(&self, params: &ParamTable) -> Result<RosNode, Exit> {
        let params = self.declared(params);
        self.report_unused(&params);
        let context = self.participant()?;
        let mut node = self.start_on(&context, &self.node_args, &params, true)?;
        self.rosout.attach(node.rosout_writer(), node.logger_name());
        self.follow_clock(&mut node)?;
        // Up once the caller has made its endpoints too (`StartupWatch::up`).
        self.startup.stage(Stage::Endpoints);
        Ok(node)
    }

    /// Creates one node per `(built-in name, params)` on one DDS participant, as a component
    /// container hosts several nodes: each has its own name (after `--ros-args` remaps aimed at
    /// it), parameters, parameter services and endpoints. The process's log goes to the first
    /// one's /rosout. Must run inside the tokio runtime.
    ///
    /// The nodes are made [`NODE_PACING`] apart: RustDDS tells its discovery thread of every
    /// new endpoint through a channel of 1024 commands and drops what does not fit ("Failed to
    /// inform Discovery about the new endpoint: sending on a full channel"), and an endpoint
    /// dropped there is never announced, so its peers never match it. A node brings about
    /// twenty endpoints (its parameter services, /rosout, /parameter_events and the
    /// protocol's); 33 made at once overflowed the channel.
    pub async fn start_nodes(&self, nodes: &[(String, ParamTable)]) -> Result<Vec<RosNode>, Exit> {
        self.start_nodes_spinning(nodes, 0).await
    }

    /// As [`Self::start_nodes`], with ros2-client's spinner on node `spinner` instead of the
    /// first. The spinner's node is the one whose match counts are kept, for the endpoints of
    /// every node of the participant (ros2-client's counts follow the participant's status
    /// events, which one spinner takes): a process that counts the matches of another node's
    /// endpoints (the world's, hosting the recorder) passes that node for counting.
    pub async fn start_nodes_spinning(
        &self,
        nodes: &[(String, ParamTable)],
        spinner: usize,
    ) -> Result<Vec<RosNode>, Exit> {
        if let Some((_, params)) = nodes.first() {
            self.report_unused(&self.declared(params));
        }
        self.startup
            .allow(PER_NODE * nodes.len().saturating_sub(1) as u32);
        open_files_for(nodes.len());
        let context = self.participant()?;
        let mut out = Vec::with_capacity(nodes.len());
        for (i, (name, params)) in nodes.iter().enumerate() {
            if i > 0 {
                tokio::time::sleep(NODE_PACING).await;
            }
            let args = self.ros.for_node(name);
            // One spinner per participant (see `start_on`).
            out.push(self.start_on(&context, &args, &self.declared(params), i == spinner)?);
        }
        if let Some(first) = out.first_mut() {
            self.rosout
                .attach(first.rosout_writer(), first.logger_name());
            // One clock for the process, as its log is one.
            self.follow_clock(first)?;
        }
        // Up once the pump has made the nodes' endpoints too (`pump::serve`).
        self.startup.stage(Stage::Endpoints);
        Ok(out)
    }

    /// The watch on this process's start (see [`crate::startup`]), for the pump to end once
    /// it has made the endpoints of the nodes [`Self::start_nodes`] made.
    pub fn startup(&self) -> &StartupWatch {
        &self.startup
    }

    /// Creates a node on `context` and starts its services; `spinner` starts ros2-client's
    /// spinner too. A process runs one spinner on its participant, on its first node: each
    /// spinner makes a `ros_discovery_info` reader and a `/clock` reader of its own, and with
    /// hundreds of nodes on one participant those readers were what the process spent its
    /// time on (every `ros_discovery_info` sample, local or remote, and every heartbeat of
    /// its writers handled once per node; docs/BENCHMARKS.md, "Scale"). Nothing this crate
    /// uses needs the spinner on the other nodes: their parameter services are this crate's
    /// own task (`RosNode::spawn_services`), the sim time comes from [`Self::follow_clock`],
    /// and their DDS match counts are not read (the pump waits for no links in a process of
    /// several nodes). The ROS graph still lists every node: the participant's
    /// `ros_discovery_info` names them all, spinner or not.
    fn start_on(
        &self,
        context: &ros2_client::Context,
        args: &NodeArgs,
        params: &ParamTable,
        spinner: bool,
    ) -> Result<RosNode, Exit> {
        let mut node = RosNode::create_on(
            context,
            NodeSpec {
                args,
                params,
                dds: &self.dds,
                rosout: self.log.rosout,
            },
        )
        .map_err(node_exit)?;
        if spinner {
            node.spawn_spinner()
                .map_err(|e| Exit::failure(e.to_string()))?;
        }
        node.spawn_services();
        tracing::info!(
            "node {} up: ROS domain {}, {}, {}",
            node.fully_qualified_name(),
            node.domain_id(),
            if self.dds.localhost_only {
                "loopback only"
            } else {
                "all interfaces"
            },
            match &self.dds.security {
                Some(e) => format!("secured (enclave {})", e.name),
                None => "unsecured".to_string(),
            }
        );
        Ok(node)
    }

    /// `params` and what every node declares besides: `use_sim_time`, as every rclcpp node
    /// does, so `ros2 param get /node use_sim_time` answers. Read-only like the others: the
    /// node's clock is chosen at its start.
    fn declared(&self, params: &ParamTable) -> ParamTable {
        let mut t = params.clone();
        t.boolean("use_sim_time", self.use_sim_time)
            .describe("use_sim_time", USE_SIM_TIME);
        t
    }

    /// Warns about supplied parameters the node does not have, or does not use as given.
    fn report_unused(&self, params: &ParamTable) {
        for (name, supplied) in self.overrides.iter() {
            match params.get(name) {
                None if supplied.specific => tracing::warn!(
                    "parameter `{name}` from {} is not a parameter of this node; ignored",
                    supplied.source
                ),
                Some(declared) if !same_value(declared, &supplied.value) => tracing::warn!(
                    "parameter `{name}` = {:?} from {} is not used: the node runs with {:?} \
                     (a flag, or the scenario file, decides it)",
                    supplied.value,
                    supplied.source,
                    declared
                ),
                _ => {}
            }
        }
    }
}

/// Open files a process needs per node it hosts. RustDDS gives every reader two socket pairs
/// (its data notification and its status channel) and every writer one: a pursuer node's 25
/// endpoints (its 14 service endpoints, /rosout, /parameter_events and the protocol's 9) hold
/// about 76 descriptors (12 603 measured for a process of 165). The large scenario's 330 pursuers in one process ran out of 20 000
/// ("Too many open files" creating a reader).
const FILES_PER_NODE: u64 = 80;

/// Raises the process's limit of open files to what `nodes` nodes need (the soft limit up to
/// the hard one, and the hard one too where the process may: root, up to the kernel's
/// `fs.nr_open`). Warns, once, when the limit stays below the need; the node whose reader
/// then cannot be made fails with RustDDS's "Too many open files".
fn open_files_for(nodes: usize) {
    let need = 1024 + FILES_PER_NODE * nodes as u64;
    let mut limit = libc::rlimit {
        rlim_cur: 0,
        rlim_max: 0,
    };
    // SAFETY: getrlimit and setrlimit read and write only the struct passed.
    if unsafe { libc::getrlimit(libc::RLIMIT_NOFILE, &mut limit) } != 0 || limit.rlim_cur >= need {
        return;
    }
    let raised = libc::rlimit {
        rlim_cur: need,
        rlim_max: limit.rlim_max.max(need),
    };
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &raised) } == 0 {
        return;
    }
    let soft = libc::rlimit {
        rlim_cur: limit.rlim_max.min(need),
        rlim_max: limit.rlim_max,
    };
    if unsafe { libc::setrlimit(libc::RLIMIT_NOFILE, &soft) } != 0 || soft.rlim_cur < need {
        tracing::warn!(
            "{nodes} nodes need about {need} open files; the limit is {} (ulimit -n): raise \
             it or host fewer nodes per process",
            soft.rlim_cur.max(limit.rlim_cur)
        );
    }
}

/// A node that cannot be made: a bad name is the user's (2), anything else DDS trouble (1).
fn node_exit(e: NodeError) -> Exit {
    match e {
        NodeError::Name(_) | NodeError::NodeName { .. } => Exit::usage(e.to_string()),
        other => Exit::failure(other.to_string()),
    }
}

fn same_value(a: &ParameterValue, b: &ParameterValue) -> bool {
    let num = |v: &ParameterValue| match v {
        ParameterValue::Integer(i) => Some(*i as f64),
        ParameterValue::Double(d) => Some(*d),
        _ => None,
    };
    match (num(a), num(b)) {
        (Some(x), Some(y)) => x == y,
        _ => a == b,
    }
}
