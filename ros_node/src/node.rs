//! One ROS 2 node of the pursuit: on a DDS participant of its own or shared with the other
//! nodes of its process (domain and interfaces from the environment, like the nodes of an rclcpp
//! component container), its name and namespace after `--ros-args`, its declared parameters served
//! through the standard parameter services, and typed publishers and subscriptions built from
//! the topic table, so no binary spells a topic name, a type name or a QoS by hand.

use crate::env::DdsEnv;
use crate::names::{resolve, NameError, Remapper};
use crate::param_service::ParamAnswers;
use crate::params::ParamTable;
use crate::qos::profile;
use crate::ros_args::NodeArgs;
use crate::type_service::{GetTypeDescriptionRequest, GetTypeDescriptionResponse, UsedTypes};
use futures::stream::{BoxStream, StreamExt};
use pursuit_msgs::topics::{Qos, Topic};
use pursuit_msgs::RosMessage;
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::log::Log;
use ros2_client::rcl_interfaces::{
    DescribeParametersRequest, DescribeParametersResponse, GetParameterTypesRequest,
    GetParameterTypesResponse, GetParametersRequest, GetParametersResponse, ListParametersRequest,
    ListParametersResponse, SetParametersAtomicallyResponse, SetParametersRequest,
    SetParametersResponse,
};
use ros2_client::service::{Server, ServiceMapping};
use ros2_client::{
    Context, MessageTypeName, Name, Node, NodeName, NodeOptions, ParameterValue, Publisher,
    QosProfile, RmwRequestId, RosoutRaw, ServiceTypeName, Subscription,
};
use serde::de::DeserializeOwned;
use serde::Serialize;
use std::collections::BTreeMap;
use std::sync::Arc;

/// A node that could not be set up. One line.
#[derive(Debug, thiserror::Error)]
pub enum NodeError {
    #[error(transparent)]
    Name(#[from] NameError),
    #[error("invalid node name `{namespace}` / `{name}`: {why}")]
    NodeName {
        namespace: String,
        name: String,
        why: String,
    },
    #[error("DDS: {0}")]
    Dds(String),
    #[error("topic `{topic}` carries {expected}, not {got}")]
    TypeMismatch {
        topic: &'static str,
        expected: &'static str,
        got: &'static str,
    },
}

/// What a node is made from.
pub struct NodeSpec<'a> {
    pub args: &'a NodeArgs,
    pub params: &'a ParamTable,
    pub dds: &'a DdsEnv,
    /// Whether to create the /rosout writer.
    pub rosout: bool,
}

pub struct RosNode {
    // Declared before the context so it is dropped first: the node leaves the ROS graph
    // before its participant goes away.
    node: Node,
    context: Context,
    remapper: Remapper,
    namespace: String,
    name: String,
    spinner: Option<tokio::task::JoinHandle<()>>,
    /// The node's services until the spinner starts, then their task.
    services: Option<Services>,
    services_task: Option<tokio::task::JoinHandle<()>>,
    used_types: UsedTypes,
}

/// How long [`RosNode::shutdown`] waits for the spinner to wind down.
const SPINNER_STOP: std::time::Duration = std::time::Duration::from_secs(2);

/// A DDS participant and its ROS context, for one node or shared by several.
pub fn participant(dds: &DdsEnv) -> Result<Context, NodeError> {
    let mut builder = DomainParticipantBuilder::new(dds.domain_id);
    if let Some(nets) = dds.only_networks() {
        builder = builder.with_only_networks(nets);
    }
    if let Some(enclave) = &dds.security {
        builder = secure(builder, enclave)?;
    }
    let participant = builder
        .build()
        .map_err(|e| NodeError::Dds(format!("cannot create the participant: {e}")))?;
    Context::from_domain_participant(participant)
        .map_err(|e| NodeError::Dds(format!("cannot create the ROS context: {e}")))
}

/// RustDDS's built-in plugins (PKI-DH authentication, access control by the signed governance
/// and permissions, AES-GCM-GMAC) with the enclave's files; the private key is unencrypted
/// PKCS#8, as SROS2 writes it, so no password.
#[cfg(feature = "security")]
fn secure(
    builder: DomainParticipantBuilder,
    enclave: &crate::security::Enclave,
) -> Result<DomainParticipantBuilder, NodeError> {
    use ros2_client::dds::rustdds::DomainParticipantSecurityConfigFiles;
    Ok(builder.builtin_security(
        DomainParticipantSecurityConfigFiles::with_ros_default_names(&enclave.dir, String::new()),
    ))
}

#[cfg(not(feature = "security"))]
fn secure(
    _builder: DomainParticipantBuilder,
    enclave: &crate::security::Enclave,
) -> Result<DomainParticipantBuilder, NodeError> {
    Err(NodeError::Dds(format!(
        "enclave {}: this binary was built without the `security` feature",
        enclave.name
    )))
}

