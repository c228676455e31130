#!/usr/bin/env python3
"""Time-series figure of one MBD-DEM vehicle run (`helica run` of a [vehicle] config, and every
run of `helica study`).

Usage: plot_vehicle.py SPEC.json PREFIX

SPEC.json (written by src/app/vehicle_figure.cpp) names the run's series.csv, the title, the
steady/averaging window, whether it was steady, the motors (series column prefixes and set
speeds) and the summary numbers. Writes PREFIX.png and PREFIX.svg: forward position and
velocity, sinkage, pitch and roll, and per motor speed, torque and power against time, with the
averaging window shaded (green when steady, orange when not), plus a panel of the summary.
"""
import json
import math
import sys

from plot_common import pyplot, save


def read_series(path, wanted):
    """Columns of a Helica time series (comment lines start with '#'), only those in `wanted`."""
    cols = {}
    header = None
    with open(path) as f:
        for line in f:
            if line.startswith("#") or not line.strip():
                continue
            fields = [x.strip() for x in line.split(",")]
            if header is None:
                header = fields
                index = [(i, h) for i, h in enumerate(header) if h in wanted]
                cols = {h: [] for _, h in index}
                continue
            for i, h in index:
                cols[h].append(float(fields[i]) if i < len(fields) else math.nan)
    missing = [w for w in wanted if w not in cols]
    return cols, missing


def main(argv):
    if len(argv) < 3:
        print("usage: plot_vehicle.py SPEC.json PREFIX", file=sys.stderr)
        return 2
    with open(argv[1]) as f:
        spec = json.load(f)
    prefix = argv[2]
    plt = pyplot("plot_vehicle.py")
    if plt is None:
        return 3

    motors = spec["motors"]
    wanted = ["time_s", "vehicle_forward_m", "vehicle_lateral_m", "vehicle_v_forward_m_s", "vehicle_sinkage_m",
              "vehicle_pitch_deg", "vehicle_roll_deg"]
    for m in motors:
        b = m["body"]
        wanted += [f"{b}_speed_rad_s", f"{b}_set_speed_rad_s", f"{b}_motor_torque_Nm", f"{b}_motor_power_W",
                   f"{b}_sinkage_m"]
    s, missing = read_series(spec["series"], wanted)
    if missing:
        print(f"plot_vehicle.py: {spec['series']} has no column(s) {', '.join(missing)}", file=sys.stderr)
        return 4
    t = s["time_s"]
    if len(t) < 2:
        print(f"plot_vehicle.py: {spec['series']} has fewer than two rows", file=sys.stderr)
        return 4

    t0, t1 = spec["window"]
    steady = bool(spec["steady"])
    shade = dict(color="tab:green" if steady else "tab:orange", alpha=0.15, lw=0)
    shade_label = "steady window (averaged)" if steady else "averaging window (NOT steady)"

    fig, axes = plt.subplots(4, 2, figsize=(11, 12), sharex=False)
    ax = axes.ravel()

    def panel(a, ylabel):
        a.axvspan(t0, t1, label=shade_label, **shade)
        a.set_xlabel("time (s)")
        a.set_ylabel(ylabel)
        a.grid(True, lw=0.3)

    panel(ax[0], "displacement (m)")
    ax[0].plot(t, s["vehicle_forward_m"], label="forward")
    ax[0].plot(t, s["vehicle_lateral_m"], "--", label="lateral")
    ax[0].set_title("position", fontsize=9)

    panel(ax[1], "forward velocity (m/s)")
    ax[1].plot(t, s["vehicle_v_forward_m_s"], lw=0.8, label="chassis")
    v = spec.get("velocity_m_s")
    if v is not None and math.isfinite(v):
        ax[1].plot([t0, t1], [v, v], "k-", lw=1.5, label=f"fit of position: {v:.4g} m/s")
    vns = spec.get("no_slip_velocity_m_s")
    if vns is not None and math.isfinite(vns):
        ax[1].axhline(vns, color="k", ls=":", lw=1, label=f"no slip: {vns:.4g} m/s")
    ax[1].set_title("velocity", fontsize=9)

    panel(ax[2], "sinkage (mm)")
    ax[2].plot(t, [1000 * x for x in s["vehicle_sinkage_m"]], "k-", label="mean of motor bodies")
    for m in motors:
        ax[2].plot(t, [1000 * x for x in s[f"{m['body']}_sinkage_m"]], lw=0.7, label=m["body"])
    ax[2].set_title("sinkage below the undisturbed surface", fontsize=9)

    panel(ax[3], "angle (deg)")
    ax[3].plot(t, s["vehicle_pitch_deg"], label="pitch (nose up)")
    ax[3].plot(t, s["vehicle_roll_deg"], label="roll (left up)")
    ax[3].set_title("attitude", fontsize=9)

    panel(ax[4], "joint speed (rad/s)")
    for m in motors:
        line, = ax[4].plot(t, s[f"{m['body']}_speed_rad_s"], lw=0.8, label=m["body"])
        ax[4].plot(t, s[f"{m['body']}_set_speed_rad_s"], ls="--", lw=0.8, color=line.get_color(),
                   label=f"{m['body']} set")
    ax[4].set_title("motor speed", fontsize=9)

    panel(ax[5], "torque (N m)")
    for m in motors:
        ax[5].plot(t, s[f"{m['body']}_motor_torque_Nm"], lw=0.8, label=m["body"])
    ax[5].set_title("motor torque", fontsize=9)

    panel(ax[6], "power (W)")
    total = [0.0] * len(t)
    for m in motors:
        p = s[f"{m['body']}_motor_power_W"]
        total = [a + b for a, b in zip(total, p)]
        ax[6].plot(t, p, lw=0.8, label=m["body"])
    if len(motors) > 1:
        ax[6].plot(t, total, "k-", lw=0.8, label="total")
    ax[6].set_title("motor power (torque x joint speed)", fontsize=9)

    for a in ax[:7]:
        a.legend(fontsize=6, loc="best")
    ax[7].axis("off")
    lines = [spec.get("title", "")] + spec.get("summary_lines", [])
    ax[7].text(0.0, 1.0, "\n".join(lines), va="top", ha="left", fontsize=8, family="monospace",
               transform=ax[7].transAxes, wrap=True)
    fig.suptitle(spec.get("title", ""), fontsize=10)
    fig.tight_layout()
    save(fig, prefix, dpi=110)
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv))
