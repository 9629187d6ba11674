"""Simulation: stepping, the callback, checkpoints shared with the command line, Ctrl-C."""

import json
import os
import shutil
import signal
import subprocess
import threading
import time
from pathlib import Path

import numpy as np
import pytest

import magbeads

REPO = Path(__file__).resolve().parents[3]


def small():
    s = magbeads.Scenario.default()
    s.set("run.bead_count", 40)
    s.set("run.phases[0].duration_s", 4e-3)
    s.set("run.phases[1].duration_s", 1e-3)
    return s


def test_a_run_reaches_its_time_calls_back_at_each_interval_and_can_be_stopped():
    sim = magbeads.Simulation(small())
    times = []
    sim.run(until_s=1e-3, every_s=2.5e-4, callback=lambda s: times.append(s.time_s), progress=False)
    assert sim.time_s == pytest.approx(1e-3)
    np.testing.assert_allclose(times, [2.5e-4, 5e-4, 7.5e-4, 1e-3], rtol=1e-12)
    obs = sim.observables()
    assert obs["time_s"] == sim.time_s and obs["beads"] == 40
    assert sim.positions.shape == sim.forces.shape == sim.velocities.shape == (40, 3)
    stopped = []
    sim.run(every_s=1e-4, callback=lambda s: stopped.append(s.time_s) or len(stopped) < 2, progress=False)
    assert len(stopped) == 2 and sim.time_s == pytest.approx(stopped[-1])
    with pytest.raises(ValueError, match="until_s"):
        sim.run(until_s=1.0)


def test_a_resumed_checkpoint_continues_bit_for_bit(tmp_path):
    a = magbeads.Simulation(small())
    with pytest.raises(ValueError, match="take a step first"):
        a.save_checkpoint(tmp_path / "early")
    a.run(until_s=1e-3, progress=False)
    a.save_checkpoint(tmp_path / "cp")
    b = magbeads.Simulation.resume(tmp_path / "cp")
    assert b.time_s == a.time_s and np.array_equal(b.positions, a.positions)
    a.run(until_s=2e-3, progress=False)
    b.run(until_s=2e-3, progress=False)
    assert np.array_equal(a.positions, b.positions)
    assert a.steps == b.steps
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "results.csv").write_text("x")
    with pytest.raises(ValueError, match="does not overwrite"):
        a.save_checkpoint(tmp_path / "other")
    with pytest.raises(magbeads.ScenarioError, match="cannot read the checkpoint"):
        magbeads.Simulation.resume(tmp_path / "nothing")


def command_line():
    """The `magbeads` binary: $MAGBEADS_BIN, this checkout's cargo build, or one on PATH."""
    if os.environ.get("MAGBEADS_BIN"):
        return Path(os.environ["MAGBEADS_BIN"])
    for name in ("release", "debug"):
        exe = REPO / "target" / name / "magbeads"
        if exe.exists():
            return exe
    return shutil.which("magbeads")


