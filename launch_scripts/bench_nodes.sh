#!/usr/bin/env bash
# Benchmarks the node system: runs an episode as separate ROS 2 processes (by default the
# paper's: world, organizer, 33 pursuers, 9 evaders; SOFM+AGRMF) a few times inside a private
# network namespace and prints launch to first tick, iterations per second over DDS next to
# the in-process runner on the same episode, tick and coalition-round latencies leg by leg,
# and CPU time and peak RSS per role. Figures only; docs/BENCHMARKS.md ("Node system") records
# them.
#
# Usage: launch_scripts/bench_nodes.sh [BENCH_NODES OPTIONS]
#   --runs N             episodes over DDS (default 3)
#   --scenario FILE      scenario (TOML); default: the paper's
#   --case NAME, --seed S
#   --json OUT.json      also write every figure as JSON
#   --keep DIR           keep every node's log and event stamps in DIR
#   --world-flags "..."  extra flags for the world (e.g. "--resend-ms 5")
#   --drop P             the namespace drops each incoming datagram with probability P
#                        (iptables; measures what loss costs)
#   --stagger-ms MS      pause between two process starts (default 0: all at once)
#   -h, --help           bench_nodes' own help
#
# Builds the release binaries first (cargo build --release). Needs root (ip netns); the
# namespace and whatever still runs in it are removed at the end, also on Ctrl-C.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
TARGET_DIR="${CARGO_TARGET_DIR:-$REPO/target}"

if [[ "$(id -u)" != 0 ]]; then
  printf 'bench_nodes.sh: needs root (ip netns): DDS must stay inside a private namespace\n' >&2
  exit 2
fi
cargo build --release --manifest-path "$REPO/Cargo.toml" -p pursuit -p experiments --bins >&2
exec bash "$REPO/launch_scripts/netns.sh" run -- \
  "$TARGET_DIR/release/bench_nodes" --bin-dir "$TARGET_DIR/release" "$@"
