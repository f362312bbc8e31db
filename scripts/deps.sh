#!/usr/bin/env bash
# Installs the Debian packages the build and the tests need, and nothing else.
# As root it runs apt-get; otherwise it prints the exact command and stops, so a
# user never gets a half-configured build.
set -euo pipefail

pkgs=(
  build-essential cmake pkg-config
  clang libclang-rt-14-dev      # libFuzzer and sanitizer runtimes for the fuzz targets
  libcjson-dev libcmocka-dev
  libuv1-dev libenet-dev
  libzstd-dev libsqlite3-dev    # recordings (zstd chunks) and their catalog
  libsodium-dev                 # the server's handshake cookies (keyed hash)
  # the windowed client (client_gfx) and its render tests
  libglfw3-dev libepoxy-dev     # window, input, GL 3.3 core loader
  libstb-dev fonts-dejavu-core  # stb_truetype for the HUD, DejaVu Sans
  xvfb xauth libgl1-mesa-dri    # render tests: xvfb-run with Mesa llvmpipe
  libopenal-dev                 # the windowed client's sound (OpenAL Soft)
  chromium                      # test_debrief renders a debrief in headless Chromium
  xdotool                       # test_render_lobby presses the admin's keys under Xvfb
)

missing=()
for p in "${pkgs[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q 'install ok installed'; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  exit 0
fi

if [ "$(id -u)" -eq 0 ]; then
  echo "deps: installing ${missing[*]}" >&2
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq --no-install-recommends "${missing[@]}"
else
  echo "deps: missing Debian packages. Run:" >&2
  echo "  sudo apt-get install -y ${missing[*]}" >&2
  exit 1
fi
