#!/usr/bin/env bash
# Builds the C++ library and its GoogleTest suite for 64-bit ARM (aarch64) with
# Debian's cross compiler and runs the suite under qemu-user, on an x86-64 Debian
# machine: the NEON kernel of the batched engine, which the x86 build does not compile.
#
#   bash scripts/test_arm64.sh            # build, ctest under qemu
#   bash scripts/test_arm64.sh --compare  # and diff every run against the native build
#
# --compare runs benchmarks/dump_batch.cpp (every built-in law, 32 gain rows, the C++
# tests' scenarios, 20 s runs, both engines) natively and under qemu and diffs the
# hex-float results; under emulation it takes several minutes. Emulated timings are not
# ARM speed figures.
set -euo pipefail
cd "$(dirname "$0")/.."

compare=0
for arg in "$@"; do
  case $arg in
    --compare) compare=1 ;;
    *) echo "usage: $0 [--compare]" >&2; exit 2 ;;
  esac
done

sudo_cmd=()
[[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
missing=()
for pkg in crossbuild-essential-arm64 qemu-user libeigen3-dev libxsimd-dev googletest cmake g++; do
  dpkg -s "$pkg" >/dev/null 2>&1 || missing+=("$pkg")
done
if ((${#missing[@]})); then
  echo "test_arm64: installing ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq "${missing[@]}" >/dev/null
fi

toolchain=$PWD/cmake/aarch64-linux-gnu.cmake
deps=$PWD/build/arm64-deps
gtest=$PWD/build/arm64-gtest

# Eigen and xsimd are header-only: the cross build sees only their two header trees
# (never the host's /usr/include, which holds amd64 headers) and Eigen's CMake package.
mkdir -p "$deps/usr/include" "$deps/usr/share/eigen3"
ln -sfn /usr/include/eigen3 "$deps/usr/include/eigen3"
ln -sfn /usr/include/xsimd "$deps/usr/include/xsimd"
rm -rf "$deps/usr/share/eigen3/cmake"
cp -r /usr/share/eigen3/cmake "$deps/usr/share/eigen3/cmake"

# GoogleTest from Debian's sources, cross compiled.
if [[ ! -f $gtest/lib/cmake/GTest/GTestConfig.cmake ]]; then
  echo "test_arm64: building GoogleTest for aarch64"
  cmake -S /usr/src/googletest -B "$gtest/build" -DCMAKE_TOOLCHAIN_FILE="$toolchain" \
    -DCMAKE_BUILD_TYPE=Release -DBUILD_GMOCK=OFF -DINSTALL_GTEST=ON \
    -DCMAKE_INSTALL_PREFIX="$gtest" >/dev/null
  cmake --build "$gtest/build" -j 2
  cmake --install "$gtest/build" >/dev/null
fi

cmake -S . -B build/arm64 -DCMAKE_TOOLCHAIN_FILE="$toolchain" \
  -DCMAKE_FIND_ROOT_PATH="$deps;$gtest" \
  -DQUADBENCH_BUILD_TESTS=ON -DQUADBENCH_BUILD_PYTHON=OFF >/dev/null
cmake --build build/arm64 -j 2
ctest --test-dir build/arm64 --output-on-failure

if ((compare)); then
  cmake -S . -B build/tests -DQUADBENCH_BUILD_TESTS=ON -DQUADBENCH_BUILD_PYTHON=OFF >/dev/null
  cmake --build build/tests -j 2 --target quadbench_dump_batch
  echo "test_arm64: dumping every run natively and under qemu (NEON)"
  build/tests/quadbench_dump_batch > build/arm64/runs-native.txt
  qemu-aarch64 -L /usr/aarch64-linux-gnu build/arm64/quadbench_dump_batch \
    > build/arm64/runs-neon.txt
  if cmp -s build/arm64/runs-native.txt build/arm64/runs-neon.txt; then
    echo "test_arm64: NEON and native results are bit-identical"
  else
    echo "test_arm64: $(diff build/arm64/runs-native.txt build/arm64/runs-neon.txt |
      grep -c '^>') of $(wc -l < build/arm64/runs-native.txt) run lines differ" \
      "(build/arm64/runs-native.txt, build/arm64/runs-neon.txt)"
  fi
fi
