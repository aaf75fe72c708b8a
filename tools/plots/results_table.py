#!/usr/bin/python3
"""The paper's experiments next to ours: a markdown table from experiment
reports (build/bin/experiment --report FILE.json).

usage: results_table.py NAME=REPORT.json [NAME=REPORT.json ...] -o TABLE.md [--timing FILE]
NAME is one of corridor, obstacle, figure8-sonar, figure8-compass-raw,
figure8-compass-sincos (it picks the paper's numbers for that row).
"""
import argparse
import json
import sys

# Section 4 of the paper. None: the paper gives no number.
PAPER = {
    "corridor": dict(task="corridor with a turn to the right (Fig. 3)", demos="3", units="121", corrected=None,
                     outcome="repeated the task autonomously"),
    "obstacle": dict(task="going around an obstacle (Fig. 4)", demos="4", units="119", corrected=None,
                     outcome="executed the task with success"),
    "figure8-sonar": dict(task="figure-8, sonar only", demos="a few", units=None, corrected=None,
                          outcome="kept circling one obstacle at the crossing"),
    "figure8-compass-raw": dict(task="figure-8, sonar + compass (raw angle, as the paper)", demos="a few",
                                units="262", corrected="935",
                                outcome="completed the 8; sometimes needed interventions"),
    "figure8-compass-sincos": dict(task="figure-8, sonar + compass (sin/cos encoding)", demos="-", units=None,
                                   corrected=None, outcome="(not in the paper)"),
}


def fail(message):
    print(f"results_table.py: {message}", file=sys.stderr)
    sys.exit(2)


def pct(x):
    return f"{100 * x:.0f} %"


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("reports", nargs="+")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--timing", default=None, help="a file with one line 'NAME SECONDS' per experiment")
    args = ap.parse_args()

    timing = {}
    if args.timing:
        with open(args.timing) as f:
            for line in f:
                parts = line.split()
                if len(parts) == 2:
                    timing[parts[0]] = float(parts[1])

    rows = []
    for item in args.reports:
        if "=" not in item:
            fail(f"'{item}': expected NAME=REPORT.json")
        name, path = item.split("=", 1)
        if name not in PAPER:
            fail(f"'{name}': unknown experiment (known: {', '.join(PAPER)})")
        try:
            with open(path) as f:
                r = json.load(f)
        except (OSError, json.JSONDecodeError) as e:
            fail(f"cannot read report {path}: {e}")
        for key in ("rounds", "demos", "units_after_demos"):
            if key not in r:
                fail(f"report {path}: field '{key}' missing")
        rows.append((name, r))

    out = []
    out.append("| experiment | inputs | demos (paper) | units after demos (paper) | trial success after demos |"
               " correction rounds | units after corrections (paper) | trial success after corrections |"
               " wall time |")
    out.append("| --- | --- | --- | --- | --- | --- | --- | --- | --- |")
    for name, r in rows:
        p = PAPER[name]
        rounds = r["rounds"]
        first, last = rounds[0], rounds[-1]
        n_trials = sum(1 for x in r["runs"] if x["kind"] == "trial" and x["round"] == first["round"])
        inputs = r["inputs"] + (f" ({r['compass_encoding']})" if r["inputs"] != "sonar" else "")
        corrected_units = f"{last['units']}" if len(rounds) > 1 else "-"
        if p["corrected"]:
            corrected_units += f" ({p['corrected']})"
        corrected_success = (f"{pct(last['success_rate'])} (progress {last['mean_progress']:.2f})"
                             if len(rounds) > 1 else "-")
        t = timing.get(name)
        out.append(
            f"| {p['task']} | {inputs} | {r['demos']} ({p['demos']}) | {r['units_after_demos']} "
            f"({p['units'] or '-'}) | {pct(first['success_rate'])} of {n_trials} (progress "
            f"{first['mean_progress']:.2f}) | {len(rounds) - 1} | {corrected_units} | {corrected_success} | "
            f"{'-' if t is None else f'{t:.1f} s'} |")
    out.append("")
    out.append("Paper's outcomes, for comparison: " +
               "; ".join(f"{PAPER[n]['task']}: {PAPER[n]['outcome']}" for n, _ in rows) + ".")
    out.append("")
    out.append("Trials start from perturbed poses that no demonstration used (world start +-0.15 m in x and y, "
               "+-10 deg heading, seeded). A trial succeeds when the robot reaches the goal (or completes the lap) "
               "without collision within twice the operator's driving time plus 10 s; progress is the fraction of "
               "the route covered. The learner is the paper's preset (eps_min 0.03, eps_max 0.5, gamma 0.9, "
               "eta 0.3, k_d 0.5) learning on every 20 Hz control tick.")
    with open(args.output, "w") as f:
        f.write("\n".join(out) + "\n")
    print(args.output)


if __name__ == "__main__":
    main()
