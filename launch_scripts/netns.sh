#!/usr/bin/env bash
# Private network namespaces for everything that speaks DDS.
#
# DDS discovery multicasts on, and sends unicast to, every interface it finds. A namespace
# with only `lo` (multicast enabled, 224.0.0.0/4 routed to it) keeps every participant, Rust
# or rclpy, on this machine and away from other runs, while the default discovery settings
# keep working unchanged inside it.
#
# As a command:
#   netns.sh run [--] CMD [ARGS...]   create a namespace, run CMD in it, delete it; exit with
#                                     CMD's status. Deleted on failure, Ctrl-C or SIGTERM too.
#   netns.sh create [NAME]            create one and print its name (delete it yourself)
#   netns.sh exec NAME CMD [ARGS...]  run CMD in an existing namespace
#   netns.sh delete NAME              stop the processes left in it and delete it
#   netns.sh list                     the namespaces this script made
#   netns.sh prune                    delete those whose creating process has exited
#
# Several hosts on one machine (as a library only): pursuit_hosts_create N makes N "host"
# namespaces, each with loopback and one Ethernet link (eth0, 10.77.0.<i>/24, multicast routed
# to it) into a switch: a bridge in a namespace of its own. DDS discovers across them by
# multicast as across real hosts on one subnet. Their names are in PURSUIT_HOSTS (host i at
# index i-1), the switch's in PURSUIT_HOSTS_SWITCH; all are deleted with the others.
# pursuit_hosts_drop P makes every host drop each datagram arriving on its link with
# probability P (iptables; this kernel has no netem), loss on the links only: traffic inside a
# host stays lossless.
#
# As a library (`source launch_scripts/netns.sh`): the same as functions pursuit_netns_run,
# pursuit_netns_create, pursuit_netns_exec, pursuit_netns_delete, pursuit_netns_list,
# pursuit_netns_prune. pursuit_netns_create sets PURSUIT_NETNS_NAME and registers the namespace
# for deletion when the sourcing shell exits (its EXIT trap; an existing EXIT trap is kept and
# run first).
#
# Names are pursuit-<pid>-<random>: unique per run, and the pid tells prune whether the owner
# is still alive. Needs root (ip netns).

PURSUIT_NETNS_PREFIX="${PURSUIT_NETNS_PREFIX:-pursuit}"
[[ -v PURSUIT_NETNS_CREATED ]] || PURSUIT_NETNS_CREATED=()

_pursuit_netns_log() { printf '[netns] %s\n' "$*" >&2; }

# Makes the namespace NAME with only loopback, up and multicast-capable. No cleanup attached.
_pursuit_netns_make() {
  local name="$1"
  ip netns add "$name" || return 1
  if ! {
    ip netns exec "$name" ip link set lo up &&
      ip netns exec "$name" ip link set lo multicast on &&
      ip netns exec "$name" ip route add 224.0.0.0/4 dev lo
  }; then
    _pursuit_netns_log "could not configure loopback in $name"
    ip netns del "$name" 2>/dev/null
    return 1
  fi
  _pursuit_netns_log "created $name"
}

# A fresh name; $1 is the owner's pid (default: this shell), which prune checks for liveness.
_pursuit_netns_new_name() {
  printf '%s-%s-%s\n' "$PURSUIT_NETNS_PREFIX" "${1:-$$}" "$(od -An -N4 -tx4 /dev/urandom | tr -d ' ')"
}

# Creates a namespace that is deleted when the calling shell exits, and leaves its name in
# PURSUIT_NETNS_NAME. Call it directly, not in $(...): a command substitution is a subshell,
# whose exit would delete the namespace at once.
# Usage: pursuit_netns_create [NAME]
pursuit_netns_create() {
  local name="${1:-$(_pursuit_netns_new_name)}"
  _pursuit_netns_make "$name" || return 1
  PURSUIT_NETNS_CREATED+=("$name")
  _pursuit_netns_arm_trap
  # shellcheck disable=SC2034 # read by the caller
  PURSUIT_NETNS_NAME="$name"
}

