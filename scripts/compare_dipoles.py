#!/usr/bin/env python3
"""Side-by-side timing of magbeads' dipolar solvers and LAMMPS pppm/dipole on the same inputs.

usage: scripts/compare_dipoles.py [--sizes 1000 10000 100000] [--acc 1e-3 1e-4 1e-5]
                                  [--direct-max 100000] [--no-lammps] [--work DIR]
                                  [--lammps-tools DIR]

Inputs come from `magbeads bench generate` (seed 1, phi = 0.05, box 1:1:0.4, reduced units).
For every size and accuracy it runs, one after the other on the same machine:
  magbeads bench dipoles --solver p3m --periodic (median of 3, tuning excluded, --check)
  LAMMPS pppm/dipole through lmp_run.py (2 MPI ranks, cutoff 6/8/10); --lammps-tools names the
  folder holding lmp_run.py and csv2lammps.py (the project's shared bench folder); without it
  LAMMPS is skipped
and, up to --direct-max, the open-boundary direct sum. Prints a markdown table with the ratio
LAMMPS time / magbeads time (> 1: magbeads is faster). Needs `cargo build --release` first and,
for LAMMPS, `apt-get install lammps`.
"""
import argparse
import json
import os
import shutil
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
BIN = os.path.join(ROOT, "target", "release", "magbeads")
LAMMPS_RC = {1e-3: 6.0, 1e-4: 8.0, 1e-5: 10.0}


def run(cmd):
    out = subprocess.run(cmd, capture_output=True, text=True)
    if out.returncode != 0:
        sys.exit(f"failed: {' '.join(cmd)}\n{out.stderr}")
    return out.stdout


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", type=int, nargs="+", default=[1000, 10000, 100000])
    ap.add_argument("--acc", type=float, nargs="+", default=[1e-3, 1e-4, 1e-5])
    ap.add_argument("--direct-max", type=int, default=100000)
    ap.add_argument("--no-lammps", action="store_true")
    ap.add_argument("--work", default="/tmp/magbeads-bench")
    ap.add_argument("--lammps-tools", default=None, help="folder with lmp_run.py and csv2lammps.py")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    tools = a.lammps_tools
    lammps = not a.no_lammps and tools is not None and shutil.which("lmp") is not None
    rows = []
    for n in a.sizes:
        csv = os.path.join(a.work, f"d{n}.csv")
        if not os.path.exists(csv):
            run([BIN, "bench", "generate", "--count", str(n), "--seed", "1", "--out", csv])
        meta = json.load(open(csv + ".json"))
        box = ",".join(repr(x) for x in meta["box_hi"])
        if lammps:
            data = csv.replace(".csv", ".data")
            if not os.path.exists(data):
                run([sys.executable, os.path.join(tools, "csv2lammps.py"), csv, data])
        for acc in a.acc:
            mb = json.loads(run([BIN, "bench", "dipoles", "--input", csv, "--units", "reduced", "--solver", "p3m",
                                 "--periodic", box, "--accuracy", str(acc), "--repeat", "3", "--check",
                                 "--format", "json"]))
            row = {"n": n, "acc": acc, "magbeads_s": mb["seconds_per_eval"], "magbeads_err": mb.get("measured_rms_force_error"),
                   "magbeads_est": mb["estimated_rms_force_error"], "tuning_s": mb["tuning_seconds"], "params": mb["parameters"]}
            if lammps:
                out = os.path.join(a.work, f"lmp_{n}_{acc}.json")
                run([sys.executable, os.path.join(tools, "lmp_run.py"), "--data", data, "--mode", "pppm", "--acc", str(acc),
                     "--rc", str(LAMMPS_RC.get(acc, 8.0)), "--np", "2", "--steps", "3", "--reps", "3", "--out", out])
                r = json.load(open(out))
                loops = sorted(p["loop"] for p in r["per_step"])
                row["lammps_s"] = loops[len(loops) // 2]
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
        if n <= a.direct_max:
            d = json.loads(run([BIN, "bench", "dipoles", "--input", csv, "--units", "reduced", "--solver", "direct",
                                "--repeat", "1" if n > 30000 else "3", "--format", "json"]))
            rows.append({"n": n, "acc": 0.0, "direct_s": d["seconds_per_eval"], "pairs_per_s": d["pair_interactions_per_second"]})
            print(json.dumps(rows[-1]), file=sys.stderr)
    print("| N | accuracy | magbeads P3M (s) | measured error | estimate | LAMMPS pppm/dipole (s) | LAMMPS / magbeads |")
    print("|---|---|---|---|---|---|---|")
    for r in rows:
        if "magbeads_s" in r:
            lm = r.get("lammps_s")
            ratio = f"{lm / r['magbeads_s']:.2f}" if lm else "-"
            lms = f"{lm:.4g}" if lm else "-"
            err = f"{r['magbeads_err']:.2e}" if r["magbeads_err"] is not None else "-"
            print(f"| {r['n']} | {r['acc']:g} | {r['magbeads_s']:.4g} | {err} | {r['magbeads_est']:.2e} | {lms} | {ratio} |")
    print()
    print("| N | direct sum (s) | ordered pair interactions / s |")
    print("|---|---|---|")
    for r in rows:
        if "direct_s" in r:
            print(f"| {r['n']} | {r['direct_s']:.4g} | {r['pairs_per_s']:.3e} |")


if __name__ == "__main__":
    main()
