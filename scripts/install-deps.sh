#!/usr/bin/env bash
# Installs every build and run-time dependency of StaMo Planner from Debian (bookworm).
# Idempotent; needs root (or sudo). Packaging fixes for Debian bookworm are included:
#  - libqhull-dev: MuJoCo's CMake config names the qhull include folder.
#  - libboost-{serialization,filesystem,system}-dev: OMPL's CMake config needs them.
#  - libopenblas0-openmp: replaces the reference BLAS that makes libtorch 5-6x slower.
set -euo pipefail
SUDO=""
if [ "$(id -u)" != "0" ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
PKGS=(
  build-essential cmake ninja-build pkg-config git ccache
  libopencv-dev libeigen3-dev
  libtorch-dev libopenblas0-openmp
  libnlopt-cxx-dev
  libompl-dev libboost-serialization-dev libboost-filesystem-dev libboost-system-dev
  libmujoco-dev libqhull-dev libosmesa6-dev
  libhdf5-dev
  cyclonedds-dev cyclonedds-tools
  libcli11-dev nlohmann-json3-dev libspdlog-dev libfmt-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  openssl  # scripts/make-security.sh (DDS Security test CA and identities; docs/security.md)
  python3-torch  # test-only: tests/fixtures/make_torchscript_encoder.py (system /usr/bin/python3)
  pybind11-dev python3-dev python3-numpy python3-pytest  # the Python module stamo (python/) and its tests
  clang-14 libclang-rt-14-dev libfuzzer-14-dev  # fuzz/ (libFuzzer targets) and scripts/proof.sh
  python3-h5py  # test-only: tests/fixtures/make_libero_file.py writes files in LIBERO's layout (libero_orientation_test)
  fastddsgen libfastrtps-dev  # examples/fastdds: a Fast DDS client generated from idl/plan.idl (FastDds.* test)
)
missing=()
for p in "${PKGS[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "[install-deps] installing: ${missing[*]}"
  $SUDO apt-get update
  $SUDO apt-get install -y --no-install-recommends "${missing[@]}"
else
  echo "[install-deps] all ${#PKGS[@]} packages present"
fi
