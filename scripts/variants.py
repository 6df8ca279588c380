#!/usr/bin/env python3
"""Judge a planner or physics change against the simulation's own noise.

A physics engine's outcome depends on the order of its floating-point work, and a push
through clutter is chaotic: two builds that differ only in rounding isolate a few different
scenes of a suite. One run of a suite per build cannot tell a change that costs a scene
from one that costs nothing. This script makes several neutral variants of the same suites
and compares builds over all of them:

    scripts/variants.py write --variants 3 --out VDIR SUITE_DIR...
        Writes VDIR/v1 ... VDIR/v3, each a copy of every SUITE_DIR (same folder names)
        whose scene files list their bricks in another order (a shuffle seeded by the
        variant and the file's name). The scenes are the same bricks at the same poses, so
        nothing physical changes: rapier builds its bodies in another order, and the
        rounding of its solver follows. The suites as written are variant 0.

    isolate bench planners --planner lookahead --json --suite VDIR/v1/... > v1.json
        One invocation per variant and build (every suite of a variant in it).

    scripts/variants.py compare --baseline B0.json B1.json ... --change C0.json C1.json ...
        Per variant: isolated, accident episodes, gave up, mean success and manipulations
        per object; their means and ranges per build; the scenes whose outcome differs
        between the builds in every variant (not only in some); and the verdict: the change
        is at least as good when its mean isolated count is at least the baseline's and its
        mean accident episodes at most the baseline's.

Exit 2 on bad input (a missing folder or file, a file that is not `bench planners` JSON,
an output folder that exists); nothing is written then.
"""

import argparse
import json
import os
import random
import shutil
import statistics
import sys
import tempfile


def fail(message):
    print(f"variants.py: {message}", file=sys.stderr)
    sys.exit(2)


def shuffled_scene(text, seed, where):
    try:
        scene = json.loads(text)
    except json.JSONDecodeError as e:
        fail(f"{where}: not JSON ({e})")
    bricks = scene.get("bricks") if isinstance(scene, dict) else None
    if not isinstance(bricks, list):
        fail(f"{where}: no `bricks` list: not a scene file")
    random.Random(seed).shuffle(bricks)
    return json.dumps(scene, indent=2) + "\n"


def write(args):
    if args.variants < 1:
        fail("--variants must be at least 1")
    if os.path.exists(args.out):
        fail(f"{args.out} exists: give a new folder")
    names = [os.path.basename(os.path.normpath(s)) for s in args.suites]
    if len(set(names)) != len(names):
        fail("two suite folders share a name: " + ", ".join(sorted(names)))
    for suite in args.suites:
        if not os.path.isdir(suite):
            fail(f"{suite}: not a folder")
    parent = os.path.dirname(os.path.abspath(args.out))
    staging = tempfile.mkdtemp(prefix=".variants-", dir=parent)
    try:
        count = 0
        for k in range(1, args.variants + 1):
            for suite, name in zip(args.suites, names):
                # Hidden files are not scenes (`.isolate-output.json` is the suite's manifest).
                files = sorted(
                    f for f in os.listdir(suite) if f.endswith(".json") and not f.startswith(".")
                )
                if not files:
                    fail(f"{suite}: no scene files (*.json)")
                into = os.path.join(staging, f"v{k}", name)
                os.makedirs(into)
                for f in files:
                    where = os.path.join(suite, f)
                    with open(where, encoding="utf-8") as fh:
                        text = fh.read()
                    with open(os.path.join(into, f), "w", encoding="utf-8") as fh:
                        fh.write(shuffled_scene(text, f"{k}/{f}", where))
                    count += 1
        os.rename(staging, args.out)
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    print(f"wrote {count} scene files: {args.variants} variants of {len(args.suites)} suites under {args.out}")
    return 0


def episodes_of(path, planner):
    try:
        with open(path, encoding="utf-8") as fh:
            report = json.load(fh)
    except (OSError, json.JSONDecodeError) as e:
        fail(f"{path}: {e}")
    if not isinstance(report, dict) or report.get("bench") != "planners":
        fail(f"{path}: not the JSON of `isolate bench planners --json`")
    eps = [e for e in report["episodes"] if e["planner"] == planner]
    if not eps:
        fail(f"{path}: no episodes of planner {planner!r}")
    return {e["scene"]: e for e in eps}


