"""Fly the shipped student and ORCA on pathway-v1 from Python and print the benchmark table.

Trains nothing: the student (models/pathway-v1/student.dsr) decides through the Rust
runtime, once in Rust (``evaluate(policy, ...)``) and once step by step from Python
(``evaluate(policy.decide, ...)``: the same figures, since the decisions are the same).

    python python/examples/fly_student.py --uavs 2,4,8 --episodes 20
"""

from __future__ import annotations

import argparse
from pathlib import Path

import dsrnet

ROOT = Path(__file__).resolve().parents[2]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--model", type=Path, default=ROOT / "models/pathway-v1/student.dsr")
    parser.add_argument("--uavs", default="2,4,8", help="comma-separated swarm sizes")
    parser.add_argument("--episodes", type=int, default=20, help="evaluation seeds 0..episodes")
    args = parser.parse_args()

    policy = dsrnet.Policy.load(args.model)
    print(policy)
    rows = []
    for n in (int(s) for s in args.uavs.split(",")):
        rows.append(dsrnet.evaluate(policy, n, args.episodes, name="student"))
        rows.append(dsrnet.evaluate(policy.decide, n, args.episodes, name="student (python)"))
        rows.append(dsrnet.evaluate("orca", n, args.episodes))
    print(dsrnet.format_table(rows))


if __name__ == "__main__":
    main()
