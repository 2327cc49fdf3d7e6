"""SewerNetwork: an EPA SWMM model run through pyswmm, one routing step at a time, with the books of what each manhole exchanged.

SWMM advances by its own routing step (the ``ROUTING_STEP`` of the .inp, which may be below a
second: pyswmm's ``step_advance`` strides in whole seconds only, so the steps here are SWMM's own,
``swmm_step``). The exchange is explicit: a discharge set with :meth:`SewerNetwork.set_exchange`
is SWMM's ``generated_inflow`` of the node, held until set again and applied over the *next*
routing step — the books here charge it to that step, as SWMM does. Signs follow
floodsph.physics.manhole: Q > 0 flows up out of the sewer into the street.

pyswmm allows one SWMM simulation per process; a second raises here with that explanation.
"""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import numpy as np

SECONDS_PER_DAY = 86400.0
#: the files SWMM writes into the run folder (the .inp itself is only read)
REPORT_NAME = "swmm.rpt"
OUTPUT_NAME = "swmm.out"


class SewerNetworkError(RuntimeError):
    """A SWMM model that cannot be run as asked (missing file or node, a second simulation, …)."""


class UnknownNodeError(SewerNetworkError):
    """A coupled node id that the SWMM model does not have."""


class SewerNetwork:
    """The SWMM model ``inp`` [path to a .inp file] and its manhole nodes ``node_ids``; SWMM's report
    and binary output go to ``run_dir``. Call :meth:`start`, then alternately :meth:`set_exchange` and
    :meth:`step`, then :meth:`close` (or use it as a context manager)."""

    def __init__(self, inp, node_ids: Sequence[str], run_dir):
        self.inp = Path(inp)
        self.node_ids = list(node_ids)
        self.run_dir = Path(run_dir)
        if not self.inp.is_file():
            raise SewerNetworkError(f"SWMM input file not found: {self.inp}")
        if len(set(self.node_ids)) != len(self.node_ids):
            raise SewerNetworkError(f"a SWMM node is coupled twice: {self.node_ids}")
        self._sim = None
        self._nodes = []
        self.time_s = 0.0  #: SWMM's elapsed time [s]
        n = len(self.node_ids)
        self._q = np.zeros(n)  #: the exchange set for the next step [m³/s], > 0 up into the street
        self.volume_up_m3 = np.zeros(n)  #: booked volume from the sewer up into the street, per node [m³]
        self.volume_down_m3 = np.zeros(n)  #: booked volume from the street down into the sewer, per node [m³]
        self.steps = 0
        self.end_s = 0.0
        self.finished = False  #: SWMM has reached its end time

    # -- life cycle ----------------------------------------------------------------------------------
    def start(self) -> "SewerNetwork":
        try:
            from pyswmm import Nodes, Simulation
        except ImportError as e:  # pragma: no cover - pyswmm is a dependency
            raise SewerNetworkError("the sewer coupling needs pyswmm (pip install pyswmm)") from e
        self.run_dir.mkdir(parents=True, exist_ok=True)
        try:
            sim = Simulation(str(self.inp), reportfile=str(self.run_dir / REPORT_NAME),
                             outputfile=str(self.run_dir / OUTPUT_NAME))
        except Exception as e:
            if type(e).__name__ == "MultiSimulationError":
                raise SewerNetworkError("pyswmm runs one SWMM simulation per process, and one is open: "
                                        "close it first (SewerNetwork.close)") from e
            raise SewerNetworkError(f"SWMM could not open {self.inp}: {e}") from e
        try:
            nodes = Nodes(sim)
            known = {node.nodeid for node in nodes}
            missing = [i for i in self.node_ids if i not in known]
            if missing:
                raise UnknownNodeError(f"node(s) {missing} not in {self.inp.name}; it has {sorted(known)}")
            self._nodes = [nodes[i] for i in self.node_ids]
            self.end_s = (sim.end_time - sim.start_time).total_seconds()  #: SWMM's end time [s]
            sim.start()
        except BaseException:
            sim.close()
            raise
        self._sim = sim
        return self

    def close(self) -> dict:
        """End the run, write SWMM's report, and return the books (:meth:`books`)."""
        if self._sim is None:
            return {}
        sim, self._sim = self._sim, None
        try:
            books = self.books()
            sim._model.swmm_end()
            books["flow_routing_error_pct"] = float(sim.flow_routing_error)
            books["runoff_error_pct"] = float(sim.runoff_error)
            sim.report()
        finally:
            sim.close()
        return books

    def __enter__(self):
        return self.start()

    def __exit__(self, *exc):
        self.close()

    # -- the exchange --------------------------------------------------------------------------------
    def heads(self) -> np.ndarray:
        """Hydraulic head H1 of each coupled node [m, SWMM's datum]."""
        return np.array([node.head for node in self._nodes])

    def storage(self) -> tuple[np.ndarray, np.ndarray]:
        """(stored volume [m³], inflow besides the exchange [m³/s]) of each coupled node: what caps the
        upward exchange. SWMM's total inflow counts the exchange as a lateral inflow (−Q); it is taken out.
        An outfall is a boundary of the network (a FIXED or TIDAL stage is a reservoir): both are +inf."""
        volume = np.array([np.inf if node.is_outfall() else node.volume for node in self._nodes])
        inflow = np.array([np.inf if node.is_outfall() else node.total_inflow for node in self._nodes]) + self._q
        return volume, inflow

    def rims(self) -> np.ndarray:
        """Rim elevation of each coupled node (invert + maximum depth) [m, SWMM's datum]."""
        return np.array([node.invert_elevation + node.full_depth for node in self._nodes])

    @property
    def routing_step_s(self) -> float:
        """SWMM's routing step [s] (ROUTING_STEP)."""
        from swmm.toolkit.shared_enum import SimSetting

        return float(self._require()._model.getSimAnalysisSetting(SimSetting.ROUTE_STEP))

    @property
    def variable_step(self) -> float:
        """SWMM's VARIABLE_STEP (Courant) factor: 0 for a fixed routing step."""
        from swmm.toolkit.shared_enum import SimSetting

        return float(self._require()._model.getSimAnalysisSetting(SimSetting.COURANT_FACTOR))

    def _require(self):
        if self._sim is None:
            raise SewerNetworkError("the SWMM model is not open (SewerNetwork.start)")
        return self._sim

    def set_exchange(self, q_up) -> None:
        """Set each node's exchange Q [m³/s] (> 0 up into the street) for the next routing step."""
        q = np.asarray(q_up, dtype=float).reshape(len(self._nodes))
        if not np.all(np.isfinite(q)):
            raise SewerNetworkError(f"non-finite exchange discharge {q}")
        for node, value in zip(self._nodes, q):
            node.generated_inflow(float(-value))  # SWMM's inflow is into the node
        self._q = q

    def step(self) -> float:
        """Advance one SWMM routing step with the exchange set; books it; returns the new time [s]
        (unchanged once SWMM has reached its end time)."""
        if self._sim is None:
            raise SewerNetworkError("SewerNetwork.step before start")
        if self.finished:
            return self.time_s
        elapsed_days = self._sim._model.swmm_step()
        if elapsed_days <= 0.0:  # SWMM's last step is routed but reports 0; SWMM's own end time is its duration
            self.finished = True  # in whole seconds (rounded down), which pyswmm's end_time does not say
            t = self.time_s + self.routing_step_s
        else:
            t = elapsed_days * SECONDS_PER_DAY
        dt = t - self.time_s
        self.volume_up_m3 += np.maximum(self._q, 0.0) * dt
        self.volume_down_m3 += np.maximum(-self._q, 0.0) * dt
        self.time_s = t
        self.steps += 1
        return t

    def books(self) -> dict:
        """Per node: the volumes booked here and SWMM's own lateral inflow volume (its ``generated``
        inflows and any it has itself), [m³]."""
        nodes = {}
        for k, (i, node) in enumerate(zip(self.node_ids, self._nodes)):
            nodes[i] = {"volume_to_street_m3": float(self.volume_up_m3[k]),
                        "volume_from_street_m3": float(self.volume_down_m3[k]),
                        "swmm_lateral_inflow_m3": float(node.statistics["lateral_infow_vol"])}
        return {"time_s": self.time_s, "steps": self.steps, "nodes": nodes}
