#!/usr/bin/python3
"""Growth of the network during training: units against the training samples
(ticks on which obms trained the network), from obms's SQLite log (the
samples table records, per tick, whether the learner was trained and the unit
count after it). Several logs can be drawn in one figure, one line each.

usage: growth.py LABEL=DB.sqlite [LABEL=DB.sqlite ...] -o FIGURE.png [--title T]
"""
import argparse
import sqlite3
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def fail(message):
    print(f"growth.py: {message}", file=sys.stderr)
    sys.exit(2)


def growth_from_db(path):
    """(samples, units) after every trained tick, in recording order, and the
    indices where a demonstration (teleop) span turns into corrections."""
    try:
        con = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
        rows = con.execute(
            "SELECT mode, learning, units FROM samples ORDER BY session_id, tick").fetchall()
    except sqlite3.Error as e:
        fail(f"{path}: cannot read the samples table: {e}")
    samples, units, first_correction = [], [], None
    n = 0
    for mode, learning, u in rows:
        if not learning:
            continue
        n += 1
        if mode != "teleop" and first_correction is None:
            first_correction = n
        samples.append(n)
        units.append(u)
    if not samples:
        fail(f"{path}: no trained samples recorded (was obms run with --db and learning on?)")
    return samples, units, first_correction


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("logs", nargs="+", help="LABEL=DB.sqlite")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--title", default="Growth of the RBF network during training (paper preset)")
    args = ap.parse_args()
    fig, ax = plt.subplots(figsize=(7, 4.5))
    for item in args.logs:
        if "=" not in item:
            fail(f"'{item}': expected LABEL=DB.sqlite")
        label, path = item.split("=", 1)
        samples, units, first_correction = growth_from_db(path)
        line, = ax.plot(samples, units, label=f"{label} ({units[-1]} units)")
        if first_correction is not None:
            ax.axvline(first_correction, color=line.get_color(), linestyle=":", linewidth=0.8)
    ax.set_xlabel("training samples (control ticks learned, 20 Hz)")
    ax.set_ylabel("units (hidden RBF units)")
    ax.set_title(args.title, fontsize=10)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, title="dotted: corrections (interventions) begin", title_fontsize=7)
    fig.tight_layout()
    fig.savefig(args.output, dpi=120)
    print(args.output)


if __name__ == "__main__":
    main()
