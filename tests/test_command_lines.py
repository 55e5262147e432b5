"""Every command line the README and docs/*.md show runs, and ends ok.

The lines are read from the documents themselves, so a new one is tested without editing this
file: every ``bid-wbc`` line of the command-line reference (the ```bash block under
"## Command line" in docs/cli.md), every ``bid-wbc`` line of a ```bash / ```sh block of
README.md and docs/*.md and every inline `bid-wbc ...` span of README.md and docs/*.md; a
README or docs line that is a command's name or synopsis, claims no result (robustness.md's
regeneration commands), or says that it falls, is listed in NOT_RUN with the reason (the
reference's lines all run).  Each runs as typed, in its own
temporary folder (the shipped names resolve from any working directory; nothing is written into
the repository), as ``python -c RUNNER ...`` = ``bid-wbc ...``; exit 1 (the robot fell) or any
other non-zero status fails its test.

"As typed" means:

* ``[--option value]`` parts are typed (a line shows them as the options it has), unless the
  table below asks for the line without them too;
* the only changes are those of ADJUST, each with its reason: an added ``--duration`` (a run
  line) or ``--quick`` (a reproduce line taking more than 60 s), a placeholder filled in
  (``NAME``) or a path outside the folder moved into it, the inputs the line names written
  first (``my.toml``, ``robots/my_robot``, a log for ``view``, a sweep file), and the viewer
  stub: ``--view`` and ``view`` without ``--html`` start no Meshcat server and open no browser
  (``start_server`` returns a server-less ``RecordingWindow`` visualizer, the live view and the
  replay do not pace to real time, and the first one-second wait of ``view``'s serve loop is a
  Ctrl-C, which ends it with exit 0 as docs/cli.md says).

The jobs (a line, or a chain of lines that share a folder: a run and the view of its log, a
sweep and its report) run two at a time, the longest first; a line whose run is another line's
(a README or docs line that is a reference line) shares its result.  On the shared 2-core
machine the file took 460 s of CPU (about 4 minutes on an otherwise idle machine); under the
other jobs' load (load average 5) it took 7.5 minutes, the reproduce lines 70-77 s each.
"""
from __future__ import annotations

import math
import os
import re
import shlex
import subprocess
import sys
import time
import tomllib
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CLI = ROOT / "docs" / "cli.md"   # the command-line reference
DOCS = sorted((ROOT / "docs").glob("*.md"))
WORKERS = 2                      # the machine's cores
TIMEOUT = 900                    # [s] per command; the longest takes about 40 s


# --------------------------------------------------------------------------- per-line table
@dataclass(frozen=True)
class Adjust:
    """How one command line is run (keyed by its text without the comment)."""

    why: str
    extra: tuple[str, ...] = ()      # appended: ("--duration", S) or ("--quick",) only
    replace: tuple[tuple[str, str], ...] = ()   # argument as typed -> argument run
    viewer: bool = False             # the Meshcat stub (no server, no browser, no pacing)
    setup: tuple[str, ...] = ()      # bid-wbc commands run first in the folder
    follows: str | None = None       # run after this line, in its folder
    files: tuple[str, ...] = ()      # inputs the line names, written first (see write_inputs)
    without_brackets: bool = False   # also run the line without its [optional] parts
    seconds: float = 5.0             # rough cost (one core), to start the long jobs first


SAME_RUN = ("the first line's run ('bid-wbc run', as typed: 12 s) with this option, which "
            "does not change the log (contract.md 'Reproducible'; tests/test_reproducible.py, "
            "tests/test_run_progress.py): 2 s here show the option's own work")
PUSH_AS_TYPED = "as typed (a shorter run would end before the push)"
MULTIBODY_LOG = "run --robot biped3d --controller biped3d --speed 0,0 --duration 1 --out out"
SHORT_SPECS = ("a shortened sweep file: the shipped examples/sweeps/*.toml written into the "
               "folder with each grid axis cut to its two ends ({min, max, count} -> count = 2, "
               "a list -> its first and last values; its first only where 8 runs would be "
               "exceeded) and a random sample to 4 points (shorten_spec; the push map: 8 runs): its 144 runs took 65 s of both cores, "
               "over a third of this file's budget; the command line itself runs as typed, on "
               "the file of that path")



