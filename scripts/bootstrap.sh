#!/usr/bin/env bash
# Create (or refresh) the local venv .venv with the pinned Python and ROS 2 wheels and the
# package itself. Idempotent: re-installs only when a requirements file or setup.py changed.
#
# Where the real ROS 2 tools are found (ros2cli, launch, launch_ros: $RAILVIB_ROS2_TOOLS, else
# ../shared/ros2-tools beside the clone) they go into .venv too: `ros2 launch`, `ros2 param`.
# With --launch-testing it also makes .venv-launch-testing: the same packages under pytest
# 7.4.4 (a ROS 2 Kilted install's, Ubuntu 24.04) with launch_testing, whose pytest plugin does
# not load under the pinned pytest (upstream ros2/launch issue 979).
set -euo pipefail
root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
python="${PYTHON:-python3.11}"
tools="${RAILVIB_ROS2_TOOLS:-$root/../shared/ros2-tools}"
[ -x "$tools/install.sh" ] || tools=''
ros_pytest=7.4.4

setup_venv() {  # setup_venv VENV [extra pip arguments...]: the pinned packages and the package
  local venv=$1; shift
  local stamp="$venv/.railvib_stamp"
  local want
  # (without the tools the last substitution must still succeed: set -e ends on its status)
  want="$(cat "$root/requirements.txt" "$root/requirements-ros.txt" "$root/setup.py" \
    | sha256sum) $tools $* $( [ -z "$tools" ] || ls "$tools/wheels" | sha256sum)"
  if [ -f "$stamp" ] && [ "$(cat "$stamp")" = "$want" ]; then
    return 0
  fi
  echo "bootstrap: setting up $venv (one-off, about a minute)" >&2
  [ -x "$venv/bin/python" ] || "$python" -m venv "$venv"
  local pip=("$venv/bin/python" -m pip install -q --disable-pip-version-check)
  "${pip[@]}" --upgrade pip
  "${pip[@]}" -r "$root/requirements.txt" -r "$root/requirements-ros.txt"
  [ $# -eq 0 ] || "${pip[@]}" "$@"
  "${pip[@]}" --no-deps --config-settings editable_mode=compat -e "$root"
  echo "$want" > "$stamp"
}

setup_venv "$root/.venv"
[ -z "$tools" ] || [ -x "$root/.venv/bin/ros2" ] || "$tools/install.sh" "$root/.venv" >/dev/null
if [ "${1:-}" = --launch-testing ] && [ -n "$tools" ]; then
  venv="$root/.venv-launch-testing"
  setup_venv "$venv" "pytest==$ros_pytest"
  [ -x "$venv/bin/launch_test" ] || "$tools/install.sh" "$venv" --launch-testing >/dev/null
fi
