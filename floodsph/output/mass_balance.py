"""Mass-balance CSV: fluid mass and the mass through each open boundary at every output time."""

from __future__ import annotations

from pathlib import Path

from .atomic import atomic_write_text


class MassBalanceRecorder:
    """Keeps ``run_dir/mass_balance.csv`` (rewritten atomically at each record): time [s], fluid mass,
    total in, total out, the balance error (fluid − initial − in + out) and per-zone in/out [kg/m in 2D]."""

    def __init__(self, run_dir: Path, simulation):
        self.path = Path(run_dir) / "mass_balance.csv"
        self.sim = simulation
        names = [z["name"] for z in simulation.zone_masses()]
        cols = ["time_s", "fluid_mass_kg", "mass_in_kg", "mass_out_kg", "balance_error_kg"]
        for name in names:
            cols += [f"{name}_in_kg", f"{name}_out_kg"]
        self.header = ("# floodsph mass balance (2D: kg per metre of width); balance_error = fluid − initial − in + out\n"
                       + ",".join(cols) + "\n")
        self.rows: list[str] = []

    def record(self, index: int, time: float, particles) -> None:
        sim = self.sim
        fluid = particles.fluid_mass()
        m_in, m_out = sim.mass_in_kg, sim.mass_out_kg
        values = [time, fluid, m_in, m_out, fluid - sim.mass_initial_kg - m_in + m_out]
        for z in sim.zone_masses():
            values += [z["mass_in_kg"], z["mass_out_kg"]]
        self.rows.append(",".join(f"{v:.12g}" for v in values) + "\n")
        atomic_write_text(self.path, self.header + "".join(self.rows), fsync=False)
