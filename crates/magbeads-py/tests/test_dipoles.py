"""magbeads.dipoles against closed forms, independent test vectors and its own accuracy claims."""

import json

import numpy as np
import pytest

import magbeads
from conftest import DATA, MU0_OVER_4PI, read_csv


def by_hand(r, mi, mj):
    """Field of dipole j at i, force on i, torque on i and pair energy, SI, written out."""
    d = np.linalg.norm(r)
    n = r / d
    field = MU0_OVER_4PI * (3 * n * (mj @ n) - mj) / d**3
    force = (
        3 * MU0_OVER_4PI / d**4
        * ((mi @ n) * mj + (mj @ n) * mi + (mi @ mj) * n - 5 * (mi @ n) * (mj @ n) * n)
    )
    energy = MU0_OVER_4PI * ((mi @ mj) - 3 * (mi @ n) * (mj @ n)) / d**3
    return field, force, np.cross(mi, field), energy


def test_two_dipoles_match_the_closed_forms():
    pos = np.array([[0.0, 0.0, 0.0], [1e-6, -2e-6, 2.5e-6]])
    mom = np.array([[1e-12, 0.0, 2e-12], [-0.5e-12, 1e-12, 1.5e-12]])
    r = magbeads.dipoles(pos, mom, solver="direct")
    field, force, torque, energy = by_hand(pos[0] - pos[1], mom[0], mom[1])
    np.testing.assert_allclose(r.field[0], field, rtol=1e-12)
    np.testing.assert_allclose(r.force[0], force, rtol=1e-12)
    np.testing.assert_allclose(r.force[1], -force, rtol=1e-12)
    np.testing.assert_allclose(r.torque[0], torque, rtol=1e-12)
    assert r.energy == pytest.approx(energy, rel=1e-12)


def test_the_force_is_minus_the_gradient_of_the_energy():
    rng = np.random.default_rng(5)
    pos = rng.uniform(0, 20e-6, (12, 3))
    mom = rng.normal(0, 1e-12, (12, 3))
    f = magbeads.dipoles(pos, mom, solver="direct").force
    h = 1e-10
    for k in range(3):
        plus, minus = pos.copy(), pos.copy()
        plus[3, k] += h
        minus[3, k] -= h
        e_plus = magbeads.dipoles(plus, mom, want=["energy"]).energy
        e_minus = magbeads.dipoles(minus, mom, want=["energy"]).energy
        assert -(e_plus - e_minus) / (2 * h) == pytest.approx(f[3, k], rel=1e-5, abs=1e-25)


