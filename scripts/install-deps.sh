#!/usr/bin/env bash
# Installs calfree's build and test dependencies from Debian 12's packages.
# Idempotent: packages already present are skipped, and apt-get runs only when
# something is missing. Used by both README commands and by CI.
#   --fuzz   also the fuzzing toolchain (clang and libFuzzer), for scripts/fuzz.sh
set -euo pipefail

packages=(
  build-essential cmake pkg-config ninja-build git
  libbullet-dev            # physics of the simulated PA-10
  libopencv-dev            # marker detection, capture, image I/O
  libeigen3-dev            # kinematics and inverse kinematics
  libtbb-dev               # parallel pretraining
  libosmesa6-dev           # offscreen rendering of the hand-eye cameras
  libyaml-cpp-dev          # configs
  liburdfdom-dev           # robot models
  libsqlite3-dev sqlite3   # the database on disk
  libcli11-dev             # the command line
  libspdlog-dev libfmt-dev # logging and formatting
  nlohmann-json3-dev       # --json output
  libcpp-httplib-dev       # MJPEG camera streams of the hardware twin
  libplplot-dev plplot-driver-cairo  # PNG figures
  libgtest-dev libgmock-dev libbenchmark-dev  # tests and benchmarks
  libopenmpi-dev openmpi-bin  # pretraining across machines (pretrain --mpi, docs/scale-out.md)
)
fuzz_packages=(
  clang libclang-rt-14-dev  # libFuzzer and the sanitizer runtimes (docs/fuzzing.md)
)

for arg in "$@"; do
  case "$arg" in
    --fuzz) packages+=("${fuzz_packages[@]}") ;;
    *) echo "install-deps: unknown argument '$arg' (expected --fuzz)" >&2; exit 2 ;;
  esac
done

missing=()
for p in "${packages[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done

if [ ${#missing[@]} -eq 0 ]; then
  echo "install-deps: all ${#packages[@]} packages present"
  exit 0
fi

if [ "$(id -u)" -ne 0 ]; then
  echo "install-deps: missing packages (${missing[*]}); run as root to install them" >&2
  exit 1
fi
echo "install-deps: installing ${missing[*]}"
export DEBIAN_FRONTEND=noninteractive
apt-get update -qq
apt-get install -y -qq --no-install-recommends "${missing[@]}"
