#!/usr/bin/env python3
"""Strong and weak scaling of one run over MPI ranks, modelled from what scripts/bench_ranks.sh
measured on the reference bed: the per-core rate (1 rank x 1 thread), the cost of a ghost grain
(the 2-rank run's time above half the 1-rank time, per ghost it held), and the ghost layer
(ghosts per square metre of cut face). Bricks come from the same recursive bisection as
src/domain (the longest side cut in proportion to ranks); a brick's ghosts are the layer on its
faces inside the bed. Between nodes each step adds the network: latency ALPHA per message and
per allreduce stage, bandwidth BETA (assumed, not measured here: typical InfiniBand).

usage: scaling_model.py WORKDIR [ROWS]   (WORKDIR: bench_ranks.sh's, ROWS: bench/results_ranks.tsv)
"""
import glob
import math
import os
import re
import statistics
import sys

ALPHA = 2e-6      # s, one message or one allreduce stage between nodes (assumed)
BETA = 10e9       # B/s between nodes (assumed)
GHOST_BYTES = 128  # per one-sphere ghost per step (x, v, w, q, sphere position)
CORES_PER_NODE = 64
COLLECTIVES_PER_STEP = 2  # the rebuild flag and the force scan's flag


def bed_extent(data):
    """Grain count and the bed's box (the data file's grains)."""
    lo, hi, n, atoms = [1e9] * 3, [-1e9] * 3, 0, False
    for line in open(data):
        if line.startswith("Atoms"):
            atoms = True
            continue
        if atoms:
            f = line.split()
            if len(f) >= 7:
                x = [float(v) for v in f[4:7]]
                lo = [min(a, b) for a, b in zip(lo, x)]
                hi = [max(a, b) for a, b in zip(hi, x)]
                n += 1
            elif n > 0 and f and not f[0].isdigit():
                break
    return n, lo, hi


def bricks(box, ranks):
    """The bricks' sides and which faces are cuts (inside the bed), by recursive bisection."""
    out = []

    def cut(size, inner, p):
        if p == 1:
            out.append((size, inner))
            return
        axis = max(range(3), key=lambda k: size[k])
        below = p // 2
        s_lo, s_hi = list(size), list(size)
        s_lo[axis] = size[axis] * below / p
        s_hi[axis] = size[axis] - s_lo[axis]
        i_lo, i_hi = [list(f) for f in inner], [list(f) for f in inner]
        i_lo[axis][1] = True   # the low half's upper face is a cut
        i_hi[axis][0] = True
        cut(s_lo, i_lo, below)
        cut(s_hi, i_hi, p - below)

    cut(list(box), [[False, False] for _ in range(3)], ranks)
    return out


def ghosts_of(brick, per_area):
    size, inner = brick
    area = 0.0
    for k in range(3):
        face = size[(k + 1) % 3] * size[(k + 2) % 3]
        area += face * (inner[k][0] + inner[k][1])
    return per_area * area


