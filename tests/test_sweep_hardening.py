"""bid-wbc sweep / sweep-report hardening: a resumed sweep refuses another spec's folder, what
would fail every run is one line before anything is written, multibody sweeps get the QP and
no leg limit, the tables a report or a rerun reads are checked, folders of the same name get
their own sections, and Ctrl-C under Dask is one line.

Fast: the tables come from an in-process engine (real runs, no worker start-up) or are never
run (the checks come first); only the Ctrl-C test starts a Dask cluster."""
from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from bid_wbc.cli import main
from bid_wbc.errors import ConfigError
from bid_wbc.sweep import load_sweep, run_sweep, sweep_from_dict
from bid_wbc.sweep.checks import check_sweep
from bid_wbc.sweep.report import write_report
from bid_wbc.sweep.results import columns, read_rows
from bid_wbc.sweep.runner import execute

# 12 short point-mass runs (projection tracker): touch-down 1 as the reference, 0.2 s after
SPEC_TEXT = """controller = "paper"
[run]
settle_steps = 1
after_push = 0.2
[fixed]
push_duration = 0.05
[axes]
push_force = [0.0, 20.0, 40.0, 60.0, 80.0, 100.0]
push_angle = [90.0, 270.0]
"""
OTHER_TEXT = SPEC_TEXT.replace("[0.0, 20.0, 40.0, 60.0, 80.0, 100.0]", "[0.0, 30.0]")


class InlineEngine:
    """Runs the tasks one after the other in this process (no worker start-up); ``stop_after``
    rows, then a KeyboardInterrupt, as Ctrl-C would."""

    name = "local"

    def __init__(self, stop_after: int | None = None):
        self.stop_after = stop_after

    def describe(self) -> dict:
        return {"engine": "local", "workers": 1}

    def check(self) -> None:
        """Nothing to check."""

    def map(self, tasks, fn=execute):
        for count, task in enumerate(tasks):
            if count == self.stop_after:
                raise KeyboardInterrupt
            yield task, fn(task)


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def snapshot(folder: Path) -> dict:
    """Every file under ``folder`` (relative path -> bytes); {} when it does not exist."""
    if not folder.exists():
        return {}
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file()}


def one_error_line(capsys, *words: str) -> str:
    """stderr is exactly one ``bid-wbc: error:`` line holding ``words``."""
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and err.startswith("bid-wbc: error: "), err
    assert "Traceback" not in err
    for word in words:
        assert word in err, err
    return err


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    """A finished 12-run sweep folder and its spec file."""
    root = tmp_path_factory.mktemp("finished")
    spec_file = write(root / "spec.toml", SPEC_TEXT)
    out = root / "sweep"
    result = run_sweep(load_sweep(spec_file), out, InlineEngine(), progress=False)
    assert len(result.rows) == 12 and result.info["complete"] is True
    return spec_file, out


def copy_of(finished, tmp_path: Path, name: str = "s") -> Path:
    folder = tmp_path / name
    shutil.copytree(finished[1], folder)
    return folder


