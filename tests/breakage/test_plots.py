import numpy as np

from millsim.breakage import FractureEnergyDistribution, fit_fracture_energy, fit_t10_tavares, t10_tavares
from millsim.plots.breakage import plot_fracture_energy_fit


def test_fit_figure_is_written(tmp_path):
    dist = FractureEnergyDistribution(44.9, 4.3, 1.28, 0.46)
    sizes = np.repeat([2.0, 8.0, 32.0], 60)
    energies = dist.sample(sizes, rng=1)
    fit = fit_fracture_energy(sizes, energies)
    x = np.geomspace(1, 30, 8)
    y = t10_tavares(x, 1.0, 60.4, 0.051)
    fig = plot_fracture_energy_fit(fit, sizes, energies, t10_data=(x, y), t10_fit=fit_t10_tavares(x, y))
    out = tmp_path / "fit.png"
    fig.savefig(out, dpi=60)
    assert len(fig.axes) == 3
    assert out.stat().st_size > 10_000