def run_elsewhere(length: str, test: str, seconds: float = 2) -> Adjust:
    """A line whose whole run (``length``, e.g. "12 s") is ``test``'s run of the same command:
    3 s here."""
    return Adjust(f"its {length} are {test}'s run of the same command: 3 s here",
                  extra=("--duration", "3"), seconds=seconds)


ADJUST: dict[str, Adjust] = {
    "bid-wbc run --controller my.toml --dt 0.002": Adjust(
        "my.toml is the user's own controller file: the test writes one, the text of the "
        "shipped controllers/paper.toml", files=("my.toml",)),
    "bid-wbc run --robot robots/my_robot": Adjust(
        "robots/my_robot is the user's own robot folder: the test writes one, "
        "point_mass_biped's robot.toml naming the shipped URDF by its absolute path; that is "
        "the first line's robot, so " + SAME_RUN, files=("robots/my_robot",),
        extra=("--duration", "2")),
    "bid-wbc run --duration 3000 --max-ticks 3000000": Adjust(
        "3,000 s (3,000,000 ticks) take about 20 minutes; the line shows that --max-ticks "
        "raises the cap, which the typed options are still checked against (the later "
        "--duration 2 then shortens the run)", extra=("--duration", "2")),
    "bid-wbc run --view": Adjust(
        "opens a Meshcat viewer and waits for a browser: stubbed; " + SAME_RUN, viewer=True,
        extra=("--duration", "2")),
    "bid-wbc run --html run.html": Adjust(SAME_RUN, extra=("--duration", "2")),
    "bid-wbc run --json": Adjust(SAME_RUN, extra=("--duration", "2")),
    "bid-wbc run --quiet": Adjust(SAME_RUN, extra=("--duration", "2")),
    "bid-wbc view out/log.npz [--html out.html]": Adjust(
        "replays the log the line 'run --scenario fig9_force_y --out out' writes (run first in "
        "the same folder); typed with --html (writes out.html) and without it (serves: "
        "stubbed, the serve loop's first wait is a Ctrl-C)",
        follows="bid-wbc run --scenario fig9_force_y --out out", viewer=True,
        without_brackets=True),
    "bid-wbc view out/log.npz --robot NAME": Adjust(
        "NAME: a robot description that draws the log's robot (biped3d); out/log.npz: a 1 s "
        "biped3d log written first; serves: stubbed", replace=(("NAME", "biped3d"),),
        setup=(MULTIBODY_LOG,), viewer=True),
    "bid-wbc bench [--json] [--quick]": Adjust(
        "as typed with its options (the full measurement, 45 s of both cores, is "
        "tests/test_bench.py's business)"),
    "bid-wbc reproduce --out DIR": Adjust(
        "the full run takes 85 s (about 1-2 min, cli.md): run with --quick", extra=("--quick",),
        seconds=40),
    "bid-wbc reproduce --multibody --out DIR [--docs docs]": Adjust(
        "the full run took 86 s: run with --quick (--docs docs writes the folder's docs/)",
        extra=("--quick",), seconds=20),
    "bid-wbc reproduce --terrain --out DIR [--docs docs]": Adjust(
        "as typed (26 s; --docs docs writes the folder's docs/)", seconds=27),
    "bid-wbc run --scenario stairs_up_down --no-qp --html stairs.html": Adjust(
        "as typed", seconds=17),
    "bid-wbc run --robot g1 --controller g1_hop --speed 0,0": Adjust("as typed", seconds=24),
    "bid-wbc sweep examples/sweeps/push_map.toml --out sweeps/push_map": Adjust(
        SHORT_SPECS, files=("sweep specs",), seconds=12),
    "bid-wbc sweep-report sweeps/push_map --out docs": Adjust(
        "reports the folder the line before writes (run first in the same folder)",
        follows="bid-wbc sweep examples/sweeps/push_map.toml --out sweeps/push_map"),
    # docs/*.md
    "bid-wbc reproduce --out /tmp/repro [--quick]": Adjust(
        "the output folder moved into the test's folder (a /tmp/repro left by anyone else "
        "would be refused); with its --quick it is the reference's reproduce line",
        replace=(("/tmp/repro", "DIR"),), seconds=40),
    "bid-wbc reproduce --terrain --out /tmp/terrain --docs docs": Adjust(
        "the output folder moved into the test's folder; then the reference's terrain line",
        replace=(("/tmp/terrain", "DIR"),), seconds=27),
    "bid-wbc run --robot g1 --controller g1_hop --speed 0,0 --html g1.html": Adjust(
        "the same run as the reference's 'run --robot g1 --speed 0,0' (run as typed for its 12 s; "
        "--html does not change the log, tests/test_reproducible.py): 2 s here",
        extra=("--duration", "2"), seconds=10),
    "bid-wbc run --robot g1 --controller g1_hop --speed 0,0 --yaw-rate 0 --duration 10": Adjust(
        "the same joystick as the reference's 'run --robot g1 --speed 0,0' (yaw rate 0 is its "
        "default), which runs as typed for 12 s: 2 s here", extra=("--duration", "2"),
        seconds=7),
    "bid-wbc run --scenario stairs_up_down --view": Adjust(
        "opens a Meshcat viewer and waits for a browser: stubbed; its claim is the live "
        "drawing of the terrain (the whole scenario runs in the reference's stairs line, with "
        "the projection; with the QP it ran its 14 s in 8 s of one core, measured once): 4 s, "
        "the first flight of stairs", viewer=True, extra=("--duration", "4")),
    "bid-wbc view out/log.npz": Adjust(
        "out/log.npz: a run on terrain (terrain.md: its [terrain] table is in the log), "
        "written first (2 s of stairs_up_down); serves: stubbed",
        setup=("run --scenario stairs_up_down --no-qp --duration 2 --out out",), viewer=True),
    "bid-wbc run --robot biped3d --speed 2,0": Adjust(
        "its claim, 2 m/s from standing, is tests/test_multibody_running.py's 20 s run of the "
        "same command: 3 s here", extra=("--duration", "3"), seconds=2),
    "bid-wbc run --robot biped3d --controller biped3d --speed 0,0": Adjust("as typed", seconds=11),
    "bid-wbc run --robot biped3d --controller biped3d --speed 0,0 --gait two_feet": Adjust(
        "as typed", seconds=11),
    "bid-wbc run --robot biped3d --controller biped3d_hop --speed 0,0": Adjust(
        "as typed", seconds=11),
    "bid-wbc run --robot biped3d --controller biped3d --speed 0,0 --view": Adjust(
        "opens a Meshcat viewer and waits for a browser: stubbed; the same run as the "
        "reference's 'run --robot biped3d --controller biped3d --speed 0,0', which runs as "
        "typed: 2 s here", viewer=True, extra=("--duration", "2"), seconds=4),
    "bid-wbc run --robot biped3d_point --controller biped3d_hop --speed 0,0 --view": Adjust(
        "opens a Meshcat viewer and waits for a browser: stubbed; the stub's drawing of the "
        "robot's meshes makes the 12 s run cost 53 s (under load): 4 s here "
        "(tests/test_multibody_hopping.py holds biped3d_point's hops)", viewer=True,
        extra=("--duration", "4"), seconds=12),
    # README.md
    "bid-wbc run --robot biped3d --speed V,0 --duration 20": Adjust(
        "V: 1, 2 or 3 m/s (the README's row): run with the fastest, 3 m/s; the row's 20 s at "
        "each speed are tests/test_multibody_running.py's runs (the same command in the same "
        "loop): 3 s here", replace=(("V,0", "3,0"),), extra=("--duration", "3"), seconds=3),
    **{f"bid-wbc run --robot biped3d --speed {command}":
       run_elsewhere("12 s", "tests/test_multibody_running.py", seconds=2)
       for command in ("-1,0", "0,0.8", "1.5,0 --yaw-rate 0.5")},
    "bid-wbc run --robot biped3d --speed 1,0 --duration 10 --push 0,50,0@5:5.3": Adjust(
        "as typed", seconds=7),
    "bid-wbc run --robot biped3d --speed 2,0 --duration 12 --push 0,200,0@6:6.2":
        Adjust(PUSH_AS_TYPED, seconds=15),
    "bid-wbc run --robot biped3d --speed 3.5,0 --duration 12 --push 0,-200,0@6:6.2":
        Adjust(PUSH_AS_TYPED, seconds=15),
    "bid-wbc run --robot biped3d": Adjust(
        "as typed (the default scenario's push comes at 9.5 s)", seconds=15),
    "bid-wbc run --robot biped3d --speed 2,0 --duration 12 --push 200,0,0@6:6.2":
        Adjust(PUSH_AS_TYPED, seconds=15),
    **{f"bid-wbc run --robot biped3d --scenario {name}":
       run_elsewhere(length, "tests/test_multibody_running.py", seconds=2)
       for name, length in (("top_speed", "15 s"), ("slalom", "12 s"))},
    **{f"bid-wbc run --robot g1 --speed {speed},0 --duration 20":
       run_elsewhere("20 s", "tests/test_robots_external_hopping.py", seconds=4)
       for speed in (1, 2)},
    **{f"bid-wbc run --robot biped3d --scenario {name}{out}":
       run_elsewhere(length, "tests/test_multibody_terrain.py", seconds=2)
       for name, length, folder in (("box_jump", "9 s", "box"), ("stairs_up_down", "14 s", "stairs"),
                                    ("hurdles", "9 s", "hurdles"))
       for out in ("", f" --out /tmp/{folder}")},
    "bid-wbc run --robot biped3d --controller biped3d_raibert --speed 2,0 --duration 20": Adjust(
        "its 20 s are tests/test_multibody_raibert.py's run of the same command (the README's "
        "row and docs/raibert.md): 3 s here", extra=("--duration", "3"), seconds=3),
    # docs/raibert.md
    "bid-wbc run --robot biped3d --controller biped3d_raibert --speed 1,0 --duration 20":
        run_elsewhere("20 s", "tests/test_multibody_raibert.py", seconds=3),
    "bid-wbc run --robot bolt --speed 0,0 --gait two_feet": Adjust("as typed", seconds=10),
    "bid-wbc run --robot bolt --speed 0.5,0 --duration 20":
        run_elsewhere("20 s", "tests/test_robots_external_hopping.py", seconds=3),
    "bid-wbc run --robot biped3d_point --speed 1,0 --duration 20": Adjust(
        "its 20 s are tests/test_multibody_running.py's run of the same command (the README's "
        "row and docs/robots.md): 3 s here", extra=("--duration", "3"), seconds=3),
    # docs/sweeps.md
    "bid-wbc sweep examples/sweeps/push_map.toml --out sweeps/push_map --workers 1": Adjust(
        SHORT_SPECS, files=("sweep specs",), seconds=12),
    "bid-wbc sweep examples/sweeps/random_pushes.toml --out sweeps/random --controller paper":
        Adjust(SHORT_SPECS, files=("sweep specs",), seconds=6),
    "bid-wbc sweep examples/sweeps/random_pushes.toml --out sweeps/random --dask-local 2": Adjust(
        SHORT_SPECS + "; a local Dask cluster of two workers", files=("sweep specs",),
        seconds=12),
    "bid-wbc sweep-report sweeps/push_map sweeps/random --out docs": Adjust(
        "reports the two folders that the lines 'sweep examples/sweeps/push_map.toml --out "
        "sweeps/push_map' and 'sweep examples/sweeps/random_pushes.toml --out sweeps/random "
        "--controller paper' write, run first in the same folder on the shortened files",
        setup=("sweep examples/sweeps/push_map.toml --out sweeps/push_map",
               "sweep examples/sweeps/random_pushes.toml --out sweeps/random --controller paper"),
        files=("sweep specs",), seconds=18),
}

