#!/usr/bin/env python3
"""Compare two `dsrnet pipeline` report folders made from the same config by different
executors (the local one, the Ray driver, `--step` by hand); exit 1 on any difference.

Every file must exist in both and be byte-identical, except what records wall-clock time,
which depends on the executor and the machine's load, not on the seeds:

* `task_times.json` and `steps/` (each step's wall time) are not compared;
* `report.md`: the line with this invocation's wall time and the wall-time column of the
  task table are masked (the task names and their order are compared);
* `models/*.MODEL_CARD.md`: the "Wall time ..." phrases are masked;
* `distill/metrics.jsonl` is compared as a sorted list of lines: the distillation's fits on
  the final dataset run on `jobs` threads and append their lines as they finish, in an order
  that varies from one run to the next with either executor (the lines themselves do not).

    python tools/compare_reports.py reports/local reports/ray
"""

import os
import re
import sys

SKIPPED = ("task_times.json", "steps" + os.sep)
INVOCATION = re.compile(rb"^(Config: `pipeline.toml` in this folder\. This invocation took ).*$", re.M)
TASK_ROW = re.compile(rb"^(\| [^|]+ \| )(?:[0-9]+ s|reused)( \|)$", re.M)
CARD_WALL = re.compile(rb"Wall time (?:[0-9]+ s \([0-9.]+ min\)|not recorded)")


def files(root):
    out = set()
    for d, _, names in os.walk(root):
        for n in names:
            rel = os.path.relpath(os.path.join(d, n), root)
            if not rel.startswith(SKIPPED):
                out.add(rel)
    return out


def comparable(rel, data):
    if rel == "report.md":
        data = INVOCATION.sub(rb"\1<wall time>", data)
        tasks = data.find(b"## Tasks")
        if tasks >= 0:
            data = data[:tasks] + TASK_ROW.sub(rb"\1<wall time>\2", data[tasks:])
    elif rel.endswith(".MODEL_CARD.md"):
        data = CARD_WALL.sub(b"Wall time <wall time>", data)
    elif rel == os.path.join("distill", "metrics.jsonl"):
        data = b"\n".join(sorted(data.splitlines()))
    return data


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    a, b = sys.argv[1:]
    fa, fb = files(a), files(b)
    bad = [f"only in {a}: {f}" for f in sorted(fa - fb)]
    bad += [f"only in {b}: {f}" for f in sorted(fb - fa)]
    for rel in sorted(fa & fb):
        with open(os.path.join(a, rel), "rb") as x, open(os.path.join(b, rel), "rb") as y:
            if comparable(rel, x.read()) != comparable(rel, y.read()):
                bad.append(f"differs: {rel}")
    for line in bad:
        print(line)
    print(f"compared {len(fa & fb)} files: {len(bad)} differences")
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
