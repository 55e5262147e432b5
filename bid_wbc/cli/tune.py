"""``bid-wbc tune ROBOT --out FILE.toml [--overrides OVERRIDES.toml]``: a controller computed
from the robot's model (:mod:`bid_wbc.tune`), written whole with a comment on every value; each
hand override (:mod:`bid_wbc.tune_overrides`) replaces tune's value, with its reason."""
from __future__ import annotations

import sys

from .common import EXIT_OK


def print_warnings(tuned) -> None:
    """Each of the tuning's warnings as one ``bid-wbc: warning:`` line on stderr."""
    for text in tuned.warnings:
        print(f"bid-wbc: warning: {text}", file=sys.stderr)


def cmd_tune(args) -> int:
    """``bid-wbc tune``: load the robot (and the overrides), tune, check, write it, say why."""
    from ..config import load_controller
    from ..robot import load_robot
    from ..tune import tuned_controller, write_controller
    from ..tune_overrides import load_overrides

    robot = load_robot(args.robot)
    overrides = load_overrides(args.overrides) if args.overrides is not None else None
    _, tuned = tuned_controller(robot, args.gait, overrides)
    path = write_controller(tuned, args.out)
    load_controller(path)  # the written file is a valid controller
    for line in tuned.notes:
        print(line)
    print_warnings(tuned)
    print(f"wrote {path} (bid-wbc run --robot {args.robot} --controller {path})")
    return EXIT_OK
