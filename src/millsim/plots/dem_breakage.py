"""Figures of breakage inside the DEM: the charge's size distribution, the accounts, the collisions' outcomes and
the fracture energies, over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def _passing_curve(ds, k):
    """(sizes m, cumulative % passing) of rocks, pending fragments (at the smallest size) and fines at record k."""
    rocks = ds.rock_mass_kg.values[k].sum(axis=0)  # coarse to fine
    fines = ds.fines_kg.values[k].sum(axis=0)
    pending = float(ds.pending_fragment_kg.values[k].sum())
    edges = np.concatenate([ds.size_edges_m.values, ds.fines_size_edges_m.values[1:-1]])
    mass = np.concatenate([rocks[:-1], [rocks[-1] + pending], fines[:-1]])
    total = mass.sum() + fines[-1]
    passing = 100.0 * (total - np.cumsum(mass)) / total if total > 0 else np.zeros_like(mass)
    return edges, np.concatenate([[100.0], passing])


def plot_breakage(ds, summary, folder):
    """breakage_size_distribution.png, breakage_accounts.png, breakage_collisions.png and
    breakage_fracture_energy.png of a breakage Dataset (:meth:`DemBreakage.to_dataset`), into ``folder``."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    folder = Path(folder)
    t = ds.time.values
    n = t.size
    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for k in sorted({0, n // 2, n - 1}):
        x, p = _passing_curve(ds, k)
        keep = x > 0
        ax.semilogx(1e3 * x[keep], p[keep], marker=".", label=f"t = {t[k]:.1f} s")
    q = summary["qualified_size_m"]
    ax.axvline(1e3 * q, color="0.5", ls="--", lw=0.8, label=f"qualified size {1e3 * q:g} mm")
    ax.axvline(1e3 * summary["min_fragment_size_m"], color="0.7", ls=":", lw=0.8, label="smallest DEM size")
    ax.set(xlabel="size (mm)", ylabel="cumulative % passing (rocks, fragments and fines)",
           title="size distribution of the ore in the mill")
    ax.legend(fontsize=8)
    fig.savefig(folder / "breakage_size_distribution.png", dpi=120)
    plt.close(fig)

    fig, (ax, ax2) = plt.subplots(2, 1, figsize=(6, 5), sharex=True, constrained_layout=True)
    ax.plot(t, ds.qualified_mass_kg.values, label=f"qualified (< {1e3 * q:g} mm)")
    ax.plot(t, ds.fines_kg.values.sum(axis=(1, 2)), label="fines account")
    ax.plot(t, ds.pending_fragment_kg.values.sum(axis=1), label="fragments waiting for a place")
    ax.plot(t, ds.abraded_kg.values, label="worn off by abrasion")
    ax.set(ylabel="mass (kg, simulated length)", title="breakage accounts")
    ax.legend(fontsize=8)
    err = np.maximum(ds.mass_balance_relative_error.values, 1e-17)
    ax2.semilogy(t, err, color="k", lw=1)
    ax2.set(xlabel="time (s)", ylabel="|rocks + pending + fines - in| / in", title="mass balance")
    fig.savefig(folder / "breakage_accounts.png", dpi=120)
    plt.close(fig)

    fig, axes = plt.subplots(1, ds.sizes["contact_class"], figsize=(10, 3.5), sharey=True, constrained_layout=True)
    counts = ds.collisions.values  # cumulative (time, outcome, class)
    for j, ax in enumerate(np.atleast_1d(axes)):
        for o, outcome in enumerate(ds.outcome.values):
            # rates over windows of about a tenth of the run
            step = max(1, n // 10)
            tt = t[::step]
            cc = counts[::step, o, j]
            rate = np.diff(cc) / np.maximum(np.diff(tt), 1e-12)
            if rate.size:
                ax.step(tt[1:], np.maximum(rate, 1e-3), where="pre", label=outcome)
        ax.set_yscale("log")
        ax.set(xlabel="time (s)", title=str(ds.contact_class.values[j]))
    np.atleast_1d(axes)[0].set_ylabel("collisions per second")
    np.atleast_1d(axes)[0].legend(fontsize=8)
    fig.suptitle(f"what the rocks' collisions did ({summary['breakage_events']} breakages)")
    fig.savefig(folder / "breakage_collisions.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.5), constrained_layout=True)
    e = ds.fracture_energy.values
    for k in sorted({0, n - 1}):
        ax.semilogx(e, ds.fracture_energy_count.values[k], drawstyle="steps-mid", label=f"t = {t[k]:.1f} s")
    ax.set(xlabel="specific fracture energy (J/kg)", ylabel="rocks", title="fracture energies of the charge")
    ax.legend(fontsize=8)
    fig.savefig(folder / "breakage_fracture_energy.png", dpi=120)
    plt.close(fig)
