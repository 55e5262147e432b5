"""The README documents every command-line option, and its Quick start stays two commands."""
from __future__ import annotations

import argparse
import re
from pathlib import Path

from bid_wbc.cli import build_parser

README = Path(__file__).resolve().parents[1] / "README.md"


def subcommands() -> dict[str, argparse.ArgumentParser]:
    parser = build_parser()
    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return dict(action.choices)


def test_every_option_is_documented_with_its_command():
    text = README.read_text()
    missing = []
    for name, sub in subcommands().items():
        # lines of the README that show this command (code examples and prose)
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
