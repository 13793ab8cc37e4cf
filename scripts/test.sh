#!/usr/bin/env bash
# Runs the whole test suite (GL tests headless through EGL, GUI tests in a real window under Xvfb).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MESA_SHADER_CACHE_DISABLE=false
if [ -z "${DISPLAY:-}" ]; then
    exec xvfb-run -a -s "-screen 0 1280x800x24" .venv/bin/python -m pytest -q "$@"
fi
exec .venv/bin/python -m pytest -q "$@"
