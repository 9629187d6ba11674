"""The magnet's field in the channel's mid-plane: |B| and the gradient force's y component on a
bead along the channel axis. Plots to field_map.png with matplotlib if it is installed."""

import sys

import numpy as np

import magbeads

s = magbeads.Scenario.default()
y = np.linspace(-4e-3, 4e-3, 81)
points = np.column_stack([np.zeros_like(y), y, np.zeros_like(y)])
B, grad = magbeads.field(s, points)
print(f"|B| on the axis: {np.linalg.norm(B, axis=1).min():.4f} to {np.linalg.norm(B, axis=1).max():.4f} T")
print(f"dBz/dy at y = 2 mm: {grad[np.argmin(abs(y - 2e-3)), 2, 1]:.3f} T/m")
try:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
except ImportError:
    print("matplotlib is not installed: no plot (pip install matplotlib)")
    sys.exit(0)
fig, ax = plt.subplots()
ax.plot(y * 1e3, B[:, 2], label="B_z")
ax.plot(y * 1e3, B[:, 1], label="B_y")
ax.set_xlabel("y (mm)")
ax.set_ylabel("B (T)")
ax.legend()
fig.savefig("field_map.png", dpi=120)
print("wrote field_map.png")
