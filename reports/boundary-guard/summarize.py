"""Summary tables of the boundary-guard study from its metrics.csv and crashes.csv.

    python3 reports/boundary-guard/summarize.py reports/boundary-guard/validation

Prints, per controller and N, success with its Wilson 95 % interval, and crashes into the
corridor's faces (floor + ceiling + side walls + end walls) of all UAVs flown. For each model
and its `+guard` twin, it also says whether the rule's two conditions hold.
"""
import csv
import sys
from pathlib import Path

FACES = ("floor", "ceiling", "side_wall", "end_wall")


def load(folder: Path) -> tuple[dict, dict]:
    metrics = {}
    with open(folder / "metrics.csv") as f:
        for r in csv.DictReader(f):
            metrics[(r["controller"], int(r["n_uavs"]))] = r
    faces = {}
    with open(folder / "crashes.csv") as f:
        for r in csv.DictReader(f):
            faces[(r["controller"], int(r["n_uavs"]))] = (
                sum(int(r[k]) for k in FACES),
                int(r["uavs"]),
            )
    return metrics, faces


def main(folder: Path) -> None:
    metrics, faces = load(folder)
    controllers = list(dict.fromkeys(c for c, _ in metrics))
    sizes = sorted({n for _, n in metrics})
    print("| controller | " + " | ".join(f"N = {n}" for n in sizes) + " |")
    print("|---|" + "---|" * len(sizes))
    for c in controllers:
        cells = []
        for n in sizes:
            m = metrics[(c, n)]
            hit, flown = faces[(c, n)]
            cells.append(
                f"{float(m['success']):.3f} [{float(m['success_lo']):.3f}, "
                f"{float(m['success_hi']):.3f}], faces {hit}/{flown}"
            )
        print(f"| {c} | " + " | ".join(cells) + " |")
    print()
    for c in controllers:
        g = c + "+guard"
        if g not in controllers:
            continue
        no_face = all(faces[(g, n)][0] == 0 for n in sizes)
        lower = [
            n
            for n in sizes
            if float(metrics[(g, n)]["success_hi"]) < float(metrics[(c, n)]["success_lo"])
        ]
        print(
            f"{c}: guarded face crashes zero at every N: {no_face}; "
            f"guarded success below unguarded beyond the intervals at: {lower or 'none'}"
        )


if __name__ == "__main__":
    main(Path(sys.argv[1]))