def main():
    work = sys.argv[1]
    rows_path = sys.argv[2] if len(sys.argv) > 2 else os.path.join(os.path.dirname(__file__), "..", "bench", "results_ranks.tsv")
    rows = [l.rstrip("\n").split("\t") for l in open(rows_path) if l.strip() and not l.startswith("#")]
    def median(size, variant):
        return statistics.median(float(r[5]) / int(r[4]) for r in rows if r[0] == size and r[1] == variant)
    n, lo, hi = bed_extent(os.path.join(work, "data", "bed50k.data"))
    step1, step2 = median("50k", "helica-1x1"), median("50k", "helica-2x1")  # s per step
    ghost_counts = []
    for log in glob.glob(os.path.join(work, "out", "ranks_50k_helica-2x1_*.log")):
        m = re.search(r"rank_ghost_grains = (.*)", open(log).read())
        if m:
            ghost_counts.append(statistics.mean(int(g) for g in m.group(1).split()))
    ghosts = statistics.mean(ghost_counts)
    per_grain = step1 / n                       # s per grain-step on one core
    per_ghost = max(0.0, step2 - step1 / 2) / ghosts  # s per ghost-step (duplicate pairs, drift, messages)
    box = [hi[k] - lo[k] for k in range(3)]
    face = box[1] * box[2]                      # the 2-rank cut: across x (8 x 8 cm box, bed height)
    per_area = ghosts / face                    # ghosts per m^2 of cut face
    density = n / (box[0] * box[1] * box[2])
    print(f"measured on the 50k bed: {1 / per_grain / 1e6:.2f} M grain-steps/s per core; "
          f"{ghosts:.0f} ghosts per rank on 2 ranks; a ghost costs {per_ghost / per_grain:.2f} grain-steps; "
          f"{per_area:.3g} ghosts per m^2 of cut ({per_area / density * 1e3:.2f} mm of bed)")
    print(f"assumed between nodes: latency {ALPHA * 1e6:.0f} us per message and allreduce stage, "
          f"{BETA / 1e9:.0f} GB/s, {CORES_PER_NODE} cores per node\n")

    def model(bed, grains, ranks):
        """Seconds per step on `ranks` ranks of one thread, and the parallel efficiency."""
        scale = (grains / density / (bed[0] * bed[1] * bed[2])) ** (1 / 3)
        sized = [b * scale for b in bed]  # the bed's proportions at this grain count
        worst = 0.0
        for brick in bricks(sized, ranks):
            own = grains / ranks
            g = ghosts_of(brick, per_area)
            t = own * per_grain + g * per_ghost
            if ranks > CORES_PER_NODE:
                neighbours = sum(brick[1][k][0] + brick[1][k][1] for k in range(3)) * 3  # faces, edges, corners
                t += neighbours * ALPHA + g * GHOST_BYTES / BETA
                t += COLLECTIVES_PER_STEP * ALPHA * math.log2(ranks)
            worst = max(worst, t)
        return worst, grains * per_grain / (ranks * worst)

    beds = {  # SPEC section 4, full size: proportions and grains
        "S1 stand (32 x 20 cm cylinder as a box, 2 mm)": ((0.2, 0.2, 0.32), 1.0e6, 1.4e12),
        "S2 craft bed (glass beads, no active region)": ((1.0, 0.4, 0.1), 1.9e6, 1.0e12),
        "S4 mass study bed (2 m x 40 cm x 10 cm)": ((2.0, 0.4, 0.1), 1.0e7, 6.0e12),
    }
    print("Strong scaling (one thread per rank): parallel efficiency and grains per rank")
    print("| bed | grains | 64 ranks | 512 ranks | 4096 ranks |")
    print("|---|---|---|---|---|")
    for name, (bed, grains, _) in beds.items():
        cells = []
        for p in (64, 512, 4096):
            _, e = model(bed, grains, p)
            cells.append(f"{e:.0%} ({grains / p:,.0f})")
        print(f"| {name} | {grains:.2g} | " + " | ".join(cells) + " |")
    print("\nWeak scaling on the S4 bed's proportions: efficiency at a fixed share per rank")
    print("| grains per rank | 64 ranks | 512 ranks | 4096 ranks |")
    print("|---|---|---|---|")
    for share in (5000, 20000, 100000):
        print(f"| {share:,} | " + " | ".join(f"{model((2.0, 0.4, 0.1), share * p, p)[1]:.0%}" for p in (64, 512, 4096)) + " |")
    print("\nWall time of one full-size run (particle-steps from the issue's table)")
    print("| run | particle-steps | 1 node (64 ranks) | 8 nodes (512 ranks) |")
    print("|---|---|---|---|")
    for name, (bed, grains, work_) in beds.items():
        cells = []
        for p in (64, 512):
            t, _ = model(bed, grains, p)
            cells.append(f"{work_ / grains * t / 3600:.1f} h")
        print(f"| {name} | {work_:.2g} | " + " | ".join(cells) + " |")


if __name__ == "__main__":
    main()
