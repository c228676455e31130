#!/usr/bin/env python3
"""Compares the result files of two Helica output folders (run, sweep or study), leaving out
what legitimately differs between two runs of the same inputs: wall-clock timings and the
folders' own absolute paths.

    scripts/compare_outputs.py REFERENCE_DIR OUTPUT_DIR [--rel-tol 1e-9] [--files a.csv,b.json]
                               [--roots REFERENCE_ROOT,OUTPUT_ROOT]

Compared: every *.csv and *.json below REFERENCE_DIR (or the --files list, paths relative to
both folders) against the same path below OUTPUT_DIR. JSON keys and CSV columns that hold wall
times (names ending in "seconds" or "_s" with "wall" in them, "steps_per_second",
"particle_steps_per_second") are skipped; strings have each folder's absolute path (or the
--roots given for each side) replaced by "<out>". Numbers must agree exactly (--rel-tol 0, the default: the same bits, as the shortest
round-trip text Helica writes) or to the relative tolerance given. Exit status 0 when all
agree, 1 with one line per difference (at most 20 per file) otherwise, 2 on bad arguments.
"""
import argparse
import csv
import json
import math
import os
import sys

TIMING_KEYS = {"steps_per_second", "particle_steps_per_second", "wall_s", "wall_seconds", "loop_seconds"}


def is_timing(name):
    return name in TIMING_KEYS or name.endswith("_seconds") or name.endswith("seconds_s")


def numbers_agree(a, b, tol):
    if a == b:
        return True
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    if tol <= 0:
        return False
    return abs(a - b) <= tol * max(abs(a), abs(b))


def as_number(text):
    try:
        return float(text)
    except ValueError:
        return None


def compare_json(a, b, path, tol, roots, out):
    if isinstance(a, dict) and isinstance(b, dict):
        for k in sorted(set(a) | set(b)):
            if is_timing(k):
                continue
            if k not in a or k not in b:
                out.append(f"{path}.{k}: only in {'output' if k in b else 'reference'}")
                continue
            compare_json(a[k], b[k], f"{path}.{k}", tol, roots, out)
        return
    if isinstance(a, list) and isinstance(b, list):
        if len(a) != len(b):
            out.append(f"{path}: {len(a)} items -> {len(b)}")
            return
        for i, (x, y) in enumerate(zip(a, b)):
            compare_json(x, y, f"{path}[{i}]", tol, roots, out)
        return
    if isinstance(a, str) and isinstance(b, str):
        if a.replace(roots[0], "<out>") != b.replace(roots[1], "<out>"):
            out.append(f"{path}: {a!r} -> {b!r}")
        return
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        if a != b:
            out.append(f"{path}: {a!r} -> {b!r}")
        return
    if isinstance(a, (int, float)) and isinstance(b, (int, float)):
        if not numbers_agree(float(a), float(b), tol):
            out.append(f"{path}: {a!r} -> {b!r}")
        return
    out.append(f"{path}: {a!r} -> {b!r}")


def read_csv(path):
    comments, rows = [], []
    with open(path, newline="") as f:
        for line in f:
            if line.startswith("#"):
                comments.append(line.rstrip("\n"))
            else:
                rows.append(line)
    return comments, list(csv.reader(rows))


def compare_csv(pa, pb, tol, roots, out):
    ca, ra = read_csv(pa)
    cb, rb = read_csv(pb)
    if [c.replace(roots[0], "<out>") for c in ca] != [c.replace(roots[1], "<out>") for c in cb]:
        out.append("comment lines differ")
    if not ra or not rb:
        if ra != rb:
            out.append("one file has no rows")
        return
    if ra[0] != rb[0]:
        out.append(f"header {ra[0]} -> {rb[0]}")
        return
    header = ra[0]
    if len(ra) != len(rb):
        out.append(f"{len(ra) - 1} rows -> {len(rb) - 1}")
    for r, (x, y) in enumerate(zip(ra[1:], rb[1:]), start=1):
        for c, name in enumerate(header):
            if is_timing(name):
                continue
            u = x[c] if c < len(x) else ""
            v = y[c] if c < len(y) else ""
            if u == v:
                continue
            nu, nv = as_number(u), as_number(v)
            if nu is not None and nv is not None and numbers_agree(nu, nv, tol):
                continue
            if u.replace(roots[0], "<out>") == v.replace(roots[1], "<out>"):
                continue
            out.append(f"row {r} {name}: {u} -> {v}")


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("reference")
    p.add_argument("output")
    p.add_argument("--rel-tol", type=float, default=0.0)
    p.add_argument("--files", default="", help="comma-separated paths relative to both folders")
    p.add_argument("--roots", default="", help="the paths standing for <out> in each side's strings")
    a = p.parse_args()
    if not os.path.isdir(a.reference) or not os.path.isdir(a.output):
        print("both arguments must be folders", file=sys.stderr)
        return 2
    roots = (os.path.abspath(a.reference), os.path.abspath(a.output))
    if a.roots:
        parts = a.roots.split(",")
        if len(parts) != 2:
            print("--roots takes two paths, comma-separated", file=sys.stderr)
            return 2
        roots = (parts[0], parts[1])
    if a.files:
        files = [f.strip() for f in a.files.split(",") if f.strip()]
    else:
        files = []
        for d, _, names in os.walk(a.reference):
            for n in names:
                if n.endswith(".csv") or n.endswith(".json"):
                    files.append(os.path.relpath(os.path.join(d, n), a.reference))
        files.sort()
    failed = 0
    for rel in files:
        pa, pb = os.path.join(a.reference, rel), os.path.join(a.output, rel)
        if not os.path.exists(pa) or not os.path.exists(pb):
            print(f"{rel}: missing in {'reference' if not os.path.exists(pa) else 'output'}")
            failed += 1
            continue
        diffs = []
        if rel.endswith(".json"):
            with open(pa) as fa, open(pb) as fb:
                compare_json(json.load(fa), json.load(fb), "", a.rel_tol, roots, diffs)
        else:
            compare_csv(pa, pb, a.rel_tol, roots, diffs)
        for d in diffs[:20]:
            print(f"{rel}: {d}")
        if len(diffs) > 20:
            print(f"{rel}: ... and {len(diffs) - 20} more")
        failed += bool(diffs)
    print(f"compared {len(files)} files: {'all agree' if not failed else f'{failed} differ'}")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