def test_the_direct_sum_matches_the_independent_vectors():
    src, ref = read_csv("random60.csv"), read_csv("random60_direct.csv")
    pos = np.column_stack([src["x"], src["y"], src["z"]])
    mom = np.column_stack([src["mx"], src["my"], src["mz"]])
    r = magbeads.dipoles(pos, mom, solver="direct")
    # The vectors are in reduced units (prefactor 1); the binding is SI (µ0/4π).
    np.testing.assert_allclose(r.force / MU0_OVER_4PI, np.column_stack([ref["fx"], ref["fy"], ref["fz"]]), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(r.torque / MU0_OVER_4PI, np.column_stack([ref["tx"], ref["ty"], ref["tz"]]), rtol=1e-9, atol=1e-12)
    meta = json.loads((DATA / "random60_direct.csv.json").read_text())
    assert r.energy / MU0_OVER_4PI == pytest.approx(meta["E_total"], rel=1e-10)


def test_periodic_p3m_matches_the_independent_ewald_vectors_to_its_accuracy():
    src, ref = read_csv("random60.csv"), read_csv("random60_ewald.csv")
    meta = json.loads((DATA / "random60_ewald.csv.json").read_text())
    pos = np.column_stack([src["x"], src["y"], src["z"]])
    mom = np.column_stack([src["mx"], src["my"], src["mz"]])
    r = magbeads.dipoles(pos, mom, box=tuple(meta["box"]), solver="p3m", accuracy=1e-4)
    assert r.solver == "p3m"
    want = np.column_stack([ref["fx"], ref["fy"], ref["fz"]])
    error = np.linalg.norm(r.force / MU0_OVER_4PI - want) / np.linalg.norm(want)
    assert error < 2e-4, error
    assert r.measured_force_error < 1e-4


def test_open_p3m_is_within_its_measured_error_of_the_direct_sum():
    rng = np.random.default_rng(11)
    n = 3000
    pos = rng.uniform(0, 200e-6, (n, 3))
    mom = rng.normal(0, 1e-12, (n, 3))
    p3m = magbeads.dipoles(pos, mom, solver="p3m", accuracy=1e-4)
    exact = magbeads.dipoles(pos, mom, solver="direct")
    error = np.linalg.norm(p3m.force - exact.force) / np.linalg.norm(exact.force)
    assert p3m.solver == "p3m-open"
    assert error == pytest.approx(p3m.measured_force_error, rel=1e-6)
    assert error < 1e-4
    assert 0 < p3m.measured_field_error < 1e-3


def test_forces_alone_are_tuned_on_the_force_and_still_meet_the_accuracy():
    rng = np.random.default_rng(12)
    n = 3000
    pos = rng.uniform(0, 200e-6, (n, 3))
    mom = np.tile([0.0, 0.0, 1.3e-12], (n, 1)) + rng.normal(0, 1e-14, (n, 3))
    exact = magbeads.dipoles(pos, mom, solver="direct")
    forces = magbeads.dipoles(pos, mom, solver="p3m", accuracy=1e-4, want=["force"])
    assert forces.field is None and forces.torque is None and forces.energy is None
    error = np.linalg.norm(forces.force - exact.force) / np.linalg.norm(exact.force)
    assert error < 1e-4
    assert error == pytest.approx(forces.measured_force_error, rel=1e-6)


def test_a_plan_evaluates_the_tuned_solver_again_without_tuning():
    rng = np.random.default_rng(13)
    n = 3000
    pos = rng.uniform(0, 200e-6, (n, 3))
    mom = rng.normal(0, 1e-12, (n, 3))
    tuned = magbeads.dipoles(pos, mom, solver="p3m", accuracy=1e-4)
    plan = tuned.plan
    assert plan["boundary"] == "open" and len(plan["mesh"]) == 3
    again = magbeads.dipoles(pos, mom, plan=plan)
    np.testing.assert_array_equal(again.force, tuned.force)
    np.testing.assert_array_equal(again.field, tuned.field)
    assert again.plan == plan and np.isnan(again.estimated_force_error)
    assert again.measured_force_error == pytest.approx(tuned.measured_force_error, rel=1e-9)
    assert again.measured_field_error == pytest.approx(tuned.measured_field_error, rel=1e-9)
    # Another configuration of the same shape: the plan's errors are measured, not assumed.
    moved = pos + rng.normal(0, 1e-6, (n, 3))
    other = magbeads.dipoles(moved, mom, plan=plan)
    exact = magbeads.dipoles(moved, mom, solver="direct")
    error = np.linalg.norm(other.force - exact.force) / np.linalg.norm(exact.force)
    assert error == pytest.approx(other.measured_force_error, rel=1e-6)
    with pytest.raises(ValueError, match="plan: a periodic plan, but the call has no box="):
        magbeads.dipoles(pos, mom, plan={**plan, "boundary": "periodic", "taper_nodes": 0})
    with pytest.raises(ValueError, match="plan: an open-boundary plan, but box="):
        magbeads.dipoles(pos, mom, plan=plan, box=(2e-4, 2e-4, 2e-4))
    with pytest.raises(ValueError, match="plan: order: 1 to 7, got 9"):
        magbeads.dipoles(pos, mom, plan={**plan, "order": 9})
    with pytest.raises(ValueError, match="plan: missing field `r_cut_m`"):
        magbeads.dipoles(pos, mom, plan={k: v for k, v in plan.items() if k != "r_cut_m"})
    with pytest.raises(ValueError, match="solver=\"direct\""):
        magbeads.dipoles(pos, mom, plan=plan, solver="direct")
    assert magbeads.dipoles(pos, mom, solver="direct").plan is None


def test_shapes_dtypes_and_values_are_checked_naming_the_argument():
    pos = [[0, 0, 0], [0, 0, 3e-6]]  # integers and lists are converted
    mom = np.asfortranarray(np.array([[0, 0, 1e-12], [0, 0, 1e-12]], dtype=np.float32))
    assert magbeads.dipoles(pos, mom).force.dtype == np.float64
    with pytest.raises(ValueError, match=r"positions: wanted shape \(N, 3\), got \(2, 2\)"):
        magbeads.dipoles(np.zeros((2, 2)), mom)
    with pytest.raises(ValueError, match=r"moments: wanted shape \(2, 3\) like positions, got \(1, 3\)"):
        magbeads.dipoles(pos, mom[:1])
    with pytest.raises(ValueError, match="moments: row 1 holds NaN"):
        magbeads.dipoles(pos, [[0, 0, 1e-12], [np.nan, 0, 0]])
    with pytest.raises(ValueError, match="positions: row 0 holds inf"):
        magbeads.dipoles([[np.inf, 0, 0], [0, 0, 1]], mom)
    with pytest.raises(ValueError, match="solver"):
        magbeads.dipoles(pos, mom, solver="fmm")
    with pytest.raises(ValueError, match="direct\" is open-boundary only"):
        magbeads.dipoles(pos, mom, box=(1e-5, 1e-5, 1e-5), solver="direct")
    with pytest.raises(ValueError, match="box"):
        magbeads.dipoles(pos, mom, box=(1e-5, -1.0, 1e-5))
    with pytest.raises(ValueError, match="want"):
        magbeads.dipoles(pos, mom, want=["potential"])
    with pytest.raises(ValueError, match="repeat: 1 to 100"):
        magbeads.dipoles(pos, mom, repeat=0)
    again = magbeads.dipoles(pos, mom, repeat=3)
    np.testing.assert_array_equal(again.force, magbeads.dipoles(pos, mom).force)
