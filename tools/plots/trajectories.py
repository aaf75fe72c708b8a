#!/usr/bin/python3
"""Trajectory figure like the paper's Figures 3, 4 and 6: the world map,
demonstrations as solid lines, autonomous trials dashed (correction runs
dotted), start poses as arrows.

Reads an experiment report (build/bin/experiment --report FILE.json) and the
world file it names, or, with --db, the trajectories recorded in obms's
SQLite log (sessions' samples with their ground-truth pose and mode).

usage: trajectories.py REPORT.json -o FIGURE.png [--round R] [--title T] [--db FILE]
"""
import argparse
import json
import math
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
from matplotlib.patches import Circle  # noqa: E402


def fail(message):
    print(f"trajectories.py: {message}", file=sys.stderr)
    sys.exit(2)


def load_json(path, what):
    try:
        with open(path) as f:
            return json.load(f)
    except OSError as e:
        fail(f"cannot read {what} {path}: {e.strerror}")
    except json.JSONDecodeError as e:
        fail(f"{what} {path} is not JSON: {e}")


def draw_world(ax, world):
    for x1, y1, x2, y2 in world.get("walls", []):
        ax.plot([x1, x2], [y1, y2], color="black", linewidth=2.5, solid_capstyle="butt")
    for x, y, r in world.get("circles", []):
        ax.add_patch(Circle((x, y), r, facecolor="0.55", edgecolor="black", linewidth=1.5))
    route = world.get("route", [])
    if route:
        ax.plot([p[0] for p in route], [p[1] for p in route], color="0.8", linewidth=1, linestyle=":", zorder=0)
    goal = world.get("goal")
    if goal and world.get("laps", 1) >= 1 and route and math.dist(route[0], route[-1]) > 0.05:
        ax.add_patch(Circle((goal[0], goal[1]), goal[2], fill=False, edgecolor="green", linestyle="--"))


def draw_start(ax, start, color):
    x, y, h = start
    ax.annotate("", xy=(x + 0.25 * math.cos(math.radians(h)), y + 0.25 * math.sin(math.radians(h))),
                xytext=(x, y), arrowprops=dict(arrowstyle="->", color=color, lw=1.2))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("report")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--round", type=int, default=None, help="trials of this round (default: the last)")
    ap.add_argument("--title", default=None)
    ap.add_argument("--world", default=None, help="world file (default: the report's world_file)")
    ap.add_argument("--max-trials", type=int, default=None, help="draw at most this many trials")
    args = ap.parse_args()

    report = load_json(args.report, "report")
    for key in ("runs", "world", "rounds"):
        if key not in report:
            fail(f"report {args.report}: field '{key}' missing (not an experiment report?)")
    world = load_json(args.world or report.get("world_file", ""), "world file")
    rnd = args.round if args.round is not None else (report["rounds"][-1]["round"] if report["rounds"] else 0)

    fig, ax = plt.subplots(figsize=(7, 5))
    draw_world(ax, world)
    demo_color = "tab:blue"
    ok_color, bad_color = "tab:green", "tab:red"
    trials = [r for r in report["runs"] if r["kind"] == "trial" and r["round"] == rnd]
    if args.max_trials is not None:
        trials = trials[: args.max_trials]
    for r in report["runs"]:
        path = r.get("path", [])
        if not path:
            continue
        xs, ys = [p[0] for p in path], [p[1] for p in path]
        if r["kind"] == "demo":
            ax.plot(xs, ys, color=demo_color, linewidth=1.4, linestyle="-")
            draw_start(ax, r["start"], demo_color)
        elif r["kind"] == "correction" and r["round"] == rnd:
            ax.plot(xs, ys, color="tab:purple", linewidth=0.8, linestyle=":")
    for i, r in enumerate(trials):
        path = r.get("path", [])
        if not path:
            continue
        color = ok_color if r["success"] else bad_color
        style = "--" if i % 2 == 0 else "-."
        ax.plot([p[0] for p in path], [p[1] for p in path], color=color, linewidth=1.1, linestyle=style)
        if r.get("collision"):
            ax.plot(path[-1][0], path[-1][1], marker="x", color=bad_color, markersize=8)
    rr = next((x for x in report["rounds"] if x["round"] == rnd), None)
    title = args.title or f"{report['world']}: {report['demos']} demos, inputs {report['inputs']}"
    if rr is not None:
        title += f"\n{rr['units']} units, success {rr['success_rate']:.0%} of {len(trials)} trials (round {rnd})"
    ax.set_title(title, fontsize=10)
    ax.plot([], [], color=demo_color, linestyle="-", label="demonstration (teleoperated, learning)")
    ax.plot([], [], color=ok_color, linestyle="--", label="autonomous trial: success")
    ax.plot([], [], color=bad_color, linestyle="--", label="autonomous trial: failure (x = collision)")
    if any(r["kind"] == "correction" and r["round"] == rnd for r in report["runs"]):
        ax.plot([], [], color="tab:purple", linestyle=":", label="correction run (operator intervenes)")
    ax.legend(loc="best", fontsize=7)
    ax.set_aspect("equal")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(args.output)


if __name__ == "__main__":
    main()
