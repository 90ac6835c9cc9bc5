#!/usr/bin/env python3
"""Summarise a transfer-study stage from its runs' validation curves (stdlib only).

    python3 tools/study_summary.py WORK_DIR --out reports/study/screen-n8 [--threshold 0.8]

WORK_DIR holds one folder per arm, each a pipeline report folder whose `runs/` has
`transfer_n<N>_seed<S>/` (and optionally `scratch_n<N>_seed<S>/`) training runs, as
`reports/study/run.sh` leaves them. For every arm, size and seed it reads `eval.csv` (greedy
evaluations on validation seeds 900,000+, never the benchmark's 0..499) and reports:

- jumpstart: success of the evaluation at env step 0, with its Wilson 95 % interval;
- final: the mean of the last five evaluations (what the study's targets use), with the
  Wilson interval of the pooled UAV outcomes, and final − jumpstart;
- best: the best evaluation and where it was;
- steps (and updates) to the threshold: the first evaluation at or above it (`-` if never).

Per arm it gives the mean over seeds of final − jumpstart with the seeds' range, and says
whether the seeds agree in sign. It writes `summary.md`, `summary.csv` and one SVG of the
curves per size (`curves_n<N>.svg`: every seed thin, the arm's mean over seeds thick).
"""
from __future__ import annotations

import argparse
import csv
import math
import re
from dataclasses import dataclass
from pathlib import Path

RUN_DIR = re.compile(r"^(transfer|scratch)_n(\d+)_seed(\d+)$")
LAST = 5


@dataclass
class Curve:
    """One run's validation evaluations."""

    arm: str
    kind: str
    n_uavs: int
    seed: int
    env_steps: list[int]
    updates: list[int]
    success: list[float]
    lo: list[float]
    hi: list[float]
    uavs_per_eval: int
    finished: bool


