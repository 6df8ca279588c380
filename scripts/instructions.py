#!/usr/bin/env python3
"""Instruction counts of isolate's work by phase, under valgrind's callgrind.

Wall times on shared machines swing by 2x from day to day; the instructions one thread
executes do not. This runs fixed workloads of a release build single-threaded (rayon at one
thread, lavapipe rasterising in the calling thread) under `valgrind --tool=callgrind`,
collecting only inside the episode (`run_episode`) or the dataset sample (`write_sample`),
so that threads waiting elsewhere (spinning rayon workers, the software GPU's queue) are
not counted, and reports the instructions of each phase (inclusive: a phase's callees are
its own):

    planning             the lookahead's `plan`, all of it
      proxy build        settling the proxy worlds it simulates in
      proxy lower ...    the proxy's pushes by phase (lower, sweep, lift, settle after)
      candidates, rest   the planning that is not proxy physics
    physics <phase>      the episode's own world: approach, lower, sweep, lift, return,
                         settle
    perception           the top render, its segmentation and regions
    render               four-view sets (with amodal masks in the dataset)
    quality              image quality from the evaluation views
    png                  encoding the dataset's images

Usage: scripts/instructions.py [--binary target/release/isolate] [--workload run|dataset]...
       [--repeat N] [--json FILE]

Each workload runs `--repeat` times (default 2) so that the report shows the count repeats.
Exit 2 when valgrind or the binary is missing or a workload fails; nothing is written then.
"""

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

# The paper configurations the `run` workload plays with the lookahead, one after another.
RUN_SCENES = ["assets/scenes/paper-02.json", "assets/scenes/paper-07.json"]

PHASES = ["approach", "lower", "sweep", "lift", "return"]


def workload_command(binary, workload, scratch, k):
    if workload == "run":
        cmd = [binary, "run", "--planner", "lookahead", "--json"]
        for scene in RUN_SCENES:
            cmd += ["--scene", scene]
        return cmd, "isolate::episode::run_episode"
    if workload == "dataset":
        out = os.path.join(scratch, f"dataset-{k}")
        cmd = [binary, "dataset", "--scenes", "2", "--seed", "7", "--out", out, "--force"]
        return cmd, "isolate::dataset::generate::write_sample"
    raise SystemExit(f"instructions.py: unknown workload {workload!r} (run or dataset)")


def run_callgrind(binary, workload, scratch, k):
    cmd, collect = workload_command(binary, workload, scratch, k)
    out_file = os.path.join(scratch, f"callgrind.{workload}.{k}.out")
    env = dict(os.environ, RAYON_NUM_THREADS="1", LP_NUM_THREADS="0")
    vg = [
        "valgrind",
        "--tool=callgrind",
        f"--callgrind-out-file={out_file}",
        f"--toggle-collect={collect}",
        # The physics phases and the settling are told apart by who called them: the
        # lookahead's proxy worlds or the episode's own.
        "--separate-callers8=*::stepped_*",
        "--separate-callers8=*::settle_collecting",
        "--separate-callers8=*::run_segment_steps",
        "--dump-instr=no",
    ]
    proc = subprocess.run(vg + cmd, env=env, capture_output=True, text=True)
    if proc.returncode != 0:
        sys.stderr.write(proc.stderr[-4000:])
        raise SystemExit(
            f"instructions.py: workload {workload} failed (exit {proc.returncode}): {' '.join(cmd)}"
        )
    return out_file


def inclusive_costs(out_file):
    """Function name -> inclusive instructions, from callgrind_annotate."""
    proc = subprocess.run(
        ["callgrind_annotate", "--inclusive=yes", "--threshold=100", out_file],
        capture_output=True,
        text=True,
        check=True,
    )
    totals = None
    costs = {}
    line_re = re.compile(r"^\s*([\d,]+)\s+(?:\([^)]*\)\s+)?(.*)$")
    for line in proc.stdout.splitlines():
        m = line_re.match(line)
        if not m:
            continue
        value = int(m.group(1).replace(",", ""))
        rest = m.group(2).strip()
        if rest.startswith("PROGRAM TOTALS"):
            totals = value
            continue
        # "file:function [object]"
        rest = re.sub(r"\s+\[[^\]]*\]$", "", rest)
        name = rest.split(":", 1)[1] if ":" in rest.split("'")[0] else rest
        costs[name] = costs.get(name, 0) + value
    return totals or 0, costs


def step_calls(out_file):
    """Caller context -> calls of `World::step` (one physics step) it made, from the raw
    callgrind file (callgrind_annotate does not print call counts)."""
    names = {}
    calls = {}
    fn = cfn = None

    def name_of(spec):
        m = re.match(r"\((\d+)\)(?:\s+(.*))?$", spec.strip())
        if not m:
            return spec.strip()
        if m.group(2):
            names[m.group(1)] = m.group(2)
        return names.get(m.group(1), "")

    with open(out_file, errors="replace") as f:
        for line in f:
            if line.startswith("fn="):
                fn = name_of(line[3:])
            elif line.startswith("cfn="):
                cfn = name_of(line[4:])
            elif line.startswith("calls=") and cfn is not None:
                callee = cfn.split("'")[0]
                count = int(line[6:].split()[0])
                if callee.endswith("physics::World::step"):
                    calls[fn] = calls.get(fn, 0) + count
                elif "LookaheadPlanner as isolate::planner::Planner>::plan" in callee:
                    calls["decisions"] = calls.get("decisions", 0) + count
    return calls