ROBUSTNESS = ("robustness.md's commands that regenerate the page: no claim that a run survives "
              "(a sweep exits 0 whatever its rows say); the reference's sweep and sweep-report "
              "lines run the same commands, and the four sweeps and their report, even "
              "shortened, took 80 s of this file's budget")
SWEEP_SYNOPSIS = ("sweeps.md's synopsis of an option (SPEC.toml, DIR: the user's files); what "
                  "the option does is tests/test_sweep.py's and tests/test_sweep_hardening.py's")
FALLS = ("the text says that the line falls (exit 1), and why")
NOT_RUN = {  # lines of the README and docs/*.md that claim no result, name a command, or fall
    "bid-wbc sweep examples/sweeps/push_map.toml --out out/sweeps/push_map": ROBUSTNESS,
    "bid-wbc sweep examples/sweeps/biped3d_push_map.toml --out out/sweeps/biped3d_push_map":
        ROBUSTNESS,
    "bid-wbc sweep examples/sweeps/random_pushes.toml --out out/sweeps/random_pushes": ROBUSTNESS,
    "bid-wbc sweep examples/sweeps/faults.toml --out out/sweeps/faults": ROBUSTNESS,
    "bid-wbc sweep examples/sweeps/floor_change.toml --out out/sweeps/floor_change": ROBUSTNESS,
    "bid-wbc sweep-report out/sweeps/push_map out/sweeps/biped3d_push_map "
    "out/sweeps/random_pushes out/sweeps/faults out/sweeps/floor_change --out docs": ROBUSTNESS,
    "bid-wbc run": "the docs name the command (the reference's block runs it)",
    "bid-wbc reproduce": ("reproduction.md names the command that generated the page, cli.md "
                          "the command with its options (the reference's block runs it)"),
    "bid-wbc sweep": "robustness.md names the command; its block holds the lines",
    "bid-wbc sweep-report": "robustness.md names the command; its block holds the lines",
    "bid-wbc check-robot ROBOT": "robots.md gives the synopsis (its block runs check-robot g1)",
    "bid-wbc run --robot biped3d --scenario stepping_stones_sole --out /tmp/stones": (
        FALLS + ": terrain.md, biped3d on terrain: after the 14th stone"),
    "bid-wbc bench": "performance.md names the command of its table (as 'bench --json' below)",
    "bid-wbc bench --json": (
        "performance.md names the measurement behind its table (45 s of both cores); the "
        "reference's 'bench [--json] [--quick]' runs the command, tests/test_bench.py checks "
        "that it reports every figure"),
    "bid-wbc tune ROBOT --out FILE.toml [--gait alternating|two_feet]": (
        "robots.md gives the synopsis (the reference's block runs 'tune biped3d_point')"),
    "bid-wbc run --robot ROBOT": (
        "robots.md's synopsis of a run with a tuned controller (tests/test_tune.py runs one)"),
    "bid-wbc sweep SPEC.toml --out DIR": SWEEP_SYNOPSIS,
    "bid-wbc sweep SPEC.toml --out DIR --time-budget 30": SWEEP_SYNOPSIS,
    "bid-wbc sweep SPEC.toml --out DIR --retry-errors": SWEEP_SYNOPSIS,
    "bid-wbc sweep SPEC.toml --out DIR --quiet": SWEEP_SYNOPSIS,
    "bid-wbc sweep-report DIR... --out docs": SWEEP_SYNOPSIS,
    "bid-wbc sweep examples/sweeps/random_pushes.toml --out sweeps/random --scheduler "
    "tcp://HOST:8786": (
        "HOST is a Dask scheduler of the user's; tests/test_sweep.py starts one and checks "
        "that its table is the local pool's"),
}

