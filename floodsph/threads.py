"""Threads of the parallel loops: the atomic counter from which they claim chunks, and the tuner of their count.

A ``prange`` splits its iterations into one static share per thread, so when another process takes
one thread's core, the whole loop waits for that thread's share (issue 14). Here each thread of a
``prange(workers)`` instead claims the next chunk from a shared counter until none is left
(:func:`claim`); a thread that lost its core then holds up only the chunk it is on.

Where a competing process makes fewer threads faster, :class:`ThreadTuner` finds out by timing the
steps at each count, and switches.
"""

from __future__ import annotations

import math

from numba import types
from numba.core import cgutils
from numba.extending import intrinsic


@intrinsic
def claim(typingctx, counter, slot):
    """``claim(counter, slot)``: atomically add 1 to the int64 ``counter[slot]`` and return its value
    before the addition — each call, from any thread, gets a different number (a chunk index)."""
    if not (isinstance(counter, types.Array) and counter.dtype == types.int64 and isinstance(slot, types.Integer)):
        return None
    sig = types.int64(counter, slot)

    def codegen(context, builder, signature, args):
        counter_v, slot_v = args
        ary = context.make_array(signature.args[0])(context, builder, counter_v)
        index = context.cast(builder, slot_v, signature.args[1], types.intp)
        ptr = cgutils.get_item_pointer(context, builder, signature.args[0], ary, [index])
        one = context.get_constant(types.int64, 1)
        return builder.atomic_rmw("add", ptr, one, "seq_cst")

    return sig, codegen


def check_thread_count(threads) -> int:
    """``threads`` as a thread count of this process's Numba pool (1 … NUMBA_NUM_THREADS), or a
    ValueError naming the setting."""
    import numba

    pool = numba.config.NUMBA_NUM_THREADS
    if isinstance(threads, bool) or not isinstance(threads, int) or not 1 <= threads <= pool:
        raise ValueError(f"threads must be 'auto' or a whole number from 1 to {pool} (NUMBA_NUM_THREADS), "
                         f"got {threads!r}")
    return threads


def thread_candidates(max_threads: int) -> tuple[int, ...]:
    """The thread counts a :class:`ThreadTuner` tries: ``max_threads``, then halving down to 1."""
    counts = []
    k = max(1, int(max_threads))
    while True:
        counts.append(k)
        if k == 1:
            return tuple(counts)
        k //= 2


class ThreadTuner:
    """Picks, from time to time, the thread count that runs the time step fastest now (issue 14).

    On an idle machine every thread helps, but beside a competing process of equal priority a small
    case runs faster on fewer threads than cores: each parallel region ends at a barrier, and waits
    for whichever of its threads the scheduler took off its core (docs/performance.md, "Threads under
    a competing load"). The tuner probes: each count of the probe runs the steps of ``probe_s``
    seconds of wall time (at least ``probe_steps``), and the fastest per particle-step then runs until
    the next probe, ``interval_s`` later — or sooner, when its steps slow down by more than
    ``slowdown`` against what its probe measured (a competitor has started). The first probe comes
    after the first step (which compiles) and tries every count of :func:`thread_candidates`; a later
    one tries the count picked and its neighbours in that list, so that a machine of many cores does
    not spend every probe on one thread; when that moves the pick, the next probe follows at once.

    The tuner changes only how many threads work (``set_threads``, numba.set_num_threads), never
    how the work is split: the caller plans its chunks for ``max_threads`` (RateEvaluator.chunk_threads),
    so a run's results do not depend on the counts picked.

    Use: ``record(seconds, particles)`` after each step; the tuner sets the count through ``set_threads``
    (``threads()`` says which is in force).
    """

    def __init__(self, max_threads: int, set_threads, probe_s: float = 0.2, probe_steps: int = 3,
                 interval_s: float = 20.0, slowdown: float = 0.25):
        self.max_threads = max(1, int(max_threads))
        self.candidates = thread_candidates(self.max_threads)
        self._set_threads = set_threads
        self.probe_s = probe_s
        self.probe_steps = probe_steps
        self.interval_s = interval_s
        self.slowdown = slowdown
        self.current = self.max_threads
        self._plan = self.candidates  # the counts of the probe under way, in the order tried
        self._probing = 0 if len(self.candidates) > 1 else None  # index into _plan, None: running the pick
        self._skip = 1  # steps not timed: the first (JIT) and the first after each change of count
        self._seconds = 0.0  # of the steps timed at the current count since the probe or the pick began
        self._particle_steps = 0
        self._steps = 0
        self._probe_rates: dict[int, float] = {}  # particle-steps/s of each candidate in the probe under way
        self._picked_rate = 0.0  # the probe's rate of the count picked
        self._wait_s = interval_s  # until the next probe: interval_s, or probe_s after a probe that moved the pick
        self.probes: list[dict] = []  #: each probe: its rates per thread count and the count picked
        self.steps_at: dict[int, int] = dict.fromkeys(self.candidates, 0)  #: steps run at each count

    def threads(self) -> int:
        """The thread count for the next step (set on the runtime when it changes)."""
        return self.current

    def _switch(self, count: int) -> None:
        if count != self.current:
            self.current = count
            self._set_threads(count)
            self._skip = 1
        self._seconds = 0.0
        self._particle_steps = 0
        self._steps = 0

    def record(self, seconds: float, particles: int) -> None:
        """Account one step of ``seconds`` wall time over ``particles`` particles, run at :meth:`threads`."""
        self.steps_at[self.current] += 1
        if len(self.candidates) == 1:
            return
        if self._skip:
            self._skip -= 1
            return
        self._seconds += seconds
        self._particle_steps += particles
        self._steps += 1
        if self._probing is not None:
            if self._steps >= self.probe_steps and self._seconds >= self.probe_s:
                self._probe_rates[self.current] = self._particle_steps / self._seconds
                self._probing += 1
                if self._probing < len(self._plan):
                    self._switch(self._plan[self._probing])
                else:
                    self._pick()
            return
        rate = self._particle_steps / self._seconds if self._seconds > 0 else math.inf
        slowed = self._steps >= self.probe_steps and self._seconds >= self.probe_s and (
            rate < (1.0 - self.slowdown) * self._picked_rate)
        if self._seconds >= self._wait_s or slowed:
            k = self.candidates.index(self.current)
            self._plan = (self.current, *self.candidates[max(k - 1, 0):k], *self.candidates[k + 1:k + 2])
            self._probe_rates = {}
            self._probing = 0
            self._switch(self.current)  # the probe begins with the count in use: its timing restarts

    def _pick(self) -> None:
        best = max(self._probe_rates, key=lambda k: (self._probe_rates[k], k))
        self.probes.append({"rates_particle_steps_per_s": {str(k): v for k, v in self._probe_rates.items()},
                            "picked": best})
        self._picked_rate = self._probe_rates[best]
        moved = len(self.probes) > 1 and best != self._plan[0]  # a later probe moved the pick: search on
        self._wait_s = self.probe_s if moved else self.interval_s
        self._probing = None
        self._switch(best)

    def report(self) -> dict:
        """The summary's ``threads_tuning`` entry: candidates, steps run at each count, the probes."""
        return {"candidates": list(self.candidates), "steps_at": {str(k): v for k, v in self.steps_at.items()},
                "probes": len(self.probes), "last_probe": self.probes[-1] if self.probes else None}