# Usage: pursuit_hosts_create N   (N >= 1; see the header)
pursuit_hosts_create() {
  local n="$1" i host
  [[ "$n" =~ ^[1-9][0-9]?$ ]] || {
    _pursuit_netns_log "pursuit_hosts_create: N must be 1..99, not $n"
    return 2
  }
  pursuit_netns_create || return 1
  PURSUIT_HOSTS_SWITCH="$PURSUIT_NETNS_NAME"
  ip -n "$PURSUIT_HOSTS_SWITCH" link add br0 type bridge &&
    ip -n "$PURSUIT_HOSTS_SWITCH" link set br0 up || {
    _pursuit_netns_log "cannot make the switch's bridge in $PURSUIT_HOSTS_SWITCH"
    return 1
  }
  PURSUIT_HOSTS=()
  for ((i = 1; i <= n; i++)); do
    pursuit_netns_create || return 1
    host="$PURSUIT_NETNS_NAME"
    if ! {
      ip -n "$host" link add eth0 type veth peer name "port$i" netns "$PURSUIT_HOSTS_SWITCH" &&
        ip -n "$PURSUIT_HOSTS_SWITCH" link set "port$i" master br0 &&
        ip -n "$PURSUIT_HOSTS_SWITCH" link set "port$i" up &&
        ip -n "$host" addr add "10.77.0.$i/24" dev eth0 &&
        ip -n "$host" link set eth0 multicast on &&
        ip -n "$host" link set eth0 up &&
        # Multicast leaves by the link (the default made by pursuit_netns_create keeps it on lo).
        ip -n "$host" route replace 224.0.0.0/4 dev eth0
    }; then
      _pursuit_netns_log "cannot connect host $i ($host) to the switch"
      return 1
    fi
    PURSUIT_HOSTS+=("$host")
  done
  _pursuit_netns_log "hosts ${PURSUIT_HOSTS[*]} on one switch ($PURSUIT_HOSTS_SWITCH), 10.77.0.1-$n"
}

# Usage: pursuit_hosts_drop P   (0 <= P < 1; after pursuit_hosts_create)
pursuit_hosts_drop() {
  local p="$1" host
  for host in "${PURSUIT_HOSTS[@]}"; do
    ip netns exec "$host" iptables -A INPUT -i eth0 -m statistic --mode random \
      --probability "$p" -j DROP || {
      _pursuit_netns_log "iptables refused the drop rule in $host"
      return 1
    }
  done
}

# Datagrams each host received on its link: "host_i=N ..." (after pursuit_hosts_create).
pursuit_hosts_rx() {
  local i=0 host
  for host in "${PURSUIT_HOSTS[@]}"; do
    i=$((i + 1))
    printf 'host_%s=%s ' "$i" "$(ip netns exec "$host" cat /sys/class/net/eth0/statistics/rx_packets)"
  done
  printf '\n'
}

# Runs a command inside a namespace. Usage: pursuit_netns_exec NAME CMD [ARGS...]
pursuit_netns_exec() {
  local name="$1"
  shift
  ip netns exec "$name" "$@"
}

# Stops whatever still runs in the namespace (TERM, then KILL after 3 s) and deletes it.
# Processes must go first: `ip netns del` alone only unmounts the name while the namespace
# lives on in its processes, still sending multicast on its loopback.
pursuit_netns_delete() {
  local name="$1" pids i
  ip netns list 2>/dev/null | awk '{print $1}' | grep -qx -- "$name" || return 0
  pids="$(ip netns pids "$name" 2>/dev/null)"
  if [[ -n "$pids" ]]; then
    # shellcheck disable=SC2086
    kill -TERM $pids 2>/dev/null
    for ((i = 0; i < 30; i++)); do
      [[ -z "$(ip netns pids "$name" 2>/dev/null)" ]] && break
      sleep 0.1
    done
    pids="$(ip netns pids "$name" 2>/dev/null)"
    # shellcheck disable=SC2086
    [[ -n "$pids" ]] && kill -KILL $pids 2>/dev/null
  fi
  ip netns del "$name" && _pursuit_netns_log "deleted $name"
  local kept=() n
  for n in "${PURSUIT_NETNS_CREATED[@]}"; do
    [[ "$n" != "$name" ]] && kept+=("$n")
  done
  PURSUIT_NETNS_CREATED=("${kept[@]}")
}

