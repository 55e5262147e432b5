"""A simulated run is a function of its inputs: the same command gives the same log, bit for bit,
in fresh processes with different ``PYTHONHASHSEED`` values, with or without ``--html``, on a
machine too slow for any wall-clock budget, and repeated in one process."""
from __future__ import annotations

import os
import subprocess
import sys
import types
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

from bid_wbc.run import RunOptions, simulate
from bid_wbc.scenario import JoystickSchedule, Scenario
from bid_wbc.wbc import WbcSettings
from bid_wbc.wbc.proxsuite_build import PORTABLE
from bid_wbc.wbc.solver import QpSolver, aligned_zeros

HOP = ["--robot", "biped3d", "--controller", "biped3d_hop", "--speed", "0,0", "--duration", "3"]
G1_HOP = ["--robot", "g1", "--controller", "g1_hop", "--speed", "0,0", "--duration", "3"]
NOISY = ["--com-vel-noise", "0.02", "--seed", "3"]

# Python's clocks advance 50 ms at every call: each tick then "takes" far longer than any
# wall-clock budget of a QP (the old 20 ms limit skipped the cold retry and the robot fell)
SLOW_CLOCK = """
import sys, time
_now = [0.0]
def _tick():
    _now[0] += 0.05
    return _now[0]
for _name in ("time", "monotonic", "perf_counter", "process_time"):
    setattr(time, _name, _tick)
for _name in ("time_ns", "monotonic_ns", "perf_counter_ns", "process_time_ns"):
    setattr(time, _name, lambda: int(_tick() * 1e9))
from bid_wbc.cli import main
sys.exit(main(sys.argv[1:]))
"""


def _bid_wbc(args: list[str], out, seed: int, slow_clock: bool = False) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONHASHSEED=str(seed))
    code = SLOW_CLOCK if slow_clock else "import sys; from bid_wbc.cli import main; sys.exit(main())"
    return subprocess.run([sys.executable, "-c", code, "run", *args, "--out", str(out)],
                          env=env, capture_output=True, text=True, timeout=600)


def _load(out) -> dict[str, np.ndarray]:
    with np.load(out / "log.npz") as log:
        return {key: log[key] for key in log.files}


RECORDING_ONLY = {"com_plan"}
"""Log fields that ``--html`` / ``--view`` add (the planned CoM path, for the viewers)."""


def assert_identical(a: dict, b: dict) -> None:
    assert set(a) ^ set(b) <= RECORDING_ONLY
    for key in set(a) & set(b):
        assert a[key].dtype == b[key].dtype and a[key].shape == b[key].shape, key
        assert a[key].tobytes() == b[key].tobytes(), f"log[{key!r}] differs"


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    """Each command in fresh processes, two at a time (the machine's cores)."""
    root = tmp_path_factory.mktemp("reproducible")
    jobs = {
        "hop_seed1": (HOP, 1, False, []), "hop_seed3_html": (HOP, 3, False, ["--html"]),
        "hop_slow_clock": (HOP, 2, True, []),
        "g1_seed1": (G1_HOP, 1, False, []), "g1_seed3": (G1_HOP, 3, False, []),
        "noisy_seed1": (NOISY, 1, False, []), "noisy_seed4_html": (NOISY, 4, False, ["--html"]),
    }

    def run(name):
        args, seed, slow, extra = jobs[name]
        if extra:
            extra = ["--html", str(root / f"{name}.html")]
        proc = _bid_wbc(args + extra, root / name, seed, slow)
        return name, proc

    with ThreadPoolExecutor(2) as pool:
        done = dict(pool.map(run, jobs))
    for name, proc in done.items():
        assert proc.returncode == 0, f"{name}: {proc.stderr}"
    return {name: _load(root / name) for name in jobs}


def test_the_portable_proxqp_build_is_in_use():
    assert PORTABLE


def test_a_biped3d_hop_is_bit_identical_in_two_processes_and_with_html(runs):
    assert_identical(runs["hop_seed1"], runs["hop_seed3_html"])
    # the first landing is where the old builds parted (tick 122): the hop reached it
    assert np.count_nonzero(np.diff(runs["hop_seed1"]["phase"]) != 0) >= 6


