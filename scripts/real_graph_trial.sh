#!/usr/bin/env bash
# The paper's real scene-graph trial: agents trained on Matterport3D room->object lists label the
# rooms of a real Hydra graph (the uHumans2 apartment). Writes results under ${OUT:-results/real_graph}.
# Needs ../shared/data (the Matterport3D lists and the graph); run after `bash scripts/setup.sh`.
set -euo pipefail
cd "$(dirname "$0")/.."
DATA=${DATA:-../shared/data}
OUT=${OUT:-results/real_graph}
GRAPH=${GRAPH:-$DATA/real_dsg/uh2_apartment.dsg.json}
AGENTS=${AGENTS:-zero-shot-embedding,zero-shot-lm,logreg,embedding-mlp}
for space in mpcat40 nyuClass; do
  .venv/bin/roomenv bench --train-source rooms-jsonl --train "$DATA/mp3d_room_objects/${space}_train.jsonl" \
    --source dsg --eval "$GRAPH" --label-space "$space" --agents "$AGENTS" --out "$OUT/$space" --quiet
  cat "$OUT/$space/rooms.md"
done
