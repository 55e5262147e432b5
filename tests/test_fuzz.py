"""Seeded fuzz test of the command-line contract (docs/contract.md).

Three families of cases, each case seeded by (seed, family, index) so that a failure replays:

* random ``bid-wbc run`` (and a few other) argument lists: valid and invalid values of every
  option, negative numbers, junk tokens, bad output paths;
* random mutations of the shipped controller and scenario TOML files (values replaced by other
  types, huge, tiny or non-finite numbers; lines deleted, duplicated or added; bytes that are
  not UTF-8; truncation), run with ``--controller`` / ``--scenario``;
* random damage to a saved log (bytes flipped, cut, inserted; arrays reversed, rescaled, made
  non-finite, retyped, reshaped, dropped), replayed with ``bid-wbc view --html``.

Every case must end within :data:`CASE_SECONDS` with exit 0, 1 or 2, never a traceback (an
exception escaping ``main`` fails the case), exit 2 with exactly one line on stderr, any
``--json`` output and ``summary.json`` strict JSON, and outputs either complete (exit 0/1:
``--out`` holds exactly log.npz and summary.json, ``--html`` exists) or absent (exit 2), with
no temporary files left behind.

CI runs :data:`CASES` cases (at least 300, under two minutes; short runs of the point mass, the
MuJoCo biped sparingly).  ``BID_WBC_FUZZ_CASES=3000 pytest tests/test_fuzz.py`` runs more
(``BID_WBC_FUZZ_SEED`` picks another seed).
"""
from __future__ import annotations

import json
import os
import re
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

from bid_wbc.cli import main
from bid_wbc.log import load_log

ROOT = Path(__file__).resolve().parents[1]
SEED = int(os.environ.get("BID_WBC_FUZZ_SEED", "20261215"))
CASES = max(int(os.environ.get("BID_WBC_FUZZ_CASES", "600")), 3)
CASE_SECONDS = 30.0
FAMILIES = {"cli": 0.5, "toml": 0.3, "log": 0.2}   # shares of the cases
COUNTS = {name: max(int(round(CASES * share)), 1) for name, share in FAMILIES.items()}

CONTROLLERS = sorted((ROOT / "controllers").glob("*.toml"))
SCENARIOS = sorted((ROOT / "examples" / "scenarios").glob("*.toml"))
NUMBERS = ["0", "-0", "1", "-1", "0.5", "-2.5", "3", "20", "-20", "25", "1e-300", "1e308",
           "-1e308", "1e30", "nan", "inf", "-inf", "1e6", "0.001", "abc", "", "1,2", "0x10"]


def rng_for(family: str, index: int) -> np.random.Generator:
    """The generator of one case (replayable)."""
    return np.random.default_rng([SEED, list(FAMILIES).index(family), index])


def pick(rng, items):
    """One of ``items``."""
    return items[int(rng.integers(len(items)))]


def number(rng, low: float = -5.0, high: float = 5.0) -> str:
    """A number as text: mostly in [low, high], sometimes an edge case."""
    if rng.random() < 0.25:
        return pick(rng, NUMBERS)
    return f"{rng.uniform(low, high):.3g}"


# --------------------------------------------------------------------------- outcome checks
def strict_json(text: str):
    """json.loads refusing NaN and Infinity."""
    def refuse(name):
        raise ValueError(f"non-JSON constant {name}")
    return json.loads(text, parse_constant=refuse)


def run_case(argv: list[str], capsys, tmp_path: Path, out: Path | None, html: Path | None):
    """Run ``main(argv)`` and check the contract; return the exit status."""
    started = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            status = main(argv)
        except BaseException as exc:  # a traceback would have reached the user
            raise AssertionError(f"{argv}: {type(exc).__name__}: {exc}") from exc
    elapsed = time.perf_counter() - started
    captured = capsys.readouterr()
    err = captured.err.strip().splitlines()
    where = f"{argv} -> {status}, stderr {err[:3]}"
    assert elapsed < CASE_SECONDS, f"{where}: took {elapsed:.1f} s"
    assert status in (0, 1, 2), where
    assert "Traceback" not in captured.err, where
    numpy_warnings = [str(w.message) for w in caught if issubclass(w.category, RuntimeWarning)]
    assert not numpy_warnings, f"{where}: {numpy_warnings}"
    if status == 2:
        assert len(err) == 1 and err[0].startswith("bid-wbc: error: "), where
    elif "--json" in argv and argv[:1] == ["run"]:
        summary = strict_json(captured.out)
        assert summary["status"] == ("ok" if status == 0 else "fell"), where
    if out is not None:
        if status == 2:
            assert not out.exists(), f"{where}: --out left behind"
        elif status in (0, 1) and argv[:1] == ["run"]:
            assert sorted(p.name for p in out.iterdir()) == ["log.npz", "summary.json"], where
            summary = strict_json((out / "summary.json").read_text())
            assert len(load_log(out / "log.npz")["t"]) == summary["ticks"], where
    if html is not None and html.parent.is_dir() and not html.is_dir():
        assert html.exists() == (status in (0, 1)), f"{where}: --html {html.exists()}"
    leftovers = [p.name for p in tmp_path.rglob("*.partial")]
    assert not leftovers, f"{where}: {leftovers}"
    return status


