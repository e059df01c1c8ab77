//! Two real processes, one talking and one listening, inside a private network namespace: the
//! plumbing end to end over DDS. The listener checks that namespace and remap rules on both
//! sides lead to the same DDS topic, that the typed endpoints carry the message, and that the
//! talker's declared parameters are served through the standard parameter services and
//! refuse changes.
//!
//! The processes are this test binary run again with `SMOKE_CHILD` set, so only code under
//! test speaks DDS, and only inside the namespace. Without root or `ip` the test says so and
//! passes: it needs a namespace, and DDS must never run in the machine's own.

use futures::StreamExt;
use pursuit_msgs::{topics, Hello};
use ros_node::params::ParamTable;
use ros_node::ros2_client::rcl_interfaces::{
    GetParametersRequest, GetParametersResponse, SetParametersRequest, SetParametersResponse,
};
use ros_node::ros2_client::{
    qos::History, Name, Parameter, ParameterValue, QosProfile, ServiceMapping, ServiceTypeName,
};
use ros_node::{split_ros_args, Launch};
use std::ffi::OsString;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

const HELLOS: usize = 5;
/// A bound on a hung child, not a performance claim.
const HANG_GUARD: Duration = Duration::from_secs(120);

fn ros_args(extra: &[&str]) -> ros_node::RosArgs {
    let argv = std::iter::once("smoke")
        .chain(extra.iter().copied())
        .map(OsString::from);
    split_ros_args(argv).expect("valid ros args").1
}

fn have_netns() -> bool {
    let root = Command::new("id")
        .arg("-u")
        .output()
        .is_ok_and(|o| String::from_utf8_lossy(&o.stdout).trim() == "0");
    let ip = Command::new("ip")
        .arg("-V")
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .status()
        .is_ok_and(|s| s.success());
    root && ip
}

/// Deletes the namespace (and whatever still runs in it) when dropped.
struct Netns(String);

impl Netns {
    fn create() -> Self {
        let name = format!("rosnode-smoke-{}", std::process::id());
        let ip = |args: &[&str]| {
            let ok = Command::new("ip")
                .args(args)
                .status()
                .is_ok_and(|s| s.success());
            assert!(ok, "ip {args:?} failed");
        };
        ip(&["netns", "add", &name]);
        let ns = Netns(name.clone());
        ip(&["netns", "exec", &name, "ip", "link", "set", "lo", "up"]);
        ip(&[
            "netns",
            "exec",
            &name,
            "ip",
            "link",
            "set",
            "lo",
            "multicast",
            "on",
        ]);
        ip(&[
            "netns",
            "exec",
            &name,
            "ip",
            "route",
            "add",
            "224.0.0.0/4",
            "dev",
            "lo",
        ]);
        ns
    }

    fn spawn(&self, child: &str) -> Child {
        let exe = std::env::current_exe().expect("test binary path");
        Command::new("ip")
            .args(["netns", "exec", &self.0])
            .arg(exe)
            .args([child, "--exact", "--nocapture", "--test-threads", "1"])
            .env("SMOKE_CHILD", child)
            .spawn()
            .expect("spawn child")
    }
}

impl Drop for Netns {
    fn drop(&mut self) {
        if let Ok(out) = Command::new("ip").args(["netns", "pids", &self.0]).output() {
            for pid in String::from_utf8_lossy(&out.stdout).split_whitespace() {
                let _ = Command::new("kill").args(["-KILL", pid]).status();
            }
        }
        let _ = Command::new("ip").args(["netns", "del", &self.0]).status();
    }
}

fn wait_guarded(child: &mut Child) -> std::process::ExitStatus {
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().expect("wait") {
            return status;
        }
        if start.elapsed() > HANG_GUARD {
            let _ = child.kill();
            panic!("child hung");
        }
        std::thread::sleep(Duration::from_millis(50));
    }
}

#[test]
fn two_nodes_in_a_namespace() {
    if std::env::var_os("SMOKE_CHILD").is_some() {
        return;
    }
    if !have_netns() {
        eprintln!("skipped: needs root and `ip` to make a private network namespace");
        return;
    }
    let ns = Netns::create();
    let mut listener = ns.spawn("child_listener");
    let mut talker = ns.spawn("child_talker");
    let status = wait_guarded(&mut listener);
    let _ = talker.kill();
    let _ = talker.wait();
    drop(ns);
    assert!(status.success(), "listener failed: {status}");
}