# --------------------------------------------------------------------------- resume
def test_sweep_json_is_written_before_the_first_row_and_another_spec_is_refused(tmp_path,
                                                                                 capsys):
    spec_file = write(tmp_path / "spec.toml", SPEC_TEXT)
    other = write(tmp_path / "other.toml", OTHER_TEXT)
    out = tmp_path / "s"
    with pytest.raises(KeyboardInterrupt):  # Ctrl-C after 3 rows
        run_sweep(load_sweep(spec_file), out, InlineEngine(stop_after=3), progress=False)
    info = json.loads((out / "sweep.json").read_text())
    assert info["complete"] is False and info["runs"] == 12
    assert len((out / "results.csv").read_text().splitlines()) == 1 + 3
    before = snapshot(out)
    assert main(["sweep", str(other), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    one_error_line(capsys, "--out", "another sweep")
    assert snapshot(out) == before
    # the rerun of the same spec resumes: 3 rows kept, 9 run
    again = run_sweep(load_sweep(spec_file), out, InlineEngine(), progress=False)
    assert again.info["skipped"] == 3 and again.info["ran"] == 9 and len(again.rows) == 12


def test_a_table_without_sweep_json_is_not_resumed(finished, tmp_path, capsys):
    """The folder an interrupted sweep of an earlier version left (results.csv, no
    sweep.json): another spec's sweep is refused, nothing changed."""
    folder = copy_of(finished, tmp_path)
    (folder / "sweep.json").unlink()
    before = snapshot(folder)
    other = write(tmp_path / "other.toml", OTHER_TEXT)
    assert main(["sweep", str(other), "--out", str(folder), "--workers", "1", "--quiet"]) == 2
    one_error_line(capsys, "--out", "no sweep.json")
    assert snapshot(folder) == before


# --------------------------------------------------------------------------- bad tables
def _rewrite(folder: Path, name: str, edit) -> None:
    path = folder / name
    path.write_bytes(edit(path.read_bytes()))


def _lines(edit):
    """An edit of the table's text lines (header first)."""
    return lambda raw: "".join(edit(raw.decode().splitlines(keepends=True))).encode()


def _cell(line_no: int, column: str, value: str):
    """Set one cell of the table (``line_no`` 1 = the first row)."""
    def edit(lines):
        header = lines[0].rstrip("\n").split(",")
        cells = lines[line_no].rstrip("\n").split(",")
        cells[header.index(column)] = value
        return lines[:line_no] + [",".join(cells) + "\n"] + lines[line_no + 1:]
    return _lines(edit)


CORRUPTIONS = {  # name: (file, edit, words of the error)
    "empty": ("results.csv", lambda raw: b"", ("results.csv", "empty")),
    "header_only": ("results.csv", _lines(lambda lines: lines[:1]), ("results.csv", "0 rows")),
    "not_utf8": ("results.csv", lambda raw: raw.replace(b"paper", b"pap\xffr", 3),
                 ("results.csv", "not UTF-8")),
    "broken_sweep_json": ("sweep.json", lambda raw: raw[: len(raw) // 2], ("sweep.json",)),
    "extra_column": ("results.csv", _lines(lambda lines: [lines[0].rstrip("\n") + ",extra\n"]
                                           + [line.rstrip("\n") + ",1\n" for line in lines[1:]]),
                     ("header", "'extra'")),
    "non_numeric": ("results.csv", _cell(2, "push_force", "abc"),
                    ("push_force = 'abc'", "line 3", "a finite number")),
    "duplicated_row": ("results.csv", _lines(lambda lines: lines + lines[-1:]),
                       ("run_id", "also on line")),
    "status_maybe": ("results.csv", _cell(4, "status", "maybe"),
                     ("status = 'maybe'", "line 5", "ok, fell, error")),
}


@pytest.mark.parametrize("name", sorted(CORRUPTIONS))
def test_sweep_report_refuses_a_bad_folder_in_one_line(finished, tmp_path, capsys, name):
    folder = copy_of(finished, tmp_path)
    file, edit, words = CORRUPTIONS[name]
    _rewrite(folder, file, edit)
    docs = tmp_path / "docs"
    assert main(["sweep-report", str(folder), "--out", str(docs)]) == 2
    one_error_line(capsys, *words)
    assert not docs.exists()  # no robustness.md, no empty img/robustness/


@pytest.mark.parametrize("name", sorted(set(CORRUPTIONS) - {"header_only"}))
def test_a_rerun_refuses_a_bad_table_in_one_line(finished, tmp_path, capsys, name):
    folder = copy_of(finished, tmp_path)
    file, edit, words = CORRUPTIONS[name]
    _rewrite(folder, file, edit)
    before = snapshot(folder)
    spec_file = finished[0]
    assert main(["sweep", str(spec_file), "--out", str(folder), "--workers", "1",
                 "--quiet"]) == 2
    one_error_line(capsys, *(("--out", "sweep.json") if file == "sweep.json" else words[:1]))
    assert snapshot(folder) == before


def test_a_rerun_on_a_header_only_table_runs_every_row(finished, tmp_path):
    """A header-only table is what a sweep interrupted before its first row leaves."""
    folder = copy_of(finished, tmp_path)
    full = (folder / "results.csv").read_text()
    _rewrite(folder, "results.csv", CORRUPTIONS["header_only"][1])
    result = run_sweep(load_sweep(finished[0]), folder, InlineEngine(), progress=False)
    assert result.info["ran"] == 12 and (folder / "results.csv").read_text() == full


def test_a_row_of_other_axis_values_is_refused(finished, tmp_path):
    """A row whose run id is the sweep's but whose values are not (an edited or mixed table)."""
    folder = copy_of(finished, tmp_path)
    _rewrite(folder, "results.csv", _cell(1, "push_angle", "45"))
    spec = load_sweep(finished[0])
    with pytest.raises(ConfigError) as err:
        read_rows(folder / "results.csv", spec, spec.tasks())
    assert err.value.field == "push_angle" and "line 2" in str(err.value)
    assert columns(spec)[3:5] == ["push_force", "push_angle"]


def test_an_unfinished_sweep_is_not_reported(tmp_path, capsys):
    spec_file = write(tmp_path / "spec.toml", SPEC_TEXT)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_sweep(spec_file), tmp_path / "s", InlineEngine(stop_after=2),
                  progress=False)
    assert main(["sweep-report", str(tmp_path / "s"), "--out", str(tmp_path / "docs")]) == 2
    one_error_line(capsys, "did not finish")
    assert not (tmp_path / "docs").exists()


def test_folders_of_the_same_name_get_their_own_sections_and_images(finished, tmp_path):
    a = copy_of(finished, tmp_path / "x")
    b = copy_of(finished, tmp_path / "y")
    path = write_report([a, b], tmp_path / "docs")
    text = path.read_text()
    assert "## x/s" in text and "## y/s" in text
    images = sorted(p.name for p in (tmp_path / "docs" / "img" / "robustness").glob("*.png"))
    assert images == ["x_s_curves.png", "x_s_push_force_push_angle.png", "y_s_curves.png",
                      "y_s_push_force_push_angle.png"]
    assert "img/robustness/x_s_curves.png" in text and "img/robustness/y_s_curves.png" in text
    with pytest.raises(ConfigError) as err:
        write_report([a, a], tmp_path / "docs2")
    assert "given twice" in str(err.value) and not (tmp_path / "docs2").exists()


# --------------------------------------------------------------------------- checked up front
UP_FRONT = {  # name: (sweep file, words of the error)
    "unknown_controller": ('controller = "nosuch"\n', ("controller = 'nosuch'", "unknown name")),
    "unknown_scenario": ('scenario = "nosuch"\n', ("scenario = 'nosuch'", "unknown name")),
    "malformed_controller": ('controller = "broken.toml"\n', ("broken.toml", "malformed TOML")),
    "invalid_controller": ('controller = "heavy.toml"\n', ("template.mass = 'heavy'",)),
    "duration_over_the_tick_cap": ("[run]\nduration = 1e9\n", ("run.duration = 1000000000.0",
                                                                "at most 1,000,000")),
    "after_push_over_the_tick_cap": ("[run]\nafter_push = 1e9\n", ("run.after_push",)),
    "reference_over_the_tick_cap": ("[fixed]\ndt = 1e-6\n", ("fixed.dt = 1e-06",
                                                             "reference run")),
    "multibody_with_the_projection": ('robot = "biped3d"\ntracker = "projection"\n',
                                      ("tracker = 'projection'", "multibody", '"qp"')),
    "multibody_with_a_leg_limit": ('robot = "biped3d"\n[run]\nmax_leg_length = 1.5\n',
                                   ("run.max_leg_length = 1.5", "multibody", '"none"')),
    "raibert_on_terrain": ('scenario = "stairs_up_down"\ncontroller = "raibert"\n',
                           ("terrain = 'steps'", "flat floor")),
}


@pytest.mark.parametrize("name", sorted(UP_FRONT))
def test_what_fails_every_run_is_one_line_before_anything_is_written(tmp_path, capsys, name):
    head, words = UP_FRONT[name]
    write(tmp_path / "broken.toml", "[template\n")
    write(tmp_path / "heavy.toml", '[template]\nmass = "heavy"\n')
    spec = write(tmp_path / "spec.toml", head + "[axes]\npush_force = [0.0, 50.0]\n")
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--workers", "1", "--quiet"]) == 2
    err = one_error_line(capsys, *words)
    assert " --" not in err  # no command-line advice for a sweep file's field
    assert not out.exists()


def test_a_multibody_sweep_names_only_its_robot():
    """robot = "biped3d": its shipped controller, the QP and no leg-length limit by default, and
    the sweep passes its checks (nothing runs)."""
    spec = sweep_from_dict({"robot": "biped3d", "run": {"settle_steps": 1},
                            "axes": {"push_force": [0.0, 50.0]}}, "test")
    assert spec.controllers == ("biped3d",) and spec.tracker == "qp"
    assert spec.settings.max_leg_length is None
    check_sweep(spec, spec.tasks())
    point = sweep_from_dict({"axes": {"push_force": [0.0]}}, "test")
    assert point.controllers == ("paper",) and point.tracker == "projection"
    assert point.settings.max_leg_length == 1.5


@pytest.mark.parametrize("address", ["notaurl", "tcp://127.0.0.1", "tcp://host:99999",
                                     "http://host:8786", "tcp://:8786"])
def test_a_bad_scheduler_address_is_one_line(tmp_path, capsys, address):
    spec = write(tmp_path / "spec.toml", SPEC_TEXT)
    out = tmp_path / "out"
    assert main(["sweep", str(spec), "--out", str(out), "--scheduler", address]) == 2
    one_error_line(capsys, f"--scheduler = {address!r}", "HOST:PORT")
    assert not out.exists()


# --------------------------------------------------------------------------- Ctrl-C
def _foreground_sigint() -> None:
    """In the child before exec: SIGINT at its default disposition, as a terminal's foreground
    job has it (a test runner started in the background hands its children SIGINT ignored, and
    a program started with SIGINT ignored keeps ignoring it)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_under_dask_is_one_line_and_keeps_the_rows(tmp_path):
    """Ctrl-C from the terminal (SIGINT to the whole process group) while a local Dask cluster
    runs: exit 130, the one line "bid-wbc: interrupted", no worker traceback; the finished rows
    are kept and a rerun would resume from them."""
    spec_file = write(tmp_path / "spec.toml", SPEC_TEXT.replace(
        "after_push = 0.2", "after_push = 2.0").replace(
        "[0.0, 20.0, 40.0, 60.0, 80.0, 100.0]", "{min = 0.0, max = 100.0, count = 300}"))
    out = tmp_path / "s"  # 300 runs: far more than a fast machine finishes before the Ctrl-C
    table = out / "results.csv"
    process = subprocess.Popen([sys.executable, "-m", "bid_wbc", "sweep", str(spec_file),
                                "--out", str(out), "--dask-local", "2", "--quiet"],
                               stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                               start_new_session=True, preexec_fn=_foreground_sigint)
    try:
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline and process.poll() is None:
            if table.is_file() and len(table.read_text().splitlines()) >= 2:
                break
            time.sleep(0.02)
        os.killpg(process.pid, signal.SIGINT)
        _, err = process.communicate(timeout=60)
    finally:
        if process.poll() is None:
            process.kill()
    assert process.returncode == 130, err
    assert err == "bid-wbc: interrupted\n"
    spec = load_sweep(spec_file)
    kept = read_rows(table, spec, spec.tasks())
    assert 1 <= len(kept) < len(spec.tasks())
    assert json.loads((out / "sweep.json").read_text())["complete"] is False


def test_a_local_dask_cluster_beside_another_prints_nothing(tmp_path):
    """A sweep's local Dask cluster while another process holds Dask's default HTTP port 8787
    (a second cluster on the machine): the sweep completes and writes nothing to stderr (the
    scheduler's HTTP server takes a free port instead of warning that 8787 is in use)."""
    import socket

    spec_file = write(tmp_path / "spec.toml", SPEC_TEXT)
    holder = socket.socket()
    try:
        holder.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        try:
            holder.bind(("127.0.0.1", 8787))
            holder.listen()
        except OSError:  # already held by another process: the situation under test
            pass
        done = subprocess.run([sys.executable, "-m", "bid_wbc", "sweep", str(spec_file),
                               "--out", str(tmp_path / "s"), "--dask-local", "2", "--quiet"],
                              capture_output=True, text=True, timeout=300)
    finally:
        holder.close()
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert json.loads((tmp_path / "s" / "sweep.json").read_text())["complete"] is True
