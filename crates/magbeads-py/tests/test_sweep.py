"""magbeads.sweep: the command line's sweep from Python, its errors and its Ctrl-C."""

import json
import os
import signal
import subprocess
import threading
import time

import pytest

import magbeads
from test_simulation import command_line

SHORT = """set = ["run.bead_count=30", "run.box_y_m=[-15e-6, 15e-6]", "run.phases[0].duration_s=0.004",
       "run.phases[1].duration_s=0.002", "run.output_interval_s=0.001"]
seeds = 2
[[axes]]
key = "beads.susceptibility"
values = [0.4, 0.8]
"""

# About 2.5 s per point on one core: long enough to be interrupted.
LONG = """set = ["run.bead_count=200", "run.box_y_m=[-50e-6, 50e-6]", "run.phases[0].duration_s=0.05",
       "run.phases[1].duration_s=0.002", "run.checkpoint_interval_s=0.001"]
[[axes]]
key = "beads.susceptibility"
values = [0.4, 0.8]
"""


def test_a_sweep_from_python_is_the_command_lines_sweep(tmp_path):
    spec = tmp_path / "short.toml"
    spec.write_text(SHORT)
    rows = magbeads.sweep(spec, out=tmp_path / "py", jobs=1, progress=False)["rows"]
    assert [r["status"] for r in rows] == ["complete"] * 4
    assert (tmp_path / "py" / "sweep.csv").exists()
    assert {r["seed"] for r in rows} == {20120101, 20120102}
    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here to compare with")
    done = subprocess.run([str(exe), "sweep", str(spec), "--out", str(tmp_path / "cli"), "--jobs", "1", "--quiet"],
                          capture_output=True, text=True, env={**os.environ, "RAYON_NUM_THREADS": str(os.cpu_count())})
    assert done.returncode == 0, done.stderr
    cli = json.loads((tmp_path / "cli" / "sweep.json").read_text())["rows"]
    assert [r["final"] for r in rows] == [r["final"] for r in cli]


def test_sweep_errors_name_the_file_and_the_key(tmp_path):
    spec = tmp_path / "bad.toml"
    spec.write_text('[[axes]]\nkey = "beads.no_such_key"\nvalues = [1.0]\n')
    with pytest.raises(magbeads.ScenarioError, match=r"bad.toml.*no_such_key"):
        magbeads.sweep(spec, out=tmp_path / "out", progress=False)
    good = tmp_path / "short.toml"
    good.write_text(SHORT)
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "x").write_text("")
    with pytest.raises(magbeads.ScenarioError, match="is not empty"):
        magbeads.sweep(good, out=tmp_path / "full", progress=False)


def test_ctrl_c_stops_a_sweep_that_then_resumes(tmp_path):
    spec = tmp_path / "long.toml"
    spec.write_text(LONG)
    out = tmp_path / "out"
    timer = threading.Timer(0.7, lambda: os.kill(os.getpid(), signal.SIGINT))
    timer.start()
    start = time.monotonic()
    with pytest.raises(KeyboardInterrupt, match="resume=True"):
        magbeads.sweep(spec, out=out, jobs=1, progress=False)
    assert time.monotonic() - start < 2.0
    assert not (out / "sweep.json").exists()
    rows = magbeads.sweep(spec, out=out, jobs=1, resume=True, progress=False)["rows"]
    assert [r["status"] for r in rows] == ["complete", "complete"]
