"""``bid-wbc sweep`` and ``sweep-report``."""
from __future__ import annotations

from pathlib import Path

from .common import EXIT_OK, UsageError

def cmd_sweep(args) -> int:
    """``bid-wbc sweep SPEC --out DIR``: validate everything, then run the sweep."""
    from ..sweep import DaskEngine, LocalEngine, load_sweep, run_sweep
    from ..validation import check_out_dir

    spec = load_sweep(args.spec)
    check_out_dir(args.out, "--out")
    chosen = [o for o, v in (("--workers", args.workers), ("--scheduler", args.scheduler),
                             ("--dask-local", args.dask_local)) if v is not None]
    if len(chosen) > 1:
        raise UsageError(f"{chosen[1]}: give one of --workers, --scheduler, --dask-local")
    if args.scheduler is not None:
        engine = DaskEngine(address=args.scheduler)
    elif args.dask_local is not None:
        engine = DaskEngine(local_workers=args.dask_local)
    else:
        engine = LocalEngine(args.workers)
    labels = {Path(c).stem if c.endswith(".toml") else c: c for c in spec.controllers}
    for name in args.controller:
        if name not in labels:
            raise UsageError(f"--controller = {name!r}: not in the sweep's controllers "
                             f"({', '.join(labels)})")
    controllers = [labels[n] for n in args.controller] or None
    result = run_sweep(spec, args.out, engine, controllers=controllers,
                       time_budget=args.time_budget, retry_errors=args.retry_errors,
                       progress=not args.quiet)
    counts = result.counts
    timing = result.info["timing"]
    rate = timing["robot_s_per_wall_s"]
    print(f"sweep: {len(result.rows)} runs in {args.out}/results.csv: {counts['ok']} ok, "
          f"{counts['fell']} fell, {counts['error']} error; ran {result.info['ran']} in "
          f"{timing['wall_s']:.1f} s" + (f" ({rate:.1f} robot-s per s)" if rate else ""))
    return EXIT_OK


def cmd_sweep_report(args) -> int:
    """``bid-wbc sweep-report DIR... --out DOCS``."""
    from ..sweep.report import load_sweep_dir, write_report
    from ..validation import check_out_dir

    for folder in args.dirs:
        load_sweep_dir(folder)  # every folder readable before anything is written
    check_out_dir(args.out, "--out")
    command = "bid-wbc sweep-report " + " ".join(args.dirs) + f" --out {args.out}"
    path = write_report(args.dirs, args.out, command=command)
    print(f"wrote {path}")
    return EXIT_OK
