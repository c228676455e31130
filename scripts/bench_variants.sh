#!/usr/bin/env bash
# Helica-only rows of BENCHMARKS.md on the reference beds that scripts/bench_bed.sh made: the
# 50k bed alone against the same bed with a spinning P6 screw mesh, spheres against bispheres
# (aspect 1.1, on a bisphere bed relaxed once and saved), and the 1M bed's memory. Each pair is
# run back to back, REPEATS times interleaved, for each thread count; one TSV line per run.
# Knobs: BENCH_WORKDIR (as for bench_bed.sh), THREADS ("1 2"), REPEATS (2), STEPS (2000).
set -euo pipefail
cd "$(dirname "$0")/.."
cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release -DHELICA_NATIVE=ON -DHELICA_BUILD_TESTS=OFF >/dev/null
cmake --build build-bench -j"$(nproc)" --target helica >/dev/null
bin=$(pwd)/build-bench/helica
data=${BENCH_WORKDIR:-${TMPDIR:-/tmp}/helica-bed-bench}/data
for f in bed50k.data; do
  [ -f "$data/$f" ] || { echo "$data/$f missing: run scripts/bench_bed.sh first (it builds the beds)" >&2; exit 1; }
done
threads=${THREADS:-1 2}
repeats=${REPEATS:-2}
steps=${STEPS:-2000}
# The bisphere bed: each grain of the 50k bed becomes a bisphere inscribed in it, which then
# falls into contact and is brought to rest with a drag (100 /s) over 24,000 steps (0.12 s).
state=$data/bisphere50k_relaxed.ckpt
if [ ! -f "$state" ]; then
  echo "# relaxing the bisphere bed once (several minutes)" >&2
  "$bin" bench --data "$data/bed50k.data" --shape bisphere --warmup 24000 --relax-drag 100 --steps 1 \
    --threads 2 --save-state "$state" >/dev/null
fi
run() {  # label, threads, args...
  local label=$1 t=$2
  shift 2
  "$bin" bench --threads "$t" "$@" | awk -F' = ' -v label="$label" -v t="$t" '
    /particle_steps_per_second/ {ps = $2} /Neighbor list builds/ {nb = $2} /mesh_only_rebuilds/ {mr = $2}
    /rebuild_seconds/ {rs = $2} /^run_bytes_per_particle/ {rb = $2} /^end_bytes_per_particle/ {eb = $2}
    /kinetic_energy/ {split($2, k, " "); ke = k[1]}
    /^force_seconds/ {fs = $2} /^drift_seconds/ {ds = $2} /^finish_seconds/ {hs = $2}
    END {printf "%s\t%s\t%.4g\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n", label, t, ps / 1e6, nb, mr, rs, rb, eb, ke, fs, ds, hs}'
}
# The phase columns (force, drift, finish seconds) let scripts/bench_compare.py say where a
# change between two runs of this script came from.
printf "variant\tthreads\tM_particle_steps_s\tfull_rebuilds\tmesh_only_rebuilds\trebuild_s\trun_B_per_particle\tend_B_per_particle\tkinetic_J\tforce_s\tdrift_s\tfinish_s\n"
for t in $threads; do
  for r in $(seq "$repeats"); do
    run plain50k "$t" --data "$data/bed50k.data" --warmup 500 --steps "$steps"
    run screw60rpm "$t" --data "$data/bed50k.data" --warmup 500 --steps "$steps" --screw-rpm 60
    run sphere50k_short "$t" --data "$data/bed50k.data" --warmup 20 --steps 500
    run bisphere50k_relaxed "$t" --data "$data/bed50k.data" --shape bisphere --start-state "$state" --warmup 20 --steps 500
  done
  if [ -f "$data/bed1m.data" ]; then run bed1m "$t" --data "$data/bed1m.data" --warmup 50 --steps 200; fi
  if [ -f "$data/bed200k.data" ]; then run bed200k "$t" --data "$data/bed200k.data" --warmup 50 --steps 1000; fi
done
