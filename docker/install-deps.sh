#!/usr/bin/env bash
# The one package list of pealab. Used by the Makefile, the Dockerfile and CI.
# Installs (as root, with apt-get) only what is missing, so a second run costs a dpkg query.
set -euo pipefail

PACKAGES=(
  build-essential cmake ninja-build pkg-config git ca-certificates
  libeigen3-dev            # 3.4: core linear algebra (fixed-size types)
  libboost-dev             # 1.74: Boost.Beast + Asio (header-only); do not mix with libboost1.81-dev
  nlohmann-json3-dev       # 3.11: JSON at the server's edge
  libsqlite3-dev sqlite3   # 3.40: RunStore
  libzstd-dev              # 1.5: lossless compression of stored trace blobs (db/trace_codec)
  libxxhash-dev            # 0.8: XXH64 checksums of stored trace blobs, verified on read
  libcli11-dev             # CLI parsing for build/pealab
  libspdlog-dev            # structured request logs
  libmatio-dev             # MATLAB .mat trace export
  libcomedi-dev            # 0.11: the `comedi` stage backend (DAQ boards: AO to the amplifier, AI from the sensor)
  libssl-dev               # 3.0: OpenSSL libcrypto: SHA-256 of controller plugins, constant-time token compare
  libgtest-dev libgmock-dev googletest  # unit and integration tests
  libbenchmark-dev         # Google Benchmark
  chromium                 # headless browser for the Playwright tests (/usr/bin/chromium)
  curl python3             # used by the server integration tests and the docs' examples
  python3-jsonschema       # 4.10: the integration tests check every answer against the OpenAPI document
  python3-venv python3-numpy python3-setuptools python3-wheel  # the Python client: an offline venv install (pip needs wheel for bdist_wheel) that sees Debian's numpy
  octave                   # 7.3: octave-cli runs the MATLAB/Octave client's test (~120 packages, ~280 MB, ~3 min)
)

# --build (the container's build stage): what building the server needs, not what the tests do.
if [ "${1:-}" = "--build" ]; then
  test_only=" libgtest-dev libgmock-dev googletest libbenchmark-dev chromium curl python3 python3-jsonschema sqlite3 git python3-venv python3-numpy python3-setuptools python3-wheel octave "
  kept=()
  for p in "${PACKAGES[@]}"; do [[ "$test_only" == *" $p "* ]] || kept+=("$p"); done
  PACKAGES=("${kept[@]}")
fi

missing=()
for p in "${PACKAGES[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
# Node.js >= 18 and npm (tests/e2e pins a playwright-core whose `engines` accepts Debian 12's Node
# 18). A node that is already there and new enough is kept (e.g. one from NodeSource). Otherwise
# `nodejs` comes from whichever apt source offers the newest one: Debian's 18 ships npm as its own
# package, NodeSource's bundles npm and conflicts with Debian's `npm`, so npm is asked for only if
# the nodejs just installed did not bring it.
node_major() { node -p 'process.versions.node.split(".")[0]' 2>/dev/null || echo 0; }
need_node=0
if ! command -v node >/dev/null 2>&1 || [ "$(node_major)" -lt 18 ]; then need_node=1; fi

if [ ${#missing[@]} -eq 0 ] && [ $need_node -eq 0 ] && command -v npm >/dev/null 2>&1; then
  exit 0
fi
SUDO=""
if [ "$(id -u)" -ne 0 ]; then
  if command -v sudo >/dev/null 2>&1; then SUDO="sudo"; else
    echo "install-deps: missing packages (${missing[*]}$([ $need_node -eq 1 ] && echo ' nodejs')) and not root; install them or run as root" >&2
    exit 1
  fi
fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
if [ $need_node -eq 1 ]; then missing+=(nodejs); fi
if [ ${#missing[@]} -gt 0 ]; then
  echo "install-deps: installing ${missing[*]}"
  $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi
if ! command -v npm >/dev/null 2>&1; then
  echo "install-deps: installing npm"
  $SUDO apt-get install -y -qq --no-install-recommends npm
fi
if [ "$(node_major)" -lt 18 ]; then
  echo "install-deps: node $(node --version 2>/dev/null) is older than 18, which the browser tests need" >&2
  exit 1
fi
