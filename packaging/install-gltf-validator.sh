#!/usr/bin/env bash
# Installs the Khronos glTF validator (npm package `gltf-validator`) where Choreo's tests find it:
# ${CHOREO_NODE_MODULES:-$HOME/.cache/choreo/node}/node_modules. Idempotent; needs node and npm.
# The glTF export tests run it on every exported .glb and skip with a message when it is missing.
set -euo pipefail
version=2.0.0-dev.3.10
prefix="${CHOREO_NODE_MODULES:-$HOME/.cache/choreo/node}"
if [[ -f "$prefix/node_modules/gltf-validator/package.json" ]] &&
  grep -q "\"version\": \"$version\"" "$prefix/node_modules/gltf-validator/package.json"; then
  echo "packaging: gltf-validator $version present in $prefix"
  exit 0
fi
if ! command -v npm >/dev/null; then
  echo "packaging: npm not found; the glTF validator tests will be skipped" >&2
  exit 0
fi
mkdir -p "$prefix"
npm install --no-audit --no-fund --prefix "$prefix" "gltf-validator@$version"