EXTRA_ALLOWED = {"run": ("--duration",), "reproduce": ("--quick",)}
"""The only options the table may add, per command."""


# --------------------------------------------------------------------------- the lines
@dataclass(frozen=True)
class Line:
    where: str        # "docs/cli.md:72"
    command: str      # without the comment, blanks collapsed, "bid-wbc ..." (no .venv/bin/)
    comment: str
    reference: bool = False   # a line of the command-line reference (never in NOT_RUN)


def _line(where: str, text: str, reference: bool = False) -> Line:
    comment = re.search(r"\s#", text)
    command = text[:comment.start()] if comment else text
    words = command.split()
    if words and words[0].endswith("/bid-wbc"):
        words[0] = "bid-wbc"
    return Line(where, " ".join(words), text[comment.end():].strip() if comment else "",
                reference)


def _is_command(text: str) -> bool:
    words = text.split()
    return bool(words) and (words[0] == "bid-wbc" or words[0].endswith("/bid-wbc"))


def _reference_block() -> tuple[int, int]:
    """The first and last line numbers (1-based) of the reference's command-line block."""
    lines = CLI.read_text(encoding="utf-8").splitlines()
    start = lines.index("## Command line")
    opening = next(i for i in range(start, len(lines)) if lines[i].startswith("```"))
    assert lines[opening] == "```bash", lines[opening]
    closing = next(i for i in range(opening + 1, len(lines)) if lines[i].startswith("```"))
    return opening + 2, closing


