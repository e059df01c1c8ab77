//! The same seed gives the same episode whether every agent runs in its own ROS 2 process
//! (over DDS, in a private network namespace) or all run in one process: an equal result (all
//! but the node's wall-clock `timing`: trajectory hash, iterations, rounds and both flexibility
//! degrees) and equal traces line for line. Also when the namespace drops datagrams at random:
//! every protocol message carries its tick or round and is re-sent until answered, so a loss
//! costs time, never a different episode.

use experiments::run_episode;
use std::time::Duration;
use system_tests::{
    assert_same_result_split, read_json, repo_root, run_scenario, run_scenario_in, Netns, Scratch,
};
use world::{Case, Scenario};

/// The network the processes run on.
enum Network {
    /// A private namespace as it is.
    Clean,
    /// A private namespace that drops each incoming datagram with this probability.
    Lossy(f64),
    /// Three hosts (network namespaces on one switch: world and organizer, pursuers,
    /// evaders; run_scenario.sh --hosts 3), each link dropping every arriving datagram with
    /// this probability.
    Hosts(f64),
    /// A private namespace as it is, for hundreds of nodes: the agents in processes of at
    /// most this many nodes (run_scenario.sh --per-process), ten minutes to join and a 120 s
    /// deadline (a loaded machine's rounds of 330 pursuers miss the default 2 s one, and at a
    /// load average of 30 twice missed 30 s; a tick or round gone without a response is
    /// another episode).
    Large(&'static str),
}

fn compare(scenario_file: &str, case: Case, seed: u64, limit: Duration) {
    compare_on(scenario_file, case, seed, limit, Network::Clean, "process");
}

/// Runs the episode over DDS in `layout` (run_scenario.sh --layout) and compares it with the
/// in-process run.
fn compare_on(
    scenario_file: &str,
    case: Case,
    seed: u64,
    limit: Duration,
    network: Network,
    layout: &str,
) {
    let path = repo_root().join(scenario_file);
    let mut scenario = Scenario::load(&path).expect("shipped scenario");
    scenario.organizer.case = case;
    scenario.seed = seed;
    let mut in_process_trace = Vec::new();
    let expected = run_episode(&scenario, Some(&mut in_process_trace)).expect("in-process run");

    let dir = Scratch::new("equivalence");
    let result = dir.path("result.json");
    let trace = dir.path("trace.jsonl");
    let seed_text = seed.to_string();
    let mut args = vec![
        "--scenario",
        path.to_str().unwrap(),
        "--case",
        case.name(),
        "--seed",
        &seed_text,
        "--result",
        result.to_str().unwrap(),
        "--trace",
        trace.to_str().unwrap(),
        "--layout",
        layout,
    ];
    let (status, stdout, stderr) = match network {
        Network::Clean => run_scenario(&args, limit),
        Network::Lossy(p) => {
            let netns = Netns::create();
            netns.drop_incoming(p);
            // DDS's own repair of a lost reliable sample waits for the writer's next
            // heartbeat (up to a second); a deadline far beyond that keeps this test about
            // repair, not about what a missed deadline does (protocol_faults covers that).
            args.extend(["--deadline-ms", "10000", "--join-timeout-s", "120"]);
            let ran = run_scenario_in(&netns, &args, limit);
            let dropped = netns.dropped();
            assert!(dropped > 0, "the drop rule dropped nothing");
            eprintln!("{dropped} datagrams dropped at {p}");
            ran
        }
        Network::Large(per_process) => {
            args.extend(["--per-process", per_process]);
            args.extend(["--join-timeout-s", "600", "--deadline-ms", "120000"]);
            run_scenario(&args, limit)
        }
        Network::Hosts(p) => {
            let p = p.to_string();
            args.extend(["--hosts", "3", "--link-loss", &p]);
            args.extend(["--deadline-ms", "10000", "--join-timeout-s", "120"]);
            let ran = run_scenario(&args, limit);
            assert_crossed_every_link(&ran.2);
            ran
        }
    };
    assert!(
        status.success(),
        "run_scenario.sh failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let got = read_json(&result);
    assert_eq!(got["timing"]["layout"], layout);
    assert_eq!(got["case"], case.name());
    assert_eq!(got["seed"], seed);
    // Every field but the node's wall-clock `timing`: trajectory hash, iterations, rounds and
    // both flexibility counts. The world only reads the counts from the organizer's
    // assignments, as the in-process runner does, by the same RoundLedger.
    let per_process = match network {
        Network::Large(per) => Some(per.parse().expect("a number of nodes")),
        _ => None,
    };
    assert_same_result_split(&got, &expected.result, &scenario, per_process);
    let dds_trace = std::fs::read_to_string(&trace).expect("trace written");
    let in_process_trace = String::from_utf8(in_process_trace).unwrap();
    let a: Vec<serde_json::Value> = in_process_trace
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let b: Vec<serde_json::Value> = dds_trace
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(a.len(), b.len(), "trace lengths differ");
    for (i, (x, y)) in a.iter().zip(&b).enumerate() {
        assert_eq!(x, y, "trace line {i} differs");
    }
}

/// run_scenario.sh's count of what each host received on its link: none may be 0 (every host
/// hears the others' discovery and data, so the episode really ran across the switch).
fn assert_crossed_every_link(stderr: &str) {
    let line = stderr
        .lines()
        .find(|l| l.contains("datagrams received on each host's link"))
        .unwrap_or_else(|| panic!("no link counters in run_scenario.sh's output:\n{stderr}"));
    let counts: Vec<u64> = line
        .split_whitespace()
        .filter_map(|w| w.strip_prefix("host_"))
        .map(|w| {
            w.split_once('=')
                .and_then(|(_, n)| n.parse().ok())
                .unwrap_or(0)
        })
        .collect();
    assert_eq!(counts.len(), 3, "{line}");
    assert!(
        counts.iter().all(|&n| n > 0),
        "a host received nothing: {line}"
    );
}

/// The paper's episode over three hosts (network namespaces joined by Ethernet links to a
/// bridge, discovery by multicast across them) is the in-process one.
#[test]
fn the_paper_episode_over_three_hosts_is_identical() {
    compare_on(
        "scenarios/paper.toml",
        Case::SofmAgrmf,
        1,
        Duration::from_secs(240),
        Network::Hosts(0.0),
        "process",
    );
}

/// ... also when every link loses 1% of the datagrams (discovery included).
#[test]
fn three_hosts_on_lossy_links_give_the_same_episode() {
    compare_on(
        "scenarios/small.toml",
        Case::SofmAgrmf,
        3,
        Duration::from_secs(240),
        Network::Hosts(0.01),
        "process",
    );
}

#[test]
fn small_scenario_sofm_is_identical_over_dds() {
    compare(
        "scenarios/small.toml",
        Case::SofmAgrmf,
        3,
        Duration::from_secs(300),
    );
}

#[test]
fn small_scenario_agrmf_is_identical_over_dds() {
    compare(
        "scenarios/small.toml",
        Case::Agrmf,
        4,
        Duration::from_secs(300),
    );
}

/// The small grid under the paper's literal reading (scenarios/small-faithful.toml): phased
/// turns with a capture check after each phase, whole group maps without a capture step, and
/// a coalition round every three ticks, so many ticks wait for an assignment and both
/// flexibility counts change often. Seed 6 ends in 26 ticks with the two counts apart (3 and
/// 2), so a mix-up of them shows.
#[test]
fn small_faithful_scenario_sofm_is_identical_over_dds() {
    compare(
        "scenarios/small-faithful.toml",
        Case::SofmAgrmf,
        6,
        Duration::from_secs(300),
    );
}

/// The paper's full scenario: world, organizer, 33 pursuers and 9 evaders, 44 processes.
#[test]
fn paper_scenario_44_processes_matches_in_process() {
    compare(
        "scenarios/paper.toml",
        Case::SofmAgrmf,
        1,
        Duration::from_secs(900),
    );
}

/// Three datagrams in a hundred lost, every one: states, moves, inquiries, responses, maps
/// and discovery alike. The run takes longer and ends the same.
#[test]
fn small_scenario_is_identical_over_a_lossy_network() {
    compare_on(
        "scenarios/small.toml",
        Case::SofmAgrmf,
        3,
        Duration::from_secs(300),
        Network::Lossy(0.03),
        "process",
    );
}

/// The paper's 44 processes with one datagram in a hundred lost.
#[test]
fn paper_scenario_is_identical_over_a_lossy_network() {
    compare_on(
        "scenarios/paper.toml",
        Case::SofmAgrmf,
        1,
        Duration::from_secs(900),
        Network::Lossy(0.01),
        "process",
    );
}

/// The paper's nodes in four processes: the world, the organizer, one process hosting the 33
/// pursuer nodes and one hosting the 9 evader nodes, each process one DDS participant.
#[test]
fn paper_scenario_composed_layout_matches_in_process() {
    compare_on(
        "scenarios/paper.toml",
        Case::SofmAgrmf,
        1,
        Duration::from_secs(600),
        Network::Clean,
        "composed",
    );
}

/// The large scenario (1000 × 1000, 330 pursuers, 90 evaders) composed: the pursuer nodes in
/// two processes of 165 (one participant each; 330 in one exceed the open-file limit), the 90
/// evader nodes in a third, to the end with the in-process trajectory.
/// Ignored: the episode alone is 354 ticks of 420 agents over DDS, which on the 2 cores of CI
/// takes far longer than its budget; docs/BENCHMARKS.md ("Scale") has the command and the
/// figures.
#[test]
#[ignore = "minutes of 420 nodes over DDS: run by hand, docs/BENCHMARKS.md \"Scale\""]
fn large_scenario_composed_matches_in_process() {
    compare_on(
        "scenarios/large.toml",
        Case::Agrmf,
        1,
        Duration::from_secs(1800),
        Network::Large("165"),
        "composed",
    );
}

/// Every node in the world's process, on one participant.
#[test]
fn small_scenario_all_in_one_matches_in_process() {
    compare_on(
        "scenarios/small.toml",
        Case::Agrmf,
        4,
        Duration::from_secs(300),
        Network::Clean,
        "all-in-one",
    );
}

/// The composed layout does not wait for its own DDS links (see ros_node::pump); a lossy
/// network must still end in the same episode.
#[test]
fn small_scenario_composed_is_identical_over_a_lossy_network() {
    compare_on(
        "scenarios/small.toml",
        Case::SofmAgrmf,
        3,
        Duration::from_secs(300),
        Network::Lossy(0.03),
        "composed",
    );
}

/// The paper's experiment on one set of running nodes (`--cases`, `--episodes`): two cases
/// of three episodes each in the composed layout, the nodes resetting by message between
/// episodes. The result file is the `experiments paper` report, episode for episode the
/// in-process one: every seed's iterations, flexibility degrees, bound and trajectory hash.
#[test]
fn a_run_of_episodes_over_dds_is_the_in_process_experiment() {
    use experiments::paper::run_paper;
    use world::plan::RunPlan;
    let path = repo_root().join("scenarios/small.toml");
    let scenario = Scenario::load(&path).expect("shipped scenario");
    let base = Scenario {
        seed: 2,
        ..scenario.clone()
    };
    let plan = RunPlan::new(base, vec![Case::Agrmf, Case::SofmAgrmf], 3).expect("6 episodes");
    let want = run_paper(&plan, &|| {}).expect("in-process experiment");

    let dir = Scratch::new("episodes");
    let result = dir.path("result.json");
    let trace = dir.path("trace.jsonl");
    let (status, stdout, stderr) = run_scenario(
        &[
            "--scenario",
            path.to_str().unwrap(),
            "--seed",
            "2",
            "--cases",
            "AGRMF,SOFM+AGRMF",
            "--episodes",
            "3",
            "--layout",
            "composed",
            "--result",
            result.to_str().unwrap(),
            "--trace",
            trace.to_str().unwrap(),
        ],
        Duration::from_secs(600),
    );
    assert!(
        status.success(),
        "run_scenario.sh failed ({status}).\nstdout:\n{stdout}\nstderr:\n{stderr}"
    );
    let got = read_json(&result);
    let cases = got["cases"].as_array().expect("a paper report");
    assert_eq!(cases.len(), 2);
    for (got, want) in cases.iter().zip(&want.cases) {
        assert_eq!(got["case"], want.case.as_str());
        assert_eq!(
            got["episodes_detail"],
            serde_json::to_value(&want.episodes_detail).unwrap(),
            "{}",
            want.case
        );
        assert_eq!(got["mean_iterations"], want.mean_iterations);
        assert_eq!(got["captured_all"], want.captured_all);
    }
    let timing = got["timing"].as_array().expect("one timing per episode");
    assert_eq!(timing.len(), 6);
    assert!(timing.iter().all(|t| t["layout"] == "composed"));
    // The trace holds the six episodes one after another, each from its header.
    let text = std::fs::read_to_string(&trace).expect("trace written");
    let headers = text
        .lines()
        .filter(|l| serde_json::from_str::<serde_json::Value>(l).unwrap()["type"] == "episode")
        .count();
    assert_eq!(headers, 6, "one header per episode");
}