# Creates a namespace, runs the command in it and deletes it, also when the command fails or
# the caller is interrupted. Returns the command's exit status. The namespace name is in
# PURSUIT_NETNS for the command (e.g. to `ip netns exec "$PURSUIT_NETNS" ...` helpers).
# Usage: pursuit_netns_run [--] CMD [ARGS...]
pursuit_netns_run() {
  [[ "${1:-}" == "--" ]] && shift
  if (($# == 0)); then
    _pursuit_netns_log "usage: pursuit_netns_run [--] CMD [ARGS...]"
    return 2
  fi
  (
    name="$(_pursuit_netns_new_name)"
    trap 'pursuit_netns_delete "$name"' EXIT
    _pursuit_netns_make "$name" || exit 1
    trap 'exit 130' INT
    trap 'exit 143' TERM
    # The command runs in the background so that the traps fire while it is still running.
    PURSUIT_NETNS="$name" ip netns exec "$name" "$@" &
    wait $!
  )
}

# Lists the namespaces made by this script (any owner).
pursuit_netns_list() {
  ip netns list 2>/dev/null | awk '{print $1}' | grep -E "^$PURSUIT_NETNS_PREFIX-[0-9]+-[0-9a-f]+$" || true
}

# Deletes the namespaces whose creating process is gone (left by a SIGKILLed run).
pursuit_netns_prune() {
  local name pid
  for name in $(pursuit_netns_list); do
    pid="${name#"$PURSUIT_NETNS_PREFIX"-}"
    pid="${pid%%-*}"
    if ! kill -0 "$pid" 2>/dev/null; then
      pursuit_netns_delete "$name"
    fi
  done
}

_pursuit_netns_cleanup_all() {
  local n
  for n in "${PURSUIT_NETNS_CREATED[@]}"; do
    pursuit_netns_delete "$n"
  done
}

# Installs one EXIT trap that deletes every namespace this shell created, after running any
# EXIT trap that was there before.
_pursuit_netns_arm_trap() {
  [[ -n "${_PURSUIT_NETNS_TRAP_ARMED:-}" && "$_PURSUIT_NETNS_TRAP_ARMED" == "$BASHPID" ]] && return
  local previous="" quoted
  # `trap -p` prints the handler shell-quoted; eval turns it back into the literal text.
  quoted="$(trap -p EXIT | sed -e 's/^trap -- //' -e 's/ EXIT$//')"
  [[ -n "$quoted" ]] && eval "previous=$quoted"
  # shellcheck disable=SC2064
  trap "${previous:+$previous;} _pursuit_netns_cleanup_all" EXIT
  _PURSUIT_NETNS_TRAP_ARMED="$BASHPID"
}

_pursuit_netns_main() {
  local cmd="${1:-}"
  shift || true
  case "$cmd" in
  run) pursuit_netns_run "$@" ;;
  create)
    # The calling shell owns it: no trap, print the name for a later `delete`.
    local name="${1:-$(_pursuit_netns_new_name "$PPID")}"
    _pursuit_netns_make "$name" || return 1
    printf '%s\n' "$name"
    ;;
  exec)
    (($# >= 2)) || {
      _pursuit_netns_log "usage: netns.sh exec NAME CMD [ARGS...]"
      return 2
    }
    pursuit_netns_exec "$@"
    ;;
  delete)
    (($# == 1)) || {
      _pursuit_netns_log "usage: netns.sh delete NAME"
      return 2
    }
    pursuit_netns_delete "$1"
    ;;
  list) pursuit_netns_list ;;
  prune) pursuit_netns_prune ;;
  *)
    sed -n '2,/^$/s/^# \{0,1\}//p' "${BASH_SOURCE[0]}" >&2
    return 2
    ;;
  esac
}

if [[ "${BASH_SOURCE[0]}" == "$0" ]]; then
  set -uo pipefail
  _pursuit_netns_main "$@"
  exit $?
fi
