#!/usr/bin/env bash
# A robot install in a venv of its own: the ROS 2 Jazzy pip wheels, the interface packages of
# msg_defs/, and the robot-side packages (socialdqn_common, hri_perception[robot],
# pepper_bridge[naoqi], socialdqn_data, socialdqn_agent) with only what their metadata declares,
# at the versions requirements.txt pins. No simulator, gymnasium, Flask, matplotlib or Ray.
#   tools/install-robot.sh VENV
# For a robot laptop without apt ROS; with apt-installed Jazzy see README.md ("On a robot laptop").
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
[[ $# == 1 ]] || { echo "usage: tools/install-robot.sh VENV" >&2; exit 2; }
VENV=$1
PYTHON=${PYTHON:-python3}

[[ -x $VENV/bin/python ]] || "$PYTHON" -m venv "$VENV" || {
  echo "error: could not create $VENV; on Debian/Ubuntu: apt-get install python3-venv" >&2; exit 1; }
pip=("$VENV/bin/python" -m pip install --disable-pip-version-check -q)

# requirements.txt stays the one list of pins: as constraints (which take no extras) for every
# requirement pip resolves here, and its ROS lines (rclpy, messages, the generators) installed by name.
scratch=$(mktemp -d)
trap 'rm -rf "$scratch"' EXIT
constraints=$scratch/constraints.txt
sed -E 's/\[[^]]*\]//' "$ROOT/requirements.txt" > "$constraints"
mapfile -t ros < <(grep -E '^(ros-jazzy-|catkin-pkg)' "$ROOT/requirements.txt" | sed -E 's/\[[^]]*\]//; s/[=<>].*//')
"${pip[@]}" -c "$constraints" "${ros[@]}" "ros-jazzy-rclpy[fastrtps]"
"${pip[@]}" --no-deps -r "$ROOT/requirements-nodeps.txt"
# built from copies: setuptools would leave build/ and egg-info folders in the source tree
for package in socialdqn_common hri_perception pepper_bridge socialdqn_data socialdqn_agent; do
  cp -rL "$ROOT/src/$package" "$scratch/"  # -L: the shipped .msg files are links into msg_defs/
  rm -rf "$scratch/$package/build" "$scratch/$package"/*.egg-info
done
"${pip[@]}" -c "$constraints" "$scratch/socialdqn_common" "$scratch/hri_perception[robot]" \
  "$scratch/pepper_bridge[naoqi]" "$scratch/socialdqn_data" "$scratch/socialdqn_agent"
"$ROOT/tools/build-interfaces.sh" "$VENV"
echo "robot install in $VENV"
