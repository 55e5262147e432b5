"""bid-wbc sweep: the same table on every engine, known outcomes, crashes and time-budget
overruns as error rows, resume, spec errors, the CLI and the report."""
from __future__ import annotations

import csv

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.errors import ConfigError
from bid_wbc.sweep import DaskEngine, LocalEngine, run_sweep, sweep_from_dict
from bid_wbc.sweep.report import write_report
from sweep_helpers import CRASH_FORCE, HANG_FORCE, crash_or_run

# 24 short runs: touch-down 1 as the reference (0.14 s), 1 s after the push
SMALL = {
    "controller": "paper",
    "run": {"settle_steps": 1, "after_push": 1.0, "max_leg_length": 1.5},
    "fixed": {"speed": 1.0, "push_duration": 0.1},
    "axes": {"push_force": [0.0, 50.0, 400.0, 5000.0], "push_angle": [90.0, 270.0],
             "push_phase": {"min": 0.0, "max": 0.5, "count": 3}},
}
RANDOM = {**SMALL, "axes": {"push_force": {"min": 0.0, "max": 800.0},
                             "push_angle": {"min": 0.0, "max": 360.0},
                             "push_duration": [0.05, 0.1]},
          "run": {**SMALL["run"], "after_push": 0.3},
          "fixed": {"speed": 1.0}, "sample": {"mode": "random", "count": 12, "seed": 3}}


def spec_of(data: dict):
    return sweep_from_dict(data, "test")


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    """The small grid sweep on three engines: folder of each."""
    root = tmp_path_factory.mktemp("sweeps")
    spec = spec_of(SMALL)
    out = {}
    for name, engine in (("one", LocalEngine(1)), ("two", LocalEngine(2)),
                         ("dask", DaskEngine(local_workers=2))):
        out[name] = root / name
        run_sweep(spec, out[name], engine, progress=False)
    return out


def rows_of(folder) -> list[dict]:
    with (folder / "results.csv").open(newline="") as handle:
        return list(csv.DictReader(handle))


def test_engines_give_the_same_table_row_for_row(tables):
    texts = {name: (folder / "results.csv").read_text() for name, folder in tables.items()}
    assert texts["one"] == texts["two"] == texts["dask"]
    rows = rows_of(tables["one"])
    assert len(rows) == 24
    assert [r["run_id"] for r in rows] == sorted(r["run_id"] for r in rows)
    assert list(rows[0])[:6] == ["run_id", "index", "controller", "push_force", "push_angle",
                                 "push_phase"]


def test_a_survivable_push_survives_and_a_fatal_one_falls_with_its_reason(tables):
    rows = rows_of(tables["two"])
    lateral_50 = [r for r in rows if r["push_force"] == "50" and r["push_angle"] == "90"]
    assert lateral_50 and all(r["status"] == "ok" for r in lateral_50)
    assert all(float(r["td_error_max"]) > 0 and r["recovery_steps"] != "" for r in lateral_50)
    huge = [r for r in rows if r["push_force"] == "5000"]
    assert huge and all(r["status"] == "fell" for r in huge)
    assert all("leg length" in r["reason"] and float(r["fall_time"]) > float(r["push_start"])
               for r in huge)
    unpushed = [r for r in rows if r["push_force"] == "0"]
    assert all(r["status"] == "ok" and r["recovery_steps"] == "0" for r in unpushed)


def test_random_samples_are_seeded(tmp_path):
    spec = spec_of(RANDOM)
    assert spec.points() == spec_of(RANDOM).points()
    assert spec.points() != spec_of({**RANDOM, "sample": {**RANDOM["sample"], "seed": 4}}).points()
    tasks = spec.tasks()
    assert len({t.seed for t in tasks}) == 12 and tasks == spec_of(RANDOM).tasks()
    rows = run_sweep(spec, tmp_path, LocalEngine(2), progress=False).rows
    assert len(rows) == 12 and len({r["push_force"] for r in rows.values()}) == 12
    assert {r["push_duration"] for r in rows.values()} == {"0.05", "0.1"}
    assert all(0 <= float(r["push_angle"]) < 360 for r in rows.values())


def test_a_running_dask_scheduler_gives_the_same_table(tmp_path):
    from distributed import LocalCluster

    spec = spec_of(RANDOM)
    run_sweep(spec, tmp_path / "local", LocalEngine(2), progress=False)
    with LocalCluster(n_workers=1, threads_per_worker=1, host="127.0.0.1",
                      dashboard_address=None, silence_logs=40) as cluster:
        run_sweep(spec, tmp_path / "dask", DaskEngine(address=cluster.scheduler_address),
                  progress=False)
    a, b = ((tmp_path / d / "results.csv").read_text() for d in ("local", "dask"))
    assert a == b and len(a.splitlines()) == 13


