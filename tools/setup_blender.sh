#!/usr/bin/env bash
# Install Blender as a Python module (bpy from PyPI) into a project-local
# virtual environment, .venv/ (gitignored), for tools/blender_check.py, and
# the OpenEXR and usd-core packages beside it for tools/exr_check.py and
# tools/usd_check.py.
#
#   tools/setup_blender.sh            # creates .venv with bpy 4.5.4
#   BPY_VERSION=4.5.4 PYTHON=python3.11 tools/setup_blender.sh
#
# bpy 4.5.x ships manylinux wheels for CPython 3.11 only (~370 MB download,
# ~950 MB installed). Safe to run again: an existing venv with the right bpy
# is left alone.
set -euo pipefail

root="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
venv="$root/.venv"
version="${BPY_VERSION:-4.5.4}"
python="${PYTHON:-}"

if [ -z "$python" ]; then
  for candidate in python3.11 python3; do
    if command -v "$candidate" >/dev/null 2>&1 &&
       "$candidate" -c 'import sys; sys.exit(0 if sys.version_info[:2] == (3, 11) else 1)' 2>/dev/null; then
      python="$candidate"
      break
    fi
  done
fi
if [ -z "$python" ]; then
  echo "$0: bpy $version needs CPython 3.11; set PYTHON=/path/to/python3.11" >&2
  exit 1
fi

exr_version="${OPENEXR_VERSION:-3.4.17}"
usd_version="${USD_CORE_VERSION:-26.11}"
ensure_openexr() {
  if ! "$venv/bin/python" -c "import importlib.metadata as m, sys; sys.exit(0 if m.version('OpenEXR') == '$exr_version' else 1)" 2>/dev/null; then
    "$venv/bin/python" -m pip install --quiet "OpenEXR==$exr_version"
  fi
  if ! "$venv/bin/python" -c "import pxr.Usd" 2>/dev/null; then
    "$venv/bin/python" -m pip install --quiet "usd-core${usd_version:+==$usd_version}"
  fi
}

if [ -x "$venv/bin/python" ] &&
   "$venv/bin/python" -c "import importlib.metadata as m, sys; sys.exit(0 if m.version('bpy') == '$version' else 1)" 2>/dev/null; then
  echo "bpy $version is already installed in $venv"
  ensure_openexr
  exit 0
fi

start=$(date +%s)
"$python" -m venv "$venv"
"$venv/bin/python" -m pip install --quiet --upgrade pip
"$venv/bin/python" -m pip install --quiet "bpy==$version"
ensure_openexr
"$venv/bin/python" -c "import bpy; print('bpy', bpy.app.version_string, 'ready in $venv')"
echo "setup took $(( $(date +%s) - start )) s"