def reference_lines() -> list[Line]:
    """The ``bid-wbc`` lines of the command-line reference's block (docs/cli.md)."""
    lines = CLI.read_text(encoding="utf-8").splitlines()
    first, last = _reference_block()
    return [_line(f"docs/cli.md:{n}", lines[n - 1], reference=True) for n in range(first, last + 1)
            if _is_command(lines[n - 1])]


def _document_lines(path: Path, label: str) -> list[Line]:
    """The ``bid-wbc`` lines of a markdown file: shell blocks' lines and inline spans."""
    found = []
    lines = path.read_text(encoding="utf-8").splitlines()
    prose = []
    block = None
    for i, text in enumerate(lines):
        if text.startswith("```"):
            block = text[3:].strip() if block is None else None
            prose.append("")
            continue
        if block is None:
            prose.append(text)
        else:
            prose.append("")
            if block in ("bash", "sh", "shell", "console") and _is_command(text):
                found.append(_line(f"{label}:{i + 1}", text))
    joined = "\n".join(prose)
    for match in re.finditer(r"`([^`]+)`", joined):
        span = " ".join(match.group(1).split())
        if _is_command(span):
            number = joined.count("\n", 0, match.start()) + 1
            found.append(_line(f"{label}:{number}", span))
    return found


def readme_lines() -> list[Line]:
    """The ``bid-wbc`` lines of the README: shell blocks' lines and inline spans."""
    return _document_lines(README, "README.md")