def test_a_killed_worker_and_a_hung_one_become_error_rows(tmp_path):
    # a budget of 8 s: the other rows (0.3 s of CPU each) finish within it on a loaded machine
    data = {**SMALL, "run": {**SMALL["run"], "time_budget": 8.0},
            "axes": {"push_force": [50.0, CRASH_FORCE, 100.0, HANG_FORCE, 150.0]}}
    engine = LocalEngine(2, hard_kill_grace=0.5)  # a silent worker is stopped after 10.1 s
    result = run_sweep(spec_of(data), tmp_path, engine, run_fn=crash_or_run, progress=False)
    status = {r["push_force"]: (r["status"], r["reason"]) for r in result.rows.values()}
    assert status["666"] == ("error", "worker died (exit code 3)")
    assert status["777"][0] == "error" and "time budget of 8 s exceeded" in status["777"][1]
    assert all(status[f][0] == "ok" for f in ("50", "100", "150")), status


def test_a_killed_dask_worker_becomes_an_error_row(tmp_path, monkeypatch):
    import sweep_helpers
    from pathlib import Path

    # the Dask worker processes import the helper module from PYTHONPATH
    here = str(Path(sweep_helpers.__file__).parent)
    monkeypatch.setenv("PYTHONPATH", here + ":" + __import__("os").environ.get("PYTHONPATH", ""))
    data = {**SMALL, "axes": {"push_force": [50.0, CRASH_FORCE]}}
    result = run_sweep(spec_of(data), tmp_path, DaskEngine(local_workers=1), run_fn=crash_or_run,
                       progress=False)
    status = {r["push_force"]: (r["status"], r["reason"]) for r in result.rows.values()}
    assert status["50"][0] == "ok"
    assert status["666"][0] == "error" and status["666"][1].startswith("worker died (KilledWorker")


def test_a_run_over_its_time_budget_is_an_error_row(tmp_path):
    data = {**SMALL, "run": {**SMALL["run"], "duration": 30.0},
            "axes": {"push_force": [50.0, 100.0]}}
    result = run_sweep(spec_of(data), tmp_path, LocalEngine(2), time_budget=0.3, progress=False)
    for row in result.rows.values():
        assert row["status"] == "error" and row["reason"].startswith("time budget of 0.3 s")


def test_fault_axes_reach_the_plant_and_refused_runs_are_error_rows(tmp_path):
    """A mass-error axis changes the run (a 20 % heavier plant under the same planned forces
    loads its leg differently); a run the loop refuses (the Raibert baseline with a floor
    change, which it cannot model) is an error row with the refusal as its reason."""
    data = {**SMALL, "axes": {"mass_error": [0.0, 20.0]}}
    rows = run_sweep(spec_of(data), tmp_path / "mass", LocalEngine(1), progress=False).rows
    by_level = {r["mass_error"]: r for r in rows.values()}
    assert by_level["0"]["status"] == "ok"
    assert by_level["20"]["status"] in ("ok", "fell")
    assert float(by_level["20"]["peak_leg_force"]) != float(by_level["0"]["peak_leg_force"])
    data = {**SMALL, "controller": "raibert", "fixed": {**SMALL["fixed"], "floor_step": 2},
            "axes": {"floor_height": [0.0, 0.05]}}
    rows = run_sweep(spec_of(data), tmp_path / "floor", LocalEngine(1), progress=False).rows
    by_level = {r["floor_height"]: r for r in rows.values()}
    assert by_level["0"]["status"] == "ok"
    assert by_level["0.05"]["status"] == "error"
    assert "faults.floor_height" in by_level["0.05"]["reason"]
    assert "Raibert" in by_level["0.05"]["reason"]


def test_speed_recovery_counts_two_stride_windows_off_the_command():
    """The speed metric from a synthetic log built by hand: the CoM runs at the command's
    1 m/s except in the first window (1.5 m/s), touch-downs every 0.4 s."""
    from bid_wbc.sweep.metrics import recovery_steps, stride_speed_errors

    dt, n = 0.01, 400
    t = np.arange(n) * dt
    speed = np.where(t < 0.8, 1.5, 1.0)
    x = np.concatenate(([0.0], np.cumsum(speed[:-1] * dt)))
    log = {"t": t, "com_pos": np.column_stack((np.zeros(n), x, np.ones(n))),
           "stance_leg": np.where((np.round(t / dt).astype(int) % 40) < 15, 0, -1),
           "t_stance": (np.round(t / dt).astype(int) % 40) * dt,
           "joystick_yaw": np.full(n, np.pi / 2),  # heading +y: vx of the heading frame is +y
           "cmd_vel": np.column_stack((np.ones(n), np.zeros(n)))}
    errors = stride_speed_errors(log, 0.0)
    assert len(errors) == 8
    assert errors[0] == pytest.approx(0.5) and np.allclose(errors[2:], 0.0, atol=1e-9)
    assert recovery_steps(errors, 0.1) == 2