impl RosNode {
    /// A node on a participant of its own.
    pub fn create(spec: NodeSpec<'_>) -> Result<Self, NodeError> {
        let context = participant(spec.dds)?;
        Self::create_on(&context, spec)
    }

    /// A node on `context`'s participant, which other nodes of the process may share.
    pub fn create_on(context: &Context, spec: NodeSpec<'_>) -> Result<Self, NodeError> {
        let args = spec.args;
        let node_name =
            NodeName::new(&args.namespace, &args.node_name).map_err(|e| NodeError::NodeName {
                namespace: args.namespace.clone(),
                name: args.node_name.clone(),
                why: e.to_string(),
            })?;
        let remapper = Remapper::new(args)?;
        let context = context.clone();

        // The parameter services are this crate's (`param_service`): ros2-client's describe
        // every parameter as undocumented and writable.
        let mut options = NodeOptions::new()
            .enable_rosout(spec.rosout)
            .start_parameter_services(false);
        let fixed: BTreeMap<String, ParameterValue> =
            spec.params.entries().iter().cloned().collect();
        for (name, value) in spec.params.entries() {
            options = options.declare_parameter(name, value.clone());
        }
        options = options.parameter_validator(Box::new(move |name, value| match fixed.get(name) {
            Some(v) if v == value => Ok(()),
            Some(_) => Err(format!(
                "parameter `{name}` is fixed for the episode; restart the node with \
                     --ros-args -p {name}:=VALUE"
            )),
            None => Err(format!("no parameter `{name}`")),
        }));
        let mut node = context
            .new_node(node_name, options)
            .map_err(|e| NodeError::Dds(format!("cannot create the node: {e}")))?;
        let used_types = UsedTypes::default();
        let services = Services::create(&mut node, spec.params, used_types.clone())?;
        Ok(Self {
            node,
            context,
            remapper,
            namespace: args.namespace.clone(),
            name: args.node_name.clone(),
            spinner: None,
            services: Some(services),
            services_task: None,
            used_types,
        })
    }

    /// The message types of the node's endpoints so far (`pkg/msg/Type`), the ones its
    /// `~/get_type_description` describes.
    pub fn used_types(&self) -> Vec<String> {
        self.used_types.names()
    }

    /// The base name (after `__node`).
    pub fn name(&self) -> &str {
        &self.name
    }

    pub fn namespace(&self) -> &str {
        &self.namespace
    }

    pub fn fully_qualified_name(&self) -> String {
        self.node.fully_qualified_name()
    }

    /// The ROS logger name: the namespace and name joined by dots (`ns.pursuer_0`).
    pub fn logger_name(&self) -> String {
        let ns = self.namespace.trim_matches('/').replace('/', ".");
        if ns.is_empty() {
            self.name.clone()
        } else {
            format!("{ns}.{}", self.name)
        }
    }

    pub fn domain_id(&self) -> u16 {
        self.context.domain_id()
    }

    /// The escape hatch for what this type does not wrap.
    pub fn node(&self) -> &Node {
        &self.node
    }

    pub fn node_mut(&mut self) -> &mut Node {
        &mut self.node
    }

    /// The /rosout writer (empty when rosout is off), for the logging bridge.
    pub fn rosout_writer(&self) -> Arc<Option<Publisher<Log>>> {
        self.node.rosout_writer()
    }

    /// The fully qualified, remapped name of a topic of the table.
    pub fn topic_name(&self, topic: &Topic) -> Result<String, NameError> {
        self.resolve_name(topic.name)
    }

    /// The fully qualified, remapped name of a topic name (relative ones in the node's
    /// namespace), for topics outside the table's static names (one per group).
    pub fn resolve_name(&self, name: &str) -> Result<String, NameError> {
        let fqn = resolve(name, &self.namespace, &self.name)?;
        Ok(self.remapper.apply(&fqn).to_string())
    }

    fn check_type<M: RosMessage>(topic: &Topic) -> Result<(), NodeError> {
        if M::PACKAGE != topic.package || M::TYPE_NAME != topic.type_name {
            return Err(NodeError::TypeMismatch {
                topic: topic.name,
                expected: topic.type_name,
                got: M::TYPE_NAME,
            });
        }
        Ok(())
    }

    fn dds_topic(
        &self,
        fqn: &str,
        type_name: MessageTypeName,
        qos: &Qos,
    ) -> Result<ros2_client::dds::rustdds::Topic, NodeError> {
        // For ~/get_type_description, which answers for the types it can describe.
        self.used_types.insert(format!(
            "{}/msg/{}",
            type_name.package_name(),
            type_name.type_name()
        ));
        let name = Name::parse(fqn).map_err(|e| NameError {
            name: fqn.to_string(),
            why: e.to_string(),
        })?;
        self.node
            .create_topic(&name, type_name, &profile(qos))
            .map_err(|e| NodeError::Dds(format!("cannot create topic {fqn}: {e}")))
    }

