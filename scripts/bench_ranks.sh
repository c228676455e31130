#!/usr/bin/env bash
# One run over MPI ranks (src/domain) against OpenMP threads and against LIGGGHTS's own ranks,
# on the reference beds of ../shared/bench, interleaved in one invocation: Helica 1 rank x 1
# thread, 1 x 2 threads and 2 ranks x 1 thread; LIGGGHTS (cdt) on 1 and 2 ranks. Prints the
# table and writes the raw rows to bench/results_ranks.tsv. Needs lammps (to settle the beds
# once), liggghts and openmpi-bin; knobs: SIZES ("50k 200k"), REPEATS, NSTEPS, NSTEPS_200K.
set -euo pipefail
cd "$(dirname "$0")/.."
root=$(pwd)
cmake -S . -B build-bench -DCMAKE_BUILD_TYPE=Release -DHELICA_NATIVE=ON -DHELICA_BUILD_TESTS=OFF >/dev/null
cmake --build build-bench -j"$(nproc)" --target helica >/dev/null
work=${BENCH_WORKDIR:-${TMPDIR:-/tmp}/helica-bed-bench}
mkdir -p "$work"
cp -rn ../shared/bench/. "$work/" 2>/dev/null || cp -r ../shared/bench/. "$work/"
chmod -R u+w "$work"
SIZES=${SIZES:-"50k 200k"}
REPEATS=${REPEATS:-2}
NSTEPS=${NSTEPS:-5000}
NSTEPS_200K=${NSTEPS_200K:-1000}
NWARM=${NWARM:-500}
MPIRUN=${MPIRUN:-"mpirun --allow-run-as-root --bind-to core --map-by core"}
export OMPI_MCA_btl=${OMPI_MCA_btl:-self,vader}
(cd "$work" && SIZES="$SIZES" ./run.sh --prepare-only)
rows=$root/bench/results_ranks.tsv
echo -e "# size\tvariant\trep\tatoms\tsteps\tloop_s\tmps\texchange_share" >"$rows"
echo "== $(date -u +%FT%TZ)  $(lscpu | sed -n 's/^Model name: *//p') $(getconf _NPROCESSORS_ONLN) cores; liggghts $(dpkg-query -W -f='${Version}' liggghts)"
for rep in $(seq 1 "$REPEATS"); do
  for size in $SIZES; do
    data=$work/data/bed$size.data
    steps=$NSTEPS
    [[ $size == 200k ]] && steps=$NSTEPS_200K
    for variant in helica-1x1 helica-1x2 helica-2x1 liggghts-1 liggghts-2; do
      helica="$root/build-bench/helica bench --data $data --steps $steps --warmup $NWARM --skin 0.0002"
      case $variant in
        helica-1x1) cmd="env OMP_NUM_THREADS=1 $helica --threads 1" ;;
        helica-1x2) cmd="env OMP_NUM_THREADS=2 $helica --threads 2" ;;
        helica-2x1) cmd="$MPIRUN -np 2 -x OMP_NUM_THREADS=1 $helica --threads 1" ;;
        liggghts-*) cmd="$MPIRUN -np ${variant#liggghts-} -x OMP_NUM_THREADS=1 liggghts -in in.bench -var model rolling
                         -var rollmodel cdt -var skin 0.0002 -var newt off -var data $data -var nsteps $steps
                         -var nwarm $NWARM -log none" ;;
      esac
      log=$work/out/ranks_${size}_${variant}_${rep}.log
      echo "   [$size $variant rep=$rep]" >&2
      (cd "$work/liggghts" && $cmd) >"$log" 2>&1
      python3 - "$log" "$size" "$variant" "$rep" >>"$rows" <<'PY'
import re, sys
log, size, variant, rep = sys.argv[1:]
text = open(log, errors="replace").read().split("BENCH-TIMED-RUN-BEGIN")[-1]
loop, procs, steps, atoms = re.findall(r"Loop time of ([0-9.eE+-]+) on (\d+) procs? for (\d+) steps with (\d+) atoms", text)[-1]
share = re.findall(r"rank_exchange_share = (.*)", text)
share = max(float(x) for x in share[-1].split()) if share else float("nan")
mps = int(atoms) * int(steps) / float(loop) / 1e6
print(f"{size}\t{variant}\t{rep}\t{atoms}\t{steps}\t{loop}\t{mps:.3f}\t{share:.3f}")
PY
    done
  done
done
python3 - "$rows" <<'PY'
import collections, statistics, sys
rows = [l.rstrip("\n").split("\t") for l in open(sys.argv[1]) if l.strip() and not l.startswith("#")]
mps = collections.defaultdict(list)
share = collections.defaultdict(list)
for size, variant, rep, atoms, steps, loop, m, s in rows:
    mps[size, variant].append(float(m))
    share[size, variant].append(float(s))
for size in dict.fromkeys(r[0] for r in rows):
    med = {v: statistics.median(mps[size, v]) for (s, v) in mps if s == size}
    print(f"\n{size} bed, million particle-steps/s (median of {len(mps[size, 'helica-1x1'])}):")
    print("| engine | 1 rank x 1 thread | 1 rank x 2 threads | 2 ranks x 1 thread | 1 -> 2 ranks | exchange share (2 ranks) |")
    print("|---|---|---|---|---|---|")
    print(f"| Helica | {med['helica-1x1']:.3f} | {med['helica-1x2']:.3f} | **{med['helica-2x1']:.3f}** | "
          f"{med['helica-2x1'] / med['helica-1x1']:.2f}x | {statistics.median(share[size, 'helica-2x1']):.1%} |")
    print(f"| LIGGGHTS (cdt) | {med['liggghts-1']:.3f} | | {med['liggghts-2']:.3f} | {med['liggghts-2'] / med['liggghts-1']:.2f}x | |")
    print(f"| **Helica / LIGGGHTS** | {med['helica-1x1'] / med['liggghts-1']:.2f}x | | "
          f"**{med['helica-2x1'] / med['liggghts-2']:.2f}x** | | |")
    print(f"2 ranks x 1 thread against 1 rank x 2 threads: {med['helica-2x1'] / med['helica-1x2']:.2f}x")
PY
