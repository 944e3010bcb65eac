"""Breakage inside the DEM: per-rock fracture energy and damage, replacement by fragments, abrasion, fines.

:class:`DemBreakage` attaches to a :class:`~millsim.dem.Simulation`; :class:`BreakageSettings` and
:class:`MaterialBreakage` say what it does. The laws are the breakage library's (fracture energy, damage, t10,
progeny, energy split); this package applies them to the collisions the engine reports.
"""

from millsim.breakage.in_dem.dem_breakage import CONTACT_CLASSES, OUTCOMES, DemBreakage
from millsim.breakage.in_dem.fines import FinesAccount, fines_size_edges
from millsim.breakage.in_dem.fragments import breakage_t10, fragment_velocities, place_fragments
from millsim.breakage.in_dem.settings import BreakageSettings, MaterialBreakage

__all__ = ["BreakageSettings", "CONTACT_CLASSES", "DemBreakage", "FinesAccount", "MaterialBreakage", "OUTCOMES",
           "breakage_t10", "fines_size_edges", "fragment_velocities", "place_fragments"]
