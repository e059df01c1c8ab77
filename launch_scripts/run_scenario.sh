#!/usr/bin/env bash
# Runs an episode (or the paper's experiment: several episodes and cases on the same nodes) as
# ROS 2 nodes over DDS: the world, the organizer, and a node per pursuer and per evader of the
# scenario. By default each node is a process of its own (the paper's shape).
#
# Usage: launch_scripts/run_scenario.sh [OPTIONS]
#   --scenario FILE      scenario (TOML); default: the paper's setup built into the binaries
#   --case NAME          override the scenario's case (the paper's scenario has SOFM+AGRMF)
#   --seed S             override the scenario's seed
#   --episodes N         N episodes per case on seeds S..S+N-1, one after another on the same
#                        nodes (they reset by message); the result is then the
#                        `experiments paper` report of the run (default: 1)
#   --cases LIST         the cases to run in turn, comma-separated (e.g. AGRMF,SOFM+AGRMF)
#   --result OUT.json    where the world writes the result (default: in the log directory)
#   --trace TRACE.jsonl  where the world writes the trace (default: none)
#   --checkpoint FILE    the world writes its checkpoint there at every tick (world --checkpoint;
#                        docs/PROTOCOL.md "A world that restarts")
#   --deadline-ms MS     per-tick deadline of the world (default: the binaries' 2000)
#   --failover-after-ms MS  organizer failover, given to every node: a pursuer takes the
#                        organizer's role after MS ms of its silence (default: the scenario's
#                        organizer.failover_after_ms, 0 = none; docs/RELIABILITY.md)
#   --tick-period-ms MS  pace the run: MS of wall time per tick, so a person can watch it; the
#                        sim time on /clock advances MS per tick (default: the scenario's, 0 =
#                        as fast as the lockstep allows)
#   --use-sim-time       every node runs with `--ros-args -p use_sim_time:=true`: its clock
#                        (its /rosout stamps, the world's state stamps) is the sim time of
#                        /clock (default: the node's clock, wall time)
#   --linger-s S         the world stays S seconds after the result, so a late
#                        `ros2 topic echo /pursuit/result` still gets it (default: 2)
#   --join-timeout-s S   how long the nodes wait for each other at the start (default: 60)
#   --layout L           process (default: one process per node), composed (one process for
#                        all pursuers and one for all evaders, a node each on one DDS
#                        participant) or all-in-one (the world's process hosts every node)
#   --per-process N      with --layout composed: at most N nodes per agent process, so the
#                        pursuers (and the evaders) are split over several processes of N
#                        nodes each (default: all of a role in one). A process needs about 76
#                        open files per pursuer node: the large scenario's 330 do not fit one
#                        process under a limit of 20 000 (docs/BENCHMARKS.md, "Scale")
#   --log-dir DIR        one log file per process (default: a new directory under /tmp)
#   --record DIR         record every topic and /rosout (with --viz the visualizer's topics
#                        too) into the rosbag2 bag DIR (a new directory): the recorder (a
#                        process of its own) starts first, then the nodes, and the world holds
#                        the episode until the recorder has matched every node's writers and
#                        heard every hello; it stops a second after the result (docs/BAGS.md)
#   --record-hosted DIR  the same with the recorder hosted in the world's process (`world
#                        --record`, a node on the world's DDS participant), which costs the run
#                        less; RustDDS 0.15.1 can hang that process as it makes the recorder's
#                        readers (docs/UPSTREAM.md), so it is not the default. Not with --secure
#                        (the world's enclave may read only the world's topics)
#   --viz                also start the visualizer node, which publishes the episode for RViz2
#                        and Foxglove (/pursuit/markers, /pursuit/map, /pursuit/payoff/group_<k>,
#                        /tf_static; rviz/pursuit.rviz, docs/RUNNING.md)
#   --viz-linger S       the visualizer stays S seconds after the result (default 0), still
#                        serving the last picture to viewers; the script waits for it
#   --netns              run every process in a private network namespace (root only), so no
#                        DDS traffic leaves this machine; the namespace is deleted at the end
#   --hosts N            like --netns, but over N "hosts": namespaces joined by Ethernet links
#                        (veth) to one switch (a bridge), discovery by multicast across them:
#                        2 = world and organizer | the agents; 3 = world and organizer |
#                        the pursuers | the evaders (recorder and visualizer beside the world)
#   --link-loss P        with --hosts: each host drops every datagram arriving on its link with
#                        probability P (iptables); the episode is the same, only slower
#   --secure             DDS Security: every process authenticated by its own identity,
#                        allowed exactly its nodes' topics, its traffic encrypted
#                        (ROS_SECURITY_ENABLE=true, ROS_SECURITY_STRATEGY=Enforce, the enclave
#                        /pursuit/<process> of a keystore made by launch_scripts/keystore.sh in
#                        the log directory; docs/RUNNING.md "Secured runs")
#   --keystore DIR       with --secure: the keystore to use, made there first if DIR is
#                        missing or empty
#   --debug              use the debug build instead of the release build
#   -h, --help           this text
#
# Builds the binaries (cargo build --release) when they are missing or older than the sources.
# The world's progress is shown on stderr; the result JSON is printed at the end. Every child is
# stopped on exit, error or Ctrl-C. Exit status: the world's (0 when the episode ran to its end),
# 2 for bad options.
set -uo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
BINS=(world organizer pursuer evader)

