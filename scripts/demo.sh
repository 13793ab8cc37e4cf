#!/usr/bin/env bash
# The main job: opens the editor on the bundled bottle when a display exists; otherwise renders
# it headless to out/bottle.png and says where it is.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
scene=${1:-examples/bottle.csv}
if [ -n "${DISPLAY:-}" ] && .venv/bin/python -c "import app.cli" 2>/dev/null; then
    exec .venv/bin/sdfnet edit "$scene"
fi
mkdir -p out
echo "no display: rendering headless instead of opening the editor"
exec .venv/bin/sdfnet render "$scene" -o "out/$(basename "${scene%.csv}").png" --size 800x600