def doc_lines() -> list[Line]:
    """The ``bid-wbc`` lines of docs/*.md (shell blocks' lines and inline spans) but the
    reference's block."""
    first, last = _reference_block()
    block = {f"docs/cli.md:{n}" for n in range(first, last + 1)}
    return [line for path in DOCS for line in _document_lines(path, f"docs/{path.name}")
            if line.where not in block]


# --------------------------------------------------------------------------- the cases and jobs
@dataclass
class Case:
    id: str
    line: Line
    argv: list[str]               # after "bid-wbc"
    adjust: Adjust


@dataclass
class Step:
    argv: list[str]
    viewer: bool
    case_ids: list[str] = field(default_factory=list)   # the lines this step is


@dataclass
class Job:
    name: str
    steps: list[Step]
    files: set[str]
    seconds: float


def _argv(command: str, brackets: bool, adjust: Adjust) -> list[str]:
    text = re.sub(r"\[([^\]]*)\]", r"\1" if brackets else "", command)
    argv = shlex.split(text)[1:]
    replace = dict(adjust.replace)
    return [replace.get(word, word) for word in argv] + list(adjust.extra)


def build_cases() -> list[Case]:
    cases = []
    for line in reference_lines() + readme_lines() + doc_lines():
        if line.command in NOT_RUN and not line.reference:
            continue
        adjust = ADJUST.get(line.command, Adjust("as typed"))
        variants = [True, False] if adjust.without_brackets else [True]
        for brackets in variants:
            argv = _argv(line.command, brackets, adjust)
            shown = " ".join(argv)
            cases.append(Case(f"{line.where} {shown}", line, argv, adjust))
    return cases


def build_jobs(cases: list[Case]) -> tuple[list[Job], dict[str, tuple[int, int]]]:
    """Jobs (chains of steps sharing a folder) and, per case id, (job, step) of its result; a
    line whose steps equal another line's (a README or docs line that is a reference line)
    shares its job."""
    jobs: list[Job] = []
    where: dict[str, tuple[int, int]] = {}
    by_command: dict[str, str] = {}
    keys: dict[tuple, int] = {}
    pending = list(cases)
    while pending:
        progress = False
        for case in list(pending):
            adjust = case.adjust
            if adjust.follows is not None:
                first = by_command.get(adjust.follows)
                if first is None:
                    continue
                index, _ = where[first]
                job = jobs[index]
                existing = next((s for s in job.steps if s.argv == case.argv), None)
                if existing is None:
                    job.steps.append(Step(case.argv, adjust.viewer))
                    existing = job.steps[-1]
                existing.case_ids.append(case.id)
                job.files |= set(adjust.files)
                job.seconds += adjust.seconds
                where[case.id] = (index, job.steps.index(existing))
            else:
                steps = [Step(shlex.split(s), False) for s in adjust.setup]
                steps.append(Step(case.argv, adjust.viewer, [case.id]))
                key = (tuple(tuple(s.argv) for s in steps), adjust.viewer, adjust.files)
                if key in keys:
                    index = keys[key]
                    jobs[index].steps[-1].case_ids.append(case.id)
                else:
                    index = keys[key] = len(jobs)
                    jobs.append(Job(f"job{index:02d}", steps, set(adjust.files), adjust.seconds))
                where[case.id] = (index, len(jobs[index].steps) - 1)
            by_command.setdefault(case.line.command, case.id)
            pending.remove(case)
            progress = True
        assert progress, f"'follows' names no line: {[c.adjust.follows for c in pending]}"
    return jobs, where


CASES = build_cases()
JOBS, WHERE = build_jobs(CASES)