    pub fn publisher<M: RosMessage + Serialize>(
        &mut self,
        topic: &Topic,
    ) -> Result<Publisher<M>, NodeError> {
        Self::check_type::<M>(topic)?;
        let fqn = self.topic_name(topic)?;
        let type_name = MessageTypeName::new(M::PACKAGE, M::TYPE_NAME);
        self.publisher_as(&fqn, type_name, &topic.qos)
    }

    pub fn subscription<M: RosMessage + DeserializeOwned + 'static>(
        &mut self,
        topic: &Topic,
    ) -> Result<Subscription<M>, NodeError> {
        Self::check_type::<M>(topic)?;
        let fqn = self.topic_name(topic)?;
        let type_name = MessageTypeName::new(M::PACKAGE, M::TYPE_NAME);
        self.subscription_as(&fqn, type_name, &topic.qos)
    }

    /// A writer on the fully qualified topic `fqn` of `type_name` with `qos`, for what the
    /// topic table does not name: a bag's recorded topics, `/rosout`.
    pub fn publisher_as<M: Serialize>(
        &mut self,
        fqn: &str,
        type_name: MessageTypeName,
        qos: &Qos,
    ) -> Result<Publisher<M>, NodeError> {
        let t = self.dds_topic(fqn, type_name, qos)?;
        self.node
            .create_publisher(&t, Some(profile(qos)))
            .map_err(|e| NodeError::Dds(format!("cannot publish on {fqn}: {e}")))
    }

    /// A reader of the fully qualified topic `fqn` (see [`Self::publisher_as`]).
    pub fn subscription_as<M: DeserializeOwned + 'static>(
        &mut self,
        fqn: &str,
        type_name: MessageTypeName,
        qos: &Qos,
    ) -> Result<Subscription<M>, NodeError> {
        let t = self.dds_topic(fqn, type_name, qos)?;
        self.node
            .create_subscription(&t, Some(profile(qos)))
            .map_err(|e| NodeError::Dds(format!("cannot subscribe to {fqn}: {e}")))
    }

    /// Runs ros2-client's background work for the node (graph bookkeeping: its match counts,
    /// `wait_for_*`) on the current tokio runtime until [`Self::shutdown`].
    pub fn spawn_spinner(&mut self) -> Result<(), NodeError> {
        let spinner = self
            .node
            .spinner()
            .map_err(|e| NodeError::Dds(format!("cannot start the spinner: {e}")))?;
        self.spinner = Some(tokio::spawn(async move {
            if let Err(e) = spinner.spin().await {
                tracing::warn!("node spinner stopped: {e}");
            }
        }));
        Ok(())
    }

    /// Answers the node's parameter services and `~/get_type_description` on the current
    /// tokio runtime until [`Self::shutdown`] (once; a second call does nothing).
    pub fn spawn_services(&mut self) {
        if let Some(services) = self.services.take() {
            self.services_task = Some(tokio::spawn(services.serve()));
        }
    }

    /// Leaves the ROS graph in order: the node, then the spinner (it holds the participant
    /// too), then the participant. Dropping a node without this lets the runtime drop the
    /// spinner last, after the participant's event loop is gone, which RustDDS reports as
    /// errors and peers see as an unannounced departure.
    pub async fn shutdown(self) {
        let RosNode {
            node,
            context,
            spinner,
            services,
            services_task,
            ..
        } = self;
        if let Some(task) = services_task {
            task.abort();
            let _ = task.await;
        }
        drop(services);
        // Dropping the node announces its departure and tells the spinner to stop.
        drop(node);
        if let Some(handle) = spinner {
            let _ = tokio::time::timeout(SPINNER_STOP, handle).await;
        }
        drop(context);
    }
}

/// A received sample without its metadata, or None after logging why it could not be read
/// (`what` names it in the log line). Every node reads its inputs this way: a sample that does
/// not decode is dropped with a warning, never fatal.
pub fn sample<T>(
    read: Result<(T, ros2_client::MessageInfo), ros2_client::ReadError>,
    what: &str,
) -> Option<T> {
    match read {
        Ok((m, _)) => Some(m),
        Err(e) => {
            tracing::warn!("{what} not read: {e}");
            None
        }
    }
}

/// The publishing writer of a sample, as hex, for log lines that must say who sent what.
pub fn publisher_id(info: &ros2_client::MessageInfo) -> String {
    info.publisher_gid()
        .as_bytes()
        .iter()
        .map(|b| format!("{b:02x}"))
        .collect()
}