# --------------------------------------------------------------------------- CLI arguments
def _speed(rng) -> str:
    if rng.random() < 0.2:
        return pick(rng, ["1", "1,2,3", "a,b", "", "nan,0", "1e308,0", "-1,0", "-55,0", ","])
    return f"{number(rng, -3, 3)},{number(rng, -1, 1)}"


def _push(rng) -> str:
    if rng.random() < 0.2:
        return pick(rng, ["0,50,0@3", "0,50@1:2", "0,50,0@2:1", "@:", "0,0,0@0:inf",
                          "-1000,0,0@0.01:0.03", "1e308,0,0@0:0.02", "0,0,-1e30@0:0.02",
                          "0,50,0@0:0.01:0.02", "x"])
    t0 = rng.uniform(0.0, 0.06)
    force = ",".join(number(rng, -3000, 3000) for _ in range(3))
    return f"{force}@{t0:.3g}:{t0 + rng.uniform(0.001, 0.1):.3g}"


def _duration(rng) -> str:
    if rng.random() < 0.08:
        return pick(rng, ["0", "-1", "1e9", "nan", "inf", "abc", "", "1e-300", "-0.05", "1e7"])
    return pick(rng, ["0.02", "0.05", "0.05", "0.1"])


def _dt(rng) -> str:
    if rng.random() < 0.15:
        return pick(rng, ["0", "1e-300", "1e-9", "0.03", "x", "-0.001", "1e-7", "inf"])
    return pick(rng, ["0.001", "0.002", "0.005", "0.01", "0.02", "0.0005"])


def cli_case(rng, tmp_path: Path):
    """(argv, out, html) of one random command line."""
    roll = rng.random()
    if roll < 0.04:
        return pick(rng, [["fly"], [], ["--version"], ["--help"], ["run", "--help"],
                          ["reproduce"], ["reproduce", "--out", ""], ["view"],
                          ["bench", "--frobnicate"], ["run", "--view", "--duration", "nan"]]), \
            None, None
    robot = pick(rng, ["point_mass_biped"] * 14 + ["biped3d", "biped3d_point", "does_not_exist",
                                                    "", "robots/biped3d"])
    argv = ["run", "--duration", _duration(rng)]
    if robot != "point_mass_biped" or rng.random() < 0.1:
        argv += ["--robot", robot]
    options = {
        "--dt": lambda: _dt(rng), "--speed": lambda: _speed(rng),
        "--yaw-rate": lambda: number(rng, -2, 2),
        "--controller": lambda: pick(rng, ["paper", "biped3d", "biped3d_hop", "nope", ""]),
        "--scenario": lambda: pick(rng, [p.stem for p in SCENARIOS] + ["nope", ""]),
        "--gait": lambda: pick(rng, ["alternating", "alternating", "two_feet", "hopping"]),
        "--max-leg-length": lambda: number(rng, 0.5, 3),
        "--max-ticks": lambda: pick(rng, ["10", "5000", "100000", "100000", "0", "x"]),
    }
    for option, value in options.items():
        if rng.random() < 0.2:
            argv += [option, value()]
    for _ in range(int(rng.integers(0, 3))):
        if rng.random() < 0.4:
            argv += ["--push", _push(rng)]
    for flag in ("--no-qp", "--no-projection", "--strict-qp", "--json"):
        if rng.random() < 0.2:
            argv.append(flag)
    out = html = None
    if rng.random() < 0.35:
        out = tmp_path / "out"
        argv += ["--out", str(out)]
    if rng.random() < 0.2:
        html = tmp_path / "run.html"
        argv += ["--html", str(html)]
    if rng.random() < 0.1:   # bad output paths
        blocker = tmp_path / "afile"
        blocker.write_text("x")
        argv += pick(rng, [["--out", str(blocker)], ["--html", str(blocker / "x.html")],
                           ["--html", str(tmp_path)], ["--out", ""], ["--html", ""]])
    if rng.random() < 0.05:
        argv.insert(int(rng.integers(1, len(argv) + 1)), pick(rng, ["--frobnicate", "-x", "junk",
                                                                     "--", "-1"]))
    return argv, out, html


