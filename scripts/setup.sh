#!/usr/bin/env bash
# One idempotent setup step, run by every README command:
#   1. Debian's ROS 1 packages (apt), only those missing;
#   2. .venv from Debian's python3 with --system-site-packages (so rospy/rosbag are visible);
#   3. the project with its dev extras (torch pinned to 2.13.0), re-run only when
#      pyproject.toml changed;
#   4. the action messages (action/*.action) generated with Debian's genpy into devel/, re-run
#      only when they or their generator changed.
# Quick (about a second) when everything is already in place.
set -euo pipefail
cd "$(dirname "$0")/.."

APT_PACKAGES=(
  ros-core python3-rospy python3-rosbag python3-std-msgs python3-sensor-msgs
  python3-geometry-msgs python3-nav-msgs python3-std-srvs python3-rostopic
  python3-roslaunch python3-rosgraph-msgs python3-rosservice rosbash python3-venv
  python3-genpy python3-genmsg python3-actionlib python3-actionlib-msgs ros-actionlib-msgs
  python3-diagnostic-updater python3-diagnostic-msgs ros-diagnostic-msgs
)

say() { printf 'setup: %s\n' "$*" >&2; }

missing=()
for pkg in "${APT_PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$pkg")
  fi
done
if [ "${#missing[@]}" -gt 0 ]; then
  sudo=""
  if [ "$(id -u)" -ne 0 ]; then
    command -v sudo >/dev/null || { say "need root (or sudo) to apt-get install ${missing[*]}"; exit 1; }
    sudo="sudo"
  fi
  say "installing Debian packages: ${missing[*]}"
  $sudo apt-get update -q
  DEBIAN_FRONTEND=noninteractive $sudo apt-get install -y -q --no-install-recommends "${missing[@]}"
fi

if [ ! -x .venv/bin/python ]; then
  say "creating .venv from /usr/bin/python3 (--system-site-packages)"
  /usr/bin/python3 -m venv --system-site-packages .venv
fi

stamp=.venv/.agv-installed
want=$(sha256sum pyproject.toml | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  say "installing the project and its dev extras into .venv (torch==2.13.0)"
  .venv/bin/python -m pip install -q --disable-pip-version-check -e '.[dev]'
  echo "$want" > "$stamp"
fi

stamp=devel/.agv-generated
want=$(cat action/*.action scripts/gen_actions.py | sha256sum | cut -d' ' -f1)
if [ ! -f "$stamp" ] || [ "$(cat "$stamp")" != "$want" ]; then
  say "generating the action messages into devel/ (genpy)"
  .venv/bin/python scripts/gen_actions.py
  echo "$want" > "$stamp"
fi
