#!/usr/bin/env bash
# Runs each libFuzzer harness of fuzz/ for SECONDS (default 60) and prints, per harness, the
# inputs executed and the crashes found. Builds them first in build-fuzz/ (clang, ASan + UBSan),
# with seed corpora from examples/ and fuzz/seeds/. A crash leaves its input in
# build-fuzz/crashes/<harness>/; such inputs become regression tests.
#   scripts/fuzz.sh [SECONDS] [HARNESS...]     (harnesses: config stl checkpoint scaling_csv mjcf)
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-60}"
shift || true
harnesses=("$@")
[ ${#harnesses[@]} -gt 0 ] || harnesses=(config stl checkpoint scaling_csv mjcf)
command -v clang++ >/dev/null || { echo "fuzz.sh: clang++ not found: scripts/install_deps.sh --deep installs it"; exit 2; }
root="$PWD"
build="$root/build-fuzz"
if [ ! -f "$build/CMakeCache.txt" ]; then
  CC=clang CXX=clang++ cmake -S . -B "$build" -DCMAKE_BUILD_TYPE=RelWithDebInfo -DHELICA_FUZZ=ON \
    -DHELICA_BUILD_TESTS=OFF -DHELICA_BUILD_BENCHMARKS=OFF -DHELICA_MPI=OFF >/dev/null
fi
cmake --build "$build" -j"$(nproc)" --target $(printf 'fuzz_%s ' "${harnesses[@]}") >/dev/null

# Seed corpora: what users give each reader.
mkdir -p "$build/corpus"
for h in "${harnesses[@]}"; do mkdir -p "$build/corpus/$h"; done
find examples tests/reference -name '*.toml' -not -path '*/out/*' -exec cp -f {} "$build/corpus/config/" \; 2>/dev/null || true
cp -f examples/geometry/*.stl "$build/corpus/stl/" 2>/dev/null || true
cp -f examples/scaling/*.csv "$build/corpus/scaling_csv/" 2>/dev/null || true
cp -f fuzz/seeds/*.xml "$build/corpus/mjcf/" 2>/dev/null || true
if [ -x build/helica ]; then
  # A coarse generated screw as binary and ASCII STL seeds, and a tiny bed as the checkpoint seed.
  build/helica geometry fuzz/seeds/coarse_screw.toml --stl "$build/corpus/stl/screw.stl" >/dev/null 2>&1 || true
  build/helica geometry fuzz/seeds/coarse_screw.toml --stl "$build/corpus/stl/screw_ascii.stl" --ascii \
    >/dev/null 2>&1 || true
  mkdir -p "$build/seed_bed"
  cp -f fuzz/seeds/tiny_bed.toml "$build/seed_bed/"
  (cd "$build/seed_bed" && "$root/build/helica" bed tiny_bed.toml -q >/dev/null 2>&1 || true)
  cp -f "$build/seed_bed/tiny_bed.ckpt" "$build/corpus/checkpoint/" 2>/dev/null || true
fi

status=0
# The inputs earlier runs found (tests/fuzz_inputs/<harness>/) are run once first.
for h in "${harnesses[@]}"; do
  if [ -d "tests/fuzz_inputs/$h" ] && [ -n "$(ls -A "tests/fuzz_inputs/$h")" ]; then
    "$build/fuzz/fuzz_$h" tests/fuzz_inputs/"$h"/* >"$build/regressions_$h.log" 2>&1 \
      || { echo "fuzz.sh: a saved input of $h fails again: $build/regressions_$h.log"; status=1; }
  fi
done
printf '%-12s %12s %8s %8s\n' harness inputs seconds crashes
for h in "${harnesses[@]}"; do
  crashes="$build/crashes/$h"
  mkdir -p "$crashes"
  log="$build/fuzz_$h.log"
  # -rss_limit_mb: a reader that allocates past this is a bug (inputs are bounded first).
  # Not stopping at the first crash: -fork=1 keeps fuzzing and collects each crash input.
  set +e
  "$build/fuzz/fuzz_$h" "$build/corpus/$h" -max_total_time="$seconds" -rss_limit_mb=4096 -timeout=20 -max_len=65536 \
    -artifact_prefix="$crashes/" -print_funcs=0 -fork=1 -ignore_crashes=1 -ignore_timeouts=1 \
    -ignore_ooms=1 >"$log" 2>&1
  set -e
  # Fork mode's progress lines ("#N: cov: ...") count the inputs of all its jobs.
  inputs=$( (grep -o '^#[0-9]*' "$log" || true) | tr -d '#' | sort -n | tail -1)
  found=$(find "$crashes" -type f | wc -l)
  printf '%-12s %12s %8s %8s\n' "$h" "${inputs:-0}" "$seconds" "$found"
  [ "$found" -eq 0 ] || status=1
done
exit $status
