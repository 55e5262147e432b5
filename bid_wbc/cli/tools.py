"""``bid-wbc bench``, ``reproduce`` and ``check-robot``."""
from __future__ import annotations

import json

from .common import EXIT_FELL, EXIT_OK


def _same_run_references():
    """``benchmarks/references.py`` of the checkout (the package's figures beside references
    timed in the same run: the reference point-mass loop, MuJoCo + Pinocchio's floor, TSID),
    or None when the package runs without its checkout (an installed wheel)."""
    import importlib.util
    import sys
    from pathlib import Path

    script = Path(__file__).resolve().parents[2] / "benchmarks" / "references.py"
    if not script.is_file():
        return None
    spec = importlib.util.spec_from_file_location("_bench_references", script)
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


def cmd_bench(args) -> int:
    """``bid-wbc bench``: the package's figures, then (in a checkout) the same-run references
    and their ratios."""
    from ..bench import run_benchmarks

    results = run_benchmarks(quick=args.quick)
    references = _same_run_references()
    if references is not None:
        results.update(references.run_references(quick=args.quick))
    if args.json:
        print(json.dumps(results, indent=2))
    else:
        for key, value in results.items():
            print(f"{key:>30}: {value:,.2f}" if isinstance(value, float)
                  else f"{key:>30}: {value}")
        print()
        if references is None:
            print("no same-run references: benchmarks/references.py is not beside the package")
        else:
            print("\n".join(references.summary_lines(results)))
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
