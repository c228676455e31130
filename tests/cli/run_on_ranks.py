#!/usr/bin/env python3
"""`helica run` as one system over MPI ranks, through the real program: the CI-sized S1 stand
(a spinning screw in a settled bed) on 2 ranks gives the one-process time series (energies,
contacts, the screw's thrust and torque) to round-off, and so does the CI-sized S2 craft
(MuJoCo co-simulation) on 2 ranks, and stopped on 2 and continued on 3, and with an active region on 2 ranks; stopped on 2 ranks it continues on 3 and
on one process to the same series; the same rank count gives the same bytes twice; SIGTERM to mpirun stops every rank at one step
with a checkpoint, from which --restart continues to the one-process series.

usage: run_on_ranks.py HELICA MPIEXEC SOURCE_DIR SCRATCH_DIR
"""
import csv
import json
import os
import shutil
import signal
import subprocess
import sys
import time


def main():
    helica, mpiexec, source, scratch = sys.argv[1], sys.argv[2], os.path.abspath(sys.argv[3]), os.path.abspath(sys.argv[4])
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    # Copies of the configs, so that their beds are made and kept here (tests beside this one run
    # the examples' own folders).
    config = os.path.join(scratch, "p4_ci.toml")
    shutil.copy(os.path.join(source, "examples", "s1", "p4_ci.toml"), config)
    craft = os.path.join(scratch, "s2_p6_ci.toml")
    shutil.copy(os.path.join(source, "examples", "mbd", "s2_p6_ci.toml"), craft)
    env = dict(os.environ, OMPI_MCA_btl_vader_single_copy_mechanism="none", OMP_NUM_THREADS="1")
    failures = []

    def run(name, ranks, *extra, cfg=config):
        out = os.path.join(scratch, name)
        cmd = [helica, "run", cfg, "-o", out, "-q", "-t", "1", *extra]
        if ranks:
            cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        if done.returncode != 0:
            failures.append(f"{name}: exit {done.returncode}\n{done.stdout[-800:]}\n{done.stderr[-800:]}")
        return out

    def series(out):
        with open(os.path.join(out, "series.csv")) as f:
            rows = [r for r in csv.reader(f) if r and not r[0].startswith("#")]
        return rows[0], [[float(x) for x in r] for r in rows[1:]]

    def compare(name, a, b, tolerance=1e-6):
        (head, ra), (_, rb) = series(a), series(b)
        if len(ra) != len(rb) or len(ra) < 10:
            failures.append(f"{name}: {len(rb)} rows against {len(ra)}")
            return
        scale = {c: max(abs(r[i]) for r in ra) for i, c in enumerate(head)}
        worst = {}
        for r, s in zip(ra, rb):
            for i, c in enumerate(head):
                if c == "neighbour_builds":  # the ranks build their lists once more when they start
                    continue
                if c in ("contacts", "wall_contacts") or c.endswith("_contacts"):
                    if abs(r[i] - s[i]) > 2:
                        failures.append(f"{name}: {c} {s[i]} against {r[i]} at t = {r[0]}")
                    continue
                d = abs(r[i] - s[i]) / scale[c] if scale[c] > 0 else 0.0
                worst[c] = max(worst.get(c, 0.0), d)
        # Round-off of another summation order, grown through the contacts over the run.
        for c, d in worst.items():
            if d > tolerance:
                failures.append(f"{name}: {c} differs by {d:.3g} of its largest value")
        print(f"{name}: largest relative difference {max(worst.values()):.3g} "
              f"(thrust {worst.get('screw_fx_N', 0):.3g}, torque {worst.get('screw_axis_torque_Nm', 0):.3g})")

    one = run("one_process", 0)
    two = run("two_ranks", 2)
    again = run("two_ranks_again", 2)
    compare("2 ranks against one process", one, two)
    with open(os.path.join(two, "series.csv"), "rb") as f, open(os.path.join(again, "series.csv"), "rb") as g:
        if f.read() != g.read():
            failures.append("two runs on 2 ranks wrote different series.csv bytes")
    # Stopped half way on 2 ranks; continued on 3 ranks, and (a copy) on one process.
    half = run("stopped_on_two", 2, "--stop-after", "0.005")
    copy = os.path.join(scratch, "stopped_on_two_copy")
    shutil.copytree(half, copy)
    os.remove(os.path.join(copy, ".helica.lock")) if os.path.exists(os.path.join(copy, ".helica.lock")) else None
    run("stopped_on_two", 3, "--restart")
    run("stopped_on_two_copy", 0, "--restart")
    compare("2 ranks then 3 against one process", one, half)
    compare("2 ranks then one process against one process", one, copy)
    # A sweep of two speeds on 2 ranks (each run divided): the one-process sweep.csv to round-off.
    def sweep(name, ranks):
        out = os.path.join(scratch, name)
        cmd = [helica, "sweep", config, "-o", out, "-q", "-t", "1", "--rpm", "30", "--rpm", "60"]
        if ranks:
            cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-np", str(ranks)] + cmd
        done = subprocess.run(cmd, capture_output=True, text=True, env=env, timeout=600)
        if done.returncode != 0:
            failures.append(f"{name}: exit {done.returncode}\n{done.stderr[-800:]}")
        with open(os.path.join(out, "sweep.csv")) as f:
            return [r for r in csv.reader(f) if r and not r[0].startswith("#")]
    one_sweep, two_sweep = sweep("sweep_one_process", 0), sweep("sweep_two_ranks", 2)
    worst = 0.0
    for a, b in zip(one_sweep[1:], two_sweep[1:]):
        for x, y in zip(a, b):
            x, y = float(x), float(y)
            if x != y:
                worst = max(worst, abs(x - y) / max(abs(x), abs(y)))
    if len(one_sweep) != 3 or len(two_sweep) != 3 or worst > 1e-9:
        failures.append(f"sweep on 2 ranks: {len(two_sweep) - 1} rows, largest relative difference {worst:.3g}")
    print(f"sweep on 2 ranks against one process: largest relative difference {worst:.3g}")
    # The CI-sized S2 craft: MuJoCo on every rank from the same summed loads; 2 ranks, and
    # stopped on 2 and continued on 3, against one process over 0.05 s.
    craft_one = run("craft_one_process", 0, "-d", "0.05", cfg=craft)
    compare("craft on 2 ranks against one process", craft_one, run("craft_two_ranks", 2, "-d", "0.05", cfg=craft))
    craft_half = run("craft_stopped_on_two", 2, "-d", "0.05", "--stop-after", "0.02", cfg=craft)
    run("craft_stopped_on_two", 3, "-d", "0.05", "--restart", cfg=craft)
    compare("craft on 2 ranks then 3 against one process", craft_one, craft_half)
    # The craft with an active region (grains resting 2 cm beyond the screws frozen): on 2 ranks
    # the same grains freeze and the series is the one-process series to round-off.
    active = os.path.join(scratch, "s2_p6_ci_active.toml")
    with open(craft) as f, open(active, "w") as g:
        g.write(f.read().replace("\nduration = 0.05\n", "\nduration = 0.05\nactive_distance = 0.02\n", 1))
    active_one = run("active_one_process", 0, cfg=active)
    active_two = run("active_two_ranks", 2, cfg=active)
    compare("craft with an active region on 2 ranks against one process", active_one, active_two)
    frozen = []
    for out in (active_one, active_two):
        with open(os.path.join(out, "summary.json")) as f:
            frozen.append(json.load(f)["results"]["frozen_grains"])
    if frozen[0] < 100 or frozen[0] != frozen[1]:
        failures.append(f"craft with an active region: {frozen[1]} grains frozen on 2 ranks, {frozen[0]} on one process")
    print(f"craft with an active region: {frozen[0]} grains frozen at the end, on one process and on 2 ranks")
    # SIGTERM (what Slurm sends before the wall-time kill) to mpirun while the ranks run.
    # Over 0.8 s the stirred bed is chaotic: round-off grows to per cent (one process against 2
    # ranks: 5e-2 of the kinetic energy after 0.4 s), so the reference is 2 ranks uninterrupted.
    long_two = run("long_two_ranks", 2, "-d", "0.8")
    out = os.path.join(scratch, "interrupted")
    cmd = [mpiexec, "--allow-run-as-root", "--oversubscribe", "-np", "2", helica, "run", config, "-o", out, "-q",
           "-t", "1", "-d", "0.8"]
    job = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    series_file = os.path.join(out, "series.csv")
    deadline = time.time() + 120
    while time.time() < deadline and job.poll() is None:
        if os.path.exists(series_file) and sum(1 for _ in open(series_file)) > 30:
            break
        time.sleep(0.1)
    job.send_signal(signal.SIGTERM)
    stdout, stderr = job.communicate(timeout=120)
    if "(interrupted)" not in stdout or "checkpoint written" not in stderr:
        failures.append(f"SIGTERM on 2 ranks: no interrupted run with a checkpoint\n{stdout[-400:]}\n{stderr[-400:]}")
    else:
        run("interrupted", 2, "-d", "0.8", "--restart")
        (head, ra), (_, rb) = series(long_two), series(out)
        # The same bits up to the checkpoint; after it the restart's lists are built anew (another
        # summation order): round-off, for the next 50 rows still below 1e-9 of the energy.
        stop = next((n for n, (x, y) in enumerate(zip(ra, rb)) if x != y), len(ra))
        ke = head.index("kinetic_energy_J")
        near = max((abs(x[ke] - y[ke]) / abs(x[ke]) for x, y in zip(ra[stop:stop + 50], rb[stop:stop + 50])), default=0)
        if len(ra) != len(rb) or stop < 5 or stop == len(ra) or near > 1e-9:
            failures.append(f"SIGTERM on 2 ranks: {len(rb)} rows against {len(ra)}, the same up to row {stop}, "
                            f"then {near:.3g} of the kinetic energy")
        print(f"interrupted on 2 ranks and continued: the same bits for {stop} rows, then within {near:.3g}")
    for f in failures:
        print("FAIL:", f)
    print(f"{len(failures)} of the run-on-ranks checks failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