# --------------------------------------------------------------------------- inputs
def shorten_spec(text: str) -> str:
    """A sweep file with each grid axis cut to its two ends and a random sample to 4 points;
    where that still leaves more than 8 runs (three axes and two controllers), the axes given
    as a list keep their first value only."""
    spec = tomllib.loads(text)
    random = spec.get("sample", {}).get("mode") == "random"
    if random:
        spec["sample"]["count"] = min(4, spec["sample"]["count"])
    else:
        axes = spec.get("axes", {})
        for name, axis in axes.items():
            if isinstance(axis, dict) and "count" in axis:
                axis["count"] = min(2, axis["count"])
            elif isinstance(axis, list) and len(axis) > 2:
                axes[name] = [axis[0], axis[-1]]
        controllers = spec.get("controller", "")
        runs = math.prod(a["count"] if isinstance(a, dict) else len(a) for a in axes.values()) \
            * (len(controllers) if isinstance(controllers, list) else 1)
        if runs > 8:
            for name, axis in axes.items():
                if isinstance(axis, list):
                    axes[name] = axis[:1]
    return dump_toml(spec)


def _toml_value(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float)):
        return repr(value)
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, list):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    if isinstance(value, dict):
        return "{" + ", ".join(f"{k} = {_toml_value(v)}" for k, v in value.items()) + "}"
    raise TypeError(value)


def dump_toml(data: dict) -> str:
    """TOML of a sweep file: top-level keys, then one [table] of plain values each."""
    head = [f"{k} = {_toml_value(v)}" for k, v in data.items() if not isinstance(v, dict)]
    body = []
    for name, table in data.items():
        if isinstance(table, dict):
            body += ["", f"[{name}]"] + [f"{k} = {_toml_value(v)}" for k, v in table.items()]
    return "\n".join(head + body) + "\n"


def write_inputs(folder: Path, files: set[str]) -> None:
    """The inputs the lines name (see ADJUST)."""
    from bid_wbc.resources import resolve

    if "my.toml" in files:
        (folder / "my.toml").write_text(resolve("controllers", "paper").read_text(encoding="utf-8"),
                                        encoding="utf-8")
    if "robots/my_robot" in files:
        shipped = resolve("robots", "point_mass_biped")
        text = re.sub(r'(?m)^urdf = .*$', f'urdf = "{(shipped.parent / "robot.urdf").as_posix()}"',
                      shipped.read_text(encoding="utf-8"))
        (folder / "robots" / "my_robot").mkdir(parents=True)
        (folder / "robots" / "my_robot" / "robot.toml").write_text(text, encoding="utf-8")
    if "sweep specs" in files:
        (folder / "examples" / "sweeps").mkdir(parents=True)
        for spec in (ROOT / "examples" / "sweeps").glob("*.toml"):
            short = shorten_spec(spec.read_text(encoding="utf-8"))
            (folder / "examples" / "sweeps" / spec.name).write_text(short, encoding="utf-8")


# --------------------------------------------------------------------------- running
RUNNER = r"""
import sys
viewer, argv = sys.argv[1] == "viewer", sys.argv[2:]
if viewer:  # no Meshcat server, no browser, no real-time pacing; view's serve loop: Ctrl-C
    import functools, time, types
    import meshcat
    import bid_wbc.cli.view, bid_wbc.viz as viz

    def start_server(*args, **kwargs):
        window = viz.RecordingWindow(keep_commands=False)
        return meshcat.Visualizer(window=window), "http://127.0.0.1:7000/static/ (stub)"

    def ctrl_c(seconds):
        raise KeyboardInterrupt

    viz.start_server = start_server
    viz.LiveView = functools.partial(viz.LiveView, realtime=False)
    viz.replay = functools.partial(viz.replay, realtime=False)
    clock = {name: getattr(time, name) for name in dir(time) if not name.startswith("_")}
    bid_wbc.cli.view.time = types.SimpleNamespace(**dict(clock, sleep=ctrl_c))
from bid_wbc.cli import main
sys.exit(main(argv))
"""


@dataclass
class Result:
    argv: list[str]
    returncode: int
    stdout: str
    stderr: str
    seconds: float


def run_job(job: Job, folder: Path) -> list[Result]:
    write_inputs(folder, job.files)
    results = []
    for step in job.steps:
        started = time.perf_counter()
        proc = subprocess.run([sys.executable, "-c", RUNNER, "viewer" if step.viewer else "plain",
                               *step.argv], cwd=folder, capture_output=True, text=True,
                              stdin=subprocess.DEVNULL, timeout=TIMEOUT,
                              env=dict(os.environ, MPLBACKEND="Agg"))
        results.append(Result(step.argv, proc.returncode, proc.stdout, proc.stderr,
                              time.perf_counter() - started))
    return results


