#!/usr/bin/env python3
"""Time LAMMPS on a dipole interchange CSV: one force + torque evaluation, static particles.

usage: scripts/lammps_dipoles.py IN.csv [--mode pppm|direct] [--acc 1e-4] [--rc 8] [--np 2]
                                 [--steps 3] [--reps 3] [--work DIR]

IN.csv is what `magbeads bench generate` writes (header x,y,z,mx,my,mz, reduced units: diameter 1,
|m| = 1, prefactor 1) with its sidecar IN.csv.json (`box_lo`, `box_hi`). The script writes a LAMMPS
data file (`atom_style hybrid sphere dipole`, the CSV's doubles as printed by repr) and an input:

  pppm   : periodic box, `pair_style lj/cut/dipole/long 0.5 RC` with the Lennard-Jones part off,
           `kspace_style pppm/dipole ACC` (in `units lj` the relative and absolute accuracy agree)
  direct : open box, `pair_style lj/cut/dipole/cut` with a cut-off beyond the box diagonal (the
           exact open-boundary sum)

No integrator is defined, so the particles never move: after `run 0` (set-up), REPS runs of STEPS
steps each time STEPS force evaluations. Prints one JSON object: the median `seconds_per_eval`
over the repetitions (LAMMPS's "Loop time" divided by the steps), every repetition's value, and
the grid LAMMPS chose. Needs `lmp` on the PATH (`apt-get install lammps`) and, for --np > 1,
`mpirun`.
"""
import argparse
import json
import os
import re
import statistics
import subprocess
import sys


def write_data(csv, data):
    meta = json.load(open(csv + ".json"))
    rows = [line.split(",") for line in open(csv).read().splitlines()[1:] if line.strip()]
    lo, hi = meta["box_lo"], meta["box_hi"]
    with open(data, "w") as f:
        f.write(f"dipoles from {csv}\n\n{len(rows)} atoms\n1 atom types\n\n")
        for k, axis in enumerate("xyz"):
            f.write(f"{lo[k]!r} {hi[k]!r} {axis}lo {axis}hi\n")
        f.write("\nMasses\n\n1 1.0\n\nAtoms # hybrid\n\n")
        # id type x y z diameter density q mux muy muz (sphere, then dipole columns)
        for i, r in enumerate(rows, start=1):
            x, y, z, mx, my, mz = (v.strip() for v in r[:6])
            f.write(f"{i} 1 {x} {y} {z} 1.0 1.9098593171027443 0.0 {mx} {my} {mz}\n")
    return [h - l for l, h in zip(lo, hi)]


def input_text(a, data, box):
    lines = ["units lj", "atom_style hybrid sphere dipole",
             "boundary f f f" if a.mode == "direct" else "boundary p p p",
             f"read_data {data}", "dielectric 1.0"]
    if a.mode == "direct":
        diagonal = sum(x * x for x in box) ** 0.5
        lines += [f"pair_style lj/cut/dipole/cut 0.5 {1.01 * diagonal + 1.0:.6f}",
                  "pair_coeff * * 0.0 1.0",
                  f"neigh_modify one {a.count + 100} page {max(100000, 11 * (a.count + 100))}"]
    else:
        lines += [f"pair_style lj/cut/dipole/long 0.5 {a.rc}", "pair_coeff * * 0.0 1.0",
                  "pair_modify table 0", f"kspace_style pppm/dipole {a.acc}"]
    lines += ["neighbor 0.3 bin", "thermo_style custom step pe", "run 0"]
    lines += [f"run {a.steps} pre no post yes"] * a.reps
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("--mode", choices=["pppm", "direct"], default="pppm")
    ap.add_argument("--acc", type=float, default=1e-4)
    ap.add_argument("--rc", type=float, default=8.0)
    ap.add_argument("--np", type=int, default=2)
    ap.add_argument("--steps", type=int, default=3)
    ap.add_argument("--reps", type=int, default=3)
    ap.add_argument("--work", default="/tmp/magbeads-bench")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    stem = os.path.join(a.work, os.path.splitext(os.path.basename(a.csv))[0] + f"_{a.mode}_{a.acc:g}")
    data = stem + ".data"
    box = write_data(a.csv, data)
    a.count = json.load(open(a.csv + ".json"))["N"]
    with open(stem + ".in", "w") as f:
        f.write(input_text(a, data, box))
    cmd = ["lmp", "-in", stem + ".in", "-log", stem + ".log", "-screen", "none", "-nocite"]
    if a.np > 1:
        cmd = ["mpirun", "--allow-run-as-root", "--oversubscribe", "-np", str(a.np)] + cmd
    done = subprocess.run(cmd, env=dict(os.environ, OMP_NUM_THREADS="1"), capture_output=True, text=True)
    log = open(stem + ".log").read() if os.path.exists(stem + ".log") else done.stdout + done.stderr
    if done.returncode != 0:
        sys.exit(f"lmp failed ({done.returncode}):\n" + "\n".join(log.splitlines()[-10:]))
    loops = [float(t) / int(s) for t, s in
             re.findall(r"Loop time of (\S+) on \d+ procs for (\d+) steps", log) if int(s) > 0]
    grid = re.search(r"grid = (\d+) (\d+) (\d+)", log)
    print(json.dumps({"n": a.count, "mode": a.mode, "accuracy": a.acc, "rc": a.rc, "ranks": a.np,
                      "seconds_per_eval": statistics.median(loops), "per_repetition_s": loops,
                      "grid": [int(g) for g in grid.groups()] if grid else None}))


if __name__ == "__main__":
    main()
