"""3D walls under a thin sheet (issue 33's street, issue 32's walls): a block of water dropped on a street bed
spreads into a sheet one to three particles deep. With DBC walls (street-site's) and with mDBC walls whose
velocity is mirrored (slip = "no_slip", English et al. 2022) no particle passes through the bed, on a plate and
on a DEM terrain; mDBC's default slip = "zero" lets some through at the same Δl (measured with
benchmarks/thin_sheet_walls.py, docs/sites.md: a record, not asserted)."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from rasterio.transform import Affine

from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.particles import KIND_FLUID
from floodsph.simulation import Simulation

DX, Z_BED = 0.1, 0.2

CASE = """[case]
name = "sheet"

[domain]
min = [0.0, 0.0, -0.6]
max = [4.0, 4.0, 1.2]
on_exit = "remove"

[particles]
dx = {dx}

[time]
t_end = 1.5
output_interval = 0.25

[output]
vtk = false
hdf5 = false

[walls]
{walls}

[[fluid]]
shape = "box"
min = [1.5, 1.5, 0.5]
max = [2.5, 2.5, 0.8]

{bed}
"""

PLATE = f"""[[wall]]
shape = "plate"
min = [0.0, 0.0]
max = [4.0, 4.0]
z = {Z_BED}
"""

TERRAIN = """[[wall]]
shape = "terrain"
file = "bed.tif"
"""


def _lowest_fluid_above_bed(tmp_path, bed: str, walls: str) -> list[float]:
    path = tmp_path / "sheet.toml"
    path.write_text(CASE.format(dx=DX, bed=bed, walls=walls))
    lowest = []

    def record(index, time, p):
        f = p.kind[: p.n] == KIND_FLUID
        lowest.append(float(p.pos[: p.n][f, 2].min()) - Z_BED if f.any() else np.inf)

    Simulation(build_case(load_case_config(path)), on_frame=[record]).run()
    return lowest


@pytest.mark.long
@pytest.mark.parametrize("walls", ['condition = "dbc"', 'slip = "no_slip"'], ids=["dbc", "mdbc-no_slip"])
@pytest.mark.parametrize("bed", ["plate", "terrain"])
def test_a_sheet_falling_on_a_3d_bed_stays_above_it_with_dbc_or_mirrored_mdbc_walls(tmp_path, bed, walls):
    if bed == "terrain":
        cell, n = 0.1, 42
        with rasterio.open(tmp_path / "bed.tif", "w", driver="GTiff", width=n, height=n, count=1, dtype="float64",
                           transform=Affine(cell, 0.0, -0.1, 0.0, -cell, 4.1)) as ds:
            ds.write(np.full((n, n), Z_BED), 1)
    lowest = _lowest_fluid_above_bed(tmp_path, PLATE if bed == "plate" else TERRAIN, walls)
    assert len(lowest) == 7
    assert min(lowest) > 0.0  # every fluid particle above the bed's surface at every frame