@pytest.fixture(scope="module")
def results(request, tmp_path_factory):
    """The jobs of the selected cases, two at a time, the longest first."""
    wanted = {item.callspec.params["case"].id for item in request.session.items
              if getattr(item, "module", None) is request.module
              and "case" in getattr(getattr(item, "callspec", None), "params", {})}
    indices = sorted({WHERE[case_id][0] for case_id in wanted}, key=lambda i: -JOBS[i].seconds)
    with ThreadPoolExecutor(WORKERS) as pool:
        futures = {i: pool.submit(run_job, JOBS[i], tmp_path_factory.mktemp(JOBS[i].name))
                   for i in indices}
        done = {i: future.result() for i, future in futures.items()}
    print("\ncommand lines: seconds per command")
    for i in indices:
        for result in done[i]:
            print(f"{result.seconds:6.1f}  exit {result.returncode}  "
                  f"bid-wbc {' '.join(result.argv)}")
    return done


def _tail(text: str, lines: int = 8) -> str:
    return "\n".join(text.strip().splitlines()[-lines:])


@pytest.mark.parametrize("case", CASES, ids=[case.id for case in CASES])
def test_command_line(case, results):
    index, step = WHERE[case.id]
    chain = results[index]
    for before in chain[:step]:
        assert before.returncode == 0, (
            f"{case.line.where}: what `{case.line.command}` needs first, `bid-wbc "
            f"{' '.join(before.argv)}`, exited {before.returncode}:\n{_tail(before.stdout)}\n"
            f"{_tail(before.stderr)}")
    result = chain[step]
    outcome = "an error (a traceback)" if "Traceback" in result.stderr else \
        {1: "the robot fell", 2: "a user error"}.get(result.returncode, "an error")
    assert result.returncode == 0, (
        f"{case.line.where}: `{case.line.command}` (run as `bid-wbc {' '.join(result.argv)}`; "
        f"{case.adjust.why}) exited {result.returncode}, {outcome}, after "
        f"{result.seconds:.0f} s:\n{_tail(result.stdout)}\n{_tail(result.stderr)}")
    assert "Traceback" not in result.stderr, result.stderr


# --------------------------------------------------------------------------- the table itself
def test_the_lines_are_found():
    reference = reference_lines()
    assert len(reference) > 30 and all(line.command.startswith("bid-wbc ") or
                                       line.command == "bid-wbc" for line in reference)
    assert len(readme_lines()) >= 10
    assert any(line.where.startswith("docs/") for line in doc_lines())


def test_the_table_names_only_lines_that_exist_and_adds_only_what_it_may():
    commands = {line.command for line in reference_lines() + readme_lines() + doc_lines()}
    assert set(ADJUST) <= commands, sorted(set(ADJUST) - commands)
    spans = {line.command for line in readme_lines() + doc_lines()}
    assert set(NOT_RUN) <= spans, sorted(set(NOT_RUN) - spans)
    for command, adjust in ADJUST.items():
        assert adjust.why, command
        name = command.split()[1]
        allowed = EXTRA_ALLOWED.get(name, ())
        options = [word for word in adjust.extra if word.startswith("--")]
        assert all(option in allowed for option in options), (command, adjust.extra)
        assert adjust.follows is None or adjust.follows in commands, adjust.follows


def test_shortened_sweep_files_keep_their_axes(tmp_path):
    from bid_wbc.sweep import load_sweep

    for spec in sorted((ROOT / "examples" / "sweeps").glob("*.toml")):
        short = tmp_path / spec.name
        short.write_text(shorten_spec(spec.read_text(encoding="utf-8")), encoding="utf-8")
        full, cut = load_sweep(spec), load_sweep(short)
        assert [a.name for a in cut.axes] == [a.name for a in full.axes], spec.name
        assert (cut.controllers, cut.fixed, cut.settings, cut.mode, cut.robot, cut.tracker) == \
            (full.controllers, full.fixed, full.settings, full.mode, full.robot, full.tracker)
        runs = len(cut.points()) * len(cut.controllers)
        assert runs <= 8 < len(full.points()) * len(full.controllers), (spec.name, runs)
