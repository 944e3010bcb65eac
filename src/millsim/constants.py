"""Physical constants used across millsim (SI)."""

# Gravitational acceleration, m/s2. 9.81 rather than the standard 9.80665 because the mill-power literature
# (Morrell 1996, Austin 1990, Bond 1961) and the LIGGGHTS bench decks use it; the DEM and the empirical
# models must agree on it.
G = 9.81
