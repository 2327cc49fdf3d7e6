"""SewerCoupler: the explicit two-way exchange between the street (floodsph) and a SWMM network, one routing step at a time.

The cycle (docs/METHOD.md, "Sewer ↔ street exchange through a manhole"), with Δ SWMM's routing step
and t_k = k Δ on floodsph's clock (SWMM's clock is ``spinup`` ahead):

1. at t_k: sewer head H1 (SWMM's, moved into floodsph's frame by the rim ↔ crest offset), street
   level H2 over each opening (the free surface averaged over it), the law's Q (physics.manhole),
   relaxed and capped (:class:`~floodsph.physics.manhole.ExchangeLimiter`); the opening's buffer
   then moves at v = Q / (the opening's flow area) along its normal (> 0 up) until t_{k+1} (2D: the
   street width times the opening's length; 3D: the area the buffer's columns carry, N·dx²);
2. floodsph steps to exactly t_{k+1} (the time loop caps its step there);
3. the volume that actually crossed each opening over the interval (the zone's mass counters:
   particles are whole, so it differs from Q Δ by a fraction of a particle layer) is SWMM's
   exchange over its routing step to t_{k+1}: the two books hold the same volume by construction.

The fluid over a draining opening lags the buffer that draws it down (by ≈ 7 % in the steady test
of tests/test_coupling.py) and whole particles cross an inlet's line in layers, so the volume that
actually crosses is tracked against the law's: the speed imposed over the next interval carries the
law's discharge plus the shortfall so far spread over :data:`TRACKING_STEPS` routing steps (the
shortfall bounded by :data:`TRACKING_LAYERS` particle layers over the opening, reset when the law
changes direction or closes the opening). The exchanged volume then follows the law's on average.

SWMM is given that volume smoothed: the law's discharge plus what the street exchanged and SWMM has
not had yet, spread over :data:`TRACKING_STEPS` steps (a node with little storage would ring under a
series of whole particle layers). SWMM integrates a node's inflow with the trapezoidal rule (half of
an interval's change lands in the next step), so the books close after SWMM is given what it is still
owed and one more step without exchange, which :meth:`SewerCoupler.close` takes when SWMM's end time
allows it (two routing steps after spinup + t_end; otherwise the summary says ``"flushed": false``). Resume replays SWMM from its start
with the discharges of exchange.csv (SWMM is deterministic), so a resumed run continues exactly.
"""

from __future__ import annotations

import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..physics.manhole import REGIME_NAMES, ExchangeLaw, ExchangeLimiter, exchange
from ..sampling.surface import free_surface_profile
from .swmm import SewerNetwork, SewerNetworkError, UnknownNodeError

#: two times are the same coupling time within this fraction of the routing step
TIME_TOLERANCE = 1e-6
#: the shortfall of the exchanged volume against the law's is made up over this many routing steps
TRACKING_STEPS = 10
#: … and bounded by this many particle layers over the opening (no wind-up while the street is dry)
TRACKING_LAYERS = 2.0
#: columns of exchange.csv, one row per manhole per routing step
EXCHANGE_COLUMNS = ("time_s", "node", "head_sewer_m", "level_surface_m", "discharge_m3s", "regime",
                    "discharge_target_m3s", "discharge_sewer_m3s")


@dataclass(frozen=True)
class Manhole:
    """A resolved [[coupling.manhole]]: SWMM ``node``, the open-boundary ``zone`` index of its opening,
    area A [m²], perimeter w [m], crest Z [m, floodsph's frame], the opening's ``stations`` (where the
    level is sampled: x [m] in 2D, (x, y) [m] in 3D), ``flow_area`` [m²] (the area its discharge crosses:
    street width × opening length in 2D, N·dx² of its buffer columns in 3D), ``volume_scale`` (m³ of
    the street per m³ of the zone's mass book: the street width in 2D, whose books are per metre; 1 in
    3D), and its law."""

    node: str
    zone: int
    opening: str
    area: float
    perimeter: float
    crest: float
    stations: np.ndarray
    flow_area: float
    volume_scale: float
    law: ExchangeLaw


