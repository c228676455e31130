"""Shared pieces of Helica's plot scripts (plot_scaling.py, plot_vehicle.py): matplotlib without a
display, and PNG + SVG written to a temporary name and renamed, like every Helica output."""
import os
import sys


def pyplot(script):
    """matplotlib.pyplot on the Agg backend, or None (with the reason on stderr) when missing."""
    try:
        import matplotlib
        matplotlib.use("Agg")  # files only; no display on build machines
        import matplotlib.pyplot as plt
    except ImportError as e:
        print(f"{script}: matplotlib is not available ({e}); on Debian: apt install python3-matplotlib",
              file=sys.stderr)
        return None
    return plt


def save(fig, prefix, dpi=150):
    """PREFIX.png and PREFIX.svg; readers never see half a figure."""
    for ext, opts in (("png", {"dpi": dpi}), ("svg", {})):
        tmp = f"{prefix}.{ext}.tmp"
        fig.savefig(tmp, format=ext, **opts)
        os.replace(tmp, f"{prefix}.{ext}")
