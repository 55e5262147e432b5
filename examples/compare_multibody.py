"""Run the same scenarios on the paper's point mass and on the biped3d multibody robot (MuJoCo).

    python examples/compare_multibody.py --out /tmp/multibody                # full run (~2 minutes)
    python examples/compare_multibody.py --out /tmp/multibody --quick        # 3 s runs (~30 s)
    python examples/compare_multibody.py --out /tmp/multibody --docs docs    # also rewrite docs/multibody.md

Same as ``bid-wbc reproduce --multibody --out DIR [--docs DOCS]``: figures, ``multibody.md`` and
``multibody.json`` in ``--out``; ``--docs`` also writes ``DOCS/multibody.md`` with the figures in
``DOCS/img/multibody/``.
"""
from __future__ import annotations

import argparse

from bid_wbc.reproduce.multibody import RUNS, compare_multibody


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--out", required=True, help="output folder for figures and tables")
    parser.add_argument("--docs", help="docs folder to write multibody.md and img/multibody/ into")
    parser.add_argument("--quick", action="store_true", help="3 s runs and fewer figures")
    args = parser.parse_args()
    results = compare_multibody(args.out, docs_dir=args.docs, quick=args.quick)
    for key, entry in results["scenarios"].items():
        cells = []
        for run, label in RUNS:
            m = entry["runs"][run]
            status = "ok" if m["status"] == "ok" else f"fell at {m['fall_time_s']:.2f} s"
            td = m["td_error_mean_m"]
            cells.append(f"{run}: {status}" + (f", td {td * 1e3:.3g} mm" if td is not None else ""))
        print(f"{key:20s} " + "; ".join(cells))
    print(f"wrote {args.out}/multibody.md and multibody.json")


if __name__ == "__main__":
    main()
