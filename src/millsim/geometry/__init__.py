"""Mill geometry: liner profiles and drum meshes, handed to the DEM as walls."""

from millsim.geometry.liners import lifter_liner_mesh, lifter_liner_profile

__all__ = ["lifter_liner_mesh", "lifter_liner_profile"]