fn is_child(role: &str) -> bool {
    std::env::var("SMOKE_CHILD").is_ok_and(|r| r == role)
}

#[test]
fn child_talker() {
    if !is_child("child_talker") {
        return;
    }
    // Relative topic in /smoke, remapped to an absolute name.
    let ros = ros_args(&[
        "--ros-args",
        "-r",
        "__ns:=/smoke",
        "-r",
        "pursuit/hello:=/smoke/chatter",
        "-p",
        "seed:=7",
    ]);
    let launch = Launch::new("smoke_talker", ros).expect("launch");
    let seed = launch.overrides.unsigned("seed").unwrap().unwrap();
    let mut params = ParamTable::new();
    params.unsigned("seed", seed).string("case", "AGR");
    let rt = ros_node::runtime().expect("runtime");
    rt.block_on(async {
        let mut node = launch.start_node(&params).expect("node");
        assert_eq!(node.topic_name(&topics::HELLO).unwrap(), "/smoke/chatter");
        let publisher = node.publisher::<Hello>(&topics::HELLO).expect("publisher");
        launch.startup().up();
        let hello = Hello {
            role: Hello::ROLE_PURSUER,
            id: 3,
            node_name: node.fully_qualified_name(),
        };
        // Says hello every 50 ms until the parent kills it.
        let until = tokio::time::Instant::now() + HANG_GUARD;
        while tokio::time::Instant::now() < until {
            publisher.publish(hello.clone()).expect("publish");
            tokio::time::sleep(Duration::from_millis(50)).await;
        }
    });
}

#[test]
fn child_listener() {
    if !is_child("child_listener") {
        return;
    }
    // The same DDS topic reached through a relative remap target in the same namespace.
    let ros = ros_args(&[
        "--ros-args",
        "-r",
        "__ns:=/smoke",
        "-r",
        "pursuit/hello:=chatter",
    ]);
    let launch = Launch::new("smoke_listener", ros).expect("launch");
    let rt = ros_node::runtime().expect("runtime");
    rt.block_on(async {
        let mut node = launch.start_node(&ParamTable::new()).expect("node");
        {
            let sub = node.subscription::<Hello>(&topics::HELLO).expect("sub");
            launch.startup().up();
            let stream = sub.async_stream();
            tokio::pin!(stream);
            for _ in 0..HELLOS {
                let (hello, _) = stream.next().await.expect("stream").expect("sample");
                assert_eq!(hello.id, 3);
                assert_eq!(hello.node_name, "/smoke/smoke_talker");
            }
        }

        let qos = QosProfile::publisher_default().history(History::KeepLast { depth: 1 });
        let get = node
            .node_mut()
            .create_client::<GetParametersRequest, GetParametersResponse>(
                ServiceMapping::Enhanced,
                &Name::new("/smoke/smoke_talker", "get_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
                qos.clone(),
                qos.clone(),
            )
            .expect("client");
        get.wait_for_service(node.node()).await;
        let response = get
            .async_call_service(GetParametersRequest {
                names: vec!["seed".into(), "case".into()],
            })
            .await
            .expect("get_parameters answer");
        let values: Vec<ParameterValue> = response
            .values
            .into_iter()
            .map(ParameterValue::from)
            .collect();
        assert_eq!(
            values,
            [
                ParameterValue::Integer(7),
                ParameterValue::String("AGR".into())
            ]
        );

        let set = node
            .node_mut()
            .create_client::<SetParametersRequest, SetParametersResponse>(
                ServiceMapping::Enhanced,
                &Name::new("/smoke/smoke_talker", "set_parameters").unwrap(),
                &ServiceTypeName::new("rcl_interfaces", "SetParameters"),
                qos.clone(),
                qos,
            )
            .expect("client");
        set.wait_for_service(node.node()).await;
        let response = set
            .async_call_service(SetParametersRequest {
                parameter: vec![Parameter {
                    name: "seed".into(),
                    value: ParameterValue::Integer(8),
                }
                .into()],
            })
            .await
            .expect("set_parameters answer");
        assert_eq!(response.results.len(), 1);
        assert!(!response.results[0].successful, "a change was accepted");
        assert!(response.results[0].reason.contains("fixed"));
        drop((get, set));
        node.shutdown().await;
    });
}
