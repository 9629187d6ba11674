"""Scenario loading and setting by the command line's rules, and the magnet's field."""

import json
import subprocess

import numpy as np
import pytest

import magbeads
from conftest import read_csv


def test_set_follows_the_command_line_rules_and_a_bad_value_changes_nothing():
    s = magbeads.Scenario.default()
    s.set("channel.width_m", 1e-3)
    s.set("fluid.profile", "poiseuille")
    s.set("run.box_y_m", [-250e-6, 250e-6])
    s.set("run.phases[0].duration_s", 30)
    assert s["channel.width_m"] == 1e-3
    assert s["fluid.profile"] == "poiseuille"
    assert s["run.box_y_m"] == [-250e-6, 250e-6]
    assert s["run.phases[0].duration_s"] == 30.0
    with pytest.raises(magbeads.ScenarioError) as e:
        s.set("channel.width_m", -1.0)
    assert isinstance(e.value, ValueError)
    assert "--set channel.width_m=-1e0: channel.width_m: must be a finite number > 0" in str(e.value)
    assert s["channel.width_m"] == 1e-3
    with pytest.raises(KeyError, match="no such scenario key"):
        s["channel.depth_m"]


def test_toml_round_trips_and_a_bad_file_names_its_line_and_key(tmp_path):
    s = magbeads.Scenario.from_toml("seed = 7\n[beads]\nsusceptibility = 0.8\n")
    assert s.seed == 7 and s["beads.susceptibility"] == 0.8
    again = magbeads.Scenario.from_toml(s.to_toml())
    assert again.to_dict() == s.to_dict()
    bad = tmp_path / "bad.toml"
    bad.write_text("seed = 1\n[beads]\nsusceptibility = -2.0\n")
    with pytest.raises(magbeads.ScenarioError, match=r"bad.toml:3: beads.susceptibility: must be"):
        magbeads.Scenario.load(bad)
    with pytest.raises(magbeads.ScenarioError, match="cannot read"):
        magbeads.Scenario.load(tmp_path / "missing.toml")


def test_check_estimates_the_run_and_refuses_one_too_large():
    s = magbeads.Scenario.default()
    assert s.check()["beads"] == 716
    s.set("run.bead_count", 10**9)
    with pytest.raises(magbeads.ScenarioError, match="run.bead_count"):
        s.check()


def test_field_matches_the_quadrature_vectors_and_is_free_of_divergence_and_curl():
    s = magbeads.Scenario.default()
    s.set("magnet.bias_T", [0.0, 0.0, 0.0])
    ref = read_csv("sheets_field.csv")
    points = np.column_stack([ref["x"], ref["y"], ref["z"]])
    B, grad = magbeads.field(s, points)
    want = np.column_stack([ref["Bx"], ref["By"], ref["Bz"]])
    np.testing.assert_allclose(B, want, rtol=1e-9, atol=1e-10)
    assert grad.shape == (len(points), 3, 3)
    trace = np.trace(grad, axis1=1, axis2=2)
    assert np.all(np.abs(trace) <= 1e-6 * np.abs(grad).max())
    np.testing.assert_allclose(grad, np.transpose(grad, (0, 2, 1)), atol=1e-6 * np.abs(grad).max())
    # grad[n, k, l] = dB_k/dx_l, against a central difference along y.
    h = 1e-8
    p = points[:1]
    Bp, _ = magbeads.field(s, p + [0, h, 0])
    Bm, _ = magbeads.field(s, p - [0, h, 0])
    np.testing.assert_allclose((Bp - Bm)[0] / (2 * h), grad[0, :, 1], rtol=1e-5, atol=1e-6)
    single, _ = magbeads.field(s, points[0])
    np.testing.assert_allclose(single, B[:1])
    with pytest.raises(ValueError, match=r"points: wanted shape \(N, 3\) or \(3,\), got \(2,\)"):
        magbeads.field(s, [0.0, 1.0])


def test_equilibrium_rows_have_the_command_lines_columns_and_curves():
    s = magbeads.Scenario.default()
    rows = magbeads.equilibrium(s, chi=[0.4], bias_T=[0.0, 0.5])
    assert [r["bias_T"] for r in rows] == [0.0, 0.5]
    for r in rows:
        assert set(r) >= {"chi", "bias_T", "y0_m", "washed_out", "drift_time_s", "holding_bias_T", "curve"}
        c = r["curve"]
        if not r["washed_out"]:
            # At y0 the gradient force balances the drag (the curve straddles it).
            k = np.searchsorted(c["y_m"], r["y0_m"])
            net = c["gradient_force_N"] + c["drag_N"]
            assert net[k - 1] * net[k] <= 0
    with pytest.raises(magbeads.ScenarioError, match="chi"):
        magbeads.equilibrium(s, chi=[float("nan")])


def test_equilibrium_equals_the_command_lines_json():
    from test_simulation import command_line

    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here to compare with")
    done = subprocess.run([str(exe), "equilibrium", "--format", "json", "--chi", "0.4,0.8", "--bias", "0,0.5"],
                          capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    cli = json.loads(done.stdout)["results"]
    rows = magbeads.equilibrium(magbeads.Scenario.default(), chi=[0.4, 0.8], bias_T=[0.0, 0.5])
    assert [{k: r[k] for k in c} for r, c in zip(rows, cli)] == cli
