"""Single-frame nearest neighbour with the ratio test (seed 002 Sec. 4.2).

The answer is the nearest route frame in ``d = 1 - cos`` of standardized descriptors,
accepted only when ``d_best / d_second < ratio``. Neighbouring route frames are almost
the same picture, so the second best is taken among route frames more than
``NEIGHBOURHOOD`` frames from the best; otherwise every frame would fail the test.
Confidence is ``1 - d_best / d_second`` scaled so the threshold maps to 0.
"""

from __future__ import annotations

import numpy as np

from intoer_app.match.base import check_query, check_route
from intoer_app.match.params import FlowParams
from intoer_app.match.result import MatchResult
from intoer_app.match.similarity import RunningStandardizer, standardize

NEIGHBOURHOOD = 3


class SingleFrameMatcher:
    def __init__(self, route_desc: np.ndarray, route_mean: np.ndarray, route_std: np.ndarray,
                 params: FlowParams | None = None, route_times: np.ndarray | None = None):
        # route_times: unused, a single frame has no motion model to put time into
        self.params = params or FlowParams()
        r = check_route(route_desc, route_mean, route_std)
        self.route_z = standardize(r, route_mean, route_std)
        self._std = RunningStandardizer(route_mean, route_std, self.params.prior_frames)
        self._t = 0

    def push(self, desc: np.ndarray, timestamp: float = 0.0, motion=None) -> MatchResult:
        z = self._std.push(check_query(desc, self.route_z.shape[1]))
        d = np.clip(1.0 - self.route_z @ z, 0.0, 2.0)
        j = int(np.argmin(d))
        far = np.abs(np.arange(d.size) - j) > NEIGHBOURHOOD
        second = float(d[far].min()) if far.any() else 2.0
        ratio = float(d[j]) / max(second, 1e-6)
        ok = ratio < self.params.ratio
        conf = float(np.clip((self.params.ratio - ratio) / self.params.ratio, 0.0, 1.0)) if ok else 0.0
        res = MatchResult(self._t, j if ok else None, conf, float(1 - d[j]), j, float(timestamp))
        self._t += 1
        return res

    def run(self, descs: np.ndarray) -> list[MatchResult]:
        return [self.push(x) for x in np.asarray(descs, np.float32)]
