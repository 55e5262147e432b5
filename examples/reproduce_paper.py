"""Regenerate the paper's figures and the paper-versus-ours table (Sec. IV-V).

    python examples/reproduce_paper.py --out /tmp/repro            # full run (1-2 minutes)
    python examples/reproduce_paper.py --out /tmp/repro --quick    # short runs (about 15 s)
    python examples/reproduce_paper.py --out /tmp/repro --docs docs  # also rewrite docs/reproduction.md

Same as ``bid-wbc reproduce --out DIR [--quick]``; ``--docs`` additionally writes the docs page
and copies the figures to ``DOCS/img/repro/``.
"""
from __future__ import annotations

import argparse

from bid_wbc.reproduce import reproduce
from bid_wbc.reproduce.table import fmt


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder for figures and table")
    parser.add_argument("--quick", action="store_true", help="short runs, coarse bisections")
    parser.add_argument("--docs", help="docs folder to write reproduction.md and img/repro/ into")
    args = parser.parse_args()
    results = reproduce(args.out, quick=args.quick, docs_dir=args.docs)
    for key in ("downward_force_limit_N", "lateral_force_survived_N", "cmp_first_stance_mm",
                "cmp_steady_mm", "speed_force_unchanged_up_to_mps", "loop_ticks_per_s"):
        m = results[key]
        print(f"{key:34s} ours {fmt(m['ours']):>10s}   paper {fmt(m['paper']):>8s} {m['unit']}")
    print(f"wrote {args.out}/reproduction.md and reproduction.json")


if __name__ == "__main__":
    main()
