#!/usr/bin/env python3
"""The whole chip's cost and memory against the bead count (issue 20's benchmark rows).

usage: scripts/chip_scaling.py [--half-lengths-um 70 250 700] [--steps 30] [--work DIR]

For each half length Y of the plug it runs, one after the other on this machine,

    magbeads run --out DIR --set channel.width_m=1e-3 --set 'run.box_y_m=[-Y,Y]'
                 --set 'run.phases[0].duration_s=30' --stop-after-steps STEPS

(70, 250 and 700 µm give 20 054, 71 620 and 200 535 beads at density 0.03, open P3M by
`auto`). It reads the checkpoint (steps, simulated time, the tuning's wall time and errors)
and the run's last lines on stderr (its peak resident memory beside the estimate), then prints
a markdown table and the growth exponent of the cost per step between neighbouring sizes.
Needs `cargo build --release` first; 200 535 beads need about 6 GB and 8 minutes on 2 cores.
"""
import argparse
import json
import math
import os
import re
import shutil
import subprocess
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
BIN = os.path.join(os.path.dirname(HERE), "target", "release", "magbeads")


def run_size(half_um, steps, work):
    """One stopped run; returns its row as a dict."""
    out = os.path.join(work, f"y{half_um}")
    shutil.rmtree(out, ignore_errors=True)
    y = f"{half_um}e-6"
    args = [
        BIN, "run", "--out", out,
        "--set", "channel.width_m=1e-3",
        "--set", f"run.box_y_m=[-{y},{y}]",
        "--set", "run.phases[0].duration_s=30",
        "--stop-after-steps", str(steps),
    ]
    done = subprocess.run(args, capture_output=True, text=True)
    if done.returncode not in (0, 130):
        raise SystemExit(f"{' '.join(args)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    memory = re.search(r"peak memory ([\d.]+) MB \(estimate ([\d.]+) MB\)", done.stderr)
    with open(os.path.join(out, "checkpoint.json")) as f:
        cp = json.load(f)
    state = cp["state"]
    tunings = state["dipole_tunings"]
    tuning_s = sum(t["wall_s"] for t in tunings)
    return {
        "beads": len(state["pos"]),
        "wall_s": cp["wall_s"],
        "tuning_s": tuning_s,
        "per_step_s": (cp["wall_s"] - tuning_s) / max(state["steps"], 1),
        "steps": state["steps"],
        "time_s": state["time_s"],
        "peak_mb": float(memory.group(1)) if memory else float("nan"),
        "estimate_mb": float(memory.group(2)) if memory else float("nan"),
        "errors": [(t["measured_rms_force_error"], t["measured_rms_field_error"]) for t in tunings],
        "limiters": state["step_limiters"],
    }


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--half-lengths-um", type=int, nargs="+", default=[70, 250, 700])
    ap.add_argument("--steps", type=int, default=30)
    ap.add_argument("--work", default=None, help="folder for the runs (default: a temporary one)")
    a = ap.parse_args()
    if not os.path.exists(BIN):
        raise SystemExit(f"{BIN} is missing: run `cargo build --release` first")
    work = a.work or tempfile.mkdtemp(prefix="magbeads-chip-")
    os.makedirs(work, exist_ok=True)
    rows = [run_size(h, a.steps, work) for h in a.half_lengths_um]
    print(f"| beads | wall ({a.steps} steps) | of it tuning | per step | simulated | peak memory | per bead | estimate | tuning errors (force / field) |")
    print("|---|---|---|---|---|---|---|---|---|")
    for r in rows:
        errors = "; ".join(f"{f:.2e} / {b:.2e}" for f, b in r["errors"]) or "direct sum"
        ratio = r["estimate_mb"] / r["peak_mb"] - 1.0
        print(
            f"| {r['beads']} | {r['wall_s']:.1f} s | {r['tuning_s']:.1f} s | {r['per_step_s']:.3f} s "
            f"| {r['time_s']:.3e} s | {r['peak_mb']:.0f} MB | {r['peak_mb'] * 1e3 / r['beads']:.1f} kB "
            f"| {r['estimate_mb']:.0f} MB ({ratio:+.0%}) | {errors} |"
        )
    for p, q in zip(rows, rows[1:]):
        exponent = math.log(q["per_step_s"] / p["per_step_s"]) / math.log(q["beads"] / p["beads"])
        print(f"cost per step {p['beads']} -> {q['beads']} beads: N^{exponent:.2f}")
    print(f"step limiters of the largest: {rows[-1]['limiters']}; runs in {work}")


if __name__ == "__main__":
    main()
