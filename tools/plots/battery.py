#!/usr/bin/python3
"""The battery's discharge curve over a run, from the CSV battery-endurance
writes (t_s, voltage_v, current_a, charge, temperature_c, level, ...): the
pack voltage and the charge against time, with the [power] warning and
critical levels marked.

usage: battery.py CURVE.csv -o FIGURE.png [--title T] [--warning 0.25] [--critical 0.10]
"""
import argparse
import csv
import sys

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402


def fail(message):
    print(f"battery.py: {message}", file=sys.stderr)
    sys.exit(2)


def read_curve(path):
    try:
        with open(path, newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError as e:
        fail(f"{path}: {e.strerror}")
    if not rows:
        fail(f"{path}: no rows")
    for key in ("t_s", "voltage_v", "charge", "current_a"):
        if key not in rows[0]:
            fail(f"{path}: no column '{key}' (is it battery-endurance's CSV?)")
    try:
        t = [float(r["t_s"]) / 60.0 for r in rows]
        v = [float(r["voltage_v"]) for r in rows]
        q = [100.0 * float(r["charge"]) for r in rows]
        i = [float(r["current_a"]) for r in rows]
    except ValueError as e:
        fail(f"{path}: {e}")
    return t, v, q, i


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("csv")
    ap.add_argument("-o", "--output", required=True)
    ap.add_argument("--title", default="Battery discharge, simulated robot on the corridor task")
    ap.add_argument("--warning", type=float, default=0.25)
    ap.add_argument("--critical", type=float, default=0.10)
    a = ap.parse_args()
    t, v, q, i = read_curve(a.csv)
    fig, (ax_v, ax_q) = plt.subplots(2, 1, sharex=True, figsize=(8, 6))
    ax_v.plot(t, v, color="tab:blue", lw=1.2)
    ax_v.set_ylabel("pack voltage [V]")
    ax_v.grid(alpha=0.3)
    ax_i = ax_v.twinx()
    ax_i.plot(t, i, color="tab:gray", lw=0.6, alpha=0.6)
    ax_i.set_ylabel("current [A]", color="tab:gray")
    ax_q.plot(t, q, color="tab:green", lw=1.2)
    ax_q.axhline(100 * a.warning, color="tab:orange", ls="--", lw=1, label=f"warning {100 * a.warning:.0f} %")
    ax_q.axhline(100 * a.critical, color="tab:red", ls="--", lw=1, label=f"critical {100 * a.critical:.0f} %")
    ax_q.axvline(60.0, color="black", ls=":", lw=1, label="60 min")
    ax_q.set_ylabel("charge [%]")
    ax_q.set_xlabel("time [min]")
    ax_q.set_ylim(0, 105)
    ax_q.grid(alpha=0.3)
    ax_q.legend(loc="upper right")
    fig.suptitle(f"{a.title}: {t[-1]:.1f} min to critical")
    fig.tight_layout()
    fig.savefig(a.output, dpi=110)


if __name__ == "__main__":
    main()
