"""ParaView frames: the files parse as VTK XML, hold every particle and triangle, and form one series."""

import math
import xml.etree.ElementTree as ET

import numpy as np
import pytest

from millsim.io import VTKFrameWriter
from millsim.mill import DrumSlice


def test_frames_of_a_turning_drum(tmp_path):
    case = DrumSlice(diameter=0.2, length=0.04, n_lifters=8, lifter_height=0.01, lifter_width=0.01,
                     ball_diameter=0.01)
    sim = case.build()
    case.start_rotation(sim)
    writer = sim.attach(VTKFrameWriter(tmp_path / "vtk"), every=0.05)
    sim.run(0.151)
    assert len(writer.frames) == 3
    pvd = ET.parse(tmp_path / "vtk" / "particles.pvd").getroot()
    sets = pvd.find("Collection").findall("DataSet")
    assert [float(d.get("timestep")) for d in sets] == pytest.approx([0.05, 0.10, 0.15], abs=1e-4)
    for d in sets:
        assert (tmp_path / "vtk" / d.get("file")).exists()
    # the binary .vtu files start with their XML header: point and cell counts
    head = (tmp_path / "vtk" / "particles_00002.vtu").read_bytes()[:2000].decode("latin1")
    assert f'NumberOfPoints="{len(sim.state)}"' in head
    n_tri = len(sim.walls[0].faces)
    walls = (tmp_path / "vtk" / "walls_00002.vtu").read_bytes()[:2000].decode("latin1")
    assert f'NumberOfCells="{n_tri}"' in walls
    assert ET.parse(tmp_path / "vtk" / "walls.pvd").getroot().find("Collection") is not None


def test_liner_is_written_where_it_has_turned():
    from millsim.io.vtk import _rotate

    p = _rotate([[1.0, 0.0, 0.5]], np.zeros(3), [0, 0, 1], math.pi / 2)
    np.testing.assert_allclose(p, [[0.0, 1.0, 0.5]], atol=1e-15)


def test_bad_frame_limit(tmp_path):
    from millsim._validation import InputError

    with pytest.raises(InputError, match="max_frames"):
        VTKFrameWriter(tmp_path, max_frames=0)