def test_the_command_line_resumes_a_checkpoint_written_in_python(tmp_path):
    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here (cargo build --release builds it)")
    sim = magbeads.Simulation(small())
    sim.run(until_s=4.5e-3, progress=False)
    out = tmp_path / "run"
    sim.save_checkpoint(out)
    done = subprocess.run([str(exe), "run", "--quiet", "--out", str(out), "--resume"], capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert (out / "summary.json").exists()
    sim.run(progress=False)
    last = (out / "observables.csv").read_text().splitlines()[-1].split(",")
    assert float(last[0]) == pytest.approx(sim.time_s)


def test_a_run_ends_on_the_command_lines_observables_bit_for_bit(tmp_path):
    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here (cargo build --release builds it)")
    sets = {"run.bead_count": 40, "run.phases[0].duration_s": 4e-3, "run.phases[1].duration_s": 1e-3,
            "run.output_interval_s": 1e-3}
    s = magbeads.Scenario.default()
    args = [str(exe), "run", "--quiet", "--out", str(tmp_path / "cli")]
    for k, v in sets.items():
        s.set(k, v)
        args += ["--set", f"{k}={v!r}"]
    sim = magbeads.Simulation(s)
    sim.run(progress=False)
    done = subprocess.run(args, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    summary = json.loads((tmp_path / "cli" / "summary.json").read_text())
    assert summary["steps"] == sim.steps
    assert sim.observables() == summary["final"]


def test_binary_checkpoints_pass_between_python_and_the_command_line(tmp_path):
    s = small()
    s.set("run.checkpoint_encoding", "binary")
    sim = magbeads.Simulation(s)
    sim.run(until_s=2e-3, progress=False)
    out = tmp_path / "run"
    sim.save_checkpoint(out)
    assert [p.name for p in out.iterdir()] == ["checkpoint.bin"]
    again = magbeads.Simulation.resume(out)
    np.testing.assert_array_equal(again.positions, sim.positions)
    again.run(progress=False)
    sim.run(progress=False)
    np.testing.assert_array_equal(again.positions, sim.positions)
    exe = command_line()
    if exe is None:
        pytest.skip("no magbeads binary here (cargo build --release builds it)")
    cli = tmp_path / "cli"
    stopped = subprocess.run([str(exe), "run", "--quiet", "--out", str(cli), "--stop-after-steps", "20",
                              "--set", "run.bead_count=40", "--set", 'run.checkpoint_encoding="binary"'],
                             capture_output=True, text=True)
    assert stopped.returncode == 130, stopped.stderr
    assert magbeads.Simulation.resume(cli).steps == 20


def test_ctrl_c_interrupts_a_long_call_within_a_second():
    rng = np.random.default_rng(3)
    pos = rng.uniform(0, 1e-3, (60000, 3))
    mom = rng.normal(0, 1e-12, (60000, 3))
    timer = threading.Timer(0.5, lambda: os.kill(os.getpid(), signal.SIGINT))
    start = time.monotonic()
    timer.start()
    with pytest.raises(KeyboardInterrupt):
        magbeads.dipoles(pos, mom, solver="direct")
    assert time.monotonic() - start < 1.5


def test_every_p3m_tuning_of_a_run_is_reported_with_its_errors():
    s = small()
    s.set("dipoles.solver", "p3m")
    sim = magbeads.Simulation(s)
    sim.step()
    history = sim.dipole_tunings
    assert len(history) >= 1 and history[0]["time_s"] == 0.0
    assert 0 < history[0]["measured_rms_force_error"] <= 1e-4
    assert 0 < history[0]["measured_rms_field_error"] <= 1e-4
    assert magbeads.Simulation(small()).dipole_tunings == []


def test_beads_come_from_run_positions_csv_as_on_the_command_line(tmp_path):
    rows = [[0.0, 0.0, 0.0], [0.0, 5e-6, 0.0], [4e-6, 1e-5, 2e-6]]
    good = tmp_path / "beads.csv"
    good.write_text("x,y,z\n" + "".join(f"{x},{y},{z}\n" for x, y, z in rows))
    s = small()
    s.set("run.positions_csv", str(good))
    np.testing.assert_array_equal(magbeads.Simulation(s).positions, np.array(rows))
    bad = tmp_path / "overlap.csv"
    bad.write_text("x,y,z\n0,0,0\n0,0,1e-6\n")
    s.set("run.positions_csv", str(bad))
    with pytest.raises(magbeads.ScenarioError, match=r"run.positions_csv: .*overlap.csv.*lines 2 and 3"):
        magbeads.Simulation(s)
    s.set("run.positions_csv", str(tmp_path / "missing.csv"))
    with pytest.raises(magbeads.ScenarioError, match="run.positions_csv: .*missing.csv"):
        magbeads.Simulation(s)


def test_positions_are_checked():
    s = small()
    with pytest.raises(ValueError, match="not inside the channel"):
        magbeads.Simulation(s, positions=[[0.0, 0.0, 1.0]])
    with pytest.raises(ValueError, match="beads 0 and 1"):
        magbeads.Simulation(s, positions=[[0.0, 0.0, 0.0], [0.0, 0.0, 1e-6]])
    sim = magbeads.Simulation(s, positions=[[0.0, 0.0, 0.0], [0.0, 0.0, 3e-6]])
    sim.step()
    assert sim.steps == 1