def test_a_rerun_resumes(tables, tmp_path):
    full = (tables["one"] / "results.csv").read_text()
    lines = full.splitlines(keepends=True)
    out = tmp_path / "resume"
    out.mkdir()
    (out / "sweep.json").write_text((tables["one"] / "sweep.json").read_text())
    # 4 rows missing and the last one cut off, as an interrupted sweep leaves it
    (out / "results.csv").write_text("".join(lines[:10] + lines[14:-1]) + lines[-1][:20])
    result = run_sweep(spec_of(SMALL), out, LocalEngine(2), progress=False)
    assert result.info["ran"] == 5 and result.info["skipped"] == 19
    assert (out / "results.csv").read_text() == full
    again = run_sweep(spec_of(SMALL), out, LocalEngine(1), progress=False)
    assert again.info["ran"] == 0
    other = {**SMALL, "axes": {"push_force": [1.0]}}
    with pytest.raises(ConfigError) as err:
        run_sweep(spec_of(other), out, LocalEngine(1), progress=False)
    assert err.value.field == "--out"


@pytest.mark.parametrize("change, field", [
    ({"tracker": "fast"}, "tracker"),
    ({"axes": {"push_forse": [1.0]}}, "axes.push_forse"),
    ({"axes": {"push_force": [-5.0]}}, "axes.push_force"),
    ({"axes": {"push_force": {"min": 0.0, "max": 10.0}}}, "axes.push_force.count"),
    ({"axes": {"delay_ticks": [1.5]}}, "axes.delay_ticks"),
    ({"fixed": {"speed": 99.0}}, "fixed.speed"),
    ({"sample": {"mode": "random"}}, "sample.count"),
    ({"sample": {"mode": "sobol"}}, "sample.mode"),
    ({"run": {"settle_steps": 0}}, "run.settle_steps"),
    ({"run": {"max_leg_length": "long"}}, "run.max_leg_length"),
    ({"controller": []}, "controller"),
    ({"extra": 1}, "sweep.extra"),
    ({"reference": {"push_impulse": -40.0, "label": "x"}}, "reference.push_impulse"),
    ({"reference": {"push_impulse": 40.0, "label": ""}}, "reference.label"),
    ({"reference": {"push_impulse": 40.0, "label": "x", "speed": 3.5}}, "reference.speed"),
])
def test_spec_errors_name_the_field(change, field):
    with pytest.raises(ConfigError) as err:
        spec_of({**SMALL, **change})
    assert err.value.field == field


