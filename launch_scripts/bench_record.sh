#!/usr/bin/env bash
# What recording costs: runs the same episode over DDS (launch_scripts/run_scenario.sh
# --netns, a fresh namespace per run) alternately without and with --record, and prints each
# run's iterations per second after the first tick (the world's timing.ticks_per_s), its join
# time, and for recorded runs the bag's messages and size and the recorder's own CPU time (its
# `cpu:` line: in total, per message, and the share of its DDS threads), a figure the machine's
# load does not change; then the medians of both. Runs
# alternate so that a noisy stretch of the machine hits both sides alike. Figures only;
# docs/BENCHMARKS.md ("Recording") records them.
#
# Usage: launch_scripts/bench_record.sh [--runs N] [--scenario FILE] [--case NAME] [--seed S]
#   --runs N          runs of each kind (default 5)
#   other options     passed to run_scenario.sh (default: the paper's scenario, SOFM+AGRMF, seed 1)
#
# Needs root (network namespaces). Builds what is missing through run_scenario.sh.
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUNS=5
PASS=()
while (($#)); do
  case "$1" in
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

PLAIN=() RECORDED=() CPU_PER=()
printf '%-9s %4s %12s %8s %10s %10s %12s %8s %8s\n' kind run "ticks/s" "join s" messages "bag KiB" "rec CPU ms" "us/msg" "DDS ms"
for ((r = 1; r <= RUNS; r++)); do
  for kind in plain recorded; do
    out="$WORK/$kind-$r"
    mkdir -p "$out"
    extra=()
    [[ "$kind" == recorded ]] && extra=(--record "$out/bag")
    if ! bash "$REPO/launch_scripts/run_scenario.sh" --netns "${PASS[@]}" --result "$out/result.json" \
      --log-dir "$out/logs" "${extra[@]}" >/dev/null 2>"$out/stderr"; then
      echo "bench_record.sh: run $r ($kind) failed: $(tail -n1 "$out/stderr")" >&2
      exit 1
    fi
    tps="$(field "$out/result.json" ticks_per_s)"
    join="$(field "$out/result.json" join_s)"
    msgs="-" kib="-" cpu="-" per="-" dds="-"
    if [[ "$kind" == recorded ]]; then
      msgs="$(python3 -c 'import sys,re; print(re.search(r"message_count: (\d+)", open(sys.argv[1]).read()).group(1))' "$out/bag/metadata.yaml")"
      kib="$(du -k "$out/bag" | tail -n1 | cut -f1)"
      line="$(grep -o 'cpu: .*' "$out/logs/recorder.log" | tail -n1)"
      cpu="$(sed -n 's/.*total_ms=\([0-9.]*\).*/\1/p' <<<"$line")"
      per="$(sed -n 's/.*us_per_message=\([0-9.]*\).*/\1/p' <<<"$line")"
      # RustDDS's own threads (receive, discovery): everything but the recorder's loop.
      dds="$(python3 -c 'import sys,re; print(round(sum(float(v) for k,v in re.findall(r"([^,=]+):([0-9.]+)", sys.argv[1].split("threads=")[-1]) if k != "recorder"), 1))' "$line")"
      CPU_PER+=("$per")
      RECORDED+=("$tps")
    else
      PLAIN+=("$tps")
    fi
    printf '%-9s %4s %12s %8s %10s %10s %12s %8s %8s\n' "$kind" "$r" "$tps" "$join" "$msgs" "$kib" "$cpu" "$per" "$dds"
  done
done
median() { printf '%s\n' "$@" | grep -v null | sort -g | awk '{a[NR]=$1} END {if (NR==0) print "n/a"; else if (NR%2) print a[(NR+1)/2]; else print (a[NR/2]+a[NR/2+1])/2}'; }
printf '\nmedian ticks/s after the first tick: plain %s, recorded %s (%s runs each)\n' \
  "$(median "${PLAIN[@]}")" "$(median "${RECORDED[@]}")" "$RUNS"
printf 'median recorder CPU per message: %s us; load average now: %s\n' \
  "$(median "${CPU_PER[@]}")" "$(cut -d' ' -f1-3 /proc/loadavg)"
