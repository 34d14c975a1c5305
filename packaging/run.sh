#!/usr/bin/env bash
# Installs what Choreo needs and opens the app on your library (first run: a copy of the bundled
# sample database, made in ~/.local/share/choreo; CHOREO_DATA_DIR moves it).
# Usage: bash packaging/run.sh [choreo arguments…]   e.g. --kiosk, or a subcommand such as `db list`
set -euo pipefail
cd "$(dirname "$0")/.."

if ! command -v cargo >/dev/null; then
  echo "Choreo builds with Rust 1.95 or newer (cargo); install it with rustup first." >&2
  exit 1
fi
bash packaging/install-deps.sh
export CARGO_TARGET_DIR="${CARGO_TARGET_DIR:-$HOME/.cache/choreo/target}"
cargo build --release --locked -p choreo_app --bin choreo
# Mesa's Wayland WSI complains without a runtime dir.
if [[ -z "${XDG_RUNTIME_DIR:-}" ]]; then
  XDG_RUNTIME_DIR=$(mktemp -d)
  export XDG_RUNTIME_DIR
fi
# Without a display (a server, CI) run the window under a virtual X server.
if [[ -z "${DISPLAY:-}${WAYLAND_DISPLAY:-}" && $# -eq 0 ]]; then
  echo "No display found: starting Choreo under xvfb-run (screen 1280x800)." >&2
  exec xvfb-run -a -s '-screen 0 1280x800x24' "$CARGO_TARGET_DIR/release/choreo"
fi
exec "$CARGO_TARGET_DIR/release/choreo" "$@"