def test_cli_sweep_and_report(tables, tmp_path, capsys, monkeypatch):
    bad = tmp_path / "bad.toml"
    bad.write_text('[axes]\npush_angle = "north"\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "axes.push_angle" in err
    assert not (tmp_path / "x").exists()
    assert main(["sweep", str(bad), "--out", str(tmp_path / "x"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    spec = tmp_path / "one.toml"
    spec.write_text('controller = "paper"\n[run]\nsettle_steps = 1\nafter_push = 0.3\n'
                    '[axes]\npush_force = [0.0, 50.0]\n')
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1",
                 "--quiet"]) == 0
    assert "2 runs" in capsys.readouterr().out
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--controller", "raibert"]) == 2
    assert "--controller = 'raibert'" in capsys.readouterr().err
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "1",
                 "--dask-local", "1"]) == 2
    capsys.readouterr()
    monkeypatch.setattr("bid_wbc.sweep.engines.CONNECT_TIMEOUT", "1s")
    assert main(["sweep", str(spec), "--out", str(tmp_path / "nowhere"),
                 "--scheduler", "tcp://127.0.0.1:9"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--scheduler" in err and not (tmp_path / "nowhere").exists()
    assert main(["sweep-report", str(tables["one"]), "--out", str(tmp_path / "docs")]) == 0
    text = (tmp_path / "docs" / "robustness.md").read_text()
    assert "| paper | 24 |" in text
    images = sorted(p.name for p in (tmp_path / "docs" / "img" / "robustness").glob("*.png"))
    assert images == ["one_curves.png", "one_push_force_push_angle.png",
                      "one_push_force_push_phase.png"]
    assert "Reference" not in text


def test_the_reference_push_is_drawn_at_its_force(tmp_path):
    """``[reference] push_impulse = 5`` with 0.1 s pushes: the report names 50 N, and the
    maps' dashed line lies at the 50 N row (grid rows 0, 50, 5000 N: position 1)."""
    from bid_wbc.sweep.report import _tick_position, reference_force, write_report

    data = {**SMALL, "axes": {"push_force": [0.0, 50.0, 5000.0], "push_angle": [90.0, 270.0]},
            "reference": {"push_impulse": 5.0, "label": "a published push"}}
    run_sweep(spec_of(data), tmp_path / "ref", LocalEngine(1), progress=False)
    write_report([tmp_path / "ref"], tmp_path / "docs")
    text = (tmp_path / "docs" / "robustness.md").read_text()
    assert "Reference (the dashed line on the maps): a published push (5 N s, 50 N" in text
    spec = spec_of(data).to_dict()
    assert reference_force(spec) == pytest.approx(50.0)
    assert _tick_position(50.0, ["0", "50", "5000"]) == pytest.approx(1.0)
    assert _tick_position(400.0, ["100", "200", "300", "400", "500", "600"]) == \
        pytest.approx(3.0)


def test_progress_line_has_counts_and_an_eta():
    import io

    from bid_wbc.sweep.progress import Progress

    stream = io.StringIO()
    bar = Progress(4, skipped=2, stream=stream)
    bar.update("ok")
    bar.update("fell")
    lines = stream.getvalue().splitlines()
    assert lines[0] == "sweep: 2 of 6 runs already done, 4 to run"
    assert "2/4" in lines[-1] and "ok 1 fell 1 error 0" in lines[-1] and "ETA" in lines[-1]


def test_shipped_sweep_files():
    from pathlib import Path

    from bid_wbc.sweep import load_sweep

    folder = Path(__file__).resolve().parents[1] / "examples" / "sweeps"
    push_map = load_sweep(folder / "push_map.toml")
    assert len(push_map.tasks()) >= 24 and push_map.axis_names == ["push_force", "push_angle",
                                                                    "push_phase"]
    random = load_sweep(folder / "random_pushes.toml")
    assert random.count >= 1000 and random.fixed["speed"] == 1.0
    assert random.controllers == ("paper", "raibert")
    assert {"push_force", "push_angle", "push_phase", "push_duration"} <= set(random.axis_names)
    faults = load_sweep(folder / "faults.toml")
    assert {"mass_error", "com_pos_noise", "delay_ticks"} <= set(faults.axis_names)
    floor = load_sweep(folder / "floor_change.toml")
    assert floor.axis_names == ["speed", "floor_height"] or set(floor.axis_names) == {
        "speed", "floor_height"}
    assert floor.fixed["floor_step"] == 6
    biped = load_sweep(folder / "biped3d_push_map.toml")
    assert biped.robot == "biped3d" and biped.tracker == "qp"
    assert biped.controllers == ("biped3d", "biped3d_raibert")
    assert biped.fixed == {"speed": 2.0, "push_duration": 0.1}
    forces = [p["push_force"] * p["push_duration"] for p in biped.points()]
    assert min(forces) == pytest.approx(10.0) and max(forces) == pytest.approx(60.0)
    assert len({p["push_angle"] for p in biped.points()}) == 8
    assert len({p["push_phase"] for p in biped.points()}) == 3
    assert biped.reference["push_impulse"] == 40.0


def test_report_has_a_row_and_a_panel_per_controller(tmp_path):
    from pathlib import Path

    paper = Path(__file__).resolve().parents[1] / "controllers" / "paper.toml"
    twin = tmp_path / "twin.toml"
    twin.write_text(paper.read_text())
    data = {**SMALL, "controller": ["paper", str(twin)],
            "axes": {"push_force": [50.0, 5000.0], "push_angle": [90.0, 270.0]}}
    run_sweep(spec_of(data), tmp_path / "two", LocalEngine(2), progress=False)
    rows = rows_of(tmp_path / "two")
    assert [r["run_id"] for r in rows][:2] == ["00000-paper", "00000-twin"]
    assert [r["status"] for r in rows if r["controller"] == "paper"] == \
        [r["status"] for r in rows if r["controller"] == "twin"]
    # only one controller run, then the other one added by a rerun: the same table
    run_sweep(spec_of(data), tmp_path / "split", LocalEngine(1), controllers=["paper"],
              progress=False)
    again = run_sweep(spec_of(data), tmp_path / "split", LocalEngine(1), progress=False)
    assert again.info["skipped"] == 4 and again.info["ran"] == 4
    assert (tmp_path / "split" / "results.csv").read_text() == \
        (tmp_path / "two" / "results.csv").read_text()
    write_report([tmp_path / "two"], tmp_path / "docs")
    text = (tmp_path / "docs" / "robustness.md").read_text()
    assert "| paper | 4 | 2 | 2 | 0 |" in text and "| twin | 4 | 2 | 2 | 0 |" in text
