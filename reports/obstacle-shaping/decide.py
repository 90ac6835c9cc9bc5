"""Applies the obstacle-shaping study's rule (README.md here) to the validation CSVs.

    python3 reports/obstacle-shaping/decide.py reports/obstacle-shaping/validation

reads `seed<s>.csv` (the `dsrnet eval --crashes` metrics of `control_seed<s>` and
`shaped_seed<s>` at N = 16, 32, 64) and `seed<s>_crashes.csv` for every seed present, and
prints per seed whether each of the rule's two conditions holds, then the answer.
"""

from __future__ import annotations

import csv
import sys
from pathlib import Path

Row = dict[str, str]


def rows(path: Path) -> dict[tuple[str, int], Row]:
    """(arm, N) -> the CSV row; the arm is the controller name before `_seed`."""
    out: dict[tuple[str, int], Row] = {}
    with path.open() as f:
        for r in csv.DictReader(f):
            out[(r["controller"].split("_seed")[0], int(r["n_uavs"]))] = r
    return out


def interval(r: Row, metric: str) -> tuple[float, float, float]:
    return float(r[metric]), float(r[metric + "_lo"]), float(r[metric + "_hi"])


def above(a: Row, b: Row, metric: str) -> bool:
    """`a` above `b` beyond the 95 % intervals (they do not overlap)."""
    return interval(a, metric)[1] > interval(b, metric)[2]


def main(folder: Path) -> int:
    seeds = sorted(int(p.stem[4:]) for p in folder.glob("seed[0-9].csv"))
    if not seeds:
        print(f"no seed<s>.csv in {folder}", file=sys.stderr)
        return 2
    yes = 0
    for s in seeds:
        m = rows(folder / f"seed{s}.csv")
        c, sh = "control", "shaped"
        safer = above(m[(sh, 32)], m[(c, 32)], "uav_obstacle_safe")
        not_worse = all(not above(m[(c, n)], m[(sh, n)], "success") for n in (16, 32, 64))
        yes += safer and not_worse
        print(f"seed {s}: obstacle_safe at 32 above beyond the intervals: {safer}; "
              f"success nowhere below beyond the intervals: {not_worse}")
        for n in (16, 32, 64):
            for arm in (c, sh):
                v, lo, hi = interval(m[(arm, n)], "success")
                o, olo, ohi = interval(m[(arm, n)], "uav_obstacle_safe")
                print(f"  N {n:2} {arm:7} success {v:.4f} [{lo:.4f}, {hi:.4f}]"
                      f"  obstacle_safe {o:.4f} [{olo:.4f}, {ohi:.4f}]")
        crashes = folder / f"seed{s}_crashes.csv"
        if crashes.exists():
            k = rows(crashes)
            for n in (32, 64):
                for arm in (c, sh):
                    r = k[(arm, n)]
                    walls = sum(int(r[x]) for x in ("floor", "ceiling", "side_wall", "end_wall"))
                    print(f"  N {n:2} {arm:7} wall/floor/ceiling crashes {walls} of {r['uavs']} UAVs"
                          f" (side walls {r['side_wall']})")
    failed = len(seeds) - yes
    answer = "yes" if yes >= 2 else "no" if failed >= 2 else "undecided (more seeds needed)"
    print(f"{yes} of {len(seeds)} seeds meet both conditions; shaping helps: {answer}")
    return 0


if __name__ == "__main__":
    sys.exit(main(Path(sys.argv[1] if len(sys.argv) > 1 else "reports/obstacle-shaping/validation")))
