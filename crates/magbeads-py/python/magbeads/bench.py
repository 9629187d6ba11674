"""The binding's dipolar solver against the command line's and FMM3D's, in one run.

    python -m magbeads.bench [--count 100000] [--accuracy 1e-4] [--magbeads PATH] [--json]

The dipoles come from `magbeads bench generate` (random, non-overlapping, the interchange
format). The same file is timed three ways:
- `magbeads bench dipoles --solver p3m` (the median of its timed evaluations, tuning excluded);
- `magbeads.dipoles(..., plan=<the command line's plan>, repeat=3)` (the median likewise: the
  same solver, so the difference is the binding's own cost), and for information the binding's
  own tuning (`solver="p3m"`), which may pick another plan: the tuners time their candidates;
- `fmm3dpy.lfmm3d` with eps = accuracy (potential, gradient and Hessian: what the force on a
  dipole needs), the median of 3, where fmm3dpy is installed.

The binding adds no overhead when its ratio to FMM3D is within 10 % of the command line's.
The `magbeads` binary is --magbeads, $MAGBEADS_BIN, or the one on PATH.
"""

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import magbeads


def binary(given):
    """The magbeads executable to compare with."""
    path = given or os.environ.get("MAGBEADS_BIN") or shutil.which("magbeads")
    if not path or not Path(path).exists():
        sys.exit("magbeads.bench: no magbeads binary (give --magbeads PATH or set MAGBEADS_BIN)")
    return path


def fmm3d_seconds(pos, mom, eps):
    """Median wall seconds of three fmm3dpy evaluations, or None without fmm3dpy."""
    try:
        import fmm3dpy
    except ImportError:
        return None
    src, dip = np.ascontiguousarray(pos.T), np.ascontiguousarray(mom.T)
    times = []
    for _ in range(3):
        start = time.perf_counter()
        fmm3dpy.lfmm3d(eps=eps, sources=src, dipvec=dip, pg=3)
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main(argv=None):
    p = argparse.ArgumentParser(prog="python -m magbeads.bench", description=__doc__.split("\n\n")[0])
    p.add_argument("--count", type=int, default=100_000, help="dipoles (default 100000)")
    p.add_argument("--accuracy", type=float, default=1e-4, help="target relative rms force error (default 1e-4)")
    p.add_argument("--magbeads", help="the magbeads binary")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")
    a = p.parse_args(argv)
    exe = binary(a.magbeads)
    with tempfile.TemporaryDirectory() as tmp:
        csv = Path(tmp) / "dipoles.csv"
        subprocess.run([exe, "bench", "generate", "--count", str(a.count), "--out", str(csv)], check=True, capture_output=True)
        cli = json.loads(subprocess.run(
            [exe, "bench", "dipoles", "--input", str(csv), "--units", "reduced", "--solver", "p3m",
             "--accuracy", str(a.accuracy), "--format", "json"],
            check=True, capture_output=True, text=True).stdout)
        data = np.loadtxt(csv, delimiter=",", skiprows=1)
    pos, mom = data[:, :3], data[:, 3:]
    # The binding's own tuning, then the command line's plan: the tuners time their
    # candidates, so on a busy machine the two may pick other plans, and only the same plan
    # tells what the binding itself costs.
    own = magbeads.dipoles(pos, mom, solver="p3m", accuracy=a.accuracy, repeat=3)
    py = magbeads.dipoles(pos, mom, plan=cli["plan"], accuracy=a.accuracy, repeat=3)
    fmm = fmm3d_seconds(pos, mom, a.accuracy)
    row = {
        "count": a.count,
        "accuracy": a.accuracy,
        "command_line_s_per_eval": cli["seconds_per_eval"],
        "python_s_per_eval": py.evaluation_s,
        "command_line_self_check_force_error": cli["tuning_self_check_rms_force_error"],
        "python_measured_force_error": py.measured_force_error,
        "python_measured_field_error": py.measured_field_error,
        "python_own_plan_s_per_eval": own.evaluation_s,
        "python_tuning_s": own.tuning_s,
        "fmm3dpy_s_per_eval": fmm,
        "python_over_command_line": py.evaluation_s / cli["seconds_per_eval"],
        "fmm3dpy_over_command_line": fmm / cli["seconds_per_eval"] if fmm else None,
        "fmm3dpy_over_python": fmm / py.evaluation_s if fmm else None,
    }
    row["command_line_plan"] = cli["plan"]
    row["python_own_plan"] = own.plan
    row["same_plan"] = own.plan == cli["plan"]
    if fmm:
        row["ratios_within_10_percent"] = abs(row["fmm3dpy_over_python"] / row["fmm3dpy_over_command_line"] - 1) <= 0.1
    if a.json:
        print(json.dumps(row))
        return
    print(f"{a.count} dipoles, accuracy {a.accuracy:g}")
    print(f"  magbeads bench dipoles   {cli['seconds_per_eval']:.3f} s per evaluation")
    print(f"  magbeads.dipoles         {py.evaluation_s:.3f} s per evaluation (the command line's plan,"
          f" measured force error {py.measured_force_error:.2e}, field {py.measured_field_error:.2e})")
    print(f"  binding / command line   {row['python_over_command_line']:.2f}x")
    same = "the same plan" if row["same_plan"] else f"another plan: {own.plan}"
    print(f"  binding, own tuning      {own.evaluation_s:.3f} s per evaluation (tuning {own.tuning_s:.1f} s; {same})")
    if fmm is None:
        print("  fmm3dpy                  not installed (pip install fmm3dpy)")
        return
    print(f"  fmm3dpy.lfmm3d           {fmm:.3f} s per evaluation")
    print(f"  FMM3D / command line     {row['fmm3dpy_over_command_line']:.2f}x")
    print(f"  FMM3D / Python           {row['fmm3dpy_over_python']:.2f}x "
          f"({'within' if row['ratios_within_10_percent'] else 'not within'} 10 % of the command line's)")


if __name__ == "__main__":
    main()
