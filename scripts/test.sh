#!/usr/bin/env bash
# Set everything up, then run the whole test suite (slow integration tests included), spread over
# the machine's cores (pytest-xdist: one worker per core, at most 4; ROOMENV_TEST_WORKERS=0 runs it
# in this one process). Each worker's torch and BLAS get one thread, so the workers do not fight
# over the cores.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROOMENV_CACHE="${ROOMENV_CACHE:-$PWD/.cache/roomenv}"
# the suite's houses are drawn unlit (generated 3x faster); tests/test_light_bake.py bakes and renders one
export ROOMENV_BAKE_LIGHT="${ROOMENV_BAKE_LIGHT:-0}"
workers="${ROOMENV_TEST_WORKERS:-$(.venv/bin/python -c 'import os; print(min(4, len(os.sched_getaffinity(0))))')}"
case "$workers" in
  ''|*[!0-9]*) echo "scripts/test.sh: ROOMENV_TEST_WORKERS must be a whole number, got '$workers'" >&2; exit 2 ;;
esac
if [ "$workers" -gt 1 ]; then
  export OMP_NUM_THREADS="${OMP_NUM_THREADS:-1}" MKL_NUM_THREADS="${MKL_NUM_THREADS:-1}"
  exec .venv/bin/python -m pytest -q -p no:cacheprovider -n "$workers" tests "$@"
fi
exec .venv/bin/python -m pytest -q -p no:cacheprovider tests "$@"
