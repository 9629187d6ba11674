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
