#!/usr/bin/env python3
"""Predicted-versus-actual figure for `helica scale compare`.

Reads the CSV written by the C++ command (columns: quantity, label, predicted, actual, unit, and
optionally predicted_error, actual_error) and writes PREFIX.png and PREFIX.svg: one panel per
quantity (power, velocity), each point one speed, with the perfect-prediction line y = x and
dotted +-10 % lines for reference; error columns, where given, are drawn as error bars
(`helica study` with replicates: the standard errors of the means).
"""
import csv
import sys

from plot_common import pyplot, save


def number(text):
    """A CSV cell as a float; 0 for an empty or missing one (no error bar)."""
    try:
        return float(text) if text else 0.0
    except ValueError:
        return 0.0


def main(argv):
    if len(argv) < 3:
        print("usage: plot_scaling.py DATA.csv PREFIX [TITLE]", file=sys.stderr)
        return 2
    data_path, prefix = argv[1], argv[2]
    title = argv[3] if len(argv) > 3 else ""
    plt = pyplot("plot_scaling.py")
    if plt is None:
        return 3

    panels = {}
    with open(data_path, newline="") as f:
        for row in csv.DictReader(f):
            panels.setdefault(row["quantity"], {"unit": row["unit"], "points": []})
            panels[row["quantity"]]["points"].append(
                (float(row["predicted"]), float(row["actual"]), row["label"],
                 number(row.get("predicted_error")), number(row.get("actual_error"))))
    if not panels:
        print(f"plot_scaling.py: {data_path} has no points", file=sys.stderr)
        return 4

    fig, axes = plt.subplots(1, len(panels), figsize=(5.2 * len(panels), 4.8), squeeze=False)
    for ax, (name, panel) in zip(axes[0], panels.items()):
        pred = [p[0] for p in panel["points"]]
        act = [p[1] for p in panel["points"]]
        # The axes hold the points with their error bars.
        tops = [p[0] + p[3] for p in panel["points"]] + [p[1] + p[4] for p in panel["points"]]
        bottoms = [p[0] - p[3] for p in panel["points"]] + [p[1] - p[4] for p in panel["points"]]
        hi = max(tops) * 1.1
        lo = min(0.0, min(bottoms))
        ax.plot([lo, hi], [lo, hi], "k-", lw=1, label="perfect prediction")
        ax.plot([lo, hi], [lo * 1.1, hi * 1.1], "k:", lw=0.8, label="±10 %")
        ax.plot([lo, hi], [lo * 0.9, hi * 0.9], "k:", lw=0.8)
        ax.scatter(pred, act, s=28, zorder=3, label="companion (one point per speed)")
        if any(p[3] > 0 or p[4] > 0 for p in panel["points"]):
            ax.errorbar(pred, act, xerr=[p[3] for p in panel["points"]], yerr=[p[4] for p in panel["points"]],
                        fmt="none", ecolor="C0", elinewidth=0.8, capsize=2, zorder=2,
                        label="standard error over replicates")
        for x, y, label, *_ in panel["points"]:
            ax.annotate(label, (x, y), textcoords="offset points", xytext=(4, -10), fontsize=7)
        ax.set_xlim(lo, hi)
        ax.set_ylim(lo, hi)
        ax.set_aspect("equal")
        ax.set_xlabel(f"predicted {name} ({panel['unit']})")
        ax.set_ylabel(f"actual {name} ({panel['unit']})")
        ax.grid(True, lw=0.3)
        ax.legend(fontsize=7, loc="upper left")
    if title:
        fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    save(fig, prefix)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
