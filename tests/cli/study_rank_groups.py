#!/usr/bin/env python3
"""`helica study` over MPI rank groups, through the real program: the tiny wheeled-craft study on
4 ranks in groups of 2 (`--ranks-per-run 2`: two points side by side, each run divided between
its group's 2 ranks) gives the one-process study.csv to round-off, and the same bytes twice; one
point (`--point 1`) on 2 ranks gives that point's one-process result; a group size that does not
divide the ranks, or one given to a single process, is refused with the reason; `--slurm
--ranks-per-run 2` writes array tasks of 2 ranks started by srun.

usage: study_rank_groups.py HELICA MPIEXEC SOURCE_DIR SCRATCH_DIR
"""
import csv
import json
import os
import shutil
import subprocess
import sys

# Round-off of another summation order grows through the contact network over a run (a granular
# flow is chaotic), so the study's means over its short windows (velocity, power, torque) of the
# 2-rank runs differ from one process's by what that growth reaches: measured 1.1e-5 and 2.0e-4
# of a column's largest value with two summation orders of the same engine. 1e-2 keeps a margin
# over that and still catches a lost or doubled load (a whole contact's share).
TOLERANCE = 1e-2


def main():
    helica, mpiexec, source, scratch = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3]), os.path.abspath(sys.argv[4])
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    config = os.path.join(scratch, "tiny_study.toml")
    shutil.copy(os.path.join(source, "tests", "reference", "tiny_study.toml"), config)
    env = dict(os.environ, OMPI_MCA_btl_vader_single_copy_mechanism="none", OMP_NUM_THREADS="1")
    failures = []

    def study(name, ranks, *extra, expect_rc=0):
        out = os.path.join(scratch, name)
        cmd = [helica, "study", config, "-o", out, "-q", "--no-run-figures", "-t", "1", *extra]
        if ranks:
            cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        if done.returncode != expect_rc:
            failures.append(f"{name}: exit {done.returncode}, expected {expect_rc}\n{done.stdout[-800:]}\n"
                            f"{done.stderr[-800:]}")
        return out, done

    def table(out):
        with open(os.path.join(out, "study.csv")) as f:
            return [r for r in csv.reader(f) if r and not r[0].startswith("#")]

    def numbers(head, row):
        values = {}
        for c, x in zip(head, row):
            if c == "wall_s":
                continue
            try:
                values[c] = float(x)
            except ValueError:
                values[c] = x
        return values

    serial, _ = study("one_process", 0)
    groups, _ = study("groups_of_two", 4, "--ranks-per-run", "2")
    again, _ = study("groups_of_two_again", 4, "--ranks-per-run", "2")
    a, b = table(serial), table(groups)
    if len(a) != 5 or len(b) != len(a) or a[0] != b[0]:
        failures.append(f"groups of 2: {len(b) - 1} rows against {len(a) - 1}")
    else:
        head = a[0]
        rows_a = [numbers(head, r) for r in a[1:]]
        rows_b = [numbers(head, r) for r in b[1:]]
        worst, where = 0.0, ""
        for c in rows_a[0]:
            if isinstance(rows_a[0][c], str):
                for x, y in zip(rows_a, rows_b):
                    if x[c] != y[c]:
                        failures.append(f"groups of 2: {c} is {y[c]} against {x[c]}")
                continue
            scale = max(abs(r[c]) for r in rows_a)
            for x, y in zip(rows_a, rows_b):
                d = abs(x[c] - y[c]) / scale if scale > 0 else 0.0
                if d > worst:
                    worst, where = d, c
        if worst > TOLERANCE:
            failures.append(f"groups of 2: {where} differs by {worst:.3g} of its largest value")
        print(f"study on 4 ranks in groups of 2 against one process: largest difference {worst:.3g} ({where})")
    # The same bits twice but for the wall times.
    strip = lambda rows: [[x for c, x in zip(rows[0], r) if c != "wall_s"] for r in rows]
    if strip(table(again)) != strip(b):
        failures.append("two studies on 4 ranks in groups of 2 wrote different study.csv values")

    # One point divided among 2 ranks: its study_point.json against the one-process study's entry.
    point, _ = study("point_on_two", 2, "--point", "1")
    with open(os.path.join(serial, "study.json")) as f:
        whole = json.load(f)
    entry = whole["runs"][1]
    found = [os.path.join(d, "study_point.json") for d, _, names in os.walk(point) if "study_point.json" in names]
    if len(found) != 1:
        failures.append(f"--point 1 on 2 ranks: {len(found)} study_point.json files")
    else:
        with open(found[0]) as f:
            mine = json.load(f)
        p_one, p_two = entry["vehicle"]["velocity_m_s"], mine["vehicle"]["velocity_m_s"]
        d = abs(p_one - p_two) / max(abs(p_one), 1e-12)
        if mine.get("status") != "ok" or entry["rpm"] != mine["rpm"] or d > TOLERANCE:
            failures.append(f"--point 1 on 2 ranks: status {mine.get('status')}, rpm {mine['rpm']} against {entry['rpm']}, "
                            f"velocity {p_two} against {p_one}")
        print(f"point 1 on 2 ranks against one process: velocity {p_two:.9g} against {p_one:.9g} ({d:.3g})")

    # Refusals.
    _, done = study("groups_of_three", 4, "--ranks-per-run", "3", expect_rc=2)
    if "--ranks-per-run 3 does not divide the 4 ranks" not in done.stderr:
        failures.append(f"--ranks-per-run 3 on 4 ranks: no reason given\n{done.stderr[-400:]}")
    _, done = study("groups_alone", 0, "--ranks-per-run", "2", expect_rc=2)
    if "started as one process" not in done.stderr:
        failures.append(f"--ranks-per-run 2 on one process: no reason given\n{done.stderr[-400:]}")
    slurm, _ = study("slurm", 0, "--slurm", "--ranks-per-run", "2")
    with open(os.path.join(slurm, "study_array.slurm")) as f:
        script = f.read()
    if "#SBATCH --ntasks=2" not in script or "\nsrun " not in script:
        failures.append(f"--slurm --ranks-per-run 2: the array script starts no 2-rank runs\n{script}")

    for f in failures:
        print("FAIL:", f)
    print(f"{len(failures)} of the study-rank-group checks failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