def phase_report(totals, costs, steps):
    """The instructions of each phase (see the module's doc)."""

    def matching(pred):
        return sum(v for n, v in costs.items() if pred(n))

    def base(name):
        return name.split("'")[0]

    def in_proxy(name):
        return "lookahead" in name.split("'", 1)[-1] if "'" in name else False

    def ends(name, suffix):
        return base(name).endswith(suffix)

    plan = matching(lambda n: ends(n, "as isolate::planner::Planner>::plan")
                    and "Lookahead" in base(n))
    decisions = steps.get("decisions", 0)
    report = {"collected": totals, "planning": plan, "decisions": decisions}
    proxy = {}
    for phase in ["lower", "sweep", "lift"]:
        proxy[phase] = matching(lambda n, p=phase: ends(n, f"::stepped_{p}") and in_proxy(n))
    proxy["settle after a push"] = matching(
        lambda n: ends(n, "::settle_collecting") and in_proxy(n) and "settled_proxy" not in n
    )
    proxy["build"] = matching(lambda n: ends(n, "LookaheadPlanner>::settled_proxy"))
    report["proxy"] = proxy
    def stepped(name, phase):
        return f"::stepped_{phase}'" in name or ends(name, f"::stepped_{phase}")

    proxy_steps = {}
    for phase in ["lower", "sweep", "lift"]:
        proxy_steps[phase] = sum(v for n, v in steps.items() if stepped(n, phase) and in_proxy(n))
    report["proxy steps"] = proxy_steps
    report["proxy instructions per step"] = {
        phase: (proxy[phase] / n if n else 0) for phase, n in proxy_steps.items()
    }
    report["candidates and the rest of planning"] = plan - sum(proxy.values())
    report["planning per decision"] = plan / decisions if decisions else 0
    physics = {}
    for phase in PHASES:
        physics[phase] = matching(
            lambda n, p=phase: ends(n, f"::stepped_{p}") and not in_proxy(n)
        )
    physics["settle"] = matching(lambda n: ends(n, "::settle_collecting") and not in_proxy(n))
    report["physics"] = physics
    physics_steps = {
        phase: sum(v for n, v in steps.items() if stepped(n, phase) and not in_proxy(n))
        for phase in PHASES
    }
    report["physics steps"] = physics_steps
    report["perception"] = matching(
        lambda n: re.search(r"Perceiver>?::perceive(_view)?$", base(n)) is not None
    )
    report["render"] = matching(
        lambda n: re.search(r"Renderer>?::render_(sets|with_amodal)$", base(n)) is not None
    )
    report["quality"] = matching(lambda n: re.search(r"isolate::quality::score\w*$", base(n))
                                 is not None)
    report["png"] = matching(lambda n: re.search(r"isolate::render::files::\w+_png$", base(n))
                             is not None)
    return report


def flatten(report, prefix=""):
    rows = []
    for key, value in report.items():
        if isinstance(value, dict):
            rows += flatten(value, f"{prefix}{key} ")
        else:
            rows.append((f"{prefix}{key}", value))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--binary", default="target/release/isolate")
    ap.add_argument("--workload", action="append", choices=["run", "dataset"])
    ap.add_argument("--repeat", type=int, default=2)
    ap.add_argument("--json", dest="json_out")
    ap.add_argument("--keep", help="a folder to keep callgrind's output files in")
    args = ap.parse_args()
    workloads = args.workload or ["run", "dataset"]
    if shutil.which("valgrind") is None or shutil.which("callgrind_annotate") is None:
        print("instructions.py: valgrind (with callgrind_annotate) is not installed: apt-get install valgrind",
              file=sys.stderr)
        return 2
    if not os.access(args.binary, os.X_OK):
        print(f"instructions.py: {args.binary} is not an executable: cargo build --release first",
              file=sys.stderr)
        return 2
    if args.repeat < 1:
        print("instructions.py: --repeat must be at least 1", file=sys.stderr)
        return 2
    results = {}
    with tempfile.TemporaryDirectory(prefix="isolate-instructions-") as scratch:
        for workload in workloads:
            runs = []
            for k in range(args.repeat):
                out_file = run_callgrind(args.binary, workload, scratch, k)
                totals, costs = inclusive_costs(out_file)
                runs.append(phase_report(totals, costs, step_calls(out_file)))
                if args.keep:
                    os.makedirs(args.keep, exist_ok=True)
                    shutil.copy(out_file, args.keep)
            results[workload] = runs
    for workload, runs in results.items():
        print(f"{workload}: instructions by phase, millions ({len(runs)} runs)")
        rows = [flatten(r) for r in runs]
        for i, (name, _) in enumerate(rows[0]):
            if "steps" in name or name == "decisions":
                values = "  ".join(f"{r[i][1]:12d}" for r in rows)
            else:
                values = "  ".join(f"{r[i][1] / 1e6:12.3f}" for r in rows)
            print(f"  {name:45s} {values}")
    print("(instructions in millions; steps and decisions counted)")
    if args.json_out:
        document = {"format": "isolate-instructions/1", "binary": args.binary, "workloads": results}
        tmp = args.json_out + ".tmp"
        with open(tmp, "w") as f:
            json.dump(document, f, indent=2)
        os.replace(tmp, args.json_out)
    return 0


if __name__ == "__main__":
    sys.exit(main())
