#!/usr/bin/env bash
# Installs every system package Gannet needs to build and test, from Debian 12 packages.
# Idempotent: packages already present are skipped. Must run as root (or with sudo).
set -euo pipefail

packages=(
  build-essential cmake ninja-build git pkg-config clang libclang-rt-14-dev
  libcli11-dev libpugixml-dev nlohmann-json3-dev libeigen3-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libboost1.81-dev libsqlite3-dev sqlite3 libgeographiclib-dev
  libmosquitto-dev mosquitto openssl libssl-dev   # MQTT; TLS for MQTT, HTTPS/WSS and the test PKIs
  python3 python3-jsonschema python3-geojson python3-gpxpy
  python3-can gpsd gpsd-clients
  chromium
)

missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi
SUDO=""
[ "$(id -u)" -eq 0 ] || SUDO="sudo"
echo "install-deps: installing ${missing[*]}"
$SUDO apt-get update -q
DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -q --no-install-recommends "${missing[@]}"
