"""A short run of a small chip that records the mean gap between chains from a callback at
every millisecond, and plots it against time (gap.png) if matplotlib is installed."""

import sys

import magbeads

s = magbeads.Scenario.default()
s.set("run.bead_count", 120)
sim = magbeads.Simulation(s)
rows = []


def record(sim):
    obs = sim.observables()
    rows.append((obs["time_s"], obs["mean_gap_m"], obs["chains"]))


sim.run(until_s=5e-3, every_s=1e-3, callback=record, progress=False)
for t, gap, chains in rows:
    gap_text = "none" if gap is None else f"{gap * 1e6:.1f} µm"
    print(f"t = {t * 1e3:.0f} ms: {chains} chains, mean gap {gap_text}")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot (pip install matplotlib)")
    sys.exit(0)
fig, ax = plt.subplots()
ax.plot([r[0] * 1e3 for r in rows if r[1] is not None], [r[1] * 1e6 for r in rows if r[1] is not None], "o-")
ax.set_xlabel("t (ms)")
ax.set_ylabel("mean gap (µm)")
fig.savefig("gap.png", dpi=120)
print("wrote gap.png")
