"""``python -m experiments``: the campaign (resumable), then the figures, T1 and ``RESULTS.md``.

Takes the campaign's flags (``python -m experiments.campaign --help``; ``--backend ray --address auto``
runs on a Ray cluster) plus ``--docs`` (default ``docs``) and ``--no-campaign`` (only redraw from the
results there are). ``make figures`` and ``make figures-smoke`` call this.
"""

from __future__ import annotations

import argparse
import sys
import time
from collections.abc import Sequence
from pathlib import Path

from experiments import campaign
from experiments.figures import make_figures
from experiments.registry import ROOT
from experiments.report import write_report


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(add_help=False)
    parser.add_argument("--docs", type=Path, default=ROOT / "docs")
    parser.add_argument("--no-campaign", action="store_true")
    own, rest = parser.parse_known_args(sys.argv[1:] if argv is None else argv)
    if {"-h", "--help"} & set(rest):
        print(__doc__)
    args = campaign.parse_args(rest)
    code = 0
    if not own.no_campaign:
        code = campaign.main(rest)
    t0 = time.time()
    infos = make_figures(args.results, own.docs)
    report = write_report(args.results, own.docs, infos, args.seeds, args.f4_seeds)
    print(f"figures and {report} written in {time.time() - t0:.0f} s")
    return code


if __name__ == "__main__":
    sys.exit(main())
