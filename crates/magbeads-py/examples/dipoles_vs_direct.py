"""The open-boundary P3M against the exact direct sum (and FMM3D's fmm3dpy where installed):
relative rms force error and wall time. `python dipoles_vs_direct.py [N]` (default 20000)."""

import sys
import time

import numpy as np

import magbeads

n = int(sys.argv[1]) if len(sys.argv) > 1 else 20000
rng = np.random.default_rng(1)
# Beads of 1 µm radius at a volume fraction of about 0.03, moments of a bead at χ = 0.4 in 0.5 T.
side = (n * 4.19e-18 / 0.03) ** (1 / 3)
pos = rng.uniform(0, side, (n, 3))
mom = np.tile([0.0, 0.0, 1.3e-12], (n, 1)) + rng.normal(0, 1e-14, (n, 3))

start = time.perf_counter()
exact = magbeads.dipoles(pos, mom, solver="direct")
print(f"N = {n}: direct sum {time.perf_counter() - start:.2f} s")
# Forces alone: P3M tuned on the force; everything: on the force and the field (finer).
for want in (["force"], ["field", "force", "torque", "energy"]):
    start = time.perf_counter()
    p3m = magbeads.dipoles(pos, mom, solver="p3m", accuracy=1e-4, want=want)
    total = time.perf_counter() - start
    error = np.linalg.norm(p3m.force - exact.force) / np.linalg.norm(exact.force)
    print(f"P3M, want={want}: {total:.2f} s ({p3m.tuning_s:.2f} s tuning, {p3m.evaluation_s:.3f} s "
          f"evaluation), force error {error:.2e} (the tuner measured {p3m.measured_force_error:.2e}, "
          f"field {p3m.measured_field_error:.2e})")
try:
    import fmm3dpy
except ImportError:
    print("fmm3dpy is not installed: no FMM3D comparison (pip install fmm3dpy)")
    sys.exit(0)
# FMM3D's Laplace FMM with dipole sources gives the field -grad(phi) of the dipoles; its
# gradient of the field gives the force. Times only, at its precision eps = 1e-4.
start = time.perf_counter()
fmm3dpy.lfmm3d(eps=1e-4, sources=pos.T.copy(), dipvec=mom.T.copy(), pg=3)
print(f"fmm3dpy.lfmm3d (eps 1e-4, potential, gradient and Hessian): {time.perf_counter() - start:.2f} s")
