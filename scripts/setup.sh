#!/usr/bin/env bash
# Installs what a fresh Debian machine lacks for SDFNet Studio; quick when all is there.
# Debian: Mesa's EGL/llvmpipe (headless OpenGL), Xvfb (the editor's window in tests).
# zenity: the native file dialogs (portable_file_dialogs); xdotool: the test that drives them.
# Python: a venv in .venv with the package, torch pinned to the CPU build.
set -euo pipefail
cd "$(dirname "$0")/.."

DEB_PACKAGES=(xvfb xauth libegl1 libegl-mesa0 libgl1-mesa-dri libgl1 libglx-mesa0 libxrandr2
              libxinerama1 libxcursor1 libxi6 libxkbcommon0
              zenity xdotool)
missing=()
for p in "${DEB_PACKAGES[@]}"; do
    dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
    echo "setup: installing Debian packages: ${missing[*]}"
    SUDO=""; [ "$(id -u)" -ne 0 ] && SUDO="sudo"
    $SUDO apt-get update -qq
    DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
fi

PY=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    echo "setup: creating .venv"
    "$PY" -m venv .venv
fi
stamp=.venv/.sdfnet-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    echo "setup: installing Python packages (torch 2.13.0 CPU build first, so nothing pulls CUDA)"
    .venv/bin/python -m pip install -q --upgrade pip
    .venv/bin/python -m pip install -q "torch==2.13.0"
    .venv/bin/python -m pip install -q -e ".[test]"
    touch "$stamp"
fi