@pytest.mark.parametrize("index", range(COUNTS["cli"]))
def test_fuzz_command_line(index, tmp_path, capsys):
    argv, out, html = cli_case(rng_for("cli", index), tmp_path)
    run_case(argv, capsys, tmp_path, out, html)


# --------------------------------------------------------------------------- TOML mutations
TOML_VALUES = ["-1", "0", "1e308", "-1e308", "nan", "inf", "-inf", '"text"', "true", "[1, 2]",
               "[]", "{}", "1e-300", "99999999999999999999", "0.0001", "1000000", "2", "0.5",
               "[[0.0, 1.0, 0.0, 100.0]]", "[[0.0, 0.0, 0.0, 0.0], [0.0, 1.0, 0.0, 0.0]]",
               '"alternating"', '"two_feet"', "[0.0, 0.0, -1.0]", "{ a = 1 }", "'''\nx\n'''"]


def mutate_toml(rng, text: str) -> bytes:
    """1-3 random mutations of a TOML document."""
    lines = text.splitlines()
    for _ in range(int(rng.integers(1, 4))):
        kind = pick(rng, ["value", "value", "scale", "scale", "scale", "scale", "delete",
                          "duplicate", "unknown", "truncate"])
        assignments = [i for i, line in enumerate(lines) if re.match(r"\s*[\w.]+\s*=", line)]
        if kind in ("value", "scale") and assignments:
            i = pick(rng, assignments)
            key = lines[i].split("=", 1)[0]
            if kind == "value":
                lines[i] = f"{key}= {pick(rng, TOML_VALUES)}"
            else:
                match = re.search(r"-?\d+\.?\d*(e-?\d+)?", lines[i].split("=", 1)[1])
                if match:
                    factor = 10.0 ** int(rng.integers(-6, 7)) * pick(rng, [1, -1])
                    scaled = repr(float(match.group()) * factor)
                    lines[i] = f"{key}= " + lines[i].split("=", 1)[1].replace(match.group(),
                                                                              scaled, 1)
        elif kind == "delete" and lines:
            del lines[int(rng.integers(len(lines)))]
        elif kind == "duplicate" and assignments:
            i = pick(rng, assignments)
            lines.insert(i, lines[i])
        elif kind == "unknown":
            lines.insert(int(rng.integers(len(lines) + 1)), "bogus_key = 1")
        elif kind == "truncate" and lines:
            joined = "\n".join(lines)
            lines = joined[: int(rng.integers(len(joined) + 1))].splitlines()
    data = ("\n".join(lines) + "\n").encode("utf-8")
    if rng.random() < 0.05:
        at = int(rng.integers(len(data) + 1))
        data = data[:at] + bytes(rng.integers(128, 256, 3, dtype=np.uint8)) + data[at:]
    return data


def toml_case(rng, tmp_path: Path):
    """(argv, out, html) of a run with a mutated controller or scenario file."""
    path = tmp_path / "mutated.toml"
    out = tmp_path / "out" if rng.random() < 0.3 else None
    if rng.random() < 0.5:
        source = pick(rng, CONTROLLERS)
        path.write_bytes(mutate_toml(rng, source.read_text()))
        argv = ["run", "--controller", str(path), "--duration", "0.03"]
        if source.stem != "paper" and rng.random() < 0.3:   # the MuJoCo biped, sparingly
            argv += ["--robot", "biped3d", "--duration", "0.02"]
        elif rng.random() < 0.5:
            argv.append("--no-qp")
    else:
        source = pick(rng, SCENARIOS)
        path.write_bytes(mutate_toml(rng, source.read_text()))
        argv = ["run", "--scenario", str(path), "--duration", "0.05", "--max-ticks", "2000"]
        if rng.random() < 0.5:
            argv.append("--no-qp")
    if rng.random() < 0.5:
        argv.append("--json")
    if out is not None:
        argv += ["--out", str(out)]
    return argv, out, None


@pytest.mark.parametrize("index", range(COUNTS["toml"]))
def test_fuzz_toml_files(index, tmp_path, capsys):
    argv, out, html = toml_case(rng_for("toml", index), tmp_path)
    run_case(argv, capsys, tmp_path, out, html)