usage() { sed -n '2,/^set -uo/{/^set -uo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}"; }
die() {
  printf 'run_scenario.sh: %s\n' "$*" >&2
  exit 2
}

SCENARIO="" CASE="" SEED="" EPISODES="" CASES="" TICK_PERIOD="" LINGER=2 RESULT="" TRACE="" CHECKPOINT="" DEADLINE="" FAILOVER="" JOIN="" LOG_DIR="" NETNS=0 PROFILE=release
LAYOUT=process VIZ=0 VIZ_LINGER="" RECORD="" HOSTED=0 HOSTS=1 LINK_LOSS="" ROS_TAIL=() SECURE=0 KEYSTORE="" PER_PROCESS=
while (($#)); do
  case "$1" in
  --scenario | --case | --seed | --episodes | --cases | --tick-period-ms | --linger-s | --result | --trace | --checkpoint | --deadline-ms | --failover-after-ms | --join-timeout-s | --log-dir | --layout | --viz-linger | --record | --record-hosted | --hosts | --link-loss | --keystore | --per-process)
    (($# >= 2)) || die "$1 needs a value"
    case "$1" in
    --scenario) SCENARIO="$2" ;;
    --case) CASE="$2" ;;
    --seed) SEED="$2" ;;
    --episodes) EPISODES="$2" ;;
    --cases) CASES="$2" ;;
    --tick-period-ms) TICK_PERIOD="$2" ;;
    --linger-s) LINGER="$2" ;;
    --result) RESULT="$2" ;;
    --trace) TRACE="$2" ;;
    --checkpoint) CHECKPOINT="$2" ;;
    --deadline-ms) DEADLINE="$2" ;;
    --failover-after-ms) FAILOVER="$2" ;;
    --join-timeout-s) JOIN="$2" ;;
    --log-dir) LOG_DIR="$2" ;;
    --layout) LAYOUT="$2" ;;
    --keystore) KEYSTORE="$2" ;;
    --viz-linger) VIZ=1 && VIZ_LINGER="$2" ;;
    --record) RECORD="$2" ;;
    --record-hosted) RECORD="$2" && HOSTED=1 ;;
    --hosts) HOSTS="$2" && NETNS=1 ;;
    --link-loss) LINK_LOSS="$2" ;;
    --per-process) PER_PROCESS="$2" ;;
    esac
    shift 2
    ;;
  --netns) NETNS=1 && shift ;;
  --secure) SECURE=1 && shift ;;
  --viz) VIZ=1 && shift ;;
  --use-sim-time) ROS_TAIL=(--ros-args -p use_sim_time:=true) && shift ;;
  --debug) PROFILE=debug && shift ;;
  -h | --help) usage && exit 0 ;;
  *) die "unknown option $1 (see --help)" ;;
  esac
