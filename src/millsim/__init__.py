"""millsim: first-principles simulation of tumbling grinding mills.

Layers (a lower layer never imports a higher one):

- :mod:`millsim.dem` -- the particle engine (state, contacts, walls, integrator);
- :mod:`millsim.breakage` -- ore breakage characteristics (Tavares/UFRJ, JK, Lvov-Chitalov);
- :mod:`millsim.models` -- empirical cross-checks (power models).
"""

from importlib.metadata import PackageNotFoundError, version

try:
    __version__ = version("millsim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
