#!/usr/bin/python3
"""The figures of a recorded teaching session, from the data that
`obms-store report SESSION --db DB --plots DIR` writes (store/episode_report.hpp):
DIR/paths.png, every episode's path from the odometry pose (demonstrations,
trials by outcome, corrections), and DIR/growth.png, the network's units
against the control tick. The same figures as the experiment's
(trajectories.py, growth.py), so that a session on the real robot and one in
simulation read alike.

usage: episodes.py DIR [--title T]
"""
import argparse
import csv
import os
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def fail(message):
    print(f"episodes.py: {message}", file=sys.stderr)
    sys.exit(2)


def read_csv(path, columns):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"cannot read {path}: {e.strerror} (write it with obms-store report ... --plots DIR)")
    if rows and not set(columns) <= set(rows[0].keys()):
        fail(f"{path}: expected the columns {','.join(columns)}")
    return rows


# How each kind of episode is drawn: colour, line style, label.
STYLE = {
    "demonstration": ("tab:blue", "-", "demonstration"),
    "correction": ("tab:orange", "-", "correction"),
    "reset": ("tab:gray", ":", "reset"),
}


def style_of(kind, outcome):
    if kind == "trial":
        return ("tab:green", "--", "trial, success") if outcome == "success" else ("tab:red", "--", "trial, failure")
    return STYLE.get(kind, ("black", "-", kind))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", help="the directory obms-store report --plots wrote")
    ap.add_argument("--title", default="")
    args = ap.parse_args()

    paths = read_csv(os.path.join(args.dir, "paths.csv"), ["episode", "kind", "outcome", "x_m", "y_m"])
    growth = read_csv(os.path.join(args.dir, "growth.csv"), ["tick", "units"])

    episodes = {}
    for row in paths:
        try:
            point = (float(row["x_m"]), float(row["y_m"]))
        except ValueError:
            fail(f"paths.csv: episode {row['episode']}: x_m/y_m are not numbers")
        episodes.setdefault(row["episode"], (row["kind"], row["outcome"], []))[2].append(point)

    fig, ax = plt.subplots(figsize=(6, 6))
    labelled = set()
    for _, (kind, outcome, points) in episodes.items():
        colour, line, label = style_of(kind, outcome)
        xs, ys = zip(*points)
        ax.plot(xs, ys, line, color=colour, linewidth=1.2, label=None if label in labelled else label)
        ax.plot(xs[0], ys[0], "o", color=colour, markersize=3)
        labelled.add(label)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set_xlabel("x [m] (odometry)")
    ax.set_ylabel("y [m] (odometry)")
    ax.set_title(args.title or "Episodes of the session")
    if labelled:
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    fig.savefig(os.path.join(args.dir, "paths.png"), dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    ticks, units = [], []
    for row in growth:
        try:
            tick, n = int(row["tick"]), int(row["units"])
        except ValueError:
            fail("growth.csv: tick/units are not integers")
        if units:  # a step: the size holds until the next change
            ticks.append(tick)
            units.append(units[-1])
        ticks.append(tick)
        units.append(n)
    ax.plot(ticks, units, color="tab:blue")
    ax.set_xlabel("control tick")
    ax.set_ylabel("units")
    ax.set_title((args.title + ": " if args.title else "") + "network growth")
    fig.tight_layout()
    fig.savefig(os.path.join(args.dir, "growth.png"), dpi=120)
    plt.close(fig)
    print(f"episodes.py: wrote {os.path.join(args.dir, 'paths.png')} ({len(episodes)} episodes) and "
          f"{os.path.join(args.dir, 'growth.png')} ({len(growth)} changes)")


if __name__ == "__main__":
    main()
