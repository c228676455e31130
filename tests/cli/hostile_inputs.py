#!/usr/bin/env python3
"""Hostile input through the real `helica` program: each case gives a bad option, a mutated
config or a damaged file and checks the exit code (docs/app.md "Exit codes") and the message.
Every case here crashed, hung, overflowed or lost data before it was handled.

usage: hostile_inputs.py HELICA SOURCE_DIR SCRATCH_DIR
"""
import os
import re
import shutil
import signal
import subprocess
import sys
import time

BAD_INPUT, SIMULATION, IO, INTERRUPTED = 2, 4, 5, 6


def main():
    helica, source, scratch = (os.path.abspath(a) for a in sys.argv[1:4])
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    with open(os.path.join(source, "examples", "s1", "p4_ci.toml")) as f:
        base = f.read()
    failures = []

    def config(name, *edits):
        text = base
        for pattern, repl in edits:
            text, n = re.subn(pattern, repl, text, count=1, flags=re.M)
            if n != 1:
                raise SystemExit(f"{name}: pattern {pattern!r} not in p4_ci.toml")
        path = os.path.join(scratch, name + ".toml")
        with open(path, "w") as f:
            f.write(text)
        return path

    def check(name, args, rc, message, timeout=120):
        try:
            done = subprocess.run([helica] + args, cwd=scratch, capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            failures.append(f"{name}: no answer within {timeout} s")
            return
        if done.returncode != rc or message not in done.stderr:
            failures.append(f"{name}: exit {done.returncode} (want {rc}), want {message!r} in stderr:\n{done.stderr[-600:]}")

    good = config("good")
    out = os.path.join(scratch, "out_good")
    # Options: NaN, overflowing durations, an empty or impossible output folder.
    check("duration nan", ["run", good, "-o", out, "--duration", "nan"], BAD_INPUT, "--duration nan: not a finite number")
    check("duration 1e20", ["run", good, "-o", out, "--duration", "1e20"], BAD_INPUT, "--duration: Value 1e20 not in range")
    check("stop-after 1e20", ["run", good, "-o", out, "--stop-after", "1e20"], BAD_INPUT, "--stop-after: Value 1e20")
    check("empty output", ["run", good, "-o", ""], BAD_INPUT, "an empty path")
    with open(os.path.join(scratch, "a_file"), "w") as f:
        f.write("x")
    check("output below a file", ["run", good, "-o", os.path.join(scratch, "a_file", "sub"), "-q"], IO,
          "a_file/sub: cannot create the folder: Not a directory")
    # Config values: integers past 32 bits, unbounded physics, beds and meshes past memory.
    cases = [
        ("threads", [(r"^threads = 2", "threads = 4294967297")], "must be in [1, 1024], got 4294967297"),
        ("blades", [(r"^blades = 2", "blades = 4294967298")], "must be in [1, 64], got 4294967298"),
        ("gravity vector", [(r'^gravity = "earth"', "gravity = [0, 0, -1e30]")], "gravity magnitude must be in [0, 1000]"),
        ("youngs modulus", [(r"^youngs_modulus = 7.0e6", "youngs_modulus = 1e300")], "must be in [1e3, 1e13] Pa"),
        ("density", [(r"^youngs_modulus = 7.0e6", "youngs_modulus = 7.0e6\ndensity = 1e300")], "must be in [1, 1e5] kg/m^3"),
        ("tiny grains", [(r"^diameter = 0.008", "diameter = 1.3e-6"), (r"^size_sd = .*", "size_sd = 0.0")],
         "the bed would hold about"),
        ("1000 m screw", [(r"^length = 0.10", "length = 1000.0")], "a generated body may have"),
        ("misspelled key", [(r"^diameter = 0.008", "diamter = 0.008")], "'diamter': a misspelling of 'diameter'?"),
        ("misspelled section", [(r"^\[medium\]", "[medum]")], "'medum': a misspelling of 'medium'?"),
    ]
    for name, edits, message in cases:
        check(name, ["info", config(name.replace(" ", "_"), *edits)], BAD_INPUT, message)
    # Scaling-law inputs: NaN and overflowing scalars, a power typed in mW among W.
    design = os.path.join(source, "examples", "scaling", "gsl1_g.toml")
    runs = os.path.join(source, "examples", "scaling", "example_runs.csv")
    check("scalar nan", ["scale", "predict", design, "--r", "nan", "--runs", runs], BAD_INPUT, "--r nan: not a finite number")
    check("scalar 1e308", ["scale", "predict", design, "--r", "1e308", "--s", "1e308", "--runs", runs], BAD_INPUT,
          "--r: Value 1e308 not in range")
    with open(runs) as f:
        slipped = f.read().replace("GSL1-G,29.6,0.40,", "GSL1-G,29.6,400,", 1)
    slip = os.path.join(scratch, "slip_runs.csv")
    with open(slip, "w") as f:
        f.write(slipped)
    check("power unit slip", ["scale", "predict", design, "--r", "2", "--runs", slip], 0,
          "power_W = 400 W is")
    # A run that goes unstable while its bed is made is a simulation failure, not a bug.
    unstable = config("unstable", (r"^time_step_fraction = .*", "time_step = 1e-3\nallow_unsafe_time_step = true"))
    check("unstable bed", ["run", unstable, "-o", os.path.join(scratch, "out_unstable"), "-q"], SIMULATION,
          "helica: simulation failed: step")
    # Files of the wrong kind: a folder as an STL and as checkpoint.ckpt, a device as an STL, a
    # settled bed in place of a run's checkpoint.
    os.makedirs(os.path.join(scratch, "a_folder"))
    for name, path, message in [("folder as STL", "a_folder", "is a folder; expected an STL file"),
                                ("device as STL", "/dev/zero", "is not a regular file (a device or a pipe)")]:
        mesh = os.path.join(scratch, name.replace(" ", "_") + ".toml")
        with open(mesh, "w") as f:
            f.write(f'[mesh]\nfile = "{path}"\nscale = 0.001\n')
        check(name, ["geometry", mesh], BAD_INPUT, message)
    folder_ckpt = os.path.join(scratch, "out_folder_ckpt")
    os.makedirs(os.path.join(folder_ckpt, "checkpoint.ckpt"))
    check("folder as checkpoint", ["run", good, "-o", folder_ckpt, "--restart", "-q"], BAD_INPUT,
          "checkpoint.ckpt: is a folder; expected a checkpoint")
    bed_out = os.path.join(scratch, "out_bed_as_ckpt")
    done = subprocess.run([helica, "bed", good, "-q"], cwd=scratch, capture_output=True, text=True)
    if done.returncode != 0:
        failures.append(f"helica bed: exit {done.returncode}\n{done.stderr[-600:]}")
    else:
        os.makedirs(bed_out)
        shutil.copy(os.path.join(scratch, "out", "ci_bed.ckpt"), os.path.join(bed_out, "checkpoint.ckpt"))
        check("bed as run checkpoint", ["run", good, "-o", bed_out, "--restart", "-q"], BAD_INPUT,
              "this is a settled bed's checkpoint, not a run's")
    # Two runs into one output folder: the second is refused while the first holds it.
    shared = os.path.join(scratch, "out_shared")
    first = subprocess.Popen([helica, "run", good, "-o", shared, "-q", "--duration", "0.3"], cwd=scratch,
                             stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    lock = os.path.join(shared, ".helica.lock")
    deadline = time.time() + 60
    while not os.path.exists(lock) and first.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    if first.poll() is not None:
        failures.append(f"the first run into one folder ended before the second started: {first.stderr.read()[-400:]}")
    else:
        check("second run into one folder", ["run", good, "-o", shared, "-q", "--duration", "0.01"], IO,
              "this output folder is in use by another Helica run (pid")
    if first.wait() != 0:
        failures.append(f"the first run into one folder failed: {first.stderr.read()[-400:]}")
    elif os.path.exists(lock):
        failures.append("the first run left its lock file behind")

    # SIGTERM (Slurm's warning before its wall-time kill): the run writes a checkpoint and ends
    # with code 6; --restart finishes it with the same series as a run never interrupted.
    whole, cut = os.path.join(scratch, "out_whole"), os.path.join(scratch, "out_cut")
    args = ["run", good, "-q", "--duration", "0.3"]
    done = subprocess.run([helica] + args + ["-o", whole], cwd=scratch, capture_output=True, text=True)
    if done.returncode != 0:
        failures.append(f"uninterrupted run: exit {done.returncode}\n{done.stderr[-400:]}")
    run = subprocess.Popen([helica] + args + ["-o", cut], cwd=scratch, stdout=subprocess.DEVNULL,
                           stderr=subprocess.PIPE, text=True)
    series = os.path.join(cut, "series.csv")
    deadline = time.time() + 60
    while not os.path.exists(series) and run.poll() is None and time.time() < deadline:
        time.sleep(0.01)
    time.sleep(0.3)
    run.send_signal(signal.SIGTERM)
    err = run.stderr.read()
    if run.wait() != INTERRUPTED or "helica: interrupted: checkpoint written at t =" not in err:
        failures.append(f"SIGTERM: exit {run.returncode} (want {INTERRUPTED}):\n{err[-400:]}")
    else:
        done = subprocess.run([helica] + args + ["-o", cut, "--restart"], cwd=scratch, capture_output=True, text=True)
        with open(os.path.join(whole, "series.csv")) as a, open(series) as b:
            if done.returncode != 0 or a.read() != b.read():
                failures.append(f"restart after SIGTERM: exit {done.returncode}, or its series differs from the "
                                f"uninterrupted run's\n{done.stderr[-400:]}")

    for f in failures:
        print("FAIL", f)
    print(f"{len(failures)} of the hostile-input cases failed")
    return 1 if failures else 0


if __name__ == "__main__":
    sys.exit(main())
