"""Issue 10: every input gets a one-line answer, every run has bounded work, nothing is
half-written.  One test (or group) per numbered item of the issue, each failing on the code
before the fix."""
from __future__ import annotations

import json
import re
import time
import types
import warnings
from pathlib import Path

import numpy as np
import pytest

from bid_wbc import cli
from bid_wbc.cli import run as cli_run
from bid_wbc.cli import main
from bid_wbc.config import load_controller
from bid_wbc.errors import ConfigError
from bid_wbc.log import LogFormatError, load_log
from bid_wbc.run import RunOptions, json_safe, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario, load_scenario
from bid_wbc.sim import ForceWindow
from bid_wbc.wbc import WbcSettings
from bid_wbc.wbc.solver import QpSolver, iteration_limits

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "controllers" / "paper.toml"
POINT_MASS = ROOT / "robots" / "point_mass_biped"


def run_cli(argv, capsys):
    """``main(argv)`` -> (status, stdout, stderr lines)."""
    status = main([str(a) for a in argv])
    captured = capsys.readouterr()
    return status, captured.out, captured.err.strip().splitlines()


def assert_user_error(argv, capsys, *words):
    """Exit 2 with one stderr line holding every word, no traceback."""
    status, _, err = run_cli(argv, capsys)
    assert status == 2, err
    assert len(err) == 1, err
    assert "Traceback" not in err[0]
    for word in words:
        assert word in err[0], (word, err[0])
    return err[0]


