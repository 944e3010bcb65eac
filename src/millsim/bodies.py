"""The mill's bodies as the engine's particle types: grinding media (balls) and ore (rocks).

The DEM engine knows particle types by number only; the spectra, mill, run and population-balance
layers name them here.
"""

BALL = 0
ROCK = 1
BODY_TYPES = {"ball": BALL, "rock": ROCK}
BODY_NAMES = {code: name for name, code in BODY_TYPES.items()}


def body_type(name, field="kind"):
    """The particle type of a body named ``name`` ("ball" or "rock"); InputError naming ``field`` otherwise."""
    from millsim._validation import InputError

    if name not in BODY_TYPES:
        raise InputError(f"{field} = {name!r} is invalid: choose one of {sorted(BODY_TYPES)}")
    return BODY_TYPES[name]