def wilson(successes: float, trials: int, z: float = 1.96) -> tuple[float, float]:
    """Wilson score interval of a proportion."""
    if trials == 0:
        return (0.0, 1.0)
    p = successes / trials
    d = 1 + z * z / trials
    c = (p + z * z / (2 * trials)) / d
    h = z * math.sqrt(p * (1 - p) / trials + z * z / (4 * trials * trials)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def read_config_value(path: Path, key: str) -> str | None:
    """A top-level `key = value` of a run's config.toml (enough for integers)."""
    if not path.exists():
        return None
    for line in path.read_text().splitlines():
        m = re.match(rf"^{key}\s*=\s*(.+?)\s*$", line)
        if m:
            return m.group(1).replace("_", "")
    return None


def load(work: Path) -> list[Curve]:
    curves = []
    for arm_dir in sorted(p for p in work.iterdir() if p.is_dir()):
        runs = arm_dir / "runs"
        if not runs.is_dir():
            continue
        for run in sorted(runs.iterdir()):
            m = RUN_DIR.match(run.name)
            if not m or not (run / "eval.csv").exists():
                continue
            rows = list(csv.DictReader((run / "eval.csv").open()))
            if not rows:
                continue
            episodes = int(read_config_value(run / "config.toml", "eval_episodes") or 0)
            n = int(m.group(2))
            curves.append(
                Curve(
                    arm=arm_dir.name,
                    kind=m.group(1),
                    n_uavs=n,
                    seed=int(m.group(3)),
                    env_steps=[int(r["env_steps"]) for r in rows],
                    updates=[int(r["updates"]) for r in rows],
                    success=[float(r["eval/success"]) for r in rows],
                    lo=[float(r["eval/success_lo"]) for r in rows],
                    hi=[float(r["eval/success_hi"]) for r in rows],
                    uavs_per_eval=episodes * n,
                    finished=(run / "model.dsr").exists(),
                )
            )
    return curves


@dataclass
class RunSummary:
    curve: Curve
    jump: float
    jump_ci: tuple[float, float]
    final: float
    final_ci: tuple[float, float]
    best: float
    best_step: int
    to_threshold: tuple[int, int] | None


def summarise(c: Curve, threshold: float) -> RunSummary:
    last = c.success[-LAST:]
    final = sum(last) / len(last)
    pooled = c.uavs_per_eval * len(last)
    to = next(
        ((s, u) for s, u, x in zip(c.env_steps, c.updates, c.success) if x >= threshold),
        None,
    )
    b = max(range(len(c.success)), key=lambda i: c.success[i])
    return RunSummary(
        curve=c,
        jump=c.success[0],
        jump_ci=(c.lo[0], c.hi[0]),
        final=final,
        final_ci=wilson(final * pooled, pooled),
        best=c.success[b],
        best_step=c.env_steps[b],
        to_threshold=to,
    )


def fmt_ci(x: float, ci: tuple[float, float]) -> str:
    return f"{x:.3f} [{ci[0]:.3f}, {ci[1]:.3f}]"


def svg_curves(curves: list[Curve], n: int, threshold: float) -> str:
    """Validation success against env steps, every seed thin and each arm's mean thick."""
    w, h, left, right, top, bottom = 820, 420, 60, 230, 20, 45
    pw, ph = w - left - right, h - top - bottom
    xmax = max(max(c.env_steps) for c in curves) or 1
    palette = ["#1f77b4", "#d62728", "#2ca02c", "#9467bd", "#ff7f0e", "#8c564b", "#17becf"]
    groups: dict[str, list[Curve]] = {}
    for c in curves:
        groups.setdefault(f"{c.arm}/{c.kind}", []).append(c)

    def xy(step: int, s: float) -> str:
        return f"{left + pw * step / xmax:.1f},{top + ph * (1 - s):.1f}"

    out = [
        f'<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" '
        f'font-family="sans-serif" font-size="12">',
        f'<rect width="{w}" height="{h}" fill="white"/>',
        f'<text x="{left}" y="14">validation success at N = {n} (greedy, seeds 900,000+)</text>',
    ]
    for k in range(6):
        y = top + ph * (1 - k / 5)
        out.append(f'<line x1="{left}" x2="{left + pw}" y1="{y:.1f}" y2="{y:.1f}" stroke="#ddd"/>')
        out.append(f'<text x="{left - 8}" y="{y + 4:.1f}" text-anchor="end">{k / 5:.1f}</text>')
    ty = top + ph * (1 - threshold)
    out.append(
        f'<line x1="{left}" x2="{left + pw}" y1="{ty:.1f}" y2="{ty:.1f}" stroke="#888" '
        f'stroke-dasharray="4,3"/>'
    )
    for k in range(5):
        x = left + pw * k / 4
        out.append(f'<text x="{x:.1f}" y="{top + ph + 18}" text-anchor="middle">{xmax * k // 4:,}</text>')
    out.append(f'<text x="{left + pw / 2}" y="{h - 6}" text-anchor="middle">env steps</text>')
    for i, (name, cs) in enumerate(sorted(groups.items())):
        color = palette[i % len(palette)]
        for c in cs:
            pts = " ".join(xy(s, x) for s, x in zip(c.env_steps, c.success))
            out.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-opacity="0.35"/>')
        common = min(len(c.success) for c in cs)
        mean = [sum(c.success[j] for c in cs) / len(cs) for j in range(common)]
        pts = " ".join(xy(cs[0].env_steps[j], mean[j]) for j in range(common))
        out.append(f'<polyline points="{pts}" fill="none" stroke="{color}" stroke-width="2.5"/>')
        ly = top + 14 + 18 * i
        out.append(f'<line x1="{left + pw + 12}" x2="{left + pw + 32}" y1="{ly}" y2="{ly}" stroke="{color}" stroke-width="2.5"/>')
        out.append(f'<text x="{left + pw + 38}" y="{ly + 4}">{name} ({len(cs)})</text>')
    out.append("</svg>")
    return "\n".join(out) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("work", type=Path, help="folder with one pipeline report folder per arm")
    ap.add_argument("--out", type=Path, required=True, help="where summary.md/.csv and SVGs go")
    ap.add_argument("--threshold", type=float, default=0.8)
    args = ap.parse_args()
    curves = load(args.work)
    if not curves:
        raise SystemExit(f"no runs with an eval.csv under {args.work}/*/runs/")
    args.out.mkdir(parents=True, exist_ok=True)
    sums = [summarise(c, args.threshold) for c in curves]

    with (args.out / "summary.csv").open("w", newline="") as f:
        wr = csv.writer(f)
        wr.writerow(["arm", "kind", "n_uavs", "seed", "finished", "last_env_steps", "jumpstart",
                     "final_last5", "final_lo", "final_hi", "final_minus_jump", "best",
                     "best_env_steps", "env_steps_to_threshold", "updates_to_threshold"])
        for s in sums:
            c = s.curve
            wr.writerow([c.arm, c.kind, c.n_uavs, c.seed, int(c.finished), c.env_steps[-1],
                         f"{s.jump:.4f}", f"{s.final:.4f}", f"{s.final_ci[0]:.4f}",
                         f"{s.final_ci[1]:.4f}", f"{s.final - s.jump:+.4f}", f"{s.best:.4f}",
                         s.best_step, s.to_threshold[0] if s.to_threshold else "",
                         s.to_threshold[1] if s.to_threshold else ""])

    lines = [
        f"# Study summary: {args.work.name}",
        "",
        "Validation success (share of UAVs that arrive without a collision) of greedy evaluations",
        "on validation seeds 900,000+; `final` is the mean of the last five evaluations with the",
        "Wilson 95 % interval of their pooled UAV outcomes (UAVs of one episode are correlated, so",
        "the interval is optimistic). Written by `python3 tools/study_summary.py`.",
        "",
        "| arm | run | N | seed | last step | jumpstart | final (last 5) | final − jump | best (at) | steps to "
        f"{args.threshold} (updates) |",
        "|---|---|---|---|---|---|---|---|---|---|",
    ]
    for s in sorted(sums, key=lambda s: (s.curve.n_uavs, s.curve.arm, s.curve.kind, s.curve.seed)):
        c = s.curve
        to = f"{s.to_threshold[0]:,} ({s.to_threshold[1]:,})" if s.to_threshold else "-"
        done = "" if c.finished else " (running)"
        lines.append(
            f"| {c.arm} | {c.kind} | {c.n_uavs} | {c.seed} | {c.env_steps[-1]:,}{done} | "
            f"{fmt_ci(s.jump, s.jump_ci)} | {fmt_ci(s.final, s.final_ci)} | {s.final - s.jump:+.3f} | "
            f"{s.best:.3f} ({s.best_step:,}) | {to} |"
        )
    lines += ["", "## Per arm (mean over seeds; range over seeds)", "",
              "| arm | run | N | seeds | jumpstart | final (last 5) | final − jump | seeds with final ≥ jump |",
              "|---|---|---|---|---|---|---|---|"]
    groups: dict[tuple[int, str, str], list[RunSummary]] = {}
    for s in sums:
        groups.setdefault((s.curve.n_uavs, s.curve.arm, s.curve.kind), []).append(s)
    for (n, arm, kind), ss in sorted(groups.items()):
        d = [s.final - s.jump for s in ss]
        lines.append(
            f"| {arm} | {kind} | {n} | {len(ss)} | {sum(s.jump for s in ss) / len(ss):.3f} | "
            f"{sum(s.final for s in ss) / len(ss):.3f} [{min(s.final for s in ss):.3f}, "
            f"{max(s.final for s in ss):.3f}] | {sum(d) / len(d):+.3f} [{min(d):+.3f}, {max(d):+.3f}] | "
            f"{sum(x >= 0 for x in d)} of {len(d)} |"
        )
    (args.out / "summary.md").write_text("\n".join(lines) + "\n")
    for n in sorted({c.n_uavs for c in curves}):
        (args.out / f"curves_n{n}.svg").write_text(
            svg_curves([c for c in curves if c.n_uavs == n], n, args.threshold))
    print((args.out / "summary.md").read_text())


if __name__ == "__main__":
    main()
