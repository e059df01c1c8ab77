#!/usr/bin/env bash
# Checks the rclpy helpers against fake_world.py, all inside one private network namespace:
# graph_probe finds the node and every topic, param_probe reads its parameters, echo_all
# records the episode up to the finished state and the latched result, and cdr_fixture runs.
# Needs the environment of launch_scripts/setup_ros_env.sh. Prints "N passed, M failed".
set -uo pipefail

HERE="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
REPO="$(cd "$HERE/../.." && pwd)"

if [[ -z "${PURSUIT_NETNS:-}" ]]; then
  exec "$REPO/launch_scripts/netns.sh" run -- "${BASH_SOURCE[0]}" "$@"
fi

# shellcheck source=launch_scripts/ros_env.sh
source "$REPO/launch_scripts/ros_env.sh"
WORK="$(mktemp -d)"
PIDS=()
cleanup() {
  local p
  for p in "${PIDS[@]}"; do kill "$p" 2>/dev/null; done
  rm -rf "$WORK"
}
trap cleanup EXIT

passed=0
failed=0
# check NAME FILE EXPR: EXPR is Python on j, the parsed FILE (a list of records for .jsonl).
check() {
  local name="$1" file="$2" expr="$3"
  if python - "$file" "$expr" <<'EOF'; then
import json, sys
path, expr = sys.argv[1], sys.argv[2]
with open(path) as f:
    text = f.read()
j = [json.loads(l) for l in text.splitlines() if l.strip()] if path.endswith(".jsonl") else json.loads(text)
sys.exit(0 if eval(expr) else 1)
EOF
    echo "ok   $name"
    passed=$((passed + 1))
  else
    echo "FAIL $name (see $file)"
    cp "$file" "/tmp/selftest-$(basename "$file")" 2>/dev/null
    failed=$((failed + 1))
  fi
}

python "$HERE/fake_world.py" --namespace /pursuit_test --ticks 25 --hold 20 &
PIDS+=($!)
python "$HERE/echo_all.py" --namespace /pursuit_test --duration 40 --linger 1.5 --require-finished \
  --output "$WORK/echo.jsonl" 2>"$WORK/echo.summary" &
ECHO_PID=$!
PIDS+=("$ECHO_PID")

python "$HERE/graph_probe.py" --node /pursuit_test/world --all-topics --namespace /pursuit_test \
  --min-publishers 1 --timeout 20 --output "$WORK/graph.json"
check "graph_probe sees the node and all topics" "$WORK/graph.json" \
  'j["ok"] and "/pursuit_test/world" in j["nodes"] and j["topics"]["/pursuit_test/pursuit/world_state"]["types"] == ["pursuit_msgs/msg/WorldState"]'

python "$HERE/graph_probe.py" --node /pursuit_test/nobody --timeout 1 --output "$WORK/graph_missing.json"
check "graph_probe reports a missing node" "$WORK/graph_missing.json" \
  'not j["ok"] and j["missing_nodes"] == ["/pursuit_test/nobody"]'

python "$HERE/param_probe.py" --node /pursuit_test/world --output "$WORK/params.json"
check "param_probe lists and reads parameters" "$WORK/params.json" \
  'j["ok"] and j["parameters"]["seed"] == {"type": "integer", "value": 7} and j["parameters"]["expected_pursuers"]["value"] == [0, 1, 2]'

wait "$ECHO_PID"
echo_rc=$?
[[ $echo_rc == 0 ]] || echo "echo_all exited $echo_rc: $(cat "$WORK/echo.summary")"
check "echo_all records the episode to the finished state" "$WORK/echo.jsonl" \
  'any(r["topic"].endswith("/world_state") and r["msg"]["finished"] for r in j) and sum(r["type"].endswith("/WorldState") for r in j) == 25'
# The counts come from the sources of truth: the topic table and the message definitions.
TOPICS="$(python -c 'import json, sys; print(len(json.load(open(sys.argv[1]))))' "$HERE/topics.json")"
MESSAGES="$(find "$REPO/msgs/msg" -name '*.msg' | wc -l)"
check "echo_all records the latched result and every topic" "$WORK/echo.jsonl" \
  'len({r["topic"] for r in j}) == '"$TOPICS"' and any(r["type"] == "pursuit_msgs/msg/EpisodeResult" and r["msg"]["seed"] == 2024 for r in j)'
check "echo_all turns arrays into lists" "$WORK/echo.jsonl" \
  'next(r for r in j if r["type"].endswith("/PayoffMap"))["msg"]["values"] == [0.5, -1.25, 0.0, 3.0, 0.125, 100.0]'

python "$HERE/cdr_fixture.py" --output "$WORK/cdr.json" 2>/dev/null
check "cdr_fixture covers every message" "$WORK/cdr.json" \
  'len({s["name"] for s in j["samples"]}) == '"$MESSAGES"' and all(s["cdr_hex"].startswith("00010000") for s in j["samples"])'

echo "selftest: $passed passed, $failed failed"
((failed == 0))
