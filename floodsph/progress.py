"""Terminal progress bar over simulated time (tqdm): percent, t, steps/s and ETA."""

from __future__ import annotations

import time

from tqdm import tqdm


class ProgressBar:
    """``update(dt, t, steps)`` after each step; refreshes at most every ``min_interval_s``."""

    def __init__(self, t_end: float, label: str = "", min_interval_s: float = 0.25, enabled: bool = True):
        self.t_end = float(t_end)
        self._bar = tqdm(
            total=self.t_end,
            desc=label,
            unit="s",
            disable=not enabled,
            mininterval=min_interval_s,
            bar_format="{desc} {percentage:5.1f}%|{bar}| t={n:.4f}/{total:.4f} s [{elapsed}<{remaining}{postfix}]",
        )
        self._last_refresh = time.perf_counter()
        self._last_steps = 0
        self._interval = min_interval_s
        self._t_shown = 0.0

    def update(self, dt: float, t: float, steps: int) -> None:
        now = time.perf_counter()
        if now - self._last_refresh >= self._interval or t >= self.t_end:
            rate = (steps - self._last_steps) / max(now - self._last_refresh, 1e-9)
            self._bar.set_postfix_str(f"{rate:.0f} steps/s", refresh=False)
            self._bar.update(min(t, self.t_end) - self._t_shown)
            self._t_shown = min(t, self.t_end)
            self._last_refresh = now
            self._last_steps = steps

    def close(self) -> None:
        self._bar.close()
