#!/usr/bin/env bash
# Builds the interface packages of msg_defs/ (socialdqn_msgs, and hri_msgs where no ROS4HRI
# hri_msgs is installed) into a venv of the ROS 2 Jazzy pip wheels, with plain CMake. Idempotent:
# a second run rebuilds nothing and takes a few seconds. See msg_defs/README.md, "Building".
#   tools/build-interfaces.sh [VENV]        (default .venv)
# With an apt-installed Jazzy use colcon instead: colcon build --base-paths msg_defs src
set -euo pipefail

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
VENV=$(cd "${1:-$ROOT/.venv}" && pwd)
PYTHON=$VENV/bin/python
BUILD=$VENV/.interfaces-build  # one per venv: its CMake cache names that venv's Python

for tool in cmake g++; do
  command -v "$tool" >/dev/null || {
    echo "error: $tool is needed to build the ROS 2 interfaces; on Debian/Ubuntu: apt-get install cmake g++" >&2
    exit 1
  }
done

# The wheels' exported CMake files name the Python and numpy include folders of the machine that
# built them (/opt/python/cp3XX-cp3XX/...); point them at this venv's, or CMake's generate step fails.
"$PYTHON" - "$VENV" <<'PY'
import re
import sys
import sysconfig
from pathlib import Path

import numpy

venv = Path(sys.argv[1])
python_include = sysconfig.get_paths()["include"]
numpy_include = numpy.get_include()
built_python = re.compile(r"/opt/python/cp3\d+-cp3\d+/include/python3\.\d+")
built_numpy = re.compile(r"/opt/python/cp3\d+-cp3\d+/lib/python3\.\d+/site-packages/numpy/_core/include")
for path in (venv / "share").glob("**/*.cmake"):
    text = path.read_text()
    fixed = built_python.sub(python_include, built_numpy.sub(numpy_include, text))
    if fixed != text:
        path.write_text(fixed)
PY

# The ament index of the wheels is found only through AMENT_PREFIX_PATH.
export AMENT_PREFIX_PATH=$VENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}

installed_elsewhere() {  # an interface package another prefix on AMENT_PREFIX_PATH provides (apt ROS)
  local prefix
  IFS=: read -ra prefixes <<< "$AMENT_PREFIX_PATH"
  for prefix in "${prefixes[@]}"; do
    [[ $prefix != "$VENV" && -e $prefix/share/ament_index/resource_index/packages/$1 ]] && return 0
  done
  return 1
}

for package in hri_msgs socialdqn_msgs; do
  if [[ $package == hri_msgs ]] && installed_elsewhere hri_msgs; then
    echo "hri_msgs: using the installed ROS4HRI package"
    continue
  fi
  cmake -S "$ROOT/msg_defs/$package" -B "$BUILD/$package" -Wno-dev --log-level=WARNING \
    -DCMAKE_INSTALL_PREFIX="$VENV" -DBUILD_TESTING=OFF -DCMAKE_BUILD_TYPE=Release \
    -DPython3_EXECUTABLE="$PYTHON" >/dev/null
  cmake --build "$BUILD/$package" -j "$(nproc)" >/dev/null
  cmake --install "$BUILD/$package" >/dev/null
  echo "$package: built into $VENV"
done
