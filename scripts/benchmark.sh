#!/usr/bin/env bash
# Set everything up, then run the main job: the benchmark of the language agents on rendered
# episodes of the built-in houses (train split -> test split). Results land in out/benchmark/.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/roomenv houses builtin --split all
exec .venv/bin/roomenv bench --source builtin --train-split train --eval-split test \
  --agents majority,logreg,subset-logreg,statistical,graphsage,embedding-mlp,zero-shot-lm,zero-shot-embedding,structured-lm --views 4 \
  --out out/benchmark "$@"
