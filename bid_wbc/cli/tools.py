"""``bid-wbc bench``, ``reproduce`` and ``check-robot``."""
from __future__ import annotations

import json

from .common import EXIT_FELL, EXIT_OK

def cmd_bench(args) -> int:
    """``bid-wbc bench``."""
    from ..bench import run_benchmarks

    results = run_benchmarks(quick=args.quick)
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for key, value in results.items():
            print(f"{key:>24}: {value:,.1f}" if isinstance(value, float) else f"{key:>24}: {value}")
    return EXIT_OK


def cmd_reproduce(args) -> int:
    """``bid-wbc reproduce``: output folders checked first."""
    from ..reproduce import reproduce
    from ..validation import check_out_dir

    check_out_dir(args.out, "--out")
    if args.docs is not None:
        check_out_dir(args.docs, "--docs")
    if args.terrain:
        from ..reproduce.terrain import terrain_figures

        terrain_figures(args.out, docs_dir=args.docs, quick=args.quick)
        return EXIT_OK
    if args.multibody:
        from ..reproduce.multibody import compare_multibody

        compare_multibody(args.out, docs_dir=args.docs, quick=args.quick)
        return EXIT_OK
    reproduce(args.out, quick=args.quick, docs_dir=args.docs)
    return EXIT_OK


def cmd_check_robot(args) -> int:
    """``bid-wbc check-robot ROBOT``: 0 when Pinocchio and MuJoCo agree, 1 when not."""
    from ..check_robot import check_robot

    report = check_robot(args.robot, configurations=args.configurations, seed=args.seed)
    for line in report.lines():
        print(line)
    return EXIT_OK if report.ok else EXIT_FELL
