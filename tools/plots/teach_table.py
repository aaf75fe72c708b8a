#!/usr/bin/python3
"""The teach-by-driving benchmark tables (markdown) from experiment reports
listed in a manifest written by scripts/generalisation. Each manifest line is
tab-separated: SECTION, CONDITION, REPORT.json, WHICH, where WHICH is "first"
(the trials after the demonstrations), "final" (after the last correction
round), a test-world index (the report's N trials in that test world: the
cross-world test) or "tests" (the trials of all its test worlds together, so
that "per report" below is per seed). Lines with the same SECTION and CONDITION are pooled (one
report per seed, or per world and seed) into one row:

- success: successes / trials over the pooled reports, with the Wilson 95 %
  score interval (trials are Bernoulli; the interval does not assume the
  normal approximation, which is poor near 100 %);
- per report: the lowest and highest success rate (stability across seeds:
  a row whose lowest is 0 % has a seed or world that failed completely);
- units: the mean and largest network size during those trials;
- samples: the mean number of samples that trained the network (sample
  selection) and of samples taught, after the demonstrations;
- failures: where the failed trials ended, by how they ended (collided,
  stuck, timed out): "on the way" before the last 10 % of the route,
  "at the goal" within it (progress >= 0.9: the route was driven but the
  robot did not arrive inside the goal). Reactive sonar policies fail in
  different places for different reasons: a collision on the way is an
  obstacle or turn not learned; a robot stuck at the goal passed every
  obstacle and then steered away from the goal or stopped short of it;
- wall: the mean wall-clock seconds of one experiment (teaching, trials and
  any cross-world tests together).

usage: teach_table.py MANIFEST.tsv -o TABLE.md
"""
import argparse
import collections
import json
import math
import sys


def fail(message):
    print(f"teach_table.py: {message}", file=sys.stderr)
    sys.exit(2)


def wilson(k, n, z=1.959964):
    if n == 0:
        return 0.0, 0.0
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return max(0.0, c - h), min(1.0, c + h)


# Progress from which a failed trial counts as failed at the goal.
AT_GOAL_PROGRESS = 0.9


def evaluation(report, which):
    """(trials, units) of one evaluation in a report."""
    tests = report.get("tests", [])
    if which in ("first", "final"):
        r = report["rounds"][0 if which == "first" else -1]
        trials = [x for x in report["runs"] if x["kind"] == "trial" and x["round"] == r["round"]]
        units = r["units"]
    elif which == "tests":
        if not tests:
            fail(f"report {report.get('world')} has no test worlds")
        trials = [t for test in tests for t in test["trials"]]
        units = max(test["units"] for test in tests)
    else:
        try:
            i = int(which)
        except ValueError:
            fail(f"unknown evaluation '{which}' (first, final, tests or a test-world index)")
        if i >= len(tests):
            fail(f"report {report.get('world')} has {len(tests)} test worlds, not {i + 1}")
        trials = tests[i]["trials"]
        units = tests[i]["units"]
    return trials, units


def failures(failed):
    """The failures column: counts by place and by how the trials ended."""
    if not failed:
        return "none"
    words = {"collision": "collided", "stuck": "stuck", "timeout": "timed out"}
    parts = []
    for place, chosen in (("on the way", [t for t in failed if t["progress"] < AT_GOAL_PROGRESS]),
                          ("at the goal", [t for t in failed if t["progress"] >= AT_GOAL_PROGRESS])):
        if not chosen:
            continue
        by_reason = collections.Counter(t["reason"] for t in chosen)
        parts.append(f"{place}: " + ", ".join(f"{n} {words.get(r, r)}" for r, n in sorted(by_reason.items())))
    return "; ".join(parts)


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("manifest")
    ap.add_argument("-o", "--output", required=True)
    args = ap.parse_args()
    rows = collections.OrderedDict()
    try:
        lines = open(args.manifest).read().splitlines()
    except OSError as e:
        fail(f"cannot read {args.manifest}: {e.strerror}")
    for no, line in enumerate(lines, 1):
        if not line.strip():
            continue
        parts = line.split("\t")
        if len(parts) != 4:
            fail(f"{args.manifest}:{no}: expected 4 tab-separated fields, got {len(parts)}")
        section, condition, path, which = parts
        try:
            with open(path) as f:
                report = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            fail(f"{args.manifest}:{no}: cannot read report {path}: {e}")
        rows.setdefault(section, collections.OrderedDict()).setdefault(condition, []).append((report, which))

    out = []
    for section, conditions in rows.items():
        out += [f"### {section}", "",
                "| condition | reports | trials | success [95 % CI] | per report min - max | units mean (max) "
                "| samples used / taught | failures | wall s |",
                "| --- | --- | --- | --- | --- | --- | --- | --- | --- |"]
        for condition, items in conditions.items():
            k = n = 0
            rates, units, used, taught, wall, failed = [], [], [], [], [], []
            for report, which in items:
                trials, u = evaluation(report, which)
                s = sum(1 for t in trials if t["success"])
                failed += [t for t in trials if not t["success"]]
                k += s
                n += len(trials)
                rates.append(s / len(trials) if trials else 0.0)
                units.append(u)
                used.append(report.get("samples_used_after_demos", 0))
                taught.append(report.get("samples_after_demos", 0))
                wall.append(report["timing"]["wall_s"])
            lo, hi = wilson(k, n)
            mean = lambda v: sum(v) / len(v)
            out.append(
                f"| {condition} | {len(items)} | {n} | {100 * k / max(n, 1):.1f} % [{100 * lo:.0f}, {100 * hi:.0f}] "
                f"| {100 * min(rates):.0f} - {100 * max(rates):.0f} % | {mean(units):.0f} ({max(units)}) "
                f"| {mean(used):.0f} / {mean(taught):.0f} | {failures(failed)} | {mean(wall):.1f} |")
        out.append("")
    with open(args.output, "w") as f:
        f.write("\n".join(out))
    print(args.output)


if __name__ == "__main__":
    main()
