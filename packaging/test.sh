#!/usr/bin/env bash
# The whole test suite: system packages, formatting, lints, layering, tests.
# Usage: bash packaging/test.sh   (what .ci/run and the README call)
set -euo pipefail
cd "$(dirname "$0")/.."

bash packaging/install-deps.sh
# Builds persist outside the clone so a second run is incremental.
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/choreo/target}"
# Mesa's Wayland WSI complains without a runtime dir; the tests need no display at all.
export XDG_RUNTIME_DIR="${XDG_RUNTIME_DIR:-$(mktemp -d)}"
chmod 700 "$XDG_RUNTIME_DIR"

echo "== cargo fmt"
cargo fmt --all -- --check
echo "== cargo clippy"
cargo clippy --workspace --all-targets --locked -- -D warnings
echo "== layering: choreo_core has no GUI dependency"
if cargo tree -p choreo_core -e normal --locked | grep -E '^\S*[ │├└─]*(egui|eframe|wgpu|winit) ' ; then
  echo "choreo_core must not depend on egui, eframe, wgpu or winit" >&2
  exit 1
fi
echo "== layering: choreo_stage has no GUI toolkit dependency"
if cargo tree -p choreo_stage -e normal --locked | grep -E '^\S*[ │├└─]*(egui|eframe|winit) ' ; then
  echo "choreo_stage must not depend on egui, eframe or winit" >&2
  exit 1
fi
echo "== unused dependencies (cargo machete)"
# 0.10 uses a library feature still unstable in Rust 1.95; 0.9.2 builds in about 2.5 minutes, once.
if ! cargo machete --version >/dev/null 2>&1; then
  cargo install --locked cargo-machete --version 0.9.2
fi
cargo machete
# Module import cycles (gui, search, synth) are checked by app/tests/module_layers.rs.
echo "== cargo test"
cargo test --workspace --locked
echo "== Kinect v2 code in the app, over the playback library (about a minute: the app rebuilds)"
cargo clippy -p choreo_app --features kinect2-playback --all-targets --locked -- -D warnings
cargo test -p choreo_app --features kinect2-playback --locked --test cli_sensors --test kinect_live
