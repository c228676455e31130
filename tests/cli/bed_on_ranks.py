#!/usr/bin/env python3
"""`helica bed` over MPI ranks, through the real program: the tiny bisphere bed settled on 2 ranks
says so, records it, and gives the same grains twice (bed.vtp bytes); one process reuses it (a
bed is independent of the rank count that settled it), and so does a run on 3 ranks; a run on 2
ranks with no bed settles one over its ranks.

usage: bed_on_ranks.py HELICA MPIEXEC SOURCE_DIR SCRATCH_DIR
"""
import json
import os
import shutil
import subprocess
import sys


def main():
    helica, mpiexec, source, scratch = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3]), os.path.abspath(sys.argv[4])
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    config = os.path.join(scratch, "tiny.toml")
    shutil.copy(os.path.join(source, "examples", "dem", "glass_beads_tiny.toml"), config)
    env = dict(os.environ, OMPI_MCA_btl_vader_single_copy_mechanism="none", OMP_NUM_THREADS="1")
    failures = []

    def helica_on(ranks, *args):
        cmd = [helica, *args, "-q", "-t", "1"]
        if ranks:
            cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        if done.returncode != 0:
            failures.append(f"{' '.join(args)} on {ranks} ranks: exit {done.returncode}\n{done.stdout[-600:]}\n"
                            f"{done.stderr[-600:]}")
        return done

    bed_dir = os.path.join(scratch, "out", "tiny")
    done = helica_on(2, "bed", config)
    if "(settled on 2 MPI ranks)" not in done.stdout:
        failures.append(f"bed on 2 ranks: the report does not say so\n{done.stdout}")
    with open(os.path.join(bed_dir, "bed_summary.json")) as f:
        summary = json.load(f)
    if summary.get("ranks") != 2 or summary["bed"]["grains"] < 100:
        failures.append(f"bed on 2 ranks: bed_summary.json says ranks {summary.get('ranks')}, "
                        f"{summary['bed']['grains']} grains")
    with open(os.path.join(bed_dir, "bed.vtp"), "rb") as f:
        first = f.read()
    helica_on(2, "bed", config)
    with open(os.path.join(bed_dir, "bed.vtp"), "rb") as f:
        if f.read() != first:
            failures.append("two beds settled on 2 ranks hold different grains (bed.vtp bytes)")

    # Reused by one process and by 3 ranks, as it is.
    for ranks, name in ((0, "one_process"), (3, "three_ranks")):
        out = os.path.join(scratch, name)
        helica_on(ranks, "run", config, "-o", out, "-d", "0.002")
        with open(os.path.join(out, "summary.json")) as f:
            bed = json.load(f)["bed"]
        if not bed.get("reused") or bed.get("grains") != summary["bed"]["grains"]:
            failures.append(f"run on {ranks} ranks: bed reused {bed.get('reused')}, {bed.get('grains')} grains "
                            f"against {summary['bed']['grains']}")
    # A run on 2 ranks with no bed settles it over them.
    fresh = os.path.join(scratch, "fresh")
    os.makedirs(fresh)
    fresh_config = os.path.join(fresh, "tiny.toml")
    shutil.copy(config, fresh_config)
    out = os.path.join(fresh, "run")
    helica_on(2, "run", fresh_config, "-o", out, "-d", "0.002")
    with open(os.path.join(out, "summary.json")) as f:
        bed = json.load(f)["bed"]
    if bed.get("reused") or not bed.get("grains"):
        failures.append(f"run on 2 ranks without a bed: reused {bed.get('reused')}, {bed.get('grains')} grains")
    print(f"bed on 2 ranks: {summary['bed']['grains']} grains, surface {summary['bed'].get('surface_height_m')} m; "
          f"a fresh run on 2 ranks settled {bed.get('grains')}")

    for f in failures:
        print("FAIL:", f)
    print(f"{len(failures)} of the bed-on-ranks checks failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