def resolve_manholes(cfg, zones, dx: float) -> list[Manhole]:
    """The [[coupling.manhole]] entries of ``cfg`` against the run's open-boundary ``zones``."""
    by_name = {z.name: z for z in zones}
    out = []
    for m in cfg.coupling.manhole:
        z = by_name[m.opening]
        if z.columns is not None:  # 3D: a horizontal opening, its level over its buffer's columns
            stations, flow_area, volume_scale = z.columns[:, :2].copy(), len(z.columns) * dx**2, 1.0
            level = float(z.origin[-1])
        else:
            ends = np.array([z.origin, z.origin + z.length * z.tangent])
            n_st = max(1, int(round(z.length / dx)))
            frac = (np.arange(n_st) + 0.5) / n_st
            stations = ends[0, 0] + frac * (ends[1, 0] - ends[0, 0])
            flow_area, volume_scale = float(m.street_width) * float(z.length), float(m.street_width)
            level = float(ends[:, -1].mean())
        crest = float(m.crest) if m.crest is not None else level
        law = ExchangeLaw(orifice=m.orifice, free_weir=m.free_weir, submerged_weir=m.submerged_weir,
                          transition_head_m=m.transition_head, g=float(np.linalg.norm(cfg.physics.gravity)))
        out.append(Manhole(node=m.node, zone=z.index, opening=z.name, area=m.opening_area,
                           perimeter=m.opening_perimeter, crest=crest, stations=stations, flow_area=flow_area,
                           volume_scale=volume_scale, law=law))
    return out


def check_network(cfg, run_dir) -> float:
    """Open the SWMM model of ``cfg.coupling`` and check it against the case before any compute: nodes,
    a fixed routing step that divides spin-up and the output times, an end time that reaches spinup +
    t_end. Returns the routing step [s]. Raises :class:`floodsph.config.errors.CaseConfigError` naming
    the field. SWMM's report of this check goes to ``run_dir`` (scratch)."""
    from ..config.errors import CaseConfigError

    c = cfg.coupling
    ids = [m.node for m in c.manhole]
    net = SewerNetwork(c.swmm, ids, run_dir)
    try:
        net.start()
    except UnknownNodeError as e:
        raise CaseConfigError([("coupling.manhole", str(e))]) from None
    except SewerNetworkError as e:
        raise CaseConfigError([("coupling.swmm", str(e))]) from None
    try:
        step, courant, end = net.routing_step_s, net.variable_step, net.end_s
    finally:
        net.close()
    problems = []
    if courant != 0.0:
        problems.append(("coupling.swmm", f"SWMM's routing step must be fixed for the coupling: set VARIABLE_STEP "
                         f"0 in [OPTIONS] (it is {courant:g})"))
    t = cfg.time
    times = [("coupling.spinup", c.spinup)]
    times += [("time.t_end", t.t_end)] + [("time.output_times", v) for v in (t.output_times or [])]
    if t.output_interval is not None:
        times.append(("time.output_interval", t.output_interval))
    for field, value in times:
        k = value / step
        if abs(k - round(k)) > TIME_TOLERANCE * max(1.0, k):
            problems.append((field, f"{value:g} s is not a multiple of SWMM's routing step {step:g} s: the street "
                             "and the sewer exchange at whole routing steps"))
    if end < c.spinup + t.t_end - TIME_TOLERANCE * step:
        problems.append(("coupling.swmm", f"SWMM's end time ({end:g} s after its start) is before spinup + t_end = "
                         f"{c.spinup + t.t_end:g} s"))
    if problems:
        raise CaseConfigError(problems)
    return step


