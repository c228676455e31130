#!/usr/bin/env bash
# A study's runs shared among MPI ranks against one process with as many threads: the CI-sized
# S2 craft at 2 speeds x Earth/Moon (4 runs of 0.25 s on its ~1,500-grain bed, beds made first
# and left out of the timing), RUNS timings of each alternately; writes bench/study_ranks.tsv and
# prints the median wall times and their ratio.
#   bash scripts/bench_study_ranks.sh [RANKS (default: nproc)] [RUNS (default 3)]
set -euo pipefail
cd "$(dirname "$0")/.."
ranks=${1:-$(nproc)}
runs=${2:-3}
helica=$(pwd)/build/helica
[ -x "$helica" ] || { echo "build first: bash scripts/test.sh" >&2; exit 2; }
command -v mpirun >/dev/null || { echo "mpirun not found (apt-get install openmpi-bin)" >&2; exit 2; }
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
cp examples/mbd/s2_p6_ci.toml "$work/ci.toml"
cd "$work"
study=(study ci.toml --rpm 30,60 --gravity earth,moon -d 0.25 --quiet --no-run-figures)
root=()
[ "$(id -u)" = 0 ] && root=(--allow-run-as-root)
"$helica" "${study[@]}" --beds -t "$ranks" >/dev/null
seconds() { local t0 t1; t0=$(date +%s.%N); "$@" >/dev/null; t1=$(date +%s.%N); awk -v a="$t0" -v b="$t1" 'BEGIN {print b - a}'; }
threads=() shared=()
for _ in $(seq "$runs"); do
  threads+=("$(seconds "$helica" "${study[@]}" -t "$ranks" -o one)")
  shared+=("$(seconds mpirun "${root[@]}" --oversubscribe -np "$ranks" "$helica" "${study[@]}" -t 1 -o ranks)")
done
median() { printf '%s\n' "$@" | sort -g | awk '{a[NR]=$1} END {print (NR % 2) ? a[(NR+1)/2] : (a[NR/2]+a[NR/2+1])/2}'; }
m1=$(median "${threads[@]}")
m2=$(median "${shared[@]}")
cd - >/dev/null
{
  printf 'mode\tprocesses\tthreads_each\twall_s\n'
  for t in "${threads[@]}"; do printf 'one_process\t1\t%s\t%.3f\n' "$ranks" "$t"; done
  for t in "${shared[@]}"; do printf 'mpi_ranks\t%s\t1\t%.3f\n' "$ranks" "$t"; done
} > bench/study_ranks.tsv
printf 'one process, %s threads: median %.2f s\n%s MPI ranks, 1 thread each: median %.2f s\nratio %.2f\n' \
  "$ranks" "$m1" "$ranks" "$m2" "$(awk -v a="$m1" -v b="$m2" 'BEGIN {print a / b}')"
