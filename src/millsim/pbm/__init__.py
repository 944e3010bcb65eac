"""The microscale population balance model (MPBM): breakage from collision spectra, grate discharge, steady state.

- classes: :class:`PbmGrid` (size x fracture energy x component), :func:`sqrt2_size_edges_mm`;
- what the mill does to the ore: :class:`Stressing`, :class:`SurfaceBreakage`, :class:`Environment`;
- the rate matrices: :func:`build_operators`, :class:`OreBreakage`;
- discharge: :func:`grate_classification`, :class:`GrateDischarge`, :func:`fit_grate_discharge`,
  :func:`whiten_steady_state`, the slurry through the grate :func:`grate_slurry_flow` /
  :func:`grate_slurry_holdup`;
- the model: :class:`Feed`, :class:`PopulationBalance`, :class:`PbmTrajectory`; no steady state where the beds
  cannot break the feed: :class:`BedsOverloaded` (an InputError);
- from a DEM run: :func:`environment_from_spectra`, :class:`BedCapture`; a case's [pbm] section:
  :func:`pbm_from_case`, :func:`run_pbm` -> :class:`PbmResult` (``to_folder``); the throughput that keeps a
  DEM charge: :func:`feed_rate_for_dem_charge`; the features of the apparent breakage rates:
  :func:`breakage_rate_features`.
"""

from millsim.pbm.discharge import (GrateDischarge, fit_grate_discharge, grate_classification, grate_slurry_flow,
                                   grate_slurry_holdup, whiten_steady_state)
from millsim.pbm.from_spectra import BedCapture, environment_from_spectra
from millsim.pbm.grid import PbmGrid, sqrt2_size_edges_mm
from millsim.pbm.model import BedsOverloaded, Feed, PbmTrajectory, PopulationBalance
from millsim.pbm.operators import OreBreakage, Operators, build_operators
from millsim.pbm.result import PbmResult, breakage_rate_features
from millsim.pbm.stressing import Environment, Stressing, SurfaceBreakage
from millsim.pbm.mill import feed_rate_for_dem_charge, pbm_from_case, run_pbm  # noqa: E402  (builds on all of the above)

__all__ = [name for name in dir() if not name.startswith("_")]
