#!/usr/bin/env bash
# The checks too slow for every commit: each libFuzzer harness for SECONDS (default 60), then
# the CTest suite built with ASan + UBSan (build-asan/, GCC), long tests excluded by label.
#   scripts/check_deep.sh [SECONDS]
# Installs clang first (scripts/install_deps.sh --deep). Exit 0 only when no harness found a
# crash and every test passed under the sanitizers.
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
scripts/install_deps.sh --deep
[ -x build/helica ] || { cmake -S . -B build -DCMAKE_BUILD_TYPE=Release >/dev/null && cmake --build build -j"$(nproc)" --target helica; }
status=0
scripts/fuzz.sh "$seconds" || status=1
if [ ! -f build-asan/CMakeCache.txt ]; then
  cmake -S . -B build-asan -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHELICA_SANITIZE=address -DHELICA_BUILD_BENCHMARKS=OFF >/dev/null
fi
cmake --build build-asan -j"$(nproc)"
# detect_leaks=0: MuJoCo and OpenMP keep process-lifetime allocations that LeakSanitizer reports.
# Excluded: the MPI cases (mpirun's own allocations are what the sanitizer would report) and
# the check that the release build's batched contact law vectorises (instrumented code does not).
ASAN_OPTIONS=detect_leaks=0:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1 \
  ctest --test-dir build-asan -j"$(nproc)" --timeout 1800 --label-exclude "mpi" \
  -E '^Build[.]BatchLawVectorisesInEveryClone$' || status=1
exit $status
