#!/usr/bin/env bash
# What recording costs: runs the same episode over DDS (launch_scripts/run_scenario.sh
# --netns, a fresh namespace per run) alternately without and with --record-hosted (the
# recorder hosted in the world's process; with --standalone also with --record, the recorder
# as a process of its own), and prints each run's iterations per second after the
# first tick (the world's timing.ticks_per_s), its join time, the bag's messages and size, and
# CPU times, which the machine's load does not change: the whole run's (every process of it,
# from the kernel's accounting of the script's children) in total and per tick, the world's
# process (its `cpu:` line), and for recorded runs the recording's own share. Then the medians
# of each kind. Runs alternate so that a noisy stretch of the machine hits every kind alike.
# Figures only; docs/BENCHMARKS.md ("Recording") records them.
#
# Usage: launch_scripts/bench_record.sh [--runs N] [--standalone] [run_scenario options]
#   --runs N          runs of each kind (default 5)
#   --standalone      a third kind: the recorder as a process of its own
#   other options     passed to run_scenario.sh (default: the paper's scenario, SOFM+AGRMF, seed 1)
#
# Needs root (network namespaces). Builds what is missing through run_scenario.sh.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUNS=5
STANDALONE=0
PASS=()
while (($#)); do
  case "$1" in
  --standalone) STANDALONE=1 && shift ;;
  --runs)
    (($# >= 2)) || { echo "bench_record.sh: --runs needs a value" >&2; exit 2; }
    [[ "$2" =~ ^[1-9][0-9]*$ ]] || { echo "bench_record.sh: --runs must be a positive integer" >&2; exit 2; }
    RUNS="$2"
    shift 2
    ;;
  -h | --help) sed -n '2,/^set -euo/{/^set -euo/d;s/^# \{0,1\}//;p}' "${BASH_SOURCE[0]}" && exit 0 ;;
  *) PASS+=("$1") && shift ;;
  esac
done
[[ "$(id -u)" == 0 ]] || { echo "bench_record.sh: needs root (ip netns)" >&2; exit 2; }
((${#PASS[@]})) || PASS=(--case SOFM+AGRMF --seed 1)

WORK="$(mktemp -d /tmp/pursuit-bench-record.XXXXXX)"
trap 'rm -rf "$WORK"' EXIT

field() { python3 -c 'import json,sys; t=json.load(open(sys.argv[1]))["timing"]; v=t[sys.argv[2]]; print("null" if v is None else round(v, 3))' "$1" "$2"; }

KINDS=(plain recorded)
((STANDALONE)) && KINDS+=(standalone)
declare -A TPS RUN_CPU PER_TICK WORLD_CPU
# The CPU time of a command and everything it waited for (RUSAGE_CHILDREN), in ms.
timed() { python3 -c 'import resource,subprocess,sys
rc = subprocess.call(sys.argv[2:], stdout=subprocess.DEVNULL, stderr=open(sys.argv[1], "w"))
u = resource.getrusage(resource.RUSAGE_CHILDREN)
print(round((u.ru_utime + u.ru_stime) * 1e3, 1)); sys.exit(rc)' "$@"; }
printf '%-10s %3s %9s %7s %6s %8s %8s %10s %8s %10s %8s %7s\n' kind run "ticks/s" "join s" ticks messages "bag KiB" "run CPU ms" "ms/tick" "world ms" "rec ms" "us/msg"
for ((r = 1; r <= RUNS; r++)); do
  for kind in "${KINDS[@]}"; do
    out="$WORK/$kind-$r"
    mkdir -p "$out"
    extra=()
    [[ "$kind" == recorded ]] && extra=(--record-hosted "$out/bag")
    [[ "$kind" == standalone ]] && extra=(--record "$out/bag")
    if ! run_ms="$(timed "$out/stderr" bash "$REPO/launch_scripts/run_scenario.sh" --netns "${PASS[@]}" \
      --result "$out/result.json" --log-dir "$out/logs" "${extra[@]}")"; then
      echo "bench_record.sh: run $r ($kind) failed: $(tail -n1 "$out/stderr")" >&2
      exit 1
    fi
    tps="$(field "$out/result.json" ticks_per_s)"
    join="$(field "$out/result.json" join_s)"
    ticks="$(python3 -c 'import json,sys; print(json.load(open(sys.argv[1]))["iterations"])' "$out/result.json")"
    per_tick="$(python3 -c 'import sys; print(round(float(sys.argv[1]) / max(int(sys.argv[2]), 1), 1))' "$run_ms" "$ticks")"
    wline="$(grep -o 'cpu: .*' "$out/logs/world.log" | tail -n1)"
    world="$(sed -n 's/.*total_ms=\([0-9.]*\).*/\1/p' <<<"$wline")"
    msgs="-" kib="-" rec="-" per="-"
    if [[ "$kind" != plain ]]; then
      msgs="$(python3 -c 'import sys,re; print(re.search(r"message_count: (\d+)", open(sys.argv[1]).read()).group(1))' "$out/bag/metadata.yaml")"
      kib="$(du -k "$out/bag" | tail -n1 | cut -f1)"
    fi
    if [[ "$kind" == standalone ]]; then
      # The recorder's whole process.
      line="$(grep -o 'cpu: .*' "$out/logs/recorder.log" | tail -n1)"
      rec="$(sed -n 's/.*total_ms=\([0-9.]*\).*/\1/p' <<<"$line")"
      per="$(sed -n 's/.*us_per_message=\([0-9.]*\).*/\1/p' <<<"$line")"
    elif [[ "$kind" == recorded ]]; then
      # The hosted recorder's own thread time is not apart from the world's (one runtime):
      # its share is the world's process against the plain runs' (see the medians).
      rec="$(sed -n 's/.*serialize_ms=\([0-9.]*\) write_ms=\([0-9.]*\) finish_ms=\([0-9.]*\).*/\1+\2+\3/p' <<<"$wline")"
    fi
    TPS[$kind]+="$tps " RUN_CPU[$kind]+="$run_ms " PER_TICK[$kind]+="$per_tick " WORLD_CPU[$kind]+="$world "
    printf '%-10s %3s %9s %7s %6s %8s %8s %10s %8s %10s %8s %7s\n' "$kind" "$r" "$tps" "$join" "$ticks" "$msgs" "$kib" "$run_ms" "$per_tick" "$world" "$rec" "$per"
  done
done
median() { printf '%s\n' "$@" | grep -v null | sort -g | awk '{a[NR]=$1} END {if (NR==0) print "n/a"; else if (NR%2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }
printf '\nmedians of %s runs each:\n' "$RUNS"
printf '%-10s %12s %14s %12s %14s\n' kind "ticks/s" "run CPU ms" "ms/tick" "world CPU ms"
for kind in "${KINDS[@]}"; do
  # shellcheck disable=SC2086
  printf '%-10s %12s %14s %12s %14s\n' "$kind" "$(median ${TPS[$kind]})" "$(median ${RUN_CPU[$kind]})" \
    "$(median ${PER_TICK[$kind]})" "$(median ${WORLD_CPU[$kind]})"
done
printf 'load average now: %s\n' "$(cut -d' ' -f1-3 /proc/loadavg)"
