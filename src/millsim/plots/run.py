"""The figures of a mill run's results folder: power trace, charge snapshots, charge shape, velocity field, spectra."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def plot_run(result, folder):
    """power_trace.png, charge_snapshot.png (by speed), charge_kind.png, charge_shape.png (against Morrell),
    velocity_field.png and energy_spectra.png of a :class:`~millsim.run.RunResult`, into ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from millsim.case.build import liner_profile
    from millsim.plots.spectra import plot_class_spectra

    folder = Path(folder)
    case, snap, checks = result.case, result.snapshot, result.summary.model_cross_checks
    toe_shoulder = result.toe_shoulder_rad
    power = result.power
    fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
    ax.plot(power.time.values, power.net_power_w.values, lw=1)
    ax.axvline(result.averaging_started_s, color="0.5", ls="--", lw=0.8, label="averaging starts")
    ax.set(xlabel="time (s)", ylabel="net power of the simulated length (W)", title="power trace")
    ax.legend()
    fig.savefig(folder / "power_trace.png", dpi=120)
    plt.close(fig)
    r = case.mill.diameter / 2
    mirror = -1.0 if case.operation.direction == "clockwise" else 1.0

    def ray(ax, angle, label, style):
        if np.isfinite(angle):
            a = angle if mirror > 0 else np.pi - angle
            ax.plot([0, r * np.cos(a)], [0, r * np.sin(a)], style, lw=1, label=label)

    def outline(ax):
        if case.liner.type in ("lifters", "wave"):
            c, s_ = np.cos(snap.liner_angle_rad), np.sin(snap.liner_angle_rad)
            prof = liner_profile(case) @ np.array([[c, s_], [-s_, c]])
            ax.fill(np.r_[prof[:, 0], prof[0, 0]], np.r_[prof[:, 1], prof[0, 1]], fill=False, ec="k", lw=1)
        else:
            ax.add_patch(plt.Circle((0, 0), r, fill=False, ec="k", lw=1))
        ax.set_aspect("equal")
        ax.set(xlabel="x (m)", ylabel="y (m)", xlim=(-1.05 * r, 1.05 * r), ylim=(-1.05 * r, 1.05 * r))

    speed = np.linalg.norm(snap.velocity, axis=1)
    size = 3e4 * (snap.radius / r) ** 2 * (0.3 if snap.radius.size > 20000 else 1.0)
    for name, colour, label in (("charge_snapshot", speed, "speed (m/s)"), ("charge_kind", snap.kind == 0, None)):
        fig, ax = plt.subplots(figsize=(5, 5), constrained_layout=True)
        order = np.argsort(snap.position[:, 2])  # the near end on top
        x, y = snap.position[order, 0], snap.position[order, 1]
        if label:
            sc = ax.scatter(x, y, c=colour[order], s=size[order], cmap="viridis", lw=0)
            fig.colorbar(sc, ax=ax, label=label, shrink=0.8)
        else:
            ax.scatter(x, y, s=size[order], lw=0, c=np.where(colour[order], "#4c72b0", "#c44e52"))
            ax.scatter([], [], c="#4c72b0", label="balls")
            ax.scatter([], [], c="#c44e52", label="rocks")
            ax.legend(loc="upper left", fontsize=8)
        outline(ax)
        for angle in toe_shoulder:
            ray(ax, angle, None, "r--")
        ax.set_title(f"charge at t = {snap.time_s:.2f} s" + (", coloured by speed" if label else ", by kind"))
        fig.savefig(folder / f"{name}.png", dpi=120)
        plt.close(fig)
    # charge shape: the mean solids fraction, DEM toe and shoulder, Morrell's charge shape
    vf = result.velocity_field
    c = vf.x.values
    h = c[1] - c[0]
    e = np.r_[c - h / 2, c[-1] + h / 2]
    solids = vf.solids_fraction.values
    fig, ax = plt.subplots(figsize=(5.5, 5), constrained_layout=True)
    im = ax.pcolormesh(e, e, solids, cmap="Greys", vmin=0, vmax=0.7, shading="flat")
    fig.colorbar(im, ax=ax, label="mean solids fraction", shrink=0.8)
    outline(ax)
    ray(ax, toe_shoulder[0], "DEM toe / shoulder", "r-")
    ray(ax, toe_shoulder[1], None, "r-")
    toe_m, sh_m = np.radians(checks["morrell_toe_deg"]), np.radians(checks["morrell_shoulder_deg"])
    ray(ax, toe_m, "Morrell toe / shoulder", "b--")
    ray(ax, sh_m, None, "b--")
    arc = np.linspace(toe_m, sh_m + 2 * np.pi, 100)
    arc = arc if mirror > 0 else np.pi - arc
    ri = checks["morrell_inner_radius_m"]
    ax.plot(ri * np.cos(arc), ri * np.sin(arc), "b:", lw=1, label="Morrell inner charge surface")
    ax.legend(loc="upper left", fontsize=7)
    ax.set_title("charge shape: DEM (mean) against Morrell (1996)")
    fig.savefig(folder / "charge_shape.png", dpi=120)
    plt.close(fig)
    # mean velocity field
    fig, ax = plt.subplots(figsize=(5.5, 5), constrained_layout=True)
    vx, vy = vf.velocity_x.values, vf.velocity_y.values
    xx, yy = np.meshgrid(c, c)
    keep = solids > 0.02
    sp = np.hypot(vx, vy)
    q = ax.quiver(xx[keep], yy[keep], vx[keep], vy[keep], sp[keep], cmap="viridis", angles="xy")
    fig.colorbar(q, ax=ax, label="mean speed (m/s)", shrink=0.8)
    outline(ax)
    ax.set_title("mean velocity of the charge")
    fig.savefig(folder / "velocity_field.png", dpi=120)
    plt.close(fig)
    plot_class_spectra(result.spectra, folder / "energy_spectra.png")
    if result.breakage is not None:
        from millsim.plots.dem_breakage import plot_breakage

        plot_breakage(result.breakage, result.breakage_summary, folder)
