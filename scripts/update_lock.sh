#!/usr/bin/env bash
# Write requirements.lock from scripts/setup.sh's .venv: run after changing a dependency, then rerun
# the benchmarks whose numbers docs/results.md gives (they were measured in the locked environment).
set -euo pipefail
cd "$(dirname "$0")/.."
{
  echo "# The environment docs/results.md's numbers were measured in (pip freeze of scripts/setup.sh's .venv,"
  echo "# Python 3.11, CPU torch). scripts/setup.sh installs with these as constraints; results.json's"
  echo "# environment.differs_from_lock lists what a run's packages differ in. Regenerate: scripts/update_lock.sh"
  # the local "+cpu" label is dropped so that the pin matches the CPU and the default build alike
  .venv/bin/python -m pip --disable-pip-version-check freeze --exclude-editable \
    | grep -v -E "^(#|ruff==)" | sed 's/^torch==\([0-9.]*\)+cpu$/torch==\1/' | LC_ALL=C sort -f
} > requirements.lock
echo "wrote requirements.lock ($(grep -vc '^#' requirements.lock) packages)"
