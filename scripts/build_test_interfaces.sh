#!/usr/bin/env bash
# Build the TEST-ONLY interface packages of tests/interfaces (README there) into
# tests/interfaces/install. Never for the cell: the real packages come from cell.repos.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
set +u
# shellcheck disable=SC1091
. "$ROOT/scripts/activate.sh"
set -u
cd "$ROOT/tests/interfaces"
exec 9>/tmp/colcon.lock
flock 9
colcon build --base-paths . --build-base build --install-base install \
    --event-handlers console_cohesion- > build.log 2>&1 || { tail -40 build.log >&2; exit 1; }
