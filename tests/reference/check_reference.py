#!/usr/bin/env python3
"""Runs one CI-sized case through the real `helica` program in a scratch folder and compares
its result files with the committed reference (scripts/compare_outputs.py: exact, timings and
paths aside), so that a change that moves results is seen, not assumed away.

    check_reference.py HELICA CASE SCRATCH [--update] [--mpirun MPIRUN]

CASE is one of the cases below; SCRATCH is emptied first; the reference is
tests/reference/<CASE>/, or the one the case names (a case that reaches the same results another
way: separate processes, MPI ranks). --update writes the reference from this run instead of
comparing (for a change that moves results on purpose: say why in the commit). The cases on MPI
ranks start helica with MPIRUN (Open MPI's mpirun).
"""
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(os.path.dirname(HERE))

# Each case: the config it copies into the scratch folder (so beds and outputs stay there), the
# helica invocations (the config is {cfg}; a first element "mpirun:N" starts it on N MPI ranks),
# the output folder compared, relative to SCRATCH, and optionally the reference it must equal.
TINY_STUDY = ["study", "{cfg}", "--quiet", "--no-run-figures", "--output", "study"]
CASES = {
    # The tiny bisphere bed: run cut short, then restarted to its end.
    "tiny_run": ("examples/dem/glass_beads_tiny.toml",
                 [["run", "{cfg}", "--quiet", "--stop-after", "0.004"], ["run", "{cfg}", "--quiet", "--restart"]],
                 "out/cfg"),
    # The CI-sized S2 twin-screw craft (MuJoCo co-simulation), cut and restarted.
    "s2_ci_run": ("examples/mbd/s2_p6_ci.toml",
                  [["run", "{cfg}", "--quiet", "--stop-after", "0.02"], ["run", "{cfg}", "--quiet", "--restart"]],
                  "out/cfg"),
    # The CI-sized S1 stand swept at two speeds.
    "p4_ci_sweep": ("examples/s1/p4_ci.toml",
                    [["sweep", "{cfg}", "--quiet", "--rpm", "30,90", "--duration", "0.02", "--output", "sweep"]],
                    "sweep"),
    # A tiny wheeled craft over two speeds on Earth and the Moon, with the scaling law beside.
    "tiny_study": ("tests/reference/tiny_study.toml",
                   [TINY_STUDY],
                   "study"),
    # The same study as a Slurm job array does it: each point its own process (out of order),
    # then the merge.
    "tiny_study_points": ("tests/reference/tiny_study.toml",
                          [TINY_STUDY + ["--point", str(i)] for i in (3, 0, 2, 1)] + [TINY_STUDY + ["--merge"]],
                          "study", "tiny_study"),
    # The same study on 3 MPI ranks sharing its 4 runs (and its 2 beds).
    "tiny_study_mpi3": ("tests/reference/tiny_study.toml", [["mpirun:3"] + TINY_STUDY], "study", "tiny_study"),
}

PLACEHOLDER = "<scratch>"

# Written from the results but not results themselves: the figure's input, drawn only with matplotlib.
SKIPPED = {"vehicle_series.json"}


def main():
    args = [a for a in sys.argv[1:] if a != "--update"]
    update = "--update" in sys.argv[1:]
    mpirun = None
    if "--mpirun" in args:
        at = args.index("--mpirun")
        mpirun = args[at + 1] if at + 1 < len(args) else None
        del args[at:at + 2]
    if len(args) != 3 or args[1] not in CASES:
        print(__doc__, file=sys.stderr)
        print("cases: " + ", ".join(CASES), file=sys.stderr)
        return 2
    helica, case, scratch = os.path.abspath(args[0]), args[1], os.path.abspath(args[2])
    config, commands, compared = CASES[case][:3]
    reference_case = CASES[case][3] if len(CASES[case]) > 3 else case
    if update and reference_case != case:
        print(f"{case} is checked against {reference_case}'s reference: update that case instead")
        return 2
    shutil.rmtree(scratch, ignore_errors=True)
    os.makedirs(scratch)
    cfg = os.path.join(scratch, "cfg.toml")
    shutil.copyfile(os.path.join(ROOT, config), cfg)
    # Open MPI's shared-memory single copy (CMA) fails in containers that restrict ptrace, as CI's
    # may: plain copies instead (the ranks exchange a few kB).
    env = dict(os.environ, OMP_WAIT_POLICY="passive", OMPI_MCA_btl_vader_single_copy_mechanism="none")
    for c in commands:
        launcher = []
        if c[0].startswith("mpirun:"):
            if not mpirun:
                print(f"{case} runs on MPI ranks: give --mpirun")
                return 2
            launcher = [mpirun, "--oversubscribe", "-np", c[0].split(":")[1]]
            if os.geteuid() == 0:
                launcher.insert(1, "--allow-run-as-root")  # CI runs as root
            c = c[1:]
        cmd = launcher + [helica] + [a.replace("{cfg}", cfg) for a in c]
        done = subprocess.run(cmd, cwd=scratch, env=env, capture_output=True, text=True)
        if done.returncode != 0:
            print(f"{' '.join(cmd)}: exit {done.returncode}\n{done.stdout}\n{done.stderr}")
            return 1
    out = os.path.join(scratch, compared)
    reference = os.path.join(HERE, reference_case)
    files = []
    for d, _, names in os.walk(out):
        for n in names:
            if (n.endswith(".csv") or n.endswith(".json")) and n not in SKIPPED:
                files.append(os.path.relpath(os.path.join(d, n), out))
    files.sort()
    scratch = os.path.abspath(scratch)
    if update:
        # The scratch folder's path is this machine's: the reference holds a placeholder.
        shutil.rmtree(reference, ignore_errors=True)
        for f in files:
            os.makedirs(os.path.dirname(os.path.join(reference, f)), exist_ok=True)
            with open(os.path.join(out, f)) as src, open(os.path.join(reference, f), "w") as dst:
                dst.write(src.read().replace(scratch, PLACEHOLDER))
        print(f"wrote {len(files)} reference files to {reference}")
        return 0
    if not os.path.isdir(reference):
        print(f"no reference for {case}: run with --update")
        return 1
    want = []
    for d, _, names in os.walk(reference):
        want += [os.path.relpath(os.path.join(d, n), reference) for n in names]
    missing = sorted(set(want) - set(files))
    extra = sorted(set(files) - set(want))
    if missing or extra:
        print(f"files differ: missing {missing}, not in the reference {extra}")
        return 1
    compare = os.path.join(ROOT, "scripts", "compare_outputs.py")
    return subprocess.run([sys.executable, compare, reference, out, "--files", ",".join(files), "--roots",
                           f"{PLACEHOLDER},{scratch}"]).returncode


if __name__ == "__main__":
    sys.exit(main())
