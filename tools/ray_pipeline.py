#!/usr/bin/env python3
"""Run a `dsrnet pipeline --plan` step graph on a Ray cluster.

    dsrnet pipeline --config configs/pipeline.toml --out /shared/study --plan /shared/plan
    python tools/ray_pipeline.py /shared/plan/plan.json --address auto --dsrnet /shared/bin/dsrnet

The pipeline's logic stays in `dsrnet`: this driver reads `plan.json`, submits every step as
one Ray task that runs the step's command (`dsrnet pipeline ... --step <id>`, the last one
`--report-only`) with the step's `num_cpus`, after the tasks of the steps it depends on, and
waits for all of them. Every machine must see the report folder at the same path (a shared
file system) and have the `dsrnet` binary.

Losing a worker (its machine, its process) makes Ray run the task again, up to
`--max-retries` times: the step's command resumes a training run from its checkpoint and
skips a finished one. A step whose command is killed by a signal (the out-of-memory killer,
say) is retried the same way; one that exits with an error is not (a bad config fails the
same way twice). Running the driver again on the same plan continues where it stopped.

Step logs go to `<plan dir>/logs/<id>.log` (`--logs` to change).
"""

import argparse
import json
import os
import signal
import subprocess
import sys
import time

import ray

PLAN_FORMAT = "dsrnet-pipeline-plan/1"


class StepFailed(Exception):
    """A step's command exited with an error: not retried."""


class StepInterrupted(Exception):
    """A step's command was killed by a signal: retried, it resumes from its checkpoint."""


def run_step(step_id, argv, log_path, lose_worker_after, *deps_done):
    """Runs one step's command in a Ray worker; returns its id.

    `deps_done` are the ids the dependencies' tasks returned: passing their object refs as
    arguments is what makes Ray start this task only after them.
    `lose_worker_after`: for testing the retry, a file (the run's checkpoint) whose
    appearance makes this worker kill its command and then itself, once; a command that
    finishes before the file is seen loses its worker right after it exits, before the task
    reports success. None: no such test.
    """
    os.makedirs(os.path.dirname(log_path), exist_ok=True)
    marker = log_path + ".lost"
    lose = lose_worker_after is not None and not os.path.exists(marker)
    with open(log_path, "ab") as log:
        log.write(f"\n$ {' '.join(argv)}\n".encode())
        log.flush()
        proc = subprocess.Popen(argv, stdout=log, stderr=subprocess.STDOUT)
        while True:
            finished = proc.poll() is not None
            if lose and (finished or os.path.exists(lose_worker_after)):
                open(marker, "w").close()
                if not finished:
                    proc.kill()
                    proc.wait()
                state = "after its command finished" if finished else "during its command"
                log.write(f"ray_pipeline: --lose-worker: killing this worker {state}\n".encode())
                log.flush()
                os.kill(os.getpid(), signal.SIGKILL)
            if finished:
                break
            time.sleep(0.05)
    if proc.returncode < 0:
        raise StepInterrupted(f"{step_id}: killed by signal {-proc.returncode}; see {log_path}")
    if proc.returncode != 0:
        raise StepFailed(f"{step_id}: exit status {proc.returncode}; see {log_path}")
    return step_id


def load_plan(path):
    with open(path) as f:
        plan = json.load(f)
    if plan.get("format") != PLAN_FORMAT:
        sys.exit(f"{path}: format {plan.get('format')!r}; this driver reads {PLAN_FORMAT!r}")
    seen = set()
    for step in plan["steps"]:
        missing = [d for d in step["deps"] if d not in seen]
        if missing:
            sys.exit(f"{path}: step {step['id']} comes before its dependencies {missing}")
        seen.add(step["id"])
    return plan


def main():
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("plan", help="plan.json written by `dsrnet pipeline --plan <dir>`")
    p.add_argument(
        "--address",
        default=None,
        help="Ray cluster to join (`auto`, `ray://host:10001`, host:port); default: "
        "RAY_ADDRESS, or a new Ray instance on this machine",
    )
    p.add_argument("--dsrnet", default="dsrnet", help="the dsrnet binary on every machine")
    p.add_argument(
        "--max-retries",
        type=int,
        default=3,
        help="runs of a step again after its worker is lost or its command killed (default 3)",
    )
    p.add_argument("--logs", default=None, help="step logs folder (default <plan dir>/logs)")
    p.add_argument(
        "--lose-worker",
        metavar="STEP",
        default=None,
        help="testing: kill the worker running STEP once, when its run has written its first "
        "checkpoint (or, if it finishes first, right after), to see the retried task resume",
    )
    args = p.parse_args()

    plan = load_plan(args.plan)
    logs = os.path.abspath(args.logs or os.path.join(os.path.dirname(args.plan) or ".", "logs"))
    steps = {s["id"]: s for s in plan["steps"]}
    if args.lose_worker is not None and args.lose_worker not in steps:
        sys.exit(f"--lose-worker: no step {args.lose_worker!r} in {args.plan}")

    ray.init(address=args.address)
    remote = ray.remote(run_step)
    refs = {}
    for s in plan["steps"]:
        lose_after = None
        if s["id"] == args.lose_worker:
            runs = [o for o in s["outputs"] if os.path.basename(os.path.dirname(o)) == "runs"]
            if not runs:
                sys.exit(f"--lose-worker: step {s['id']} is not a training run")
            lose_after = os.path.join(runs[0], "checkpoint.bin")
        refs[s["id"]] = remote.options(
            name=f"dsrnet:{s['id']}",
            num_cpus=s["num_cpus"],
            max_retries=args.max_retries,
            retry_exceptions=[StepInterrupted],
        ).remote(
            s["id"],
            [args.dsrnet] + s["argv"][1:],
            os.path.join(logs, f"{s['id']}.log"),
            lose_after,
            *[refs[d] for d in s["deps"]],
        )

    t0 = time.monotonic()
    id_of = {ref: i for i, ref in refs.items()}
    pending = list(refs.values())
    while pending:
        done, pending = ray.wait(pending, num_returns=1)
        for ref in done:
            try:
                ray.get(ref)
            except Exception as e:  # the step's error, or a lost worker out of retries
                print(f"ray_pipeline: step {id_of[ref]} failed: {e}", file=sys.stderr)
                return 1
            print(f"[{time.monotonic() - t0:6.0f} s] {steps[id_of[ref]]['name']}: done", flush=True)
    print(f"ray_pipeline: {len(refs)} steps done; report in {plan['out']}/report.md")
    return 0


if __name__ == "__main__":
    sys.exit(main())
