#!/usr/bin/env bash
# Builds the two ROS 2 packages of the repository with colcon, as a ROS 2 user would:
# pursuit_msgs (msgs/, ament_cmake: rosidl) and pursuit (nodes/, ament_cargo: the node
# binaries, through colcon-ros-cargo and cargo-ament-build), then checks the install space:
# every binary of nodes/Cargo.toml in lib/pursuit/ where `ros2 run pursuit <binary>` finds it
# (found here the way ros2run does, through the ament index, and run with
# --print-type-hashes, which starts no DDS), the launch file, scenarios and viewer
# configurations in share/pursuit/, and pursuit_msgs importable from its own install prefix.
#
# Needs the virtualenv of launch_scripts/setup_ros_env.sh; adds the pinned colcon packages to
# it (a stamp keeps pip from running again). To keep it cheap:
#   - pursuit's cargo build runs in the workspace's own target directory (colcon's build
#     directory for it is a link to it), so after `cargo build --release` it compiles nothing
#     that is already built;
#   - pursuit_msgs is built in setup_ros_env.sh's cmake build directory (colcon's build
#     directory for it is a link there too), so rosidl's generated code is not compiled twice.
#
# Environment overrides:
#   PURSUIT_VENV        the virtualenv                     (default: $REPO/.venv)
#   PURSUIT_ROS_BUILD   setup_ros_env.sh's build root       (default: $REPO/.ros_build)
#   PURSUIT_COLCON_WS   colcon's build/, install/, log/     (default: $REPO/.colcon)
#   CARGO_TARGET_DIR    the cargo target directory          (default: $REPO/target)
set -euo pipefail

