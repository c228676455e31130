#!/usr/bin/env python3
"""Compares two runs of scripts/bench_variants.sh (TSV rows, one per run) variant by variant.

For each (variant, threads) in both files: the median rate of each and their ratio, and, where
both files have them, the median seconds of each phase (force, drift, finish, rebuild). Rows
whose rate or a phase moved by more than --threshold (default 5 %) are marked, so that a
regression shows up with the phase it came from. This VM's speed drifts by a few per cent
between runs: a mark says "look", alternated pairs say "changed".

    python3 scripts/bench_compare.py bench/variants_OLD.tsv bench/variants_NEW.tsv
"""

import argparse
import csv
import statistics
import sys

RATE = "M_particle_steps_s"
PHASES = ("force_s", "drift_s", "finish_s", "rebuild_s")


def read_rows(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f, delimiter="\t"))
    except OSError as e:
        sys.exit(f"bench_compare: {path}: {e.strerror}")
    if not rows or "variant" not in rows[0] or "threads" not in rows[0] or RATE not in rows[0]:
        sys.exit(f"bench_compare: {path}: not a bench_variants.sh table (needs variant, threads, {RATE})")
    groups = {}
    for line, row in enumerate(rows, start=2):
        key = (row["variant"], row["threads"])
        for column in (RATE,) + PHASES:
            text = row.get(column)
            if text in (None, ""):
                continue
            try:
                value = float(text)
            except ValueError:
                sys.exit(f"bench_compare: {path}: line {line}: {column} = '{text}' is not a number")
            groups.setdefault(key, {}).setdefault(column, []).append(value)
    return groups


def main():
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("old", help="TSV of the reference run")
    parser.add_argument("new", help="TSV of the run to compare")
    parser.add_argument("--threshold", type=float, default=5.0, help="percent change that marks a row (default 5)")
    args = parser.parse_args()
    if not args.threshold > 0:
        sys.exit(f"bench_compare: --threshold must be positive (got {args.threshold})")
    old, new = read_rows(args.old), read_rows(args.new)
    common = [key for key in new if key in old]
    if not common:
        sys.exit("bench_compare: the two tables have no (variant, threads) in common")
    print("variant\tthreads\trate_old\trate_new\trate_ratio\t" + "\t".join(f"{p}_ratio" for p in PHASES) + "\tmark")
    marked = 0
    for key in common:
        o, n = old[key], new[key]
        rate_old, rate_new = statistics.median(o[RATE]), statistics.median(n[RATE])
        ratio = rate_new / rate_old
        moved = abs(ratio - 1) * 100 > args.threshold
        cells = []
        for phase in PHASES:
            if phase in o and phase in n and statistics.median(o[phase]) > 0:
                r = statistics.median(n[phase]) / statistics.median(o[phase])
                moved = moved or (abs(r - 1) * 100 > args.threshold and statistics.median(o[phase]) >= 0.05)
                cells.append(f"{r:.3f}")
            else:
                cells.append("-")
        marked += moved
        print(f"{key[0]}\t{key[1]}\t{rate_old:.4g}\t{rate_new:.4g}\t{ratio:.3f}\t" + "\t".join(cells) +
              ("\t<-" if moved else "\t"))
    only = sorted(set(old) ^ set(new))
    if only:
        print("# in one table only: " + ", ".join(f"{v} ({t} threads)" for v, t in only))
    print(f"# {marked} of {len(common)} rows moved by more than {args.threshold:g} %")


if __name__ == "__main__":
    main()