def test_a_g1_hop_is_bit_identical_in_two_processes(runs):
    assert_identical(runs["g1_seed1"], runs["g1_seed3"])


def test_a_point_mass_run_with_faults_is_bit_identical_in_two_processes(runs):
    log = runs["noisy_seed1"]
    assert "com_vel_meas" in log and np.abs(log["com_vel_meas"] - log["com_vel"]).max() > 0.01
    assert_identical(log, runs["noisy_seed4_html"])


def test_a_slow_clock_changes_nothing(runs):
    """No wall-clock time inside the loop: with clocks advancing 50 ms a call the log is the
    real clock's, and no QP tick fell back."""
    assert_identical(runs["hop_seed1"], runs["hop_slow_clock"])
    assert not np.any(runs["hop_slow_clock"]["qp_status"] == 2)


def test_a_run_repeated_in_one_process_is_bit_identical():
    scenario = Scenario(duration=0.4, joystick=JoystickSchedule.constant(0.0, 0.0, 0.0),
                        name="repeat")
    options = RunOptions(robot="biped3d")
    first = simulate("biped3d_hop", scenario, options)
    ballast = [np.empty(n) for n in range(1, 300)]  # another heap layout for the second run
    second = simulate("biped3d_hop", scenario, options)
    del ballast
    assert first.summary["status"] == "ok"
    assert_identical(first.log, second.log)


def _recorded_problems(n_ticks: int = 200):
    """The QP problems of the first ticks of a biped3d hop (through its first landing)."""
    problems = []

    class Recorder(QpSolver):
        def solve(self, problem):
            problems.append(problem.copy())
            return super().solve(problem)

    import bid_wbc.wbc.multibody as multibody

    original = multibody.QpSolver
    multibody.QpSolver = Recorder
    try:
        scenario = Scenario(duration=n_ticks * 1e-3, joystick=JoystickSchedule.constant(0, 0, 0),
                            name="record")
        simulate("biped3d_hop", scenario, RunOptions(robot="biped3d"))
    finally:
        multibody.QpSolver = original
    return problems


def _at_offset(array: np.ndarray, offset: int) -> np.ndarray:
    """A copy of ``array`` whose data starts ``offset`` bytes after a 64-byte boundary."""
    raw = np.full(array.nbytes + 128, 0xFF, dtype=np.uint8)
    start = -raw.ctypes.data % 64 + offset
    out = raw[start:start + array.nbytes].view(array.dtype).reshape(array.shape)
    out[...] = array
    return out


def test_qp_results_do_not_depend_on_where_the_arrays_lie():
    """The same QP sequence, handed over at every 8-byte offset and after unrelated
    allocations, gives the same solutions bit for bit (the vectorised builds did not)."""
    problems = _recorded_problems()
    assert len({p.H.shape for p in problems}) >= 2  # flight and stance both met

    def solve_all(offset, ballast):
        solver, xs, kept = QpSolver(), [], []
        for problem in problems:
            kept.append(np.empty(ballast))
            shifted = types.SimpleNamespace(**{name: _at_offset(getattr(problem, name), offset)
                                               for name in ("H", "g", "A", "b", "C", "l", "u")})
            xs.append(solver.solve(shifted).x)
        return xs

    reference = solve_all(0, 0)
    for offset, ballast in ((8, 0), (16, 3), (24, 100), (32, 17), (48, 1000)):
        for x, y in zip(reference, solve_all(offset, ballast)):
            assert x.tobytes() == y.tobytes()


def test_aligned_zeros_start_on_the_boundary():
    for shape in (1, 7, (3, 5), (42, 42)):
        array = aligned_zeros(shape)
        assert array.ctypes.data % 64 == 0 and array.flags.c_contiguous
        assert array.shape == ((shape,) if isinstance(shape, int) else shape)
        assert not array.any()


def test_no_wall_clock_limit_by_default():
    assert WbcSettings().time_limit is None
    assert QpSolver().time_limit is None
    assert WbcSettings.from_table({"time_limit": 0.002}).time_limit == 0.002
