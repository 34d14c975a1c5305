#!/usr/bin/env bash
# Screenshots of each screen from a real window on a virtual X display (xvfb-run, xdotool,
# ImageMagick's `import`). Usage: bash docs/screenshots/take.sh [path/to/choreo]
set -euo pipefail
cd "$(dirname "$0")/../.."
bin="${1:-${CARGO_TARGET_DIR:-target}/debug/choreo}"
out=docs/screenshots
data="$(mktemp -d)"
export XDG_DATA_HOME="$data" XDG_RUNTIME_DIR="$data/run"
mkdir -p "$XDG_RUNTIME_DIR" && chmod 700 "$XDG_RUNTIME_DIR"

shoot() { # shoot <choreo args...> -- <xdotool steps: "click X Y" | "wait S" | "shot NAME">
  xvfb-run -a -s '-screen 0 1280x800x24' bash -c '
    bin="$1"; out="$2"; shift 2
    args=(); while [ "$1" != "--" ]; do args+=("$1"); shift; done; shift
    "$bin" "${args[@]}" & pid=$!
    sleep 8
    while [ $# -gt 0 ]; do
      case "$1" in
        click) xdotool mousemove "$2" "$3"; sleep 1; xdotool click 1; shift 3 ;;
        wait) sleep "$2"; shift 2 ;;
        shot) xdotool mousemove 1279 799; sleep 1; import -window root "$out/$2.png"; shift 2 ;;
      esac
    done
    kill "$pid"; wait "$pid" || true
  ' _ "$bin" "$out" "$@"
}

shoot -- shot start click 640 334 wait 2 click 200 172 wait 4 shot library \
  click 145 12 wait 2 click 640 279 wait 30 shot compose \
  click 512 457 wait 2 click 512 435 wait 2 click 707 547 wait 4 shot compose-dancers
shoot -- click 312 12 wait 2 click 58 470 wait 150 click 22 596 wait 1 click 22 619 wait 1 \
  click 53 642 wait 200 shot capture
shoot --kiosk -- shot kiosk
# A recorded visitor as the kiosk's sensor: they step up, are tracked, hold 60_01's pose, and the
# search finds it.
visitor="$data/visitor"
"$bin" capture simulate --clip 60_01 --rig kinect1 --hold-frame 763 --seconds 3 --out "$visitor"
shoot --kiosk --sensor "$visitor" -- wait 8 shot kiosk-sensor
