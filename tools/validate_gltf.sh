#!/usr/bin/env bash
# Validate every .glb/.gltf under the given directories (and any files given
# directly) with the Khronos glTF-Validator; exit 1 if any file has errors.
#
#   tools/validate_gltf.sh out/demo out/outputs_check/mesh.glb
#
# Installs the validator into tools/node_modules from the committed
# package-lock.json (npm ci) the first time; needs node >= 18 and npm.
set -euo pipefail

tools="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"

if [ "$#" -eq 0 ]; then
  echo "usage: $0 DIR_OR_FILE..." >&2
  exit 2
fi
if ! command -v node >/dev/null 2>&1; then
  echo "$0: node is not installed (apt-get install nodejs npm)" >&2
  exit 1
fi

if [ ! -d "$tools/node_modules/gltf-validator" ]; then
  if [ -f "$tools/package-lock.json" ]; then
    npm ci --prefix "$tools" --no-audit --no-fund --loglevel=error >&2
  else
    npm install --prefix "$tools" --no-audit --no-fund --loglevel=error >&2
  fi
fi

files=()
for arg in "$@"; do
  if [ -d "$arg" ]; then
    while IFS= read -r -d '' f; do
      files+=("$f")
    done < <(find "$arg" -type f \( -name '*.glb' -o -name '*.gltf' \) ! -name '.*' -print0 | sort -z)
  elif [ -f "$arg" ]; then
    files+=("$arg")
  else
    echo "$0: $arg: no such file or directory" >&2
    exit 1
  fi
done

if [ "${#files[@]}" -eq 0 ]; then
  echo "$0: no .glb or .gltf files found in: $*" >&2
  exit 1
fi

exec node "$tools/validate_gltf.mjs" "${files[@]}"
