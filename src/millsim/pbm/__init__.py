"""The microscale population balance model (MPBM): breakage from collision spectra, grate discharge, steady state.

- classes: :class:`PbmGrid` (size x fracture energy x component), :func:`sqrt2_size_edges_mm`;
- what the mill does to the ore: :class:`Stressing`, :class:`SurfaceBreakage`, :class:`Environment`;
- the rate matrices: :func:`build_operators`, :class:`OreBreakage`;
- discharge: :func:`grate_classification`, :class:`GrateDischarge`, :func:`fit_grate_discharge`,
  :func:`whiten_steady_state`;
- the model: :class:`Feed`, :class:`PopulationBalance`, :class:`PbmTrajectory`.
"""

from millsim.pbm.discharge import GrateDischarge, fit_grate_discharge, grate_classification, whiten_steady_state
from millsim.pbm.grid import PbmGrid, sqrt2_size_edges_mm
from millsim.pbm.model import Feed, PbmTrajectory, PopulationBalance
from millsim.pbm.operators import OreBreakage, Operators, build_operators
from millsim.pbm.stressing import Environment, Stressing, SurfaceBreakage

__all__ = [name for name in dir() if not name.startswith("_")]
