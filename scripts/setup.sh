#!/usr/bin/env bash
# Installs the Debian packages lapknot needs to build and test, only those that are missing.
# Used by `make demo`, `make test` and .ci/run, so a fresh Debian 12 machine needs nothing by hand.
set -euo pipefail

packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libfcl-dev libccd-dev nlohmann-json3-dev libsqlite3-dev sqlite3
  # the central database: libpq to build against, the server for the tests' throwaway cluster
  libpq-dev postgresql
  libgtest-dev libgmock-dev libbenchmark-dev
  # tools/function_lengths.sh (ctest layout.functions_within_80_lines): functions' start and end lines
  universal-ctags
  # viewer: GLFW window, GL/EGL through glvnd, Mesa's software renderer, PNG; Xvfb for its tests
  libglfw3-dev libgl-dev libegl-dev libgl1-mesa-dri libglx-mesa0 libegl-mesa0 libpng-dev
  xvfb xauth
  # lapknot serve: the HTTP server, password hashing (Argon2id); headless Chromium for its page tests
  libcpp-httplib-dev libsodium-dev chromium
  # the OpenIGTLink tests' peer (tests/hw/igtl_peer): a tracker and a bridge built on the reference library
  libopenigtlink-dev
)

missing=()
for p in "${packages[@]}"; do
  status=$(dpkg-query -W -f='${Status}' "$p" 2>/dev/null || true)
  [[ "$status" == "install ok installed" ]] || missing+=("$p")
done

if [[ ${#missing[@]} -eq 0 ]]; then
  exit 0
fi

echo "setup: installing ${missing[*]}"
sudo=""
if [[ $(id -u) -ne 0 ]]; then
  command -v sudo >/dev/null || { echo "setup: need root or sudo to install: ${missing[*]}" >&2; exit 1; }
  sudo="sudo"
fi
export DEBIAN_FRONTEND=noninteractive
$sudo apt-get update -qq
$sudo apt-get install -y -qq --no-install-recommends "${missing[@]}"
