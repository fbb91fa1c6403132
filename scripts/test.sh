#!/usr/bin/env bash
# Set everything up, then run the whole test suite (slow integration tests included).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export ROOMENV_CACHE="${ROOMENV_CACHE:-$PWD/.cache/roomenv}"
exec .venv/bin/python -m pytest -q -p no:cacheprovider tests "$@"
