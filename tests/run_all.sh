#!/usr/bin/env bash
# The whole test suite, as CI runs it (`.ci/run`): prepares what it needs on a fresh Debian
# machine (cmake, a Python venv with rclpy from PyPI, pursuit_msgs built for rclpy), builds the
# release binaries, checks formatting and lints, then runs every test — unit, property,
# in-process and the multi-process ROS 2 tests (each inside its own network namespace).
# Idempotent: a second run reuses the venv and the builds.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
export CARGO_TERM_COLOR="${CARGO_TERM_COLOR:-never}"

step() { printf '\n==> %s\n' "$*"; }

step "ROS 2 environment (venv, pursuit_msgs for rclpy)"
bash launch_scripts/setup_ros_env.sh

step "release build of every binary"
cargo build --release --workspace --bins

step "colcon build of pursuit_msgs and pursuit (the ROS 2 packages), install space checks"
bash launch_scripts/colcon_build.sh

step "formatting and lints"
cargo fmt --all -- --check
cargo clippy --release --workspace --all-targets -- -D warnings

step "rclpy fixtures and helper self test (inside a private network namespace)"
mkdir -p target
launch_scripts/netns.sh run -- bash -c 'source launch_scripts/ros_env.sh && python tests/ros/cdr_fixture.py --output target/cdr_fixture.json && python tests/ros/std_cdr_fixture.py --output target/std_cdr_fixture.json && python tests/ros/type_hashes.py --output target/type_hashes.json'
export PURSUIT_CDR_FIXTURE="$PWD/target/cdr_fixture.json"
export PURSUIT_STD_CDR_FIXTURE="$PWD/target/std_cdr_fixture.json"
export PURSUIT_TYPE_HASH_FIXTURE="$PWD/target/type_hashes.json"
bash tests/ros/selftest.sh

step "test tools (iptables, for the lossy-network tests)"
if ! command -v iptables >/dev/null 2>&1; then
  [[ "$(id -u)" == 0 ]] || { echo "run_all.sh: iptables is missing and this is not root" >&2; exit 1; }
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends iptables >/dev/null
fi
iptables --version

step "tests"
# A node whose start stalls prints every thread's backtrace (gdb, when the machine has it)
# before it ends and is started again (ros_node::startup): the diagnosis of a rare stall.
export PURSUIT_STALL_BACKTRACES=1
cargo test --release --workspace -- --test-threads=1
