"""Per-phase wall-clock timing of a run (``floodsph run --profile``): where the time of a step goes."""

from __future__ import annotations

import time
from contextlib import nullcontext

#: the phases a run reports, in step order (a phase that never ran is left out of the report)
PHASES = (
    ("sort", "cell list: bin and reorder the particles"),
    ("mdbc", "mDBC walls: ghost-node interpolation (walls.condition = \"mdbc\")"),
    ("open_boundaries_assign", "open boundaries: buffer velocity/density, extrapolation, lining walls"),
    ("eos", "Tait EOS: pressure, sound speed and volume m/ρ of every particle"),
    ("sps", "SPS pre-pass: strain rate and stress (physics.viscosity = \"laminar_sps\")"),
    ("pair_loop", "pair loop: continuity, momentum, viscosity, density diffusion"),
    ("time_step", "time-step limits (max |a|, max viscous term)"),
    ("update", "predictor and corrector updates"),
    ("open_boundaries_update", "open boundaries: buffer ↔ fluid bookkeeping"),
    ("health", "health check: NaN, density bounds, domain; with domain.on_exit = \"remove\" the removal too"),
    ("coupling", "sewer coupling: SWMM's step, the street levels, the exchange law ([coupling])"),
    ("output", "frames, gauges, mass balance"),
    ("progress", "progress bar"),
)
PHASE_NAMES = tuple(name for name, _ in PHASES)


class _Phase:
    __slots__ = ("timer", "name", "t0")

    def __init__(self, timer: "PhaseTimer", name: str):
        self.timer = timer
        self.name = name
        self.t0 = 0.0

    def __enter__(self):
        self.t0 = time.perf_counter()
        return self

    def __exit__(self, *exc):
        self.timer.add(self.name, time.perf_counter() - self.t0)
        return False


class PhaseTimer:
    """Accumulates wall-clock seconds and calls per phase: ``with timer.phase("sort"): …``.

    Numba's parallel kernels return when their work is done, so a phase's wall time is its cost.
    """

    enabled = True

    def __init__(self):
        self.seconds = dict.fromkeys(PHASE_NAMES, 0.0)
        self.calls = dict.fromkeys(PHASE_NAMES, 0)

    def reset(self) -> None:
        """Forget what was timed so far (the run calls it after its first step, which carries the JIT)."""
        for name in self.seconds:
            self.seconds[name] = 0.0
            self.calls[name] = 0

    def phase(self, name: str) -> _Phase:
        if name not in self.seconds:
            raise KeyError(f"unknown phase {name!r}; the phases are {PHASE_NAMES}")
        return _Phase(self, name)

    def add(self, name: str, seconds: float) -> None:
        self.seconds[name] += seconds
        self.calls[name] += 1

    def report(self, loop_s: float, steps: int, particle_steps: int) -> dict:
        """The ``profile`` entry of summary.json: per phase seconds, calls, share of the loop's wall
        time ``loop_s`` [s] over ``steps`` steps and µs per step; "other" is the loop time no phase
        accounts for (Python between kernels)."""
        total = max(loop_s, 1e-12)
        phases = {}
        for name, what in PHASES:
            if self.calls[name]:
                s = self.seconds[name]
                phases[name] = {"seconds": s, "calls": self.calls[name], "share": s / total,
                                "us_per_step": 1e6 * s / max(steps, 1), "what": what}
        other = loop_s - sum(self.seconds.values())
        phases["other"] = {"seconds": other, "calls": steps, "share": other / total,
                           "us_per_step": 1e6 * other / max(steps, 1),
                           "what": "the rest of the loop: Python between kernels and phases"}
        return {"loop_s": loop_s, "steps": steps, "particle_steps": particle_steps,
                "ns_per_particle_step": 1e9 * loop_s / max(particle_steps, 1), "phases": phases}


class NullTimer:
    """The timer of an unprofiled run: every phase is a no-op context."""

    enabled = False
    _none = nullcontext()

    def reset(self) -> None:
        pass

    def phase(self, name: str):
        return self._none


NULL_TIMER = NullTimer()


def format_profile(profile: dict) -> list[str]:
    """The profile as text lines, the largest phase first (``floodsph run --profile``)."""
    lines = [f"  profile: {profile['steps']} steps after the first (its JIT left out), {profile['loop_s']:.2f} s, "
             f"{profile['ns_per_particle_step']:.1f} ns per particle-step"]
    rows = sorted(profile["phases"].items(), key=lambda kv: -kv[1]["seconds"])
    lines.append(f"    {'phase':<24} {'seconds':>9} {'share':>7} {'µs/step':>9}  what")
    for name, ph in rows:
        lines.append(f"    {name:<24} {ph['seconds']:9.3f} {100 * ph['share']:6.1f}% {ph['us_per_step']:9.1f}  {ph['what']}")
    return lines
