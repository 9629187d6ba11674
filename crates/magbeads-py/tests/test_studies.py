"""stretch and cell_on_chain: the same code as the subcommands, the same numbers."""

import json
import subprocess

import numpy as np
import pytest

import magbeads
from test_simulation import command_line


def test_stretch_lengthens_the_cell_and_agrees_with_the_command_line():
    forces = [0.0, 20e-12, 40e-12]
    r = magbeads.stretch(magbeads.Scenario.default(), forces_N=forces)
    np.testing.assert_array_equal(r["force_N"], forces)
    assert np.all(np.diff(r["axial_m"]) > 0) and np.all(np.diff(r["transverse_m"]) < 0)
    assert r["shear_modulus_N_per_m"] > 0
    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here for the comparison")
    cli = json.loads(subprocess.run([str(exe), "stretch", "--forces", "0,20e-12,40e-12", "--format", "json", "--quiet"], capture_output=True, text=True, check=True).stdout)
    np.testing.assert_array_equal(r["axial_m"], [p["axial_m"] for p in cli["points"]])
    np.testing.assert_array_equal(r["transverse_m"], [p["transverse_m"] for p in cli["points"]])
    assert r["shear_modulus_N_per_m"] == cli["mu_N_per_m"]
    assert r["residual_m"] == cli["residual_m"]
    with pytest.raises(ValueError, match="forces_N"):
        magbeads.stretch(magbeads.Scenario.default(), forces_N=[-1e-12])


def test_a_cell_on_a_chain_pushes_its_beads_downstream():
    r = magbeads.cell_on_chain(magbeads.Scenario.default(), upstream_m=7e-6, duration_s=0.01)
    t = r["time_s"]
    assert r["force_N"].shape == (len(t), 10, 3) and r["centre_m"].shape == (len(t), 3)
    # The cell moves downstream (+y) with the flow, and once it touches the chain its force on
    # the beads points downstream too.
    assert r["centre_m"][-1, 1] > r["centre_m"][0, 1]
    touching = r["contacts"] > 0
    assert touching.any()
    assert r["force_N"][touching][:, :, 1].sum() > 0
    with pytest.raises(ValueError, match="hold"):
        magbeads.cell_on_chain(magbeads.Scenario.default(), hold="glued")
    with pytest.raises(ValueError, match="upstream_m: the release point must lie inside"):
        magbeads.cell_on_chain(magbeads.Scenario.default(), upstream_m=1.0)
