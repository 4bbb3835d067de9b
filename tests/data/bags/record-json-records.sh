#!/bin/bash
# How tests/data/bags/json_records was made: the node graph of commit e5550bd, the last one whose
# records travelled as JSON in std_msgs/String, with an exploring agent, stopped after 6 steps.
# Run from the repository root with the venv installed (make install); writes $OUT/json_records.
set -euo pipefail
OUT=${1:-$(mktemp -d)}
OLD=$(mktemp -d)/e5550bd
git worktree add --detach "$OLD" e5550bd >/dev/null
export PYTHONPATH=$(ls -d "$OLD"/src/*/ | tr '\n' ':')  # that commit's packages before the venv's
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST ROS_DOMAIN_ID=224 ROS_LOG_DIR=$OUT/log
PY=$PWD/.venv/bin/python
pids=()
run() {
  (cd "$OLD" && exec "$PY" -c "import sys; from $1 import main; sys.exit(main(sys.argv[1:]))" --ros-args "${@:2}") \
    > "$OUT/$1.log" 2>&1 &
  pids+=($!)
}
run sim_human.node --params-file src/sim_human/config/sim_human.yaml -p rate:=20.0 -p camera_style:=flat -p seed:=3
run hri_perception.node --params-file src/hri_perception/config/hri_perception.yaml
run pepper_bridge.node --params-file src/pepper_bridge/config/pepper_bridge.yaml
run socialdqn_agent.recorder_node --params-file src/socialdqn_agent/config/recorder.yaml \
  -p output_dir:="$OUT" -p bag_name:=json_records
run socialdqn_agent.agent_node --params-file src/socialdqn_agent/config/socialdqn_agent.yaml \
  -p checkpoint:="''" -p epsilon:=1.0
for _ in $(seq 1 600); do
  [ "$(grep -c " step " "$OUT/socialdqn_agent.agent_node.log" || true)" -ge 6 ] && break
  sleep 0.2
done
for ((k = ${#pids[@]} - 1; k >= 0; k--)); do kill -INT "${pids[k]}"; sleep 1; done
wait
git worktree remove --force "$OLD"
echo "$OUT/json_records"