def summary(eps):
    values = list(eps.values())
    return {
        "episodes": len(values),
        "isolated": sum(1 for e in values if e["isolated"]),
        "accident_episodes": sum(1 for e in values if e["accidental"]),
        "gave_up": sum(1 for e in values if e["gave_up_reason"]),
        "success_pct": statistics.mean(e["success_pct"] for e in values),
        "manipulations_per_object": statistics.mean(e["manipulations_per_object"] for e in values),
    }


KEYS = ["isolated", "accident_episodes", "gave_up", "success_pct", "manipulations_per_object"]


def compare(args):
    builds = {"baseline": args.baseline, "change": args.change}
    runs = {b: [(f, episodes_of(f, args.planner)) for f in files] for b, files in builds.items()}
    scenes = None
    for b, rs in runs.items():
        for f, eps in rs:
            if scenes is None:
                scenes = set(eps)
            elif set(eps) != scenes:
                fail(f"{f}: not the same scenes as {args.baseline[0]}")
    report = {"format": "isolate-variants/1", "planner": args.planner, "scenes": len(scenes)}
    for b, rs in runs.items():
        per = [dict(file=f, **summary(eps)) for f, eps in rs]
        report[b] = {
            "variants": per,
            "mean": {k: statistics.mean(p[k] for p in per) for k in KEYS},
            "range": {k: [min(p[k] for p in per), max(p[k] for p in per)] for k in KEYS},
        }
    # Scenes isolated in every variant of one build and in none of the other's.
    def isolated_everywhere(b):
        return {s for s in scenes if all(eps[s]["isolated"] for _, eps in runs[b])}

    def failed_everywhere(b):
        return {s for s in scenes if not any(eps[s]["isolated"] for _, eps in runs[b])}

    report["lost_by_change"] = sorted(isolated_everywhere("baseline") & failed_everywhere("change"))
    report["gained_by_change"] = sorted(failed_everywhere("baseline") & isolated_everywhere("change"))
    report["flipping_in_baseline"] = sorted(
        scenes - isolated_everywhere("baseline") - failed_everywhere("baseline")
    )
    mb, mc = report["baseline"]["mean"], report["change"]["mean"]
    report["at_least_as_good"] = (
        mc["isolated"] >= mb["isolated"] and mc["accident_episodes"] <= mb["accident_episodes"]
    )
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        print()
        return 0
    print(f"{len(scenes)} scenes, planner {args.planner}")
    for b in builds:
        print(f"{b}:")
        for p in report[b]["variants"]:
            print(
                f"  {p['isolated']:4d} isolated, {p['accident_episodes']} accident episodes, "
                f"{p['gave_up']} gave up, success {p['success_pct']:.2f} %, "
                f"{p['manipulations_per_object']:.3f} manipulations per object  ({p['file']})"
            )
        m, r = report[b]["mean"], report[b]["range"]
        print(
            f"  mean {m['isolated']:.2f} isolated ({r['isolated'][0]}-{r['isolated'][1]}), "
            f"{m['accident_episodes']:.2f} accident episodes ({r['accident_episodes'][0]}-{r['accident_episodes'][1]}), "
            f"{m['gave_up']:.2f} gave up, success {m['success_pct']:.2f} %, {m['manipulations_per_object']:.3f}"
        )
    print(f"scenes that flip between variants of the baseline: {len(report['flipping_in_baseline'])}")
    print(f"lost by the change in every variant: {', '.join(report['lost_by_change']) or 'none'}")
    print(f"gained by the change in every variant: {', '.join(report['gained_by_change']) or 'none'}")
    verdict = "at least as good" if report["at_least_as_good"] else "worse"
    print(f"verdict (mean isolated, then mean accident episodes): {verdict}")
    return 0


def main(argv=None):
    ap = argparse.ArgumentParser(prog="scripts/variants.py", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="command", required=True)
    w = sub.add_parser("write", help="neutral variants of scene suites (bricks listed in another order)")
    w.add_argument("--variants", type=int, default=3)
    w.add_argument("--out", required=True)
    w.add_argument("suites", nargs="+")
    c = sub.add_parser("compare", help="two builds over the same variants")
    c.add_argument("--baseline", nargs="+", required=True)
    c.add_argument("--change", nargs="+", required=True)
    c.add_argument("--planner", default="lookahead")
    c.add_argument("--json", action="store_true")
    args = ap.parse_args(argv)
    return write(args) if args.command == "write" else compare(args)


if __name__ == "__main__":
    sys.exit(main())
