#!/usr/bin/env python3
"""Side-by-side timing of magbeads' dipolar solvers and LAMMPS pppm/dipole on the same inputs.

usage: scripts/compare_dipoles.py [--sizes 1000 10000 100000] [--acc 1e-3 1e-4 1e-5]
                                  [--direct-max 100000] [--no-lammps] [--fmm3d-eps 1e-3]
                                  [--work DIR]

Inputs come from `magbeads bench generate` (seed 1, phi = 0.05, box 1:1:0.4, reduced units).
For every size and accuracy it runs, one after the other on the same machine:
  magbeads bench dipoles --solver p3m --periodic (median of 3, tuning excluded, --check)
  LAMMPS pppm/dipole through scripts/lammps_dipoles.py (2 MPI ranks, cut-off 6/8/10), where
  `lmp` is on the PATH (`apt-get install lammps`) and --no-lammps is not given
and, with --fmm3d-eps, the open boundaries: magbeads open P3M (--check) beside FMM3D at that
eps through scripts/fmm3d_dipoles.py (`pip install fmm3dpy`; its errors against the direct
sum's dump, up to --direct-max). Up to --direct-max it also times the open-boundary direct sum.
Prints markdown tables with the ratio of the other code's time to magbeads' (> 1: magbeads is
faster). Needs `cargo build --release` first.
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
    ap.add_argument("--fmm3d-eps", type=float, default=None, help="also time FMM3D at this eps")
    a = ap.parse_args()
    os.makedirs(a.work, exist_ok=True)
    lammps = not a.no_lammps and shutil.which("lmp") is not None
    rows, open_rows = [], []
    for n in a.sizes:
        csv = os.path.join(a.work, f"d{n}.csv")
        if not os.path.exists(csv):
            run([BIN, "bench", "generate", "--count", str(n), "--seed", "1", "--out", csv])
        meta = json.load(open(csv + ".json"))
        box = ",".join(repr(x) for x in meta["box_hi"])
        for acc in a.acc:
            mb = json.loads(run([BIN, "bench", "dipoles", "--input", csv, "--units", "reduced", "--solver", "p3m",
                                 "--periodic", box, "--accuracy", str(acc), "--repeat", "3", "--check",
                                 "--format", "json"]))
            row = {"n": n, "acc": acc, "magbeads_s": mb["seconds_per_eval"], "magbeads_err": mb.get("measured_rms_force_error"),
                   "magbeads_est": mb["estimated_rms_force_error"], "tuning_s": mb["tuning_seconds"], "params": mb["parameters"]}
            if lammps:
                r = json.loads(run([sys.executable, os.path.join(HERE, "lammps_dipoles.py"), csv, "--acc", str(acc),
                                    "--rc", str(LAMMPS_RC.get(acc, 8.0)), "--np", "2", "--work", a.work]))
                row["lammps_s"] = r["seconds_per_eval"]
            rows.append(row)
            print(json.dumps(row), file=sys.stderr)
        if n <= a.direct_max:
            d = json.loads(run([BIN, "bench", "dipoles", "--input", csv, "--units", "reduced", "--solver", "direct",
                                "--repeat", "1" if n > 30000 else "3", "--format", "json"]))
            rows.append({"n": n, "acc": 0.0, "direct_s": d["seconds_per_eval"], "pairs_per_s": d["pair_interactions_per_second"]})
            print(json.dumps(rows[-1]), file=sys.stderr)
        if a.fmm3d_eps is not None:
            open_rows += open_boundaries(a, csv, n)
    print_tables(rows, open_rows)


def open_boundaries(a, csv, n):
    """magbeads open P3M at each accuracy beside FMM3D at --fmm3d-eps on the same file."""
    ref = []
    if n <= a.direct_max:
        dump = os.path.join(a.work, f"ref{n}.csv")
        run([BIN, "bench", "dipoles", "--input", csv, "--units", "reduced", "--solver", "direct",
             "--repeat", "1", "--dump", dump, "--format", "json"])
        ref = ["--reference", dump]
    env = dict(os.environ, OMP_NUM_THREADS="2")
    out = subprocess.run([sys.executable, os.path.join(HERE, "fmm3d_dipoles.py"), csv, str(a.fmm3d_eps)] + ref,
                         capture_output=True, text=True, env=env)
    if out.returncode != 0:
        sys.exit(f"fmm3d_dipoles.py failed:\n{out.stderr}")
    fmm = json.loads(out.stdout)
    rows = []
    for acc in a.acc:
        mb = json.loads(run([BIN, "bench", "dipoles", "--input", csv, "--units", "reduced", "--solver", "p3m",
                             "--accuracy", str(acc), "--repeat", "3", "--check", "--format", "json"]))
        rows.append({"n": n, "acc": acc, "magbeads_s": mb["seconds_per_eval"],
                     "magbeads_err": mb.get("measured_rms_force_error"), "fmm3d_s": fmm["seconds_per_eval"],
                     "fmm3d_err": fmm.get("rms_force_error")})
        print(json.dumps(rows[-1]), file=sys.stderr)
    return rows


def print_tables(rows, open_rows):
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
    if open_rows:
        fmt = lambda e: f"{e:.2e}" if e is not None else "-"
        print()
        print("| N | accuracy | magbeads open P3M (s) | its error | FMM3D (s) | FMM3D error | FMM3D / magbeads |")
        print("|---|---|---|---|---|---|---|")
        for r in open_rows:
            print(f"| {r['n']} | {r['acc']:g} | {r['magbeads_s']:.4g} | {fmt(r['magbeads_err'])} | "
                  f"{r['fmm3d_s']:.4g} | {fmt(r['fmm3d_err'])} | {r['fmm3d_s'] / r['magbeads_s']:.2f} |")


if __name__ == "__main__":
    main()
