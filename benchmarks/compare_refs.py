"""Run benchmarks of two versions of skicarve alternately in one session; print ratios.

    python benchmarks/compare_refs.py main [--new HEAD] [--rounds 3] \
        [--bench bench_turn_paper.py --bench bench_diagram.py]

Each version is a ``git archive`` of its ref in a temporary folder (``--new`` defaults to
the working tree), run as ``python benchmarks/<bench>`` with ``PYTHONPATH`` on its
``src``. The rounds alternate old, new, old, new, ... so that the load of a shared
machine falls on both alike. Every timing in the output (a number followed by ``ms`` or
``s``) is matched line by line between the runs; the table shows the median of each
over the rounds and the ratio new / old.
"""

from __future__ import annotations

import argparse
import os
import re
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
TIMING = re.compile(r"(\d+(?:\.\d+)?)\s*(ms|s)\b")


def export(ref: str, dest: Path) -> Path:
    """The tree of ``ref`` (src and benchmarks) unpacked into ``dest``."""
    data = subprocess.run(
        ["git", "-C", str(ROOT), "archive", ref, "src", "benchmarks"], check=True, capture_output=True
    ).stdout
    subprocess.run(["tar", "-x", "-C", str(dest)], input=data, check=True)
    return dest


def run(tree: Path, bench: str) -> list[tuple[str, list[float]]]:
    """(line label, its timings in s) of one run of ``bench`` on ``tree``."""
    env = dict(os.environ, PYTHONPATH=str(tree / "src"))
    out = subprocess.run(
        [sys.executable, str(tree / "benchmarks" / bench)],
        cwd=tree,
        env=env,
        check=True,
        capture_output=True,
        text=True,
    ).stdout
    rows = []
    for line in out.splitlines():
        found = TIMING.findall(line)
        if found:
            secs = [float(v) / (1e3 if unit == "ms" else 1.0) for v, unit in found]
            rows.append((TIMING.sub("#", line).strip()[:60], secs))
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("old", help="git ref of the baseline, e.g. main")
    ap.add_argument("--new", default=None, help="git ref to compare (default: the working tree)")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--bench", action="append", help="benchmark file in benchmarks/ (repeatable)")
    args = ap.parse_args()
    benches = args.bench or ["bench_turn_paper.py", "bench_diagram.py"]
    with tempfile.TemporaryDirectory() as d_old, tempfile.TemporaryDirectory() as d_new:
        trees = {
            "old": export(args.old, Path(d_old)),
            "new": ROOT if args.new is None else export(args.new, Path(d_new)),
        }
        for bench in benches:
            runs: dict[str, list] = {"old": [], "new": []}
            for _ in range(args.rounds):
                for side in ("old", "new"):
                    runs[side].append(run(trees[side], bench))
            print(
                f"{bench}: {args.old} (old) vs {args.new or 'working tree'} (new), "
                f"medians of {args.rounds} alternating rounds"
            )
            print(f"  {'line':<60} {'old':>9} {'new':>9} {'new/old':>8}")
            for i, (label, secs) in enumerate(runs["old"][0]):
                for j in range(len(secs)):
                    try:
                        old = statistics.median(r[i][1][j] for r in runs["old"])
                        new = statistics.median(r[i][1][j] for r in runs["new"])
                    except IndexError:
                        continue  # the outputs differ in shape: nothing to pair
                    print(f"  {label:<60} {old:>9.4g} {new:>9.4g} {new / old:>8.2f}")


if __name__ == "__main__":
    main()