/// The services every node offers besides ros2-client's: the six parameter services and
/// `~/get_type_description`.
struct Services {
    answers: ParamAnswers,
    used_types: UsedTypes,
    get: Server<GetParametersRequest, GetParametersResponse>,
    types: Server<GetParameterTypesRequest, GetParameterTypesResponse>,
    set: Server<SetParametersRequest, SetParametersResponse>,
    set_atomically: Server<SetParametersRequest, SetParametersAtomicallyResponse>,
    list: Server<ListParametersRequest, ListParametersResponse>,
    describe: Server<DescribeParametersRequest, DescribeParametersResponse>,
    type_description: Server<GetTypeDescriptionRequest, GetTypeDescriptionResponse>,
}

/// One request to any of [`Services`].
enum Request {
    Get(RmwRequestId, GetParametersRequest),
    Types(RmwRequestId, GetParameterTypesRequest),
    Set(RmwRequestId, SetParametersRequest),
    SetAtomically(RmwRequestId, SetParametersRequest),
    List(RmwRequestId, ListParametersRequest),
    Describe(RmwRequestId, DescribeParametersRequest),
    TypeDescription(RmwRequestId, GetTypeDescriptionRequest),
}

/// rcl's service QoS (`rmw_qos_profile_services_default`): reliable, volatile, keep last 10.
fn service_qos() -> QosProfile {
    QosProfile::publisher_default().history(ros2_client::qos::History::KeepLast { depth: 10 })
}

impl Services {
    fn create(
        node: &mut Node,
        params: &ParamTable,
        used_types: UsedTypes,
    ) -> Result<Self, NodeError> {
        let fqn = node.fully_qualified_name();
        fn server<Q, R>(
            node: &mut Node,
            fqn: &str,
            name: &str,
            package: &str,
            service: &str,
        ) -> Result<Server<Q, R>, NodeError>
        where
            Q: ros2_client::Message + Clone + 'static,
            R: ros2_client::Message + 'static,
        {
            let full =
                Name::new(fqn, name).map_err(|e| NodeError::Dds(format!("{fqn}/{name}: {e}")))?;
            node.create_server(
                ServiceMapping::Enhanced,
                &full,
                &ServiceTypeName::new(package, service),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| NodeError::Dds(format!("cannot serve {fqn}/{name}: {e}")))
        }
        let rcl = "rcl_interfaces";
        Ok(Self {
            answers: ParamAnswers::new(params.clone()),
            used_types,
            get: server(node, &fqn, "get_parameters", rcl, "GetParameters")?,
            types: server(node, &fqn, "get_parameter_types", rcl, "GetParameterTypes")?,
            set: server(node, &fqn, "set_parameters", rcl, "SetParameters")?,
            set_atomically: server(
                node,
                &fqn,
                "set_parameters_atomically",
                rcl,
                "SetParametersAtomically",
            )?,
            list: server(node, &fqn, "list_parameters", rcl, "ListParameters")?,
            describe: server(node, &fqn, "describe_parameters", rcl, "DescribeParameters")?,
            type_description: server(
                node,
                &fqn,
                "get_type_description",
                "type_description_interfaces",
                "GetTypeDescription",
            )?,
        })
    }

    /// Answers requests until the task is aborted.
    async fn serve(self) {
        macro_rules! requests {
            ($server:expr, $variant:ident) => {
                $server
                    .receive_request_stream()
                    .filter_map(|r| async move {
                        match r {
                            Ok((id, q)) => Some(Request::$variant(id, q)),
                            Err(e) => {
                                tracing::debug!("service request not read: {e}");
                                None
                            }
                        }
                    })
                    .boxed()
            };
        }
        let streams: Vec<BoxStream<'_, Request>> = vec![
            requests!(self.get, Get),
            requests!(self.types, Types),
            requests!(self.set, Set),
            requests!(self.set_atomically, SetAtomically),
            requests!(self.list, List),
            requests!(self.describe, Describe),
            requests!(self.type_description, TypeDescription),
        ];
        let mut all = futures::stream::select_all(streams);
        let a = &self.answers;
        while let Some(request) = all.next().await {
            let sent = match request {
                Request::Get(id, q) => self.get.async_send_response(id, a.get(&q)).await,
                Request::Types(id, q) => self.types.async_send_response(id, a.types(&q)).await,
                Request::Set(id, q) => self.set.async_send_response(id, a.set(&q)).await,
                Request::SetAtomically(id, q) => {
                    self.set_atomically
                        .async_send_response(id, a.set_atomically(&q))
                        .await
                }
                Request::List(id, q) => self.list.async_send_response(id, a.list(&q)).await,
                Request::Describe(id, q) => {
                    self.describe.async_send_response(id, a.describe(&q)).await
                }
                Request::TypeDescription(id, q) => {
                    self.type_description
                        .async_send_response(id, self.used_types.answer(&q))
                        .await
                }
            };
            if let Err(e) = sent {
                tracing::debug!("service response not sent: {e:?}");
            }
        }
    }
}
