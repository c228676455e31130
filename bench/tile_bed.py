#!/usr/bin/env python3
"""Tile a settled LAMMPS sphere bed (atom_style sphere data file) nx x ny times side by side.

A quick stand-in for ../shared/bench/run.sh's 200k/1m preparation (which tiles and then relaxes
with LAMMPS for 5-15 min): grains on each side of a seam sat against a wall, so they touch
without overlapping; no relaxation, velocities set to zero. Used for cost-per-particle-step
benchmarks only.  Usage: tile_bed.py IN OUT NX NY
"""
import sys


def main():
    src, out, nx, ny = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
    lines = open(src).read().splitlines()
    box = {}
    atoms = []
    section = None
    for line in lines:
        s = line.strip()
        if s.endswith("xlo xhi") or s.endswith("ylo yhi") or s.endswith("zlo zhi"):
            lo, hi = map(float, s.split()[:2])
            box[s.split()[2][0]] = (lo, hi)
        elif s.startswith("Atoms"):
            section = "atoms"
        elif s.startswith("Velocities"):
            section = None
        elif section == "atoms" and s:
            atoms.append(s.split())
    lx = box["x"][1] - box["x"][0]
    ly = box["y"][1] - box["y"][0]
    n = len(atoms)
    with open(out + ".tmp", "w") as f:
        f.write(f"LAMMPS data file: {src} tiled {nx} x {ny} (bench/tile_bed.py)\n\n")
        f.write(f"{n * nx * ny} atoms\n1 atom types\n\n")
        f.write(f"{box['x'][0]} {box['x'][0] + nx * lx} xlo xhi\n")
        f.write(f"{box['y'][0]} {box['y'][0] + ny * ly} ylo yhi\n")
        f.write(f"{box['z'][0]} {box['z'][1]} zlo zhi\n\nAtoms # sphere\n\n")
        k = 0
        for ix in range(nx):
            for iy in range(ny):
                for a in atoms:
                    k += 1
                    x = float(a[4]) + ix * lx
                    y = float(a[5]) + iy * ly
                    f.write(f"{k} {a[1]} {a[2]} {a[3]} {x!r} {y!r} {a[6]} 0 0 0\n")
    import os
    os.replace(out + ".tmp", out)


if __name__ == "__main__":
    main()
