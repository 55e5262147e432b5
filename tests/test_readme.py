"""The command-line reference (docs/cli.md, with docs/sweeps.md for the sweeps) documents every
option; the README stays short (at most 250 lines), its Quick start two commands, and its Python
example runs."""
from __future__ import annotations

import argparse
import re
from pathlib import Path

from bid_wbc.cli import build_parser

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
REFERENCE = (ROOT / "docs" / "cli.md", ROOT / "docs" / "sweeps.md")
"""Where the options are documented: the command-line reference and the sweeps' page."""
MAX_README_LINES = 250


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_is_documented_with_its_command():
    text = "\n".join(path.read_text(encoding="utf-8") for path in REFERENCE)
    missing = []
    for name, sub in subcommands().items():
        # lines of the reference that show this command (code examples and prose)
        lines = [line for line in text.splitlines() if f"bid-wbc {name}" in line]
        assert lines, name
        for action in sub._actions:
            for option in action.option_strings:
                if option.startswith("--") and option != "--help":
                    pattern = re.compile(re.escape(option) + r"(?![\w-])")
                    if not any(pattern.search(line) for line in lines):
                        missing.append(f"bid-wbc {name} {option}")
    assert not missing, missing


def test_quick_start_is_two_commands():
    text = README.read_text()
    quick = text.split("## Quick start", 1)[1].split("\n## ", 1)[0]
    blocks = re.findall(r"```bash\n(.*?)```", quick, flags=re.S)
    commands = [line for block in blocks for line in block.splitlines() if line.strip()]
    assert len(commands) == 2, commands
    # the README installs what CI installs (the extras with the test dependencies, the robots
    # and the Drake engine)
    ci = (README.parent / ".ci" / "run").read_text()
    extras = re.search(r"pip install -q -e '(\.\[[^\]]*\])'", ci).group(1)
    assert extras == ".[dev,robots,drake]"
    assert f"pip install -e '{extras}'" in commands[0]


def test_readme_is_at_most_250_lines():
    lines = README.read_text(encoding="utf-8").splitlines()
    assert len(lines) <= MAX_README_LINES, len(lines)


def test_the_python_example_runs(tmp_path, monkeypatch, capsys):
    """The README's ```python block, as it stands, in an empty folder (it writes out/)."""
    blocks = re.findall(r"```python\n(.*?)```", README.read_text(encoding="utf-8"), flags=re.S)
    assert len(blocks) == 1, len(blocks)
    monkeypatch.chdir(tmp_path)
    exec(compile(blocks[0], "README.md", "exec"), {"__name__": "readme"})
    out = capsys.readouterr().out.splitlines()
    assert out[0] == "ok (8000, 3)" and out[1].startswith("ok "), out
    assert (tmp_path / "out" / "log.npz").is_file() and (tmp_path / "out" / "summary.json").is_file()
