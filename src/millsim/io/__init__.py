"""Output for other tools: ParaView frames (VTK, ``.pvd`` time series)."""

from millsim.io.vtk import VTKFrameWriter

__all__ = ["VTKFrameWriter"]
