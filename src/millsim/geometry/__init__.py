"""Mill geometry: liner profiles and drum meshes, handed to the DEM as walls."""

from millsim.geometry.liners import (
    cone_end_mesh,
    lifter_liner_mesh,
    lifter_liner_profile,
    profile_mesh,
    wave_liner_profile,
)

__all__ = ["cone_end_mesh", "lifter_liner_mesh", "lifter_liner_profile", "profile_mesh", "wave_liner_profile"]
