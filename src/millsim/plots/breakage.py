"""Figures of breakage characterisation: P(E) per size, t10 against energy, E50 against size (Tavares & Carvalho Fig. 7)."""

from __future__ import annotations

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from millsim.breakage.fitting import e50_by_size  # noqa: E402


def plot_fracture_energy_fit(fit, size_mm, energy, broken=None, t10_data=None, t10_fit=None):
    """Three panels: P(E) data and fitted curves per size; E50 against size; t10 against E/E50b.

    ``fit``: result of :func:`millsim.breakage.fit_fracture_energy`; ``size_mm``, ``energy`` and
    ``broken`` are the data it was fitted to. ``t10_data`` = (E/E50b, t10 %) and ``t10_fit`` (a
    :func:`fit_t10_tavares` result) add the third panel.
    """
    sizes = np.asarray(size_mm, float)
    energies = np.asarray(energy, float)
    dist = fit.distribution
    ncols = 3 if t10_data is not None else 2
    fig, axes = plt.subplots(1, ncols, figsize=(4.5 * ncols, 4.0), constrained_layout=True)
    e_grid = np.geomspace(energies.min() / 3, energies.max() * 3, 300)
    for k, d in enumerate(np.unique(sizes)):
        color = f"C{k % 10}"
        sel = sizes == d
        if broken is None:
            e_sorted = np.sort(energies[sel])
            axes[0].plot(e_sorted, (np.arange(e_sorted.size) + 0.5) / e_sorted.size, "o", ms=3, color=color)
        axes[0].plot(e_grid, dist.probability(e_grid, d), "-", color=color, label=f"{d:g} mm")
    axes[0].set(xscale="log", xlabel="specific energy E (J/kg)", ylabel="P(E): fraction broken", ylim=(0, 1))
    axes[0].legend(fontsize=7)
    per_size = e50_by_size(sizes, energies, broken)
    d_data = np.array(sorted(per_size))
    axes[1].plot(d_data, [per_size[d][0] for d in d_data], "o", label="per-size ML median")
    d_grid = np.geomspace(d_data.min() / 2, d_data.max() * 2, 200)
    p = fit.params
    axes[1].plot(d_grid, dist.median(d_grid), "-",
                 label=f"E_inf={p['e_inf']:.3g} J/kg, d0={p['d0_mm']:.3g} mm, phi={p['phi']:.3g}")
    axes[1].set(xscale="log", yscale="log", xlabel="particle size d (mm)", ylabel="E50 (J/kg)")
    axes[1].legend(fontsize=7)
    if t10_data is not None:
        x, y = (np.asarray(v, float) for v in t10_data)
        axes[2].plot(x, y, "o", label="data")
        if t10_fit is not None:
            xg = np.linspace(0, x.max() * 1.2, 200)
            a, b = t10_fit["A"], t10_fit["b_prime"]
            axes[2].plot(xg, a * (1 - np.exp(-b * xg)), "-", label=f"A={a:.3g}, b'={b:.3g}")
        axes[2].set(xlabel="E / E50b (-)", ylabel="t10 (%)")
        axes[2].legend(fontsize=7)
    return fig