done
[[ -z "$SCENARIO" || -f "$SCENARIO" ]] || die "no scenario file $SCENARIO"
[[ -z "$SEED" || "$SEED" =~ ^[0-9]+$ ]] || die "--seed must be a non-negative integer"
[[ -z "$EPISODES" || "$EPISODES" =~ ^[1-9][0-9]*$ ]] || die "--episodes must be a positive integer"
[[ -z "$TICK_PERIOD" || "$TICK_PERIOD" =~ ^[0-9]+$ ]] || die "--tick-period-ms must be a non-negative integer"
[[ "$LINGER" =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "--linger-s must be a non-negative number"
[[ "$LAYOUT" =~ ^(process|composed|all-in-one)$ ]] || die "--layout must be process, composed or all-in-one"
[[ -z "$PER_PROCESS" || "$PER_PROCESS" =~ ^[1-9][0-9]*$ ]] || die "--per-process must be a positive integer"
[[ -z "$PER_PROCESS" || "$LAYOUT" == composed ]] || die "--per-process needs --layout composed"
[[ "$HOSTS" =~ ^[1-3]$ ]] || die "--hosts must be 1, 2 or 3"
[[ "$HOSTS" == 1 || "$LAYOUT" != all-in-one ]] || die "--layout all-in-one is one process: it cannot span --hosts $HOSTS"
if [[ -n "$LINK_LOSS" ]]; then
  [[ "$LINK_LOSS" =~ ^0?\.[0-9]+$|^0$ ]] || die "--link-loss must be a probability in [0, 1)"
  ((HOSTS > 1)) || die "--link-loss needs --hosts 2 or 3 (it drops on the links between hosts)"
fi
[[ -z "$VIZ_LINGER" || "$VIZ_LINGER" =~ ^[0-9]+(\.[0-9]+)?$ ]] || die "--viz-linger must be a number of seconds"
((VIZ)) && BINS+=(visualizer)
if [[ -n "$RECORD" ]]; then
  [[ -e "$RECORD" && -n "$(ls -A "$RECORD" 2>/dev/null)" ]] &&
    die "--record $RECORD exists and is not empty; a bag is written into a new directory"
  # A secured world may read only its own topics; a recorder of its own has its enclave.
  ((SECURE && HOSTED)) && die "--record-hosted cannot be --secure (the world's enclave may read only its topics); use --record"
  ((HOSTED)) || BINS+=(recorder)
fi
[[ -z "$KEYSTORE" ]] || ((SECURE)) || die "--keystore needs --secure"
if ((NETNS)) && [[ "$(id -u)" != 0 ]]; then
  die "--netns needs root (ip netns); run as root or without --netns"
fi

# --- build -------------------------------------------------------------------------------
TARGET_DIR="${CARGO_TARGET_DIR:-$REPO/target}"
BIN_DIR="$TARGET_DIR/$PROFILE"
needs_build() {
  local b newest
  for b in "${BINS[@]}"; do
    [[ -x "$BIN_DIR/$b" ]] || return 0
  done
  # Any source, manifest or message definition newer than the oldest binary.
  newest="$(cd "$REPO" && find Cargo.toml Cargo.lock msgs world organizer pursuer evader nodes \
    ros_node ros_std_msgs viz bag \( -name '*.rs' -o -name '*.toml' -o -name '*.msg' \) \
    -newer "$BIN_DIR/$(oldest_bin)" -print -quit 2>/dev/null)"
  [[ -n "$newest" ]]
}
oldest_bin() { (cd "$BIN_DIR" && ls -tr "${BINS[@]}" | head -n1); }
if needs_build; then
  printf 'run_scenario.sh: building the node binaries (%s)\n' "$PROFILE" >&2
  build=(cargo build --manifest-path "$REPO/Cargo.toml" -p pursuit)
  [[ "$PROFILE" == release ]] && build+=(--release)
  for b in "${BINS[@]}"; do build+=(--bin "$b"); done
  "${build[@]}" >&2 || die "build failed"
fi

# --- what to run -------------------------------------------------------------------------
COMMON=()
[[ -n "$SCENARIO" ]] && COMMON+=(--scenario "$(cd "$(dirname "$SCENARIO")" && pwd)/$(basename "$SCENARIO")")
[[ -n "$CASE" ]] && COMMON+=(--case "$CASE")
[[ -n "$SEED" ]] && COMMON+=(--seed "$SEED")
[[ -n "$EPISODES" ]] && COMMON+=(--episodes "$EPISODES")
[[ -n "$CASES" ]] && COMMON+=(--cases "$CASES")
[[ -n "$DEADLINE" ]] && COMMON+=(--deadline-ms "$DEADLINE")
[[ -n "$FAILOVER" ]] && COMMON+=(--failover-after-ms "$FAILOVER")
[[ -n "$JOIN" ]] && COMMON+=(--join-timeout-s "$JOIN")

COUNTS="$("$BIN_DIR/world" "${COMMON[@]}" --print-agents)" || exit 2
read -r PURSUERS EVADERS <<<"$COUNTS"
[[ "$PURSUERS" =~ ^[0-9]+$ && "$EVADERS" =~ ^[0-9]+$ ]] || die "cannot read the agent counts ($COUNTS)"

if [[ -z "$LOG_DIR" ]]; then
  LOG_DIR="$(mktemp -d /tmp/pursuit-run.XXXXXX)"
else
  mkdir -p "$LOG_DIR" || die "cannot create $LOG_DIR"
fi
[[ -n "$RESULT" ]] || RESULT="$LOG_DIR/result.json"
if ((SECURE)); then
  [[ -n "$KEYSTORE" ]] || KEYSTORE="$LOG_DIR/keystore"
  if [[ ! -d "$KEYSTORE/enclaves" ]]; then
    bash "$REPO/launch_scripts/keystore.sh" "$KEYSTORE" --pursuers "$PURSUERS" --evaders "$EVADERS" ||
      die "cannot make the keystore $KEYSTORE"
  fi
  KEYSTORE="$(cd "$KEYSTORE" && pwd)"
  # ROS 2's variables; each process gets its enclave by ROS_SECURITY_ENCLAVE_OVERRIDE (start).
  export ROS_SECURITY_ENABLE=true ROS_SECURITY_STRATEGY=Enforce ROS_SECURITY_KEYSTORE="$KEYSTORE"
  printf 'run_scenario.sh: secured with the keystore %s\n' "$KEYSTORE" >&2
fi
# enclave NAME CMD...: CMD (a command or a function) with NAME's enclave (/pursuit/NAME) when
# the run is secured.
enclave() {
  local name="$1"
  shift
  if ((SECURE)); then
    (
      export ROS_SECURITY_ENCLAVE_OVERRIDE="/pursuit/$name"
      "$@"
    )
  else
    "$@"
  fi
}
WORLD_ARGS=(--result "$RESULT" --layout "$LAYOUT" --linger-s "$LINGER")
[[ -n "$TICK_PERIOD" ]] && WORLD_ARGS+=(--tick-period-ms "$TICK_PERIOD")
[[ -n "$PER_PROCESS" ]] && WORLD_ARGS+=(--per-process "$PER_PROCESS")
[[ -n "$TRACE" ]] && WORLD_ARGS+=(--trace "$TRACE")
[[ -n "$CHECKPOINT" ]] && WORLD_ARGS+=(--checkpoint "$CHECKPOINT")
if [[ -n "$RECORD" ]] && ! ((HOSTED)); then
  # The world holds the episode (its nodes and endpoints up, nothing sent) until the recorder
  # has matched the writers of every node, whichever process hosts them: with all-in-one the
  # world's own process hosts them all, so it cannot simply start after the match.
  rm -f "$LOG_DIR/recorder.ready" "$LOG_DIR/recorder.matched"
  WORLD_ARGS+=(--hold-until "$LOG_DIR/recorder.matched")
elif [[ -n "$RECORD" ]]; then
  # The world's process hosts the recorder and holds the episode for its matches itself.
  WORLD_ARGS+=(--record "$RECORD")
  ((VIZ)) && WORLD_ARGS+=(--record-viz)
fi

# --- children and cleanup ----------------------------------------------------------------
# Each child runs in its own process group (job control), so stopping a group also stops
# whatever it started.
set -m
CHILDREN=()
cleanup() {
  local pid i alive
  for pid in "${CHILDREN[@]}"; do kill -TERM -- "-$pid" 2>/dev/null; done
  for ((i = 0; i < 30; i++)); do
    alive=0
    for pid in "${CHILDREN[@]}"; do kill -0 -- "-$pid" 2>/dev/null && alive=1; done
    ((alive)) || break
    sleep 0.1
  done
  for pid in "${CHILDREN[@]}"; do kill -KILL -- "-$pid" 2>/dev/null; done
  CHILDREN=()
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# HOST_NS[i]: the namespace of host i (0: the world's); empty without --netns.
HOST_NS=()
if ((NETNS)); then
  if [[ -f "$REPO/launch_scripts/netns.sh" ]]; then
    # shellcheck source=netns.sh
    source "$REPO/launch_scripts/netns.sh"
    # Keeps our EXIT trap and deletes the namespaces after it.
    if ((HOSTS > 1)); then
      pursuit_hosts_create "$HOSTS" || die "cannot create $HOSTS hosts"
      [[ -z "$LINK_LOSS" ]] || pursuit_hosts_drop "$LINK_LOSS" || die "cannot drop on the links (iptables)"
      HOST_NS=("${PURSUIT_HOSTS[@]}")
    else
      pursuit_netns_create || die "cannot create a network namespace"
      HOST_NS=("$PURSUIT_NETNS_NAME")
    fi
  else
    ((HOSTS == 1)) || die "--hosts needs launch_scripts/netns.sh"
    NS="pursuit-run-$$"
    ip netns add "$NS" || die "cannot create network namespace $NS"
    trap 'cleanup; ip netns del "$NS" 2>/dev/null' EXIT
    ip netns exec "$NS" ip link set lo up &&
      ip netns exec "$NS" ip link set lo multicast on &&
      ip netns exec "$NS" ip route add 224.0.0.0/4 dev lo || die "cannot configure $NS"
    HOST_NS=("$NS")
  fi
  printf 'run_scenario.sh: network namespace(s) %s\n' "${HOST_NS[*]}" >&2
elif [[ "${ROS_LOCALHOST_ONLY:-}" != 1 && "${ROS_AUTOMATIC_DISCOVERY_RANGE:-}" != LOCALHOST ]]; then
  printf 'run_scenario.sh: warning: DDS traffic may leave this machine; use --netns, or set ROS_LOCALHOST_ONLY=1\n' >&2
fi

on_host() { # on_host H CMD...: runs CMD on host H (0: the world's, 1: the pursuers', 2: the evaders')
  local h="$1"
  shift
  ((h < HOSTS)) || h=$((HOSTS - 1))
  if ((${#HOST_NS[@]})); then
    ip netns exec "${HOST_NS[$h]}" "$@"
  else
    "$@"
  fi
}
# supervised NAME CMD...: runs CMD, and again (twice at most) when it ends with status 75: a
# node whose start stalled gives up with it (ros_node::startup), and a new start goes through.
supervised() {
  local name="$1" attempt rc
  shift
  for attempt in 1 2 3; do
    "$@"
    rc=$?
    ((rc == 75 && attempt < 3)) || return "$rc"
    printf 'run_scenario.sh: %s stalled at start-up; starting it again\n' "$name" >&2
  done
}
start() { # start H NAME CMD...: runs CMD on host H in the background, its output in NAME.log
  local host="$1" name="$2"
  shift 2
  supervised "$name" enclave "$name" on_host "$host" "$@" "${ROS_TAIL[@]}" >"$LOG_DIR/$name.log" 2>&1 &
  CHILDREN+=("$!")
}

# start_composed H ROLE COUNT: ROLE's COUNT nodes on host H, in one process (log ROLEs.log)
# or, with --per-process N, in processes of N nodes (ROLEs_0.log, ROLEs_1.log, ...).
start_composed() {
  local host="$1" role="$2" count="$3" per first last part=0
  ((count > 0)) || return 0
  per="${PER_PROCESS:-$count}"
  if ((per >= count)); then
    start "$host" "${role}s" "$BIN_DIR/$role" --ids "0-$((count - 1))" "${COMMON[@]}"
    return 0
  fi
  for ((first = 0; first < count; first += per)); do
    last=$((first + per - 1 < count - 1 ? first + per - 1 : count - 1))
    start "$host" "${role}s_$part" "$BIN_DIR/$role" --ids "$first-$last" "${COMMON[@]}"
    part=$((part + 1))
  done
}

printf 'run_scenario.sh: %s pursuers, %s evaders; logs in %s\n' "$PURSUERS" "$EVADERS" "$LOG_DIR" >&2
RECORDER_PID=""
[[ -n "$RECORD" ]] && ((HOSTED)) && printf 'run_scenario.sh: recording into %s (in the world'"'"'s process)\n' "$RECORD" >&2
if [[ -n "$RECORD" ]] && ! ((HOSTED)); then
  # The recorder is given the episode's scenario, case and seed and listens before any node
  # starts (a participant that discovers the others late would miss what they sent before).
  REC_ARGS=(--output "$RECORD" --ready-file "$LOG_DIR/recorder.ready" --matched-file "$LOG_DIR/recorder.matched")
  ((VIZ)) && REC_ARGS+=(--viz)
  start 0 recorder "$BIN_DIR/recorder" "${COMMON[@]}" "${REC_ARGS[@]}"
  RECORDER_PID="${CHILDREN[-1]}"
  for ((i = 0; i < 300; i++)); do
    [[ -f "$LOG_DIR/recorder.ready" ]] && break
    kill -0 "$RECORDER_PID" 2>/dev/null || die "the recorder exited before it was ready: $(tail -n1 "$LOG_DIR/recorder.log")"
    sleep 0.1
  done
  [[ -f "$LOG_DIR/recorder.ready" ]] || die "the recorder was not ready after 30 s (log: $LOG_DIR/recorder.log)"
  printf 'run_scenario.sh: recording into %s\n' "$RECORD" >&2
fi
# The visualizer first, so that it is listening by the first state and the first round.
if ((VIZ)); then
  VIZ_ARGS=()
  [[ -n "$VIZ_LINGER" ]] && VIZ_ARGS+=(--linger-s "$VIZ_LINGER")
  start 0 visualizer "$BIN_DIR/visualizer" "${COMMON[@]}" "${VIZ_ARGS[@]}"
  VIZ_PID="${CHILDREN[-1]}"
fi
# The world's log is also followed on stderr (its progress lines).
WORLD_ENCLAVE=world
[[ "$LAYOUT" == all-in-one ]] && WORLD_ENCLAVE=all_in_one
supervised world enclave "$WORLD_ENCLAVE" on_host 0 "$BIN_DIR/world" "${COMMON[@]}" "${WORLD_ARGS[@]}" "${ROS_TAIL[@]}" 2> >(tee "$LOG_DIR/world.log" >&2) &
WORLD_PID=$!
CHILDREN+=("$WORLD_PID")
case "$LAYOUT" in
process)
  start 0 organizer "$BIN_DIR/organizer" "${COMMON[@]}"
  for ((i = 0; i < PURSUERS; i++)); do start 1 "pursuer_$i" "$BIN_DIR/pursuer" --id "$i" "${COMMON[@]}"; done
  for ((i = 0; i < EVADERS; i++)); do start 2 "evader_$i" "$BIN_DIR/evader" --id "$i" "${COMMON[@]}"; done
  ;;
composed)
  start 0 organizer "$BIN_DIR/organizer" "${COMMON[@]}"
  start_composed 1 pursuer "$PURSUERS"
  start_composed 2 evader "$EVADERS"
  ;;
all-in-one) ;; # the world's process hosts them all
esac

wait "$WORLD_PID"
STATUS=$?
RESTARTED="$(grep -l 'stalled at start-up; starting it again' "$LOG_DIR"/*.log 2>/dev/null | xargs -r -n1 basename | sed 's/\.log$//' | tr '\n' ' ')"
[[ -z "$RESTARTED" ]] || printf 'run_scenario.sh: started again after a stalled start: %s\n' "$RESTARTED" >&2
# What crossed the links: every host must have received (discovery at least) from the others.
((HOSTS > 1)) && printf 'run_scenario.sh: datagrams received on each host'"'"'s link: %s\n' "$(pursuit_hosts_rx)" >&2
if [[ -n "$RECORDER_PID" ]]; then
  # It stops by itself a moment after the result; a failed run has none, so it is told to
  # stop (SIGINT finishes the bag too). The signal goes to its process group (set -m): the
  # PID is the job's shell, which would not pass it on. One that still runs 10 s after that
  # is stuck and is killed.
  for ((i = 0; i < 150; i++)); do
    kill -0 "$RECORDER_PID" 2>/dev/null || break
    ((STATUS != 0 && i == 0)) && kill -INT -- "-$RECORDER_PID" 2>/dev/null
    ((i == 50)) && kill -INT -- "-$RECORDER_PID" 2>/dev/null
    sleep 0.1
  done
  if kill -0 "$RECORDER_PID" 2>/dev/null; then
    printf 'run_scenario.sh: the recorder did not stop within 10 s of SIGINT; killing it\n' >&2
    kill -KILL -- "-$RECORDER_PID" 2>/dev/null
  fi
  wait "$RECORDER_PID"
  REC_STATUS=$?
  if ((REC_STATUS != 0)); then
    printf 'run_scenario.sh: the recorder exited with status %s: %s\n' "$REC_STATUS" "$(tail -n1 "$LOG_DIR/recorder.log")" >&2
    ((STATUS == 0)) && STATUS=1
  else
    printf 'run_scenario.sh: %s\n' "$(grep -o 'stopped by .*' "$LOG_DIR/recorder.log" | tail -n1)" >&2
  fi
fi
if [[ -n "$RECORD" ]] && ((HOSTED)); then
  printf 'run_scenario.sh: %s\n' "$(grep -o 'stopped by .*' "$LOG_DIR/world.log" | tail -n1)" >&2
fi
if ((STATUS == 0)); then
  # The agents exit on the final state; give them a moment before the cleanup stops them.
  for ((i = 0; i < 20; i++)); do
    alive=0
    for pid in "${CHILDREN[@]}"; do
      [[ "$pid" == "$WORLD_PID" || "$pid" == "${VIZ_PID:-}" || "$pid" == "$RECORDER_PID" ]] && continue
      kill -0 "$pid" 2>/dev/null && alive=1
    done
    ((alive)) || break
    sleep 0.1
  done
  if ((VIZ)) && [[ -n "$VIZ_LINGER" ]]; then
    printf 'run_scenario.sh: the visualizer stays %s s\n' "$VIZ_LINGER" >&2
    wait "$VIZ_PID"
  fi
  cat "$RESULT"
else
  printf 'run_scenario.sh: the world exited with status %s; node logs in %s\n' "$STATUS" "$LOG_DIR" >&2
  grep -l -E '\[(ERROR|WARN)\]' "$LOG_DIR"/*.log 2>/dev/null | head -n 5 | while read -r f; do
    printf '  %s: %s\n' "$(basename "$f")" "$(grep -E '\[(ERROR|WARN)\]' "$f" | tail -n1)" >&2
  done
fi
exit "$STATUS"