def strict_json(text: str):
    """json.loads that refuses NaN and Infinity."""
    def refuse(name):
        raise ValueError(f"non-JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


@pytest.fixture(scope="module")
def saved_log(tmp_path_factory):
    """A short point-mass run saved with --out: (folder, log dict)."""
    out = tmp_path_factory.mktemp("saved") / "run"
    assert main(["run", "--no-qp", "--duration", "0.05", "--out", str(out)]) == 0
    with np.load(out / "log.npz") as data:
        return out, {key: data[key] for key in data.files}


# ---------------------------------------------------------------------- 1. damaged logs
def _damaged(kind: str, folder: Path, log: dict, tmp_path: Path) -> Path:
    raw = (folder / "log.npz").read_bytes()
    path = tmp_path / "damaged.npz"
    if kind == "truncated":
        path.write_bytes(raw[: len(raw) // 2])
    elif kind == "empty":
        path.write_bytes(b"")
    elif kind == "flipped":      # a byte inside t.npy's compressed data: bad CRC or zlib error
        data = bytearray(raw)
        data[150] ^= 0xFF
        path.write_bytes(bytes(data))
    elif kind == "garbage":
        path.write_bytes(np.random.default_rng(0).bytes(2000))
    elif kind == "npy":
        np.save(tmp_path / "array.npy", np.zeros(3))
        (tmp_path / "array.npy").rename(path)
    else:
        changed = dict(log)
        if kind == "reversed":
            changed["t"] = log["t"][::-1].copy()
        elif kind == "strings":
            changed["t"] = np.array([str(x) for x in log["t"]])
        elif kind == "scaled":
            changed["t"] = log["t"] * 1e9
        elif kind == "nan":
            changed["com_pos"] = log["com_pos"].copy()
            changed["com_pos"][3, 0] = np.nan
        elif kind == "inf":
            changed["foot_pos"] = log["foot_pos"].copy()
            changed["foot_pos"][3, 1, 2] = np.inf
        elif kind == "object":
            changed["f_leg"] = np.array([None] * len(log["t"]), dtype=object)
        np.savez(path, **changed)
    return path


@pytest.mark.parametrize("kind,word", [
    ("truncated", "log path"), ("empty", "log path"), ("flipped", "log path"),
    ("garbage", "not a readable .npz"), ("npy", "log path"), ("reversed", "log['t']"),
    ("strings", "log['t'].dtype"), ("scaled", "log['t']"), ("nan", "log['com_pos']"),
    ("inf", "log['foot_pos']"), ("object", "log['f_leg']"),
])
def test_1_damaged_logs_are_one_line_errors(kind, word, saved_log, tmp_path, capsys):
    folder, log = saved_log
    path = _damaged(kind, folder, log, tmp_path)
    html = tmp_path / "view.html"
    started = time.perf_counter()
    line = assert_user_error(["view", path, "--html", html], capsys, word)
    assert time.perf_counter() - started < 10
    assert not html.exists()
    if kind == "garbage":
        assert "pickle" not in line
    with pytest.raises(LogFormatError):
        load_log(path)


def test_1_a_sound_log_loads_and_validates(saved_log):
    folder, log = saved_log
    loaded = load_log(folder / "log.npz")
    assert set(loaded) == set(log)
    for key in log:
        np.testing.assert_array_equal(loaded[key], log[key])


# ---------------------------------------------------------------------- 2. QP iteration limit
def _hard_problem(g):
    """A small QP whose huge linear cost makes ProxQP run out of iterations."""
    return types.SimpleNamespace(H=np.eye(3), g=np.asarray(g, float), A=np.ones((1, 3)),
                                 b=np.array([1.0]), C=np.eye(3), l=np.zeros(3),
                                 u=np.full(3, 1e30))


@pytest.mark.parametrize("budget", [1, 7, 50, 200])
def test_2_iterations_per_tick_never_exceed_max_iter(budget):
    outer, inner = iteration_limits(budget)
    assert outer * (inner + 1) <= budget
    solver = QpSolver(max_iter=budget)
    for g in ([0, 0, 0], [1e30, -1e30, 0], [1e30, -1e30, 0], [0, 1e30, -1e30]):
        out = solver.solve(_hard_problem(g))
        assert out.iterations <= budget


def test_2_the_time_limit_skips_the_cold_retry():
    feasible = types.SimpleNamespace(H=np.eye(3), g=np.zeros(3), A=np.ones((2, 3)),
                                     b=np.array([1.0, 1.0]), C=np.eye(3), l=np.zeros(3),
                                     u=np.full(3, 1e30))
    infeasible = types.SimpleNamespace(**{**vars(feasible), "b": np.array([1.0, 2.0])})
    patient, hasty = QpSolver(time_limit=10.0), QpSolver(time_limit=1e-9)
    for solver in (patient, hasty):
        assert solver.solve(feasible).solved
    slow = hasty.solve(infeasible)
    assert not slow.solved and slow.timed_out and slow.status == "TIME_LIMIT"
    assert hasty.n_timeouts == 1
    retried = patient.solve(infeasible)
    assert not retried.timed_out and retried.iterations > slow.iterations   # the cold retry ran


def test_2_a_huge_push_runs_in_bounded_time_and_iterations():
    scenario = Scenario(duration=0.5, pushes=(ForceWindow((0.0, 1e30, 0.0), 0.2, 0.4),),
                        name="huge")
    started = time.perf_counter()
    result = simulate("paper", scenario, RunOptions())
    assert time.perf_counter() - started < 20   # the old code took minutes (300,200 per tick)
    assert result.log["qp_iterations"].max() <= 200
    assert result.summary["qp_max_iterations"] <= 200
    assert result.summary["qp_fallbacks"] == int(np.count_nonzero(result.log["qp_status"] == 2))
    strict = simulate("paper", scenario, RunOptions(strict_qp=True))
    assert strict.summary["status"] == "fell"
    reported = int(re.search(r"after (\d+) iterations", strict.summary["reason"]).group(1))
    assert reported <= 200


@pytest.mark.parametrize("table,field", [
    ({"time_limit": 0.0}, "wbc.time_limit"), ({"time_limit": float("nan")}, "wbc.time_limit"),
    ({"time_limit": 100.0}, "wbc.time_limit"), ({"max_iter": 10**9}, "wbc.max_iter"),
])
def test_2_solver_limits_are_validated(table, field):
    with pytest.raises(ConfigError, match=re.escape(field)):
        WbcSettings.from_table(table)
    assert WbcSettings.from_table({"time_limit": 0.5, "max_iter": 20}).time_limit == 0.5


# ---------------------------------------------------------------------- 3. bounded work
@pytest.mark.parametrize("argv,word", [
    (["--duration", "1e9"], "max_ticks"),
    (["--dt", "1e-300"], "dt"),
    (["--dt", "1e-9", "--duration", "0.02"], "dt"),
    (["--dt", "1e-5", "--duration", "20"], "max_ticks"),
    (["--duration", "0.05", "--max-ticks", "10"], "max_ticks"),
])
def test_3_runs_beyond_the_tick_cap_are_user_errors(argv, word, capsys):
    started = time.perf_counter()
    assert_user_error(["run", "--no-qp", *argv], capsys, word)
    assert time.perf_counter() - started < 5


def test_3_the_tick_cap_is_overridable(capsys):
    status, out, _ = run_cli(["run", "--no-qp", "--duration", "0.05", "--max-ticks", "50",
                              "--json"], capsys)
    assert status == 0 and strict_json(out)["options"]["max_ticks"] == 50
    with pytest.raises(ConfigError, match="max_ticks"):
        simulate("paper", Scenario(duration=0.05), RunOptions(tracker="projection", max_ticks=49))
    with pytest.raises(ConfigError, match="max_ticks"):
        RunOptions(max_ticks=0)


# ---------------------------------------------------------------------- 4. non-UTF-8 TOML
@pytest.mark.parametrize("option", ["--controller", "--scenario"])
def test_4_toml_that_is_not_utf8_is_one_line(option, tmp_path, capsys):
    source = PAPER if option == "--controller" else ROOT / "examples/scenarios/default.toml"
    path = tmp_path / "latin1.toml"
    path.write_bytes(source.read_bytes() + "# caf\xe9\n".encode("latin-1"))
    assert_user_error(["run", option, path], capsys, "UTF-8", str(path))


# ---------------------------------------------------------------------- 5. yaw-rate range
@pytest.mark.parametrize("value", ["1e308", "1e6", "-11"])
def test_5_yaw_rate_out_of_range(value, capsys):
    assert_user_error(["run", "--yaw-rate", value], capsys, "--yaw-rate", value)


def test_5_joystick_ranges_in_scenarios_and_python(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text("duration = 1.0\n[joystick]\nkeyframes = [[0.0, 1.0, 0.0, 1e6]]\n")
    with pytest.raises(ConfigError, match="yaw_rate"):
        load_scenario(path)
    path.write_text("duration = 1.0\n[joystick]\nkeyframes = [[0.0, 60.0, 0.0, 0.0]]\n")
    with pytest.raises(ConfigError, match="vx"):
        load_scenario(path)
    with pytest.raises(ConfigError, match="yaw_rate"):
        JoystickSchedule.constant(0.0, 0.0, 11.0)


# ---------------------------------------------------------------------- 6. JSON summary
def test_6_summary_is_strict_json_and_stderr_stays_clean(tmp_path, capsys):
    out = tmp_path / "d"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        status, _, err = run_cli(["run", "--no-qp", "--duration", "1", "--push",
                                  "0,1e308,0@0.2:0.4", "--out", out], capsys)
    assert status == 1 and not err
    assert not [w for w in caught if issubclass(w.category, RuntimeWarning)]
    summary = strict_json((out / "summary.json").read_text())
    assert summary["status"] == "fell"
    assert json_safe({"a": float("inf"), "b": [np.float64("nan"), 1.0]}) == {"a": None,
                                                                             "b": [None, 1.0]}


# ---------------------------------------------------------------------- 7. output paths first
@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if a simulation starts."""
    def refuse(*args, **kwargs):
        raise AssertionError("the simulation started")
    monkeypatch.setattr("bid_wbc.run.simulate", refuse)


def test_7_out_on_an_existing_file(tmp_path, capsys, no_simulation):
    afile = tmp_path / "afile"
    afile.write_text("x")
    assert_user_error(["run", "--out", afile], capsys, "--out", "not a folder")


def test_7_bad_html_writes_nothing(tmp_path, capsys, no_simulation):
    afile = tmp_path / "afile"
    afile.write_text("x")
    good = tmp_path / "good"
    assert_user_error(["run", "--out", good, "--html", afile / "x.html"], capsys, "--html")
    assert not good.exists()
    assert_user_error(["run", "--html", tmp_path], capsys, "--html", "folder")


def test_7_interrupted_and_failed_runs_leave_no_output(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"

    def interrupted(*args, **kwargs):
        assert out.is_dir()          # created before the run ...
        raise KeyboardInterrupt
    monkeypatch.setattr("bid_wbc.run.simulate", interrupted)
    status, _, err = run_cli(["run", "--out", out, "--html", tmp_path / "x.html"], capsys)
    assert status == 130 and err == ["bid-wbc: interrupted"]
    assert not out.exists() and list(tmp_path.iterdir()) == []   # ... and removed


# ---------------------------------------------------------------------- 8. negative values
def test_8_negative_values_as_typed(tmp_path, capsys):
    status, out, err = run_cli(["run", "--no-qp", "--duration", "0.05", "--speed", "-1,0",
                                "--push", "-1000,0,0@0.01:0.03", "--json"], capsys)
    assert status == 0, err
    summary = strict_json(out)
    assert summary["overrides"]["speed"] == [-1.0, 0.0]
    assert summary["overrides"]["push"] == ["-1000,0,0@0.01:0.03"]
    assert "--speed -1,0" in " ".join(build_help("run").split())


def build_help(command: str | None = None) -> str:
    parser = cli.build_parser()
    if command is None:
        return parser.format_help()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    return sub.choices[command].format_help()


# ---------------------------------------------------------------------- 9. silent overrides
def test_9_yaw_rate_keeps_the_scenarios_speed_schedule():
    args = cli.build_parser().parse_args(["run", "--scenario", "fig7_accelerate",
                                          "--yaw-rate", "0.2"])
    scenario, overrides = cli_run._scenario_from_args(args)
    fig7 = load_scenario("fig7_accelerate")
    for t in (0.0, 2.0, 4.0, 6.0, 9.0):
        vx, vy, yaw = scenario.joystick.at(t)
        assert (vx, vy) == fig7.joystick.at(t)[:2] and yaw == 0.2
    assert scenario.name == "fig7_accelerate" and overrides == {"yaw_rate": 0.2}
    assert scenario.pushes == fig7.pushes


def test_9_speed_alone_is_the_documented_constant_scenario(capsys):
    status, out, _ = run_cli(["run", "--no-qp", "--speed", "1,0", "--duration", "0.05",
                              "--json"], capsys)
    summary = strict_json(out)
    assert status == 0 and summary["scenario"] == "constant"
    assert summary["overrides"] == {"speed": [1.0, 0.0], "duration": 0.05}
    assert "'constant' scenario" in " ".join(build_help("run").split())


def test_9_robot_is_loaded_without_the_qp(capsys, no_simulation):
    assert_user_error(["run", "--no-qp", "--robot", "does_not_exist"], capsys, "robot",
                      "does_not_exist")


# ---------------------------------------------------------------------- 10. unrunnable robots
def _robot_variant(tmp_path, old: str, new: str) -> Path:
    folder = tmp_path / "variant"
    folder.mkdir()
    (folder / "robot.urdf").write_text((POINT_MASS / "robot.urdf").read_text())
    text = (POINT_MASS / "robot.toml").read_text()
    assert old in text
    (folder / "robot.toml").write_text(text.replace(old, new))
    return folder


@pytest.mark.parametrize("old,new,word", [
    ('root_joint = "translation"', 'root_joint = "fixed"', "root_joint"),
    ('model = "massless_leg_point_foot"', 'model = "rigid_point_foot"', "rigid_point_foot"),
])
@pytest.mark.parametrize("tracker", [[], ["--no-qp"]])
def test_10_robots_the_loop_cannot_simulate(old, new, word, tracker, tmp_path, capsys,
                                            no_simulation):
    folder = _robot_variant(tmp_path, old, new)
    if "rigid_point_foot" in new:
        text = (folder / "robot.toml").read_text()
        (folder / "robot.toml").write_text(re.sub(r"\nleg_attachment = .*\n", "\n", text))
    assert_user_error(["run", *tracker, "--robot", folder, "--out", tmp_path / "out"], capsys,
                      word)
    assert not (tmp_path / "out").exists()


# ---------------------------------------------------------------------- 11. URDF errors
def test_11_nan_mass_names_the_link(tmp_path, capsys):
    folder = _robot_variant(tmp_path, 'urdf = "robot.urdf"', 'urdf = "robot.urdf"')
    urdf = (folder / "robot.urdf").read_text()
    (folder / "robot.urdf").write_text(re.sub(r'<mass value="[^"]*"', '<mass value="nan"',
                                              urdf, count=1))
    line = assert_user_error(["run", "--robot", folder], capsys, "link 'base'", "mass")
    assert "singular" not in line


def test_11_urdfdom_messages_are_folded_into_one_line(tmp_path, capfd):
    folder = tmp_path / "bad"
    folder.mkdir()
    (folder / "robot.urdf").write_text("""<?xml version="1.0"?>
<robot name="r">
  <link name="base"><inertial><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <link name="arm"><inertial><mass value="1"/>
    <inertia ixx="1" ixy="0" ixz="0" iyy="1" iyz="0" izz="1"/></inertial></link>
  <joint name="hinge" type="revolute"><parent link="base"/><child link="arm"/>
    <axis xyz="0 0 1"/></joint>
</robot>
""")
    (folder / "robot.toml").write_text((POINT_MASS / "robot.toml").read_text())
    assert main(["run", "--robot", str(folder)]) == 2
    err = capfd.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "urdf" in err[0], err


# ---------------------------------------------------------------------- 12. no "DESIGN pitfall"
def test_12_no_references_to_a_document_users_do_not_have():
    cited = re.compile(r"DESIGN pitfall|pitfalls? \d")
    found = []
    for folder in ("bid_wbc", "tests", "docs", "robots", "examples"):
        for path in (ROOT / folder).rglob("*"):
            if path.suffix in (".py", ".md", ".toml", ".urdf") and path.is_file():
                for n, line in enumerate(path.read_text(errors="replace").splitlines(), 1):
                    if cited.search(line) and path.name != "test_hardening.py":
                        found.append(f"{path.relative_to(ROOT)}:{n}")
    assert not cited.search((ROOT / "README.md").read_text())
    assert not found, found


# ---------------------------------------------------------------------- 13. smaller items
def _controller(tmp_path, old: str, new: str) -> Path:
    text = PAPER.read_text()
    assert old in text
    path = tmp_path / "ctrl.toml"
    path.write_text(text.replace(old, new))
    return path


def test_13_stance_shorter_than_two_ticks(tmp_path, capsys, no_simulation):
    path = _controller(tmp_path, "stance_time = 0.15", "stance_time = 0.015")
    assert_user_error(["run", "--controller", path, "--dt", "0.01"], capsys,
                      "template.stance_time")


def test_13_sway_offset_range(tmp_path):
    with pytest.raises(ConfigError, match="template.sway_offset"):
        load_controller(_controller(tmp_path, "sway_offset = 0.06", "sway_offset = 1.0"))


def test_13_push_after_the_run(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("duration = 2.0\n[[push]]\nforce = [0.0, 50.0, 0.0]\nstart = 3.0\nend = 4.0\n")
    with pytest.raises(ConfigError, match=r"push\[0\].start"):
        load_scenario(path)
    assert_user_error(["run", "--duration", "1", "--push", "0,50,0@2:3"], capsys, "--push")


def test_13_initial_com_below_the_floor(tmp_path, capsys, no_simulation):
    path = tmp_path / "s.toml"
    path.write_text("duration = 1.0\n[initial]\ncom_pos = [0.0, 0.0, -0.5]\n")
    assert_user_error(["run", "--scenario", path], capsys, "initial.com_pos")


def test_13_messages_echo_what_was_typed(tmp_path, capsys):
    assert_user_error(["run", "--push", "0,50,0@1:inf"], capsys, "'0,50,0@1:inf'")
    path = tmp_path / "s.toml"
    path.write_text("duration = 1.0\n[joystick]\nkeyframes = []\n")
    line = assert_user_error(["run", "--scenario", path], capsys, "joystick.keyframes", "[]")
    assert "array(" not in line


def test_13_empty_out_is_an_error(capsys, no_simulation):
    assert_user_error(["run", "--out", ""], capsys, "--out")


def test_13_one_step_is_singular(capsys):
    status, out, _ = run_cli(["run", "--no-qp", "--duration", "0.2"], capsys)
    assert status == 0 and "1 step," in out and "1 steps" not in out


def test_13_compute_rate_leaves_the_viewer_out(capsys, monkeypatch):
    monkeypatch.setattr(cli_run._LazyLiveView, "_draw", lambda self, row: time.sleep(0.01))
    status, out, _ = run_cli(["run", "--no-qp", "--duration", "0.05", "--view"], capsys)
    rate = float(re.search(r"computed at ([\d,]+) ticks/s", out).group(1).replace(",", ""))
    assert status == 0 and rate > 500   # with the 0.5 s of "viewer" it would be < 100


def test_13_summary_records_overrides_and_says_what_distance_is(capsys):
    status, out, _ = run_cli(["run", "--no-qp", "--duration", "0.05", "--dt", "0.002",
                              "--push", "0,10,0@0:0.01", "--json"], capsys)
    summary = strict_json(out)
    assert summary["overrides"] == {"duration": 0.05, "dt": 0.002, "push": ["0,10,0@0:0.01"]}
    readme = " ".join((ROOT / "README.md").read_text().split())
    assert "`distance` (the net horizontal displacement" in readme


def test_13_help_lists_names_exit_codes_and_version(capsys):
    text = " ".join(build_help("run").split())
    for word in ("paper", "biped3d", "fig7_accelerate", "point_mass_biped", "130", "exit status"):
        assert word in text, word
    assert "130" in build_help()
    assert "Ctrl-C" in build_help("view")
    status, out, _ = run_cli(["--version"], capsys)
    assert status == 0 and re.match(r"bid-wbc \d", out)


def test_13_html_of_a_fallen_run_says_so(tmp_path, capsys):
    html, out = tmp_path / "fell.html", tmp_path / "out"
    status, _, _ = run_cli(["run", "--no-qp", "--duration", "0.5", "--push",
                            "0,0,-20000@0:0.3", "--html", html, "--out", out], capsys)
    assert status == 1
    assert 'id="bid-note">fell: t = ' in html.read_text()
    replayed = tmp_path / "replayed.html"
    assert main(["view", str(out / "log.npz"), "--html", str(replayed)]) == 0
    assert 'id="bid-note">fell: t = ' in replayed.read_text()


def test_13_a_run_that_falls_at_once_still_writes_whole_outputs(tmp_path, capsys):
    path = tmp_path / "s.toml"
    path.write_text("duration = 1.0\n[initial]\ncom_pos = [0.0, 0.0, 0.0]\n")
    html, out = tmp_path / "x.html", tmp_path / "out"
    status, _, err = run_cli(["run", "--no-qp", "--scenario", path, "--html", html,
                              "--out", out], capsys)
    assert status == 1, err
    assert strict_json((out / "summary.json").read_text())["ticks"] == 0
    assert "fell" in html.read_text()