class SewerCoupler:
    """Runs the SWMM network of ``case.config.coupling`` beside a :class:`~floodsph.simulation.Simulation`.

    ``network_dir``: where SWMM writes its report and output (the run folder). ``replay``: the rows of
    exchange.csv of the run being resumed (dicts with :data:`EXCHANGE_COLUMNS`); SWMM is replayed with
    their discharges up to the resume time. ``rows`` collects the new rows (floodsph.output.exchange
    writes them).
    """

    def __init__(self, case, network_dir, replay=(), log=None):
        cfg = case.config
        c = cfg.coupling
        self.config = c
        self.log = log or (lambda message: None)
        self.rho0 = case.constants.rho0
        self.h = case.constants.h
        self.dx = case.constants.dx
        self.z_range = (float(case.domain_min[-1]), float(case.domain_max[-1]))
        self.threshold = cfg.output.surface_threshold
        self.manholes = resolve_manholes(cfg, case.zones, self.dx)
        self.network = SewerNetwork(c.swmm, [m.node for m in self.manholes], network_dir)
        self.limiter = ExchangeLimiter(relaxation=c.relaxation)
        self.replay_rows = list(replay)
        n = len(self.manholes)
        self.step_s = 0.0  #: SWMM's routing step Δ [s]
        self.offset = np.zeros(n)  #: crest − rim: SWMM head + offset = head in floodsph's frame [m]
        self.q_target = np.zeros(n)  #: the law's discharge (relaxed, capped) over the current interval [m³/s]
        self.shortfall_m3 = np.zeros(n)  #: law's volume − exchanged volume since the law's last change of direction
        self._q_last_target = np.zeros(n)
        self.sewer_debt_m3 = np.zeros(n)  #: volume the street exchanged that SWMM has not been given yet [m³]
        self.regime = np.zeros(n, dtype=np.int8)
        self.rows: list[dict] = []
        self.t_sync = 0.0  #: floodsph time of the last exchange [s]
        self._mass = np.zeros((n, 2))  #: each zone's (mass in, mass out) at the last exchange [kg/m]
        self.volume_to_street_m3 = np.zeros(n)
        self.volume_to_sewer_m3 = np.zeros(n)
        self.intervals = 0
        self.time_s = 0.0  #: wall time spent in the coupling (SWMM steps, levels, law) [s]
        self.books: dict = {}
        self._open = False

    # -- life cycle ----------------------------------------------------------------------------------
    def begin(self, sim) -> None:
        """Start SWMM, run its spin-up (and, resuming, replay it to ``sim.time``), then set the first
        interval's exchange from the state at ``sim.time``."""
        t0 = _time.perf_counter()
        net = self.network.start()
        self._open = True
        self.step_s = net.routing_step_s
        rims = net.rims()
        given = [m.rim for m in self.config.manhole]
        rims = np.array([r if g is None else float(g) for r, g in zip(rims, given)])
        self.offset = np.array([m.crest for m in self.manholes]) - rims
        zero = np.zeros(len(self.manholes))
        net.set_exchange(zero)
        n_spin = int(round(self.config.spinup / self.step_s))
        for _ in range(n_spin):
            self._swmm_step()
        self._replay(sim.time)
        self.t_sync = sim.time
        self._mass = self._zone_masses(sim)
        self._set_targets(sim)
        self.time_s += _time.perf_counter() - t0
        self.log(f"  coupling: SWMM {Path(self.config.swmm).name}, routing step {self.step_s:g} s, spin-up "
                 f"{self.config.spinup:g} s, {len(self.manholes)} manhole(s): "
                 + ", ".join(f"{m.node} ↔ {m.opening}" for m in self.manholes))

    def _replay(self, t_resume: float) -> None:
        """Step SWMM through the intervals of the resumed run up to ``t_resume`` with their discharges."""
        if t_resume <= 0.0:
            return
        n_int = int(round(t_resume / self.step_s))
        by_time: dict[int, dict[str, dict]] = {}
        for r in self.replay_rows:
            k = int(round(float(r["time_s"]) / self.step_s))
            if 1 <= k <= n_int:
                by_time.setdefault(k, {})[str(r["node"])] = r
        nodes = [m.node for m in self.manholes]
        missing = [k for k in range(1, n_int + 1) if set(by_time.get(k, {})) != set(nodes)]
        if missing:
            raise SewerNetworkError(f"exchange.csv lacks the exchange of {len(missing)} routing step(s) before the "
                                    f"resume time {t_resume:g} s (first at t = {missing[0] * self.step_s:g} s): "
                                    "SWMM cannot be replayed")
        for k in range(1, n_int + 1):
            rows = [by_time[k][i] for i in nodes]
            q = np.array([float(r["discharge_m3s"]) for r in rows])
            q_target = np.array([float(r["discharge_target_m3s"]) for r in rows])
            self.imposed_discharge(q_target)  # the interval's start, as in the run: the shortfall's restarts
            self.network.set_exchange(self._sewer_discharge(q, q_target))
            self._swmm_step()
            self._book(q)
            self._track(q_target, q)
            self.rows.extend(dict(r) for r in rows)
        self.q_target = q_target
        self.intervals = n_int

    def close(self) -> dict:
        """End SWMM (after one more step without exchange, which books the last interval's second half,
        when SWMM's end time allows it) and return its books and continuity errors."""
        if not self._open:
            return self.books
        t0 = _time.perf_counter()
        net = self.network
        flushed = False
        try:  # what SWMM is still owed over one step, then a step without exchange (the trapezoid's second half)
            if net.time_s + 1.5 * self.step_s <= net.end_s:
                net.set_exchange(self.sewer_debt_m3 / self.step_s)
                net.step()
                self.sewer_debt_m3 = np.zeros(len(self.manholes))
                net.set_exchange(np.zeros(len(self.manholes)))
                net.step()
                flushed = True
        finally:
            self.books = net.close()
            self._open = False
        self.books["flushed"] = flushed
        self.time_s += _time.perf_counter() - t0
        return self.books

    # -- the time loop ------------------------------------------------------------------------------
    def next_time(self) -> float:
        """floodsph time of the next exchange [s]."""
        return self.t_sync + self.step_s

    def at_sync(self, t: float) -> bool:
        """True if ``t`` [s] is the time of the last exchange (a run may stop there)."""
        return abs(t - self.t_sync) <= TIME_TOLERANCE * self.step_s

    def reached(self, t: float) -> bool:
        """True if the time loop has reached the next exchange."""
        return t >= self.next_time() - TIME_TOLERANCE * self.step_s

    def sync(self, sim) -> None:
        """At an exchange time: give SWMM the volume each opening exchanged over the interval, step
        SWMM to the same time, record the row, set the next interval's discharges."""
        t0 = _time.perf_counter()
        masses = self._zone_masses(sim)
        d_in, d_out = (masses - self._mass).T
        self._mass = masses
        scale = np.array([m.volume_scale for m in self.manholes])
        q = (d_in - d_out) / self.rho0 * scale / self.step_s  # m³/s into the street over the interval
        q_sewer = self._sewer_discharge(q, self.q_target)
        self.network.set_exchange(q_sewer)
        self._swmm_step()
        self._book(q)
        self._track(self.q_target, q)
        self.t_sync = self.next_time()
        self.intervals += 1
        q_was, regime_was = self.q_target.copy(), self.regime.copy()
        heads, levels = self._set_targets(sim)
        for k, m in enumerate(self.manholes):
            self.rows.append({"time_s": self.t_sync, "node": m.node, "head_sewer_m": float(heads[k]),
                              "level_surface_m": float(levels[k]), "discharge_m3s": float(q[k]),
                              "regime": REGIME_NAMES[int(regime_was[k])], "discharge_target_m3s": float(q_was[k]),
                              "discharge_sewer_m3s": float(q_sewer[k])})
        self.time_s += _time.perf_counter() - t0

    # -- pieces ----------------------------------------------------------------------------------------
    def _swmm_step(self) -> None:
        t_before = self.network.time_s
        t = self.network.step()
        if abs(t - t_before - self.step_s) > TIME_TOLERANCE * self.step_s + 1e-9:
            raise SewerNetworkError(f"SWMM stepped from {t_before:.9g} s to {t:.9g} s instead of one routing step of "
                                    f"{self.step_s:g} s (has it reached its end time?)")

    def _sewer_discharge(self, q_street, q_target) -> np.ndarray:
        """What SWMM is given over the interval [m³/s]: the law's discharge plus the volume the street
        exchanged and SWMM has not yet had, spread over TRACKING_STEPS routing steps. The street's
        exchange comes in whole particle layers (0 or a layer per interval); SWMM's node, with little
        storage, would ring under such a series. What is still owed is given at :meth:`close`."""
        v = np.asarray(q_street, dtype=float) * self.step_s
        q_sewer = q_target + (self.sewer_debt_m3 + v - q_target * self.step_s) / (TRACKING_STEPS * self.step_s)
        self.sewer_debt_m3 = self.sewer_debt_m3 + v - q_sewer * self.step_s
        return q_sewer

    def _book(self, q) -> None:
        self.volume_to_street_m3 += np.maximum(q, 0.0) * self.step_s
        self.volume_to_sewer_m3 += np.maximum(-q, 0.0) * self.step_s

    def _track(self, q_target, q_exchanged) -> None:
        """Add an interval's shortfall (law's − exchanged volume [m³]) to the running one, bounded."""
        layer = np.array([self.dx * m.flow_area for m in self.manholes])
        self.shortfall_m3 = np.clip(self.shortfall_m3 + (q_target - q_exchanged) * self.step_s,
                                    -TRACKING_LAYERS * layer, TRACKING_LAYERS * layer)

    def imposed_discharge(self, q_target) -> np.ndarray:
        """The discharge the openings are driven with [m³/s]: the law's plus the shortfall spread over
        TRACKING_STEPS routing steps, never against the law's direction; the shortfall restarts when
        the law closes the opening or turns."""
        q_target = np.asarray(q_target, dtype=float)
        restart = (q_target == 0.0) | (q_target * self._q_last_target < 0.0)
        self.shortfall_m3 = np.where(restart, 0.0, self.shortfall_m3)
        self._q_last_target = q_target.copy()
        q = q_target + self.shortfall_m3 / (TRACKING_STEPS * self.step_s)
        return np.where(q_target > 0.0, np.maximum(q, 0.0), np.where(q_target < 0.0, np.minimum(q, 0.0), 0.0))

    def _zone_masses(self, sim) -> np.ndarray:
        ob = sim.open_bc
        return np.array([[ob.mass_in[m.zone], ob.mass_out[m.zone]] for m in self.manholes])

    def levels(self, particles) -> np.ndarray:
        """Water level H2 over each opening [m]: the free surface averaged over its stations (the crest
        where the street is dry)."""
        p = particles
        n = p.n
        kind = p.kind[:n]
        out = np.empty(len(self.manholes))
        for k, m in enumerate(self.manholes):
            eta = free_surface_profile(p.pos[:n], p.mass[:n], p.rho[:n], kind, self.h, p.dim, m.stations,
                                       m.crest - 3.0 * self.h, self.z_range[1], 0.25 * self.dx, self.threshold)
            eta = eta[np.isfinite(eta)]
            out[k] = max(float(eta.mean()), m.crest) if eta.size else m.crest
        return out

    def _set_targets(self, sim) -> tuple[np.ndarray, np.ndarray]:
        """The law's discharge for the next interval from the state now, relaxed and capped, imposed on
        the openings; returns (H1, H2) [m, floodsph's frame]."""
        heads = self.network.heads() + self.offset
        levels = self.levels(sim.particles)
        node_volume, node_inflow = self.network.storage()
        crest = np.array([m.crest for m in self.manholes])
        q_law = np.empty(len(self.manholes))
        for k, m in enumerate(self.manholes):
            q, regime = exchange(heads[k], levels[k], m.crest, m.area, m.perimeter, m.law)
            q_law[k], self.regime[k] = float(q), int(regime)
        street_volume = np.array([(lv - z) * m.flow_area for lv, z, m in zip(levels, crest, self.manholes)])
        self.q_target = self.limiter.limit(q_law, self.q_target, self.step_s, node_volume, node_inflow, street_volume)
        q_drive = self.imposed_discharge(self.q_target)
        for k, m in enumerate(self.manholes):
            sim.open_bc.set_normal_speed(m.zone, q_drive[k] / m.flow_area)
        return heads, levels

    def summary(self, loop_time_s: float = 0.0, steps: int = 0) -> dict:
        """The "coupling" entry of summary.json."""
        nodes = {}
        swmm_nodes = self.books.get("nodes", {})
        for k, m in enumerate(self.manholes):
            up, down = float(self.volume_to_street_m3[k]), float(self.volume_to_sewer_m3[k])
            entry = {"opening": m.opening, "volume_to_street_m3": up, "volume_to_sewer_m3": down}
            s = swmm_nodes.get(m.node)
            if s is not None:
                swmm_net_up = -s["swmm_lateral_inflow_m3"]
                entry["swmm_lateral_inflow_m3"] = s["swmm_lateral_inflow_m3"]
                entry["books_difference_m3"] = (up - down) - swmm_net_up
                gross = up + down
                entry["books_difference_pct"] = 100.0 * abs(entry["books_difference_m3"]) / gross if gross else 0.0
            nodes[m.node] = entry
        out = {"swmm": Path(self.config.swmm).name, "routing_step_s": self.step_s, "spinup_s": self.config.spinup,
               "intervals": self.intervals, "nodes": nodes, "time_s": self.time_s,
               "time_per_step_s": self.time_s / steps if steps else 0.0,
               "time_fraction": self.time_s / loop_time_s if loop_time_s > 0 else 0.0}
        for key in ("flow_routing_error_pct", "runoff_error_pct", "flushed"):
            if key in self.books:
                out[key] = self.books[key]
        return out

