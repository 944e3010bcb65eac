"""Stressing events: how often the material of each class is stressed, and with what specific energy.

This is what the DEM hands the population balance, once the collision spectra have been turned into
stressing of particles (:mod:`millsim.pbm.from_spectra`). Two kinds of capture (Tavares & Carvalho 2009;
Carvalho & Tavares 2013):

- ``body``: a DEM-size rock is stressed as a whole, by its own collisions with balls, rocks and liner.
  The rate is per unit mass of the class and does not depend on the rest of the hold-up: a class with
  N_i rocks, whose rocks take f_(i,l) collisions per second in specific-energy bin l, has
  rate_(i,l) = f_(i,l) / N_i (1/s).
- ``bed``: sub-DEM particles are captured between two colliding bodies; a collision captures a mass
  m_c,i of particles of size x_i, drawn from the sub-DEM hold-up W in proportion to its composition,
  so the share of class i stressed per second is lambda_l m_c,i / W. ``rate`` then holds
  lambda_l m_c,i (kg/s) and the population balance divides it by the current W.

Energies are per unit mass of the stressed material, J/kg.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from millsim._validation import InputError

CAPTURES = ("body", "bed")


@dataclass(frozen=True)
class Stressing:
    """Stressing of each (component, size) class in L energy bins.

    rate: (n_components, n_sizes, L); 1/s for ``body`` capture, kg/s (lambda m_c) for ``bed`` capture.
    specific_energy_j_per_kg: (n_components, n_sizes, L), the energy each stressed kilogram takes.
    name: the mechanism (for example "ball-ball bed" or "rock impact"), used in reports.
    """

    capture: str
    rate: np.ndarray
    specific_energy_j_per_kg: np.ndarray
    name: str = ""

    def __post_init__(self):
        if self.capture not in CAPTURES:
            raise InputError(f"capture = {self.capture!r} is invalid: choose one of {list(CAPTURES)}")
        rate = np.asarray(self.rate, float)
        energy = np.asarray(self.specific_energy_j_per_kg, float)
        if rate.ndim != 3 or rate.shape != energy.shape:
            raise InputError(f"stressing {self.name!r}: rate {rate.shape} and specific energy {energy.shape} must be "
                             "arrays of the same shape (components, sizes, energy bins)")
        if not np.all(np.isfinite(rate)) or np.any(rate < 0):
            raise InputError(f"stressing {self.name!r}: rates must be finite and >= 0")
        if not np.all(np.isfinite(energy)) or np.any(energy < 0):
            raise InputError(f"stressing {self.name!r}: specific energies must be finite and >= 0 (J/kg)")
        object.__setattr__(self, "rate", rate)
        object.__setattr__(self, "specific_energy_j_per_kg", energy)

    def scaled(self, factor):
        """The same energies at ``factor`` times the rate (collision frequency)."""
        return Stressing(self.capture, self.rate * float(factor), self.specific_energy_j_per_kg, self.name)


@dataclass(frozen=True)
class SurfaceBreakage:
    """Abrasion: the share of each (component, size) class's mass worn off its surface per second, 1/s.

    From the shear energy the class dissipates (k_a times its specific shear power, Carvalho & Tavares
    2013) or given directly. The worn material reports below a tenth of the parent size
    (:func:`millsim.breakage.abrasion_appearance`).
    """

    rate: np.ndarray
    name: str = "surface"
    gaudin_schuhmann_slope: float = 1.0

    def __post_init__(self):
        rate = np.asarray(self.rate, float)
        if rate.ndim != 2 or not np.all(np.isfinite(rate)) or np.any(rate < 0):
            raise InputError("surface breakage rate must be a finite (components, sizes) array >= 0 (1/s)")
        object.__setattr__(self, "rate", rate)


@dataclass(frozen=True)
class Environment:
    """Everything the mill does to the ore while the spectra hold: stressing events and abrasion."""

    stressing: tuple = ()
    surface: SurfaceBreakage | None = None
    source: dict = field(default_factory=dict)

    def check(self, grid):
        for s in self.stressing:
            if s.rate.shape[:2] != (grid.n_components, grid.n_sizes):
                raise InputError(f"stressing {s.name!r} covers {s.rate.shape[:2]} (components, sizes); the grid has "
                                 f"{(grid.n_components, grid.n_sizes)}")
        if self.surface is not None and self.surface.rate.shape != (grid.n_components, grid.n_sizes):
            raise InputError(f"surface breakage covers {self.surface.rate.shape} (components, sizes); the grid has "
                             f"{(grid.n_components, grid.n_sizes)}")

    def scaled(self, factor):
        """Every rate times ``factor``: the same energies, more (or fewer) collisions per second."""
        surface = None if self.surface is None else SurfaceBreakage(self.surface.rate * float(factor),
                                                                    self.surface.name,
                                                                    self.surface.gaudin_schuhmann_slope)
        return Environment(tuple(s.scaled(factor) for s in self.stressing), surface, dict(self.source))
