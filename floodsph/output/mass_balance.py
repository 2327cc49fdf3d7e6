"""Mass-balance CSV: fluid mass and the mass through each open boundary at every output time."""

from __future__ import annotations

from pathlib import Path

from .atomic import atomic_write_text, recorded
from .run_folder import MASS_BALANCE_NAME


class MassBalanceRecorder:
    """Keeps ``run_dir/mass_balance.csv`` (rewritten atomically at each record): time [s], fluid mass,
    total in, total out through open boundaries, the mass removed by ``domain.on_exit = "remove"``, the balance error (fluid − initial − in + out + left) and per-zone in/out
    [kg/m in 2D].

    With ``resume=True`` the rows already in the file are kept, except those at or after the first
    time recorded now (a run resumed from a frame rewrites its rows from there on). With a
    ``manifest`` (:class:`floodsph.output.run_folder.RunManifest`) the file is listed in it and its hash recorded.
    """

    def __init__(self, run_dir: Path, simulation, resume: bool = False, manifest=None):
        self.path = Path(run_dir) / MASS_BALANCE_NAME
        self.manifest = manifest
        self.sim = simulation
        names = [z["name"] for z in simulation.zone_masses()]
        cols = ["time_s", "fluid_mass_kg", "mass_in_kg", "mass_out_kg", "mass_removed_kg", "balance_error_kg"]
        for name in names:
            cols += [f"{name}_in_kg", f"{name}_out_kg"]
        self.header = ("# floodsph mass balance (2D: kg per metre of width); balance_error = fluid − initial − in + out + left\n"
                       + ",".join(cols) + "\n")
        self.rows: list[str] = []
        self._trim = resume and self.path.is_file()
        if self._trim:
            self.rows = [line + "\n" for line in self.path.read_text(encoding="utf-8").splitlines()[2:] if line]

    def record(self, index: int, time: float, particles) -> None:
        if self._trim:
            self.rows = [r for r in self.rows if float(r.split(",", 1)[0]) < time * (1 - 1e-12)]
            self._trim = False
        sim = self.sim
        fluid = particles.fluid_mass()
        m_in, m_out, m_left = sim.mass_in_kg, sim.mass_out_kg, sim.mass_removed_kg
        values = [time, fluid, m_in, m_out, m_left, fluid - sim.mass_initial_kg - m_in + m_out + m_left]
        for z in sim.zone_masses():
            values += [z["mass_in_kg"], z["mass_out_kg"]]
        self.rows.append(",".join(f"{v:.12g}" for v in values) + "\n")
        with recorded(self.manifest, self.path):
            atomic_write_text(self.path, self.header + "".join(self.rows), fsync=False)
