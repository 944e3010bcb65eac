"""Figures of collision energy spectra (Tavares & Carvalho Figures 5 and 6, Lvov & Chitalov 2021 Figure 13)."""

from __future__ import annotations

import numpy as np


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def plot_cumulative_spectra(runs, path, measure="total", contact_class=None, specific=False):
    """Cumulative collision frequency against energy, one line per run (Tavares & Carvalho Figure 5).

    runs: {label: spectra Dataset}. contact_class None sums every class. With 95 % bands from the
    batch standard errors when there are several batches.
    """
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    y_min, e_span = np.inf, [np.inf, 0.0]
    for label, ds in runs.items():
        cf = ds.cumulative_frequency.sel(measure=measure)
        se = ds.cumulative_frequency_stderr.sel(measure=measure)
        if contact_class is None:
            y, s = cf.sum("contact_class"), np.sqrt((se**2).sum("contact_class"))
        else:
            y, s = cf.sel(contact_class=contact_class), se.sel(contact_class=contact_class)
        e = ds.energy_j.values
        keep = y.values > 0
        line, = ax.loglog(e[keep], y.values[keep], label=label)
        if np.any(keep):
            y_min = min(y_min, y.values[keep].min())
            e_span = [min(e_span[0], e[keep][0]), max(e_span[1], e[keep][-1])]
        if np.any(np.isfinite(s.values[keep])):
            # a band never below a tenth of the line, so that a thin tail does not stretch the axis
            lo = np.maximum(y.values - 1.96 * s.values, 0.1 * y.values)
            ax.fill_between(e[keep], lo[keep], (y.values + 1.96 * s.values)[keep], color=line.get_color(), alpha=0.2,
                            lw=0)
    if np.isfinite(y_min):
        ax.set_ylim(bottom=0.1 * y_min)
        ax.set_xlim(e_span[0] / 2, e_span[1] * 2)
    what = "all classes" if contact_class is None else contact_class
    ax.set(xlabel=f"{measure} energy per collision E (J)", ylabel="collisions per second with energy >= E",
           title=f"collision energy spectra ({what})")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_class_spectra(ds, path, measure="total"):
    """Cumulative frequency and the energy-weighted spectrum (W per bin) of every class of one run."""
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(11, 4), constrained_layout=True)
    e = ds.energy_j.values
    centres = np.sqrt(ds.energy_bin_low_j.values[1:-1] * ds.energy_bin_high_j.values[1:-1])
    for c in ds.contact_class.values:
        y = ds.cumulative_frequency.sel(contact_class=c, measure=measure).values
        if not np.any(y > 0):
            continue
        a1.loglog(e[y > 0], y[y > 0], label=str(c))
        w = ds.dissipation_rate.sel(contact_class=c, measure=measure).values[1:-1]
        a2.semilogx(centres, w, label=str(c))
    a1.set(xlabel=f"{measure} energy per collision E (J)", ylabel="collisions per second with energy >= E",
           title="cumulative collision frequency")
    a2.set(xlabel=f"{measure} energy per collision (J)", ylabel="energy per second in the bin (W)",
           title="energy-weighted spectrum")
    counts = ds.collision_count.sel(measure=measure).sum("contact_class").values[1:-1]
    if np.any(counts > 0):
        nz = np.flatnonzero(counts)
        lo, hi = ds.energy_bin_low_j.values[1:-1][nz[0]], ds.energy_bin_high_j.values[1:-1][nz[-1]]
        for a in (a1, a2):
            a.set_xlim(lo / 2, hi * 2)
    for a in (a1, a2):
        a.grid(True, which="both", alpha=0.3)
        a.legend(fontsize=8)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_run_comparison(runs, path, quantile=0.8, measure="total"):
    """Net power, collision frequency and the E80 of several runs side by side (Tavares & Carvalho Figure 6)."""
    plt = _plt()
    labels = list(runs)
    power = [runs[k].attrs["net_power_w"] for k in labels]
    freq = [float(runs[k].collision_frequency.sum()) for k in labels]
    e80 = []
    for k in labels:
        ds = runs[k]
        from millsim.spectra.spectra import binned_quantile

        counts = ds.collision_count.sel(measure=measure).sum("contact_class").values
        e80.append(float(binned_quantile(counts, ds.energy_j.values, quantile)))
    fig, axes = plt.subplots(3, 1, figsize=(5, 7), sharex=True, constrained_layout=True)
    for ax, values, label in zip(axes, (power, freq, e80),
                                 ("net power (W)", "collisions per second", f"E{int(100 * quantile)} (J)")):
        ax.bar(labels, values, color="C0")
        ax.set_ylabel(label)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_specific_power(ds, path, kind="rock", measure="total", component=0):
    """Cumulative specific power W_s(j) against specific energy per size class (Lvov & Chitalov 2021 Figure 13)."""
    plt = _plt()
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    e = ds.specific_energy_j_per_kg.values
    ws = ds.specific_power_cumulative.sel(kind=kind, measure=measure, component=component)
    plotted = False
    for sc in ds.size_class.values:
        y = ws.sel(size_class=sc).values
        ok = np.isfinite(y) & (y > 0)
        if np.any(ok):
            ax.loglog(e[ok], y[ok], label=str(sc))
            plotted = True
    ax.set(xlabel="specific energy per collision e (J/kg)", ylabel="W_s: specific power with energy >= e (W/kg)",
           title=f"cumulative specific power by size class ({kind})")
    ax.grid(True, which="both", alpha=0.3)
    if plotted:
        ax.legend(fontsize=7, ncol=2)
    fig.savefig(path, dpi=120)
    plt.close(fig)
