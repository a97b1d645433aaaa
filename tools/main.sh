#!/usr/bin/env bash
# The main job on the built-in database. Extra arguments go to `brdfval main`.
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
bash "$ROOT/tools/setup.sh"
cd "$ROOT"
exec .venv/bin/brdfval main "$@"