# --------------------------------------------------------------------------- damaged logs
@pytest.fixture(scope="module")
def saved_logs(tmp_path_factory):
    """A point-mass log and a multibody (biped3d) log, saved by ``bid-wbc run --out``."""
    folder = tmp_path_factory.mktemp("fuzz_logs")
    assert main(["run", "--duration", "0.05", "--out", str(folder / "point")]) == 0
    assert main(["run", "--robot", "biped3d", "--duration", "0.03",
                 "--out", str(folder / "biped")]) == 0
    return [folder / "point" / "log.npz", folder / "biped" / "log.npz"]


def damage_bytes(rng, raw: bytes) -> bytes:
    """Flip, cut, insert or zero bytes."""
    data = bytearray(raw)
    kind = pick(rng, ["flip", "flip", "cut", "insert", "zero", "empty"])
    if kind == "flip":
        for _ in range(int(rng.integers(1, 10))):
            data[int(rng.integers(len(data)))] ^= int(rng.integers(1, 256))
    elif kind == "cut":
        data = data[: int(rng.integers(len(data)))]
    elif kind == "insert":
        at = int(rng.integers(len(data)))
        data[at:at] = bytes(rng.integers(0, 256, int(rng.integers(1, 64)), dtype=np.uint8))
    elif kind == "zero":
        at = int(rng.integers(len(data)))
        data[at:at + int(rng.integers(1, 200))] = bytes(min(200, len(data) - at))
    else:
        data = bytearray()
    return bytes(data)


def damage_arrays(rng, log: dict) -> dict:
    """Change one or two arrays: order, scale, non-finite values, dtype, shape, presence."""
    log = dict(log)
    for _ in range(int(rng.integers(1, 3))):
        key = pick(rng, sorted(log))
        value = np.asarray(log[key])
        kind = pick(rng, ["reverse", "scale", "nan", "inf", "str", "complex", "bool", "reshape",
                          "drop", "junk", "short", "int"])
        if kind == "reverse" and value.ndim:
            log[key] = value[::-1].copy()
        elif kind == "scale" and value.dtype.kind == "f":
            log[key] = value * 10.0 ** int(rng.integers(-12, 13))
        elif kind in ("nan", "inf") and value.dtype.kind == "f" and value.size:
            bad = value.copy()
            bad.flat[int(rng.integers(value.size))] = np.nan if kind == "nan" else -np.inf
            log[key] = bad
        elif kind == "str":
            log[key] = value.astype(str)
        elif kind == "complex" and value.dtype.kind in "fiu":
            log[key] = value.astype(complex)
        elif kind == "bool":
            log[key] = value.astype(bool)
        elif kind == "int" and value.dtype.kind == "f":
            log[key] = value.astype(np.int64)
        elif kind == "reshape" and value.size:
            log[key] = value.reshape(-1)
        elif kind == "drop":
            del log[key]
        elif kind == "junk":
            log[pick(rng, ["junk", "t2", "robot"])] = pick(rng, [np.zeros(3), np.array("x"),
                                                                  np.array(1.5)])
        elif kind == "short" and value.ndim:
            log[key] = value[: max(len(value) - 1, 0)]
    return log


def log_case(rng, tmp_path: Path, logs: list[Path]):
    """(argv, out, html) replaying a damaged log."""
    source = logs[0] if rng.random() < 0.75 else logs[1]
    path = tmp_path / "damaged.npz"
    if rng.random() < 0.5:
        path.write_bytes(damage_bytes(rng, source.read_bytes()))
    else:
        with np.load(source) as data:
            log = damage_arrays(rng, {key: data[key] for key in data.files})
        (np.savez_compressed if rng.random() < 0.5 else np.savez)(path, **log)
    html = tmp_path / "view.html"
    argv = ["view", str(path), "--html", str(html)]
    if rng.random() < 0.15:
        argv += ["--robot", pick(rng, ["biped3d", "biped3d_point", "point_mass_biped", "nope"])]
    if rng.random() < 0.1:
        argv += ["--mass", number(rng, 1, 100)]
    return argv, None, html


@pytest.mark.parametrize("index", range(COUNTS["log"]))
def test_fuzz_damaged_logs(index, tmp_path, capsys, saved_logs):
    argv, out, html = log_case(rng_for("log", index), tmp_path, saved_logs)
    status = run_case(argv, capsys, tmp_path, out, html)
    assert status in (0, 2), argv   # a replay has no robot to fall


def test_fuzz_runs_enough_cases():
    assert sum(COUNTS.values()) >= min(CASES, 300)
