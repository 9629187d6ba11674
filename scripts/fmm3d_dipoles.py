#!/usr/bin/env python3
"""Time Flatiron FMM3D (fmm3dpy) on a dipole interchange CSV, open boundaries.

usage: OMP_NUM_THREADS=2 scripts/fmm3d_dipoles.py IN.csv EPS [--reference REF.csv] [--repeat 3]

IN.csv: header x,y,z,mx,my,mz in reduced units (prefactor 1), as `magbeads bench generate` writes.
The field is B = -grad u and the force on dipole i is F_i = grad(m_i . B) = -(hess u) m_i, with u
the dipoles' potential sum_j m_j . (x - x_j)/|x - x_j|^3; the torque is m_i x B. The script first
evaluates two dipoles and compares with the closed form B = (3(m.r^)r^ - m)/r^3, so that FMM3D's
normalisation of its Laplace kernel (1/r or 1/(4 pi r)) is found, not assumed. With
REF.csv (`magbeads bench dipoles --solver direct --dump REF.csv`: fx,fy,fz,tx,ty,tz,...) it also
prints the relative rms force and torque errors. Prints one JSON object; needs
`pip install fmm3dpy numpy`.
"""
import argparse
import json
import time

import fmm3dpy
import numpy as np


def field_and_force(points, moments, eps, scale):
    out = fmm3dpy.lfmm3d(eps=eps, sources=np.ascontiguousarray(points.T),
                         dipvec=np.ascontiguousarray(moments.T), pg=3)
    b = -scale * out.grad.T
    h = out.hess.T  # columns xx, yy, zz, xy, xz, yz
    m = moments
    f = -scale * np.stack([h[:, 0] * m[:, 0] + h[:, 3] * m[:, 1] + h[:, 4] * m[:, 2],
                           h[:, 3] * m[:, 0] + h[:, 1] * m[:, 1] + h[:, 5] * m[:, 2],
                           h[:, 4] * m[:, 0] + h[:, 5] * m[:, 1] + h[:, 2] * m[:, 2]], axis=1)
    return b, f


def kernel_scale():
    """The factor that turns FMM3D's gradient into the reduced-unit field, from a closed form."""
    points = np.array([[0.0, 0.0, 0.0], [1.3, 0.4, -0.7]])
    moments = np.array([[0.2, -0.5, 0.9], [0.0, 0.0, 1.0]])
    b, _ = field_and_force(points, moments, 1e-12, 1.0)
    r = points[1] - points[0]
    d = np.linalg.norm(r)
    exact = (3 * np.dot(moments[0], r) * r / d**2 - moments[0]) / d**3
    ratio = np.dot(exact, b[1]) / np.dot(b[1], b[1])
    for scale in (1.0, 4 * np.pi):
        if abs(ratio / scale - 1) < 1e-6:
            return scale
    raise SystemExit(f"FMM3D's dipole field is {ratio:.6g} x the closed form: unknown kernel")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("eps", type=float)
    ap.add_argument("--reference")
    ap.add_argument("--repeat", type=int, default=3)
    a = ap.parse_args()
    d = np.loadtxt(a.csv, delimiter=",", skiprows=1, ndmin=2)
    points, moments = d[:, :3], d[:, 3:6]
    scale = kernel_scale()
    times = []
    for _ in range(a.repeat):
        start = time.perf_counter()
        b, f = field_and_force(points, moments, a.eps, scale)
        times.append(time.perf_counter() - start)
    result = {"n": len(points), "eps": a.eps, "seconds_per_eval": float(np.median(times)),
              "per_repetition_s": times}
    if a.reference:
        ref = np.loadtxt(a.reference, delimiter=",", skiprows=1, ndmin=2)
        t = np.cross(moments, b)
        rel = lambda x, y: float(np.sqrt(np.sum((x - y) ** 2) / np.sum(y**2)))
        result["rms_force_error"] = rel(f, ref[:, 0:3])
        result["rms_torque_error"] = rel(t, ref[:, 3:6])
    print(json.dumps(result))


if __name__ == "__main__":
    main()
