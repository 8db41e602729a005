"""Where a walk that began away from the route will enter it: at the route's start.

A walker who starts navigating before reaching the route (seed 002 Fig. 18: the first
third of the route removed) is heading for the place where the recording began. While
the matcher has never fixed a position, the graph's free start lets a path join the route
anywhere, and at night, when the true frames beat the hidden cost by a few hundredths
each, a look-alike stretch further along can explain the window as well as the truth
and hold the first fix back (on Gardens Point night, 36 frames after reaching the start).

So, once the walk has *shown* that it began off the route -- ``FlowParams.entry_after``
consecutive confident "off route" answers before any fix -- joining the route beyond its
first ``entry_free`` columns costs up to ``entry_prior`` (distance units), rising linearly
over the next ``entry_free`` columns. The prior stays until one window after the first
confident fix (so the window that found the start keeps the costs it was found under),
then never returns: a walker who later leaves the route rejoins it wherever they are.

A walk that starts on the route, at its start or anywhere along it (a restart mid-walk),
gives no such run of confident "off route" answers (none on Gardens Point, the corridor or
Nordland), so it is matched exactly as without the prior.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# "off route" answers at least this confident count as evidence of starting off the route
OFF_CONFIDENCE = 0.5
# a matched answer this confident is the walk's first fix
FIX_CONFIDENCE = 0.7


@dataclass
class RouteEntry:
    """The per-walk state behind the entry prior (pure; fed the matcher's answers)."""

    entry_prior: float
    entry_free: int
    entry_after: int
    window: int
    off_confidence: float = OFF_CONFIDENCE
    fix_confidence: float = FIX_CONFIDENCE
    off_run: int = 0  # consecutive confident "off route" answers before any fix
    armed: bool = False
    since_fix: int | None = None  # frames since the first fix, None before it

    @property
    def active(self) -> bool:
        return self.armed and (self.since_fix is None or self.since_fix < self.window)

    def costs(self, n_columns: int) -> np.ndarray | None:
        """Extra cost of joining the route at each graph column, None when inactive."""
        if not self.active or self.entry_prior <= 0:
            return None
        free = max(int(self.entry_free), 1)
        ramp = np.clip((np.arange(n_columns) - free) / free, 0.0, 1.0)
        return self.entry_prior * ramp

    def observe(self, matched: bool, confidence: float) -> None:
        """Update with the answer the matcher just gave."""
        if self.since_fix is not None:
            self.since_fix += 1
            return
        if matched and confidence >= self.fix_confidence:
            self.since_fix = 0
            return
        self.off_run = self.off_run + 1 if (not matched and confidence >= self.off_confidence) else 0
        if self.off_run >= self.entry_after:
            self.armed = True
