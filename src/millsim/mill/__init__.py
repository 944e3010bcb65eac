"""Mills built on the DEM engine: geometry, charge, rotation and power (first pieces; issue 3 grows it)."""

from millsim.mill.drum import DrumSlice, PowerLogger, critical_speed

__all__ = ["DrumSlice", "PowerLogger", "critical_speed"]