REPO="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${PURSUIT_VENV:-$REPO/.venv}"
BUILD_ROOT="${PURSUIT_ROS_BUILD:-$REPO/.ros_build}"
WS="${PURSUIT_COLCON_WS:-$REPO/.colcon}"
TARGET="${CARGO_TARGET_DIR:-$REPO/target}"
[[ "$TARGET" = /* ]] || TARGET="$REPO/$TARGET"
export PIP_NO_INPUT=1

# colcon-ros-cargo pulls in colcon-cargo and the cargo-ament-build wheel (the cargo subcommand
# it runs); colcon-ros brings the ament_cmake build of pursuit_msgs.
COLCON_REQUIREMENTS=(
  "colcon-core==0.21.3"
  "colcon-ros==0.5.0"
  "colcon-cmake==0.2.30"
  "colcon-recursive-crawl==0.2.3"
  "colcon-library-path==0.2.1"
  "colcon-ros-cargo==0.2.0"
  "colcon-cargo==0.2.0"
  "cargo-ament-build==0.1.11"
)

START=$SECONDS
log() { printf '[colcon_build +%3ds] %s\n' "$((SECONDS - START))" "$*"; }
die() {
  printf '[colcon_build] ERROR: %s\n' "$*" >&2
  exit 1
}

[[ -x "$VENV/bin/python" ]] || die "$VENV is missing: run launch_scripts/setup_ros_env.sh first"
STAMP="$VENV/.pursuit_colcon_requirements"
WANT="$(printf '%s\n' "${COLCON_REQUIREMENTS[@]}")"
if [[ ! -f "$STAMP" || "$(cat "$STAMP")" != "$WANT" ]]; then
  log "pip install ${COLCON_REQUIREMENTS[*]}"
  "$VENV/bin/pip" install --quiet --disable-pip-version-check "${COLCON_REQUIREMENTS[@]}" \
    || die "pip install of the colcon packages failed"
  printf '%s\n' "$WANT" >"$STAMP"
fi

# shellcheck source=launch_scripts/ros_env.sh
source "$REPO/launch_scripts/ros_env.sh"
export PATH="$VENV/bin:$PATH" # cargo ament-build

mkdir -p "$WS/build" "$BUILD_ROOT/pursuit_msgs" "$TARGET"
link() { # make $1 a link to $2
  if [[ -L "$1" ]]; then
    [[ "$(readlink "$1")" == "$2" ]] && return
    rm "$1"
  elif [[ -e "$1" ]]; then
    rm -rf "$1"
  fi
  ln -s "$2" "$1"
}
link "$WS/build/pursuit" "$TARGET"
link "$WS/build/pursuit_msgs" "$BUILD_ROOT/pursuit_msgs"

# setup_ros_env.sh holds this lock while it builds pursuit_msgs in the same directory.
exec 9>"$BUILD_ROOT/.lock"
flock 9

log "colcon build (pursuit_msgs, pursuit)"
(
  cd "$WS"
  colcon --log-base "$WS/log" build \
    --base-paths "$REPO/msgs" "$REPO/nodes" \
    --build-base "$WS/build" --install-base "$WS/install" \
    --event-handlers console_direct- \
    --cmake-args "-DPython3_EXECUTABLE=$VENV/bin/python" -DBUILD_TESTING=OFF \
    --cargo-args --release
) >"$WS/colcon_build.log" 2>&1 || {
  tail -n 60 "$WS/colcon_build.log" >&2
  die "colcon build failed (log: $WS/colcon_build.log)"
}
log "colcon build done"

# ---------------------------------------------------------------------------------------------
# The install space.
INSTALL="$WS/install"
fails=0
check() { # description, command...
  local what="$1"
  shift
  if "$@" >/dev/null 2>&1; then
    printf '  ok    %s\n' "$what"
  else
    printf '  FAIL  %s\n' "$what"
    fails=$((fails + 1))
  fi
}
BINS=$(sed -n '/^\[\[bin\]\]/,/^name/ s/^name *= *"\(.*\)"/\1/p' "$REPO/nodes/Cargo.toml")
[[ -n "$BINS" ]] || die "no [[bin]] in nodes/Cargo.toml"
for b in $BINS; do
  check "lib/pursuit/$b" test -x "$INSTALL/pursuit/lib/pursuit/$b"
done
for f in launch/paper.launch.py scenarios/paper.toml scenarios/small.toml rviz/pursuit.rviz \
  foxglove/pursuit.layout.json package.xml; do
  check "share/pursuit/$f" test -f "$INSTALL/pursuit/share/pursuit/$f"
done
for p in pursuit pursuit_msgs; do
  check "ament index: $p" test -f "$INSTALL/$p/share/ament_index/resource_index/packages/$p"
done

# `ros2 run pursuit world ...` in a shell that sourced install/setup.sh: ros2run takes the
# package prefix from the ament index and runs lib/<package>/<executable>.
RUN_CHECK=$(
  set +u
  # shellcheck disable=SC1091
  . "$INSTALL/setup.sh"
  python - "$TARGET/release/world" <<'PY'
import os, subprocess, sys
from ament_index_python.packages import get_package_prefix
exe = os.path.join(get_package_prefix("pursuit"), "lib", "pursuit", "world")
got = subprocess.run([exe, "--print-type-hashes"], check=True, capture_output=True, text=True).stdout
want = subprocess.run([sys.argv[1], "--print-type-hashes"], check=True, capture_output=True, text=True).stdout
import pursuit_msgs.msg
where = os.path.realpath(pursuit_msgs.msg.__file__)
ok = got == want and got.count("RIHS01_") > 10 and where.startswith(os.path.realpath(get_package_prefix("pursuit_msgs")))
print("ok" if ok else f"bad: {exe} printed {got[:200]!r}; pursuit_msgs from {where}")
PY
) || RUN_CHECK="failed"
check "ros2 run pursuit world --print-type-hashes (through the ament index); pursuit_msgs from install/" \
  test "$RUN_CHECK" = ok
[[ "$RUN_CHECK" == ok ]] || printf '        %s\n' "$RUN_CHECK"

((fails == 0)) || die "$fails install check(s) failed"
log "install space: every check passed"
log "done in $((SECONDS - START)) s"
