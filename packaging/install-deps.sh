#!/usr/bin/env bash
# Installs the Debian packages Choreo needs to build, test and run headless.
# Idempotent: packages already present are skipped, so running it twice is cheap.
set -euo pipefail

packages=(
  # Software Vulkan (lavapipe) for the wgpu stage and the headless GUI tests.
  libvulkan1 mesa-vulkan-drivers
  # GL fallback for wgpu when Vulkan is unavailable.
  libegl1 libegl-mesa0 libgl1-mesa-dri
  # A real window under a virtual X server, and screenshots of it.
  xvfb xauth libx11-6 libx11-xcb1 libxcursor1 libxrandr2 libxi6 libxkbcommon-x11-0 imagemagick xdotool
  # Building bundled C code (SQLite) and pkg-config probes.
  gcc pkg-config
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if ((${#missing[@]} == 0)); then
  echo "packaging: all system packages present"
  exit 0
fi

sudo_cmd=()
if [[ $(id -u) -ne 0 ]]; then sudo_cmd=(sudo); fi
echo "packaging: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
"${sudo_cmd[@]}" apt-get -o DPkg::Lock::Timeout=900 update -qq
"${sudo_cmd[@]}" apt-get -o DPkg::Lock::Timeout=900 install -y -qq --no-install-recommends "${missing[@]}"
