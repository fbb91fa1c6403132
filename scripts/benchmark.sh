#!/usr/bin/env bash
# Set everything up, then run the main job: the benchmark of the language and image agents on
# rendered episodes of the built-in houses (train split -> test split, the paper's image protocol:
# 16 views per training room, every fourth sampled pose up to 25 views per test room). Results land
# in out/benchmark/. structured-lm (6.5 min of fine-tuning) runs separately: see docs/results.md.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/roomenv houses builtin --split all
exec .venv/bin/roomenv bench --source builtin --train-split train --eval-split test \
  --agents majority,logreg,subset-logreg,statistical,graphsage,embedding-mlp,zero-shot-lm,zero-shot-embedding,visible-objects,color-histogram,depth-geometry,cnn-scratch,cnn,fused \
  --out out/benchmark "$@"
