"""millsim: first-principles simulation of tumbling grinding mills.

Layers (a lower layer never imports a higher one):

- :mod:`millsim.dem` -- the particle engine (state, contacts, walls, integrator);
- :mod:`millsim.breakage` -- ore breakage characteristics (Tavares/UFRJ, JK, Lvov-Chitalov);
- :mod:`millsim.models` -- empirical cross-checks (power models).
"""

import os
from importlib.metadata import PackageNotFoundError, version

import numba

# The step loop launches several short parallel kernels per step. Under the TBB layer their launch
# cost grows with the number of launches (a 125-particle box slowed 100x over 2000 steps); OpenMP
# and the workqueue do not. Prefer OpenMP unless the user chose a layer.
if "NUMBA_THREADING_LAYER" not in os.environ and "NUMBA_THREADING_LAYER_PRIORITY" not in os.environ:
    numba.config.THREADING_LAYER_PRIORITY = ["omp", "workqueue", "tbb"]

try:
    __version__ = version("millsim")
except PackageNotFoundError:  # running from a source tree without installation
    __version__ = "0.0.0+unknown"

__all__ = ["__version__"]
