"""The examples run as a newcomer runs them (without matplotlib they skip the plot and say so)."""

import subprocess
import sys
from pathlib import Path

import pytest

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"


@pytest.mark.parametrize(
    "script, args, says, plots",
    [
        ("field_map.py", [], "|B| on the axis", True),
        ("dipoles_vs_direct.py", ["4000"], "force error", False),
        ("gap_callback.py", [], "t = 5 ms", True),
    ],
)
def test_example_runs(tmp_path, script, args, says, plots):
    done = subprocess.run([sys.executable, str(EXAMPLES / script), *args], cwd=tmp_path, capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert says in done.stdout
    if plots:
        assert "matplotlib is not installed" in done.stdout or list(tmp_path.glob("*.png"))


def test_the_benchmark_runs_and_compares_like_with_like():
    import os

    from test_simulation import command_line

    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here for the benchmark")
    done = subprocess.run([sys.executable, "-m", "magbeads.bench", "--count", "3000", "--json", "--magbeads", str(exe)], capture_output=True, text=True, timeout=600, env={**os.environ})
    assert done.returncode == 0, done.stderr
    import json

    row = json.loads(done.stdout)
    assert row["count"] == 3000 and row["command_line_s_per_eval"] > 0 and row["python_s_per_eval"] > 0
    assert set(row["python_own_plan"]) == set(row["command_line_plan"])
    # The binding evaluated the command line's solver: the same plan has the same error.
    assert row["python_measured_force_error"] == pytest.approx(row["command_line_self_check_force_error"], rel=1e-6)
