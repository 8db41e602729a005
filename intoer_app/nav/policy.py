"""The cue policy: what the user hears, decided from the matcher's answers (and, where a
receiver is fitted, whether its GNSS fix rules the matched place out: ``nav/gnss_gate.py``).

Pure and deterministic: no clocks, no I/O. Time comes from the ``MatchResult``
timestamps and the ``t`` arguments, so a replayed walk produces exactly the cues of the
live walk. A wrong confident cue is worse than silence, hence the hysteresis: one odd
frame never flips on/off route, nothing about position is said while confidence is low
or while the newest match is off the track's line, "off route" is never said before the
first position fix, and the position estimate is a robust line through recent matches
that never steps backwards on one frame. The thresholds come from real walks that leave
the route and rejoin it (``benchmarks/guidance_walks.py``, ``docs/guidance.md``).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from enum import Enum
from functools import cached_property

import numpy as np

from intoer_app.config import check_fields, setting
from intoer_app.capture.frame import GnssFix
from intoer_app.errors import RouteFileError
from intoer_app.gnss.plausible import EARTH_RADIUS_M
from intoer_app.match.result import MatchResult
from intoer_app.match.route_axis import usual_spacing
from intoer_app.nav.gnss_gate import RouteFixes, gate, verdict
from intoer_app.route.model import Landmark
from intoer_app.speak.cue import Cue, CueKind, Priority

# Earcon names (see speak/earcons.py) attached to cue kinds.
EARCONS: dict[CueKind, str] = {
    CueKind.TICK: "tick",
    CueKind.OFF_ROUTE: "off_route",
    CueKind.BACK_ON_ROUTE: "back_on_route",
    CueKind.LANDMARK_AHEAD: "landmark",
    CueKind.LANDMARK_REACHED: "landmark_reached",
    CueKind.ARRIVED: "arrived",
    CueKind.CAMERA_LOST: "camera_lost",
    CueKind.CAMERA_BACK: "back_on_route",
}


class Verbosity(str, Enum):
    """quiet: only off/back on route, landmarks reached, arrived (and answers to the
    user's own buttons); normal: + landmarks ahead, progress every 25 %, off-route
    reminders; detailed: + progress every 10 %, on-route ticks, landmarks to go."""

    QUIET = "quiet"
    NORMAL = "normal"
    DETAILED = "detailed"


_FRAMES = dict(lo=0, hi=100_000)
_FRAMES1 = dict(lo=1, hi=100_000)
_SECONDS = dict(lo=0, hi=3600)


@dataclass(frozen=True)
class PolicySettings:
    """Cue policy knobs (TOML table ``[policy]``). Frame counts are query frames."""

    # Value: "normal", the first design's, not tuned.
    verbosity: str = setting("normal", "how much is said", choices=tuple(v.value for v in Verbosity))
    # A match below this confidence never moves the position nor counts towards "back
    # on route"; while tracking it is neutral (the matcher often answers the right place
    # with low confidence, so it is not evidence of having left either). Not the
    # matcher's ``min_confidence`` ([match], 0.3), below which a frame has no position
    # at all: this is the higher bar for a position to be spoken (it was named
    # min_confidence too until 2026-12-15; same value, 0.5, from docs/guidance.md's sweep).
    # Value: 0.5, the first design's (7dd85f4), kept by that sweep (run on the earlier,
    # sliding-window matcher, as are all its figures below): the lowest swept value with
    # every position claim right (0.4: 221/222, 0.3: 222/224 and 2 false "off route"
    # against 1; 0.6: all right but 201 claims against 210).
    position_confidence: float = setting(0.5, "a match below this confidence never moves the spoken position",
                                         lo=0, hi=1)
    # "Off route" once this many frames speak against the track (rejected, or matched
    # elsewhere); a supporting frame takes 2 off the count. Set from the matcher's runs
    # of false rejections while truly on route (docs/guidance.md): lower it only with a
    # matcher that rarely rejects on route.
    # Value: 5 (643b5c7; 4 in the first design, 6 in e2b510a): on the walks that start on
    # the route, on-route rejection runs were at most 4 outside Nordland (docs/guidance.md);
    # in its sweep 6 said "off route" late on 1 of 6 walks, 8 on 4 of 6 with 2 false
    # against 1, and 4 only moved the slowest from 5 frames to 4.
    off_route_frames: int = setting(5, '"off route" once this many frames speak against the track',
                                    **_FRAMES1)
    # While tracking, a frame the matcher is unsure of (its cheapest path is on the
    # route, but not where) counts against the track only when the view has changed: a
    # walker waiting at a crossing repeats one view, the matcher cannot tell standing
    # from walking on without new evidence and so grows unsure within about 5 frames,
    # and that is not a sign of having left (it said "off route" at 2 of the 3 stops of
    # the tuning set's stop walk, and back on route when the walker moved on). Such a
    # frame is neutral below this ``MatchResult.novelty``.
    # Value: 0.5 (2026-12-15), chosen before measuring: half of what the matcher counts
    # as a new look (``FlowParams.still_cosine``). On the tuning set the repeated frames
    # of the stop walk (sensor noise, sigma 2 grey levels) bring 0.05 and every frame of
    # a moving walk 1.0 (5th percentile); on Nordland (report-only) a stop's frames bring
    # 0.3-0.45 and a moving train's 0.12 at the 5th percentile, so there an unsure frame
    # on a featureless stretch is neutral too.
    repeat_novelty: float = setting(0.5, "an unsure frame that brings less new evidence than this is neutral "
                                    "while tracking", lo=0, hi=1)
    # Never localized since the start (or since the camera came back): after this many
    # frames without a position fix say "Route not found yet." once -- never "off route",
    # because the matcher may simply not have settled (or it is dark).
    # Value: 10, its first value (ed9151c, replacing start_grace_frames), not tuned.
    not_found_notice_frames: int = setting(10, 'frames without a first fix before "Route not found yet."',
                                           **_FRAMES)
    # ...and again while still not found, first after this many seconds, each interval
    # twice the last (0 disables): silence for minutes reads as a dead device.
    # Value: 30 s, its first value (f924cb8), not tuned.
    not_found_repeat_s: float = setting(30.0, '"Route not found yet." again after this many seconds, '
                                        "doubling (0 = once)", **_SECONDS)
    # Never localized this long since the start: add "This may be the wrong route." (0
    # disables; the wrong route file is the likeliest cause by then).
    # Value: 90 s, its first value (f924cb8), not tuned.
    wrong_route_after_s: float = setting(90.0, 'add "This may be the wrong route." after this many '
                                         "seconds without any fix (0 = never)", **_SECONDS)
    # A match counts as evidence only when the single-frame nearest neighbour lies within
    # this many route frames of it (0 disables): a sequence matcher that carries its path
    # along the route while the frames themselves point elsewhere (walking through a part
    # that is not on the route) is not evidence of a position.
    # Value: 0 (off), from docs/guidance.md's sweep (e2b510a): 4 removed about a fifth of the
    # right position claims, mostly at night (last sweep: 173 claims against 210).
    nn_agree_frames: int = setting(0, "a match counts only within this many frames of the nearest neighbour"
                                   " (0 = off)", **_FRAMES)
    # Consecutive confident, mutually consistent matches before "back on route"
    # (a single rejected frame inside the run is tolerated).
    # Value: 5, the first design's (said on the 5th, within the 10-frame target), kept by
    # docs/guidance.md's sweep: 3 and 4 gave 3 and 2 wrong position claims, 6 no gain.
    back_on_frames: int = setting(5, 'consistent confident matches before "back on route"', **_FRAMES1)
    # Count the sequence matcher's revised answers for the last few frames
    # (``MatchResult.recent``) towards that run when its newest answer has at least
    # ``path_min_confidence``: when the walker rejoins, the window solution moves the
    # change several frames back at once, so the sustained run is there frames before
    # the per-frame answers alone show it (0.5 also let look-alike stretches through).
    # Values (643b5c7, docs/guidance.md): path_evidence took "back on route" within 10
    # frames from 4/8 to 6/8 (off, in the last sweep: first fix within 10 frames 1/4, not 3/4);
    # path_min_confidence 0.7 from its sweep: 0.5 gave 3 wrong position claims and 3 false
    # "off route", 0.6 2 wrong claims, 0.8 a first fix missed (2/4 within 10 frames).
    path_evidence: bool = setting(True, "count the sequence matcher's revised recent answers as evidence")
    path_min_confidence: float = setting(0.7, "newest-answer confidence needed for path_evidence", lo=0, hi=1)
    # "Back on route" (and relocalizing while on route) needs the run to advance at this
    # fraction of the recorded pace (0 disables; the first fix may stand still).
    # Value: 0.3 (643b5c7): the rule came from nordland_detour, where the matcher sat on one
    # look-alike frame for 16 frames (docs/guidance.md; 0 then gave 5 wrong position claims
    # of 213 at 311f156; the same figures in the last sweep). Only 0 was swept: 0.3 itself
    # is the first value, not tuned.
    min_rejoin_pace: float = setting(0.3, "back on route needs this fraction of the recorded pace (0 = off)",
                                     lo=0, hi=10)
    # Per query frame, how far the route index may step back / forward and still be
    # consistent. Forward 4 = walking up to 4x faster than recorded when the walk is
    # processed at the recording's frame rate; raise it if queries are sparser.
    # Values: the first design's, not tuned (forward 4 stands for the 4x above).
    max_step_back: int = setting(3, "route frames a consistent match may step back per query frame",
                                 **_FRAMES)
    max_step_forward: int = setting(4, "route frames a consistent match may step forward per query frame",
                                    **_FRAMES1)
    # Position = robust line (Theil-Sen) through the confident matches of the last
    # ``pace_window_s`` seconds (at least ``position_window`` matches), read at "now".
    # Values: position_window 5, the first design's, not tuned; pace_window_s 10 s (6 s in
    # the first design) from docs/guidance.md (e2b510a): 82/96 position claims right
    # against 77/93 with 6 s on that day's matcher (later sweeps: 6 s as good).
    position_window: int = setting(5, "fewest confident matches the position line is fitted through",
                                   **_FRAMES1)
    pace_window_s: float = setting(10.0, "seconds of confident matches the position line is fitted through",
                                   lo=0, lo_open=True, hi=3600)
    # A position is spoken (progress, landmarks, arrival, where-am-I) only on a frame
    # whose own match lies within this many route frames of that line: a matcher that
    # lags or sticks shows up as a residual, and then silence beats a wrong position.
    # Value: 2.0, its first value (ed9151c), kept by docs/guidance.md's sweep: 1.0 lost 3
    # landmark cues (on e2b510a's matcher also its one "back on route" within 10 frames),
    # 3.0 was no better.
    tight_residual_frames: float = setting(2.0, "a position is spoken only if the frame's match is this close"
                                           " to the line", lo=0, lo_open=True, hi=100_000)
    # Progress cadence in percent of the route (0 disables); detailed uses its own.
    # Values: the first design's (25 and 10), not tuned.
    progress_step_percent: float = setting(25.0, "progress cue every this many percent (0 = off)", lo=0,
                                           hi=100)
    detailed_progress_step_percent: float = setting(10.0, "progress cadence in detailed verbosity (0 = off)",
                                                    lo=0, hi=100)
    # Announce a landmark when it is this many seconds ahead at the current pace...
    # Value: 8 s, the first design's, not tuned.
    landmark_ahead_s: float = setting(8.0, "announce a landmark this many seconds ahead", **_SECONDS)
    # ...or, when no pace is known (no timestamps, standing still), this many frames.
    # Value: 8, the first design's, not tuned.
    landmark_ahead_frames: int = setting(8, "...or this many frames ahead when no pace is known", **_FRAMES)
    # "Ahead" must have been heard out in full this many seconds before the landmark is
    # reached at the current pace (the cue's deadline: the audio engine, which knows how
    # long the words take, drops it rather than run it into "reached").
    # Value: 1 s, its first value (f924cb8), not tuned (docs/heard.md reports it, no sweep).
    reached_gap_s: float = setting(1.0, '"ahead" must be heard out this many seconds before the '
                                   "landmark", lo=0, hi=60)
    # Within this many route frames of a landmark counts as reached (0: at or past it;
    # 1 was early by one frame on Nordland's +-1 tolerance, docs/guidance.md).
    # Value: 0 (1 in the first design), for that reason (ed9151c).
    landmark_reached_frames: int = setting(0, "within this many frames of a landmark counts as reached",
                                           **_FRAMES)
    # "Arrived" once the position is within this many frames of the last route frame.
    # Value: 2, the first design's, not tuned.
    arrive_frames: int = setting(2, '"Arrived" within this many frames of the route\'s end', **_FRAMES)
    # After "Arrived", a new position fix (or relocalization) at least this many route
    # frames before the end means the arrival was mistaken or the walk goes round again:
    # guidance resumes from there, and the walker is told.
    # Value: 10, its first value (f924cb8), not tuned.
    rearm_frames: int = setting(10, 'after "Arrived", a fix this many frames before the end resumes '
                                "guidance", **_FRAMES)
    # Repeat "still off route" this often while off route (0 disables; not in quiet).
    # Value: 30 s, the first design's, not tuned.
    off_route_reminder_s: float = setting(30.0, 'repeat "still off route" this often (0 = off)', **_SECONDS)
    # Detailed only: a soft tick this often while confidently on route (0 disables).
    # Value: 10 s, the first design's, not tuned.
    tick_every_s: float = setting(10.0, "detailed: a soft tick this often while on route (0 = off)",
                                  **_SECONDS)
    # where_am_i answers with a position only if a confident match is this recent.
    # Value: 3 s, the first design's, not tuned.
    position_fresh_s: float = setting(3.0, "where am I answers a position only from a match this recent",
                                      lo=0, lo_open=True, hi=3600)
    # Where the route was recorded with a GNSS receiver and the walk has one too, a fix
    # farther from the route's fixes than both fixes' errors allow takes the position
    # away (``nav/gnss_gate.py``): "off route" when it is outside every recorded fix's
    # allowance, no position when it is outside those of the matched place (within
    # ``gnss_near_s`` of route time of it). The camera alone said "off route" 13-34 s
    # after a detour began on the Gardens Point day walks (docs/honest_walks.md).
    # Values chosen before any use from typical consumer-receiver figures, not measured
    # here (no dataset of this project records GNSS): horizontal error about ``gnss_error_m``
    # per unit of HDOP at one sigma (5 m: single-frequency consumer receivers' usual
    # user-equivalent range error), ``gnss_sigmas`` 3 of it for the pair of fixes, and
    # never less than ``gnss_floor_m`` (30 m: street multipath moves a consumer fix by
    # 10-30 m with a good HDOP; below that a fix is not trusted to rule a place out).
    # Deep urban canyons can move a fix by up to 100 m (the plausibility bound,
    # docs/reliability.md), mostly with a worse HDOP and so a wider allowance; where a
    # fix is that wrong with a good HDOP, the gate takes a true position away for as
    # long as it lasts (``gnss_gate = false`` turns it off).
    # ``gnss_near_s`` 10 s of route: the matched place may be a few frames off (the
    # matcher's wrong answers lie within 5 frames of the truth on the pace walks).
    gnss_gate: bool = setting(True, "a GNSS fix far from the route's recorded fixes takes the position away")
    gnss_error_m: float = setting(5.0, "gnss_gate: one-sigma horizontal error per unit of HDOP, metres",
                                  lo=0, lo_open=True, hi=1000)
    gnss_sigmas: float = setting(3.0, "gnss_gate: how many combined errors a fix may be from a recorded one",
                                 lo=0, lo_open=True, hi=100)
    gnss_floor_m: float = setting(30.0, "gnss_gate: the least allowance, metres", lo=0, hi=10_000)
    gnss_near_s: float = setting(10.0, "gnss_gate: route seconds either side of the matched place whose "
                                 "fixes count as there", lo=0, hi=3600)
    # While tracking, a walker the camera's IMU says is standing (``MatchResult.standing``)
    # has neither left the route nor moved along it, so for up to this long a frame that
    # speaks against the track (a bus passing in front of the camera, people crossing)
    # is neutral (and "where am I?" does not reckon the walker on past where they
    # stopped). A walker who moves on is counted again at once. Without an IMU verdict
    # nothing changes.
    # Value: 120 s, chosen before any use: longer than most waits at a signalled
    # crossing (a pedestrian cycle is 60-120 s), and a bound because an IMU that takes a
    # smooth ride (a wheelchair, a tram) for standing would otherwise keep "off route"
    # from being said at all; 0 = off. Not measured on walks: no dataset here records an
    # IMU (tests/test_imu_standing.py, a real stop with the view blocked).
    imu_hold_s: float = setting(120.0, "while the IMU says the walker stands, frames against the track are "
                                "neutral for up to this many seconds (0 = off)", **_SECONDS)

    def __post_init__(self) -> None:
        check_fields(self, "[policy]")


@dataclass(frozen=True)
class RouteFacts:
    """What the policy needs to know about the route (plain data, no descriptors).

    ``cum_dist_m[i]`` is the distance walked from frame 0 to frame i, from GNSS when
    the route has fixes, else from ``frame_spacing_m``; ``None`` when neither is known
    (landmarks are then announced as "ahead" without a distance).
    """

    name: str
    n_frames: int
    landmarks: tuple[Landmark, ...] = ()
    timestamps: tuple[float, ...] | None = None
    frame_spacing_m: float | None = None
    cum_dist_m: tuple[float, ...] | None = None
    fixes: RouteFixes | None = field(default=None, compare=False)

    def __post_init__(self) -> None:
        if self.n_frames < 2:
            raise RouteFileError(f"route {self.name!r}: needs at least 2 frames, "
                                 f"has {self.n_frames}")
        for lm in self.landmarks:
            if not 0 <= lm.frame_index < self.n_frames:
                raise RouteFileError(f"route {self.name!r}: landmark {lm.label!r} at frame "
                                     f"{lm.frame_index} outside 0..{self.n_frames - 1}")
        if self.timestamps is not None and len(self.timestamps) != self.n_frames:
            raise RouteFileError(f"route {self.name!r}: {len(self.timestamps)} timestamps "
                                 f"for {self.n_frames} frames")
        if self.cum_dist_m is not None and len(self.cum_dist_m) != self.n_frames:
            raise RouteFileError(f"route {self.name!r}: {len(self.cum_dist_m)} distances "
                                 f"for {self.n_frames} frames")
        if self.cum_dist_m is None and self.frame_spacing_m is not None:
            if not self.frame_spacing_m > 0:
                raise RouteFileError(f"route {self.name!r}: frame spacing must be > 0 m")
            object.__setattr__(self, "cum_dist_m", tuple(
                float(i * self.frame_spacing_m) for i in range(self.n_frames)))
        object.__setattr__(self, "landmarks",
                           tuple(sorted(self.landmarks, key=lambda lm: lm.frame_index)))

    @classmethod
    def from_route(cls, route, frame_spacing_m: float | None = None) -> "RouteFacts":
        """From a loaded ``Route``: GNSS distances when at least two frames have fixes,
        else ``frame_spacing_m`` (argument, or ``route.meta["frame_spacing_m"]``)."""
        n = len(route)
        cum = gnss_cumulative_m(route.gnss, n) if route.gnss else None
        if frame_spacing_m is None and route.meta.get("frame_spacing_m") is not None:
            frame_spacing_m = float(route.meta["frame_spacing_m"])
        ts = tuple(float(x) for x in np.asarray(route.timestamps, dtype=float)) \
            if route.timestamps is not None and len(route.timestamps) == n else None
        return cls(name=route.name, n_frames=n, landmarks=tuple(route.landmarks),
                   timestamps=ts, frame_spacing_m=frame_spacing_m, cum_dist_m=cum,
                   fixes=RouteFixes.from_fixes(route.gnss[:n]) if route.gnss else None)

    def distance_m(self, a: float, b: float) -> float | None:
        """Route distance from frame ``a`` to frame ``b`` (fractional frames allowed)."""
        if self.cum_dist_m is None:
            return None
        idx = np.arange(self.n_frames)
        return float(np.interp(b, idx, self.cum_dist_m) - np.interp(a, idx, self.cum_dist_m))

    @cached_property
    def frames_per_second(self) -> float | None:
        """The recording's usual frame rate (median spacing), None without timestamps."""
        spacing = usual_spacing(self.timestamps)
        return None if spacing is None else 1.0 / spacing

    @property
    def length_m(self) -> float | None:
        return None if self.cum_dist_m is None else float(self.cum_dist_m[-1])


# Fixes that moved less than this over the whole route say nothing about its length: a
# receiver indoors (holding its last fix) or lying still while the route was recorded
# gives a few centimetres of rounding, which was said as "about 1 metre" with every
# distance cue "in about 1 metre". Two consumer fixes' error apart (5 m each).
GNSS_MOVED_M = 10.0


def gnss_cumulative_m(gnss, n_frames: int, smooth: int = 5) -> tuple[float, ...] | None:
    """Cumulative walked distance per frame from per-frame fixes (None entries allowed).

    Fixes are smoothed with a centred moving average of ``smooth`` fixes first, because
    GNSS jitter while standing would otherwise add metres that were never walked.
    Frames without a fix get their distance interpolated between neighbouring fixes.
    None with fewer than two fixes, or fixes that moved less than ``GNSS_MOVED_M``.
    """
    have = [(i, f) for i, f in enumerate(gnss[:n_frames]) if f is not None]
    if len(have) < 2:
        return None
    lat = np.array([f.lat for _, f in have], dtype=float)
    lon = np.array([f.lon for _, f in have], dtype=float)
    if smooth > 1:
        lat, lon = _symmetric_mean(lat, smooth // 2), _symmetric_mean(lon, smooth // 2)
    r = EARTH_RADIUS_M
    p1, p2 = np.radians(lat[:-1]), np.radians(lat[1:])
    dphi, dlmb = p2 - p1, np.radians(lon[1:] - lon[:-1])
    a = np.sin(dphi / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dlmb / 2) ** 2
    steps = 2 * r * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))
    cum_at_fix = np.concatenate([[0.0], np.cumsum(steps)])
    if cum_at_fix[-1] < GNSS_MOVED_M:
        return None
    idx = np.array([i for i, _ in have], dtype=float)
    return tuple(float(x) for x in np.interp(np.arange(n_frames), idx, cum_at_fix))


def _symmetric_mean(x: np.ndarray, half: int) -> np.ndarray:
    """Centred moving average whose window shrinks at the ends, so end points (and any
    straight track) are kept exactly."""
    c = np.concatenate([[0.0], np.cumsum(x)])
    i = np.arange(len(x))
    k = np.minimum(half, np.minimum(i, len(x) - 1 - i))
    return (c[i + k + 1] - c[i - k]) / (2 * k + 1)


class _State(str, Enum):
    UNKNOWN = "unknown"  # no position fix yet (start, camera back)
    ON = "on"
    OFF = "off"


@dataclass
class _Obs:
    query_index: int
    route_index: int
    t: float
    confidence: float = 1.0
    agrees: bool = True  # the single-frame nearest neighbour is near route_index


@dataclass
class _Memory:
    """Everything the policy remembers between updates (mutable, private)."""

    state: _State = _State.UNKNOWN
    searching: int = 0  # frames without a fix while UNKNOWN
    notice_said: bool = False  # "Route not found yet." said since the last fix
    search_start_t: float | None = None  # first frame of this search (start, camera back)
    next_notice_t: float | None = None  # when "not found yet" is due again
    notice_interval_s: float = 0.0
    ever_fixed: bool = False  # any position fix on this walk
    wrong_route_said: bool = False
    rearmed: bool = False  # a fix well before the end after "Arrived" (see rearm_frames)
    against: int = 0  # evidence against the track while ON (see off_route_frames)
    misses: int = 0  # rejected frames since the last run member while searching
    good_run: list[_Obs] = field(default_factory=list)
    window: deque = field(default_factory=deque)  # accepted _Obs while ON
    pos: int | None = None
    tight: bool = False  # the newest frame's match agreed with the track line
    last_accepted: _Obs | None = None
    last_confident_t: float | None = None
    standing_since: float | None = None  # while ON: when the IMU's "standing" began
    passed: set = field(default_factory=set)  # indices into RouteFacts.landmarks
    ahead_said: set = field(default_factory=set)
    progress_said: float = 0.0
    last_off_cue_t: float | None = None
    last_tick_t: float | None = None
    last_cue: Cue | None = None
    arrived: bool = False
    frame: int = -1
    times: deque = field(default_factory=lambda: deque(maxlen=32))  # (query_index, t)


class CuePolicy:
    """Turns ``MatchResult``s into ``Cue``s; see the module docstring for the rules."""

    def __init__(self, route: RouteFacts, settings: PolicySettings | None = None) -> None:
        self.route = route
        self.settings = settings or PolicySettings()
        self.verbosity = Verbosity(self.settings.verbosity)
        self._m = _Memory()
        self.gnss_gated = 0  # matched frames whose position a GNSS fix took away

    # ----------------------------------------------------------------- public API
    @property
    def position(self) -> int | None:
        """Current robust route-frame estimate, or None while not on route."""
        return self._m.pos if self._m.state is _State.ON else None

    @property
    def state(self) -> str:
        return self._m.state.value

    def position_at(self, t: float) -> int | None:
        """The position a where-am-I answer at time ``t`` states (None: it states none)."""
        mem, s = self._m, self.settings
        fresh = (mem.last_confident_t is not None
                 and t - mem.last_confident_t <= s.position_fresh_s)
        if mem.state is not _State.ON or not fresh or mem.against >= 2 or mem.pos is None \
                or not mem.tight:
            return None
        # Dead reckoning since the newest accepted match, at the walker's own pace, and
        # not past the moment the IMU said the walker stopped.
        fps = self._pace_fps() or 0.0
        until = t if mem.standing_since is None else min(t, mem.standing_since)
        dt = min(max(0.0, until - mem.last_accepted.t), s.position_fresh_s) if mem.last_accepted else 0
        return int(min(self.route.n_frames - 1, math.floor(mem.pos + fps * dt + 0.5)))

    def start(self, t: float) -> list[Cue]:
        text = "Navigation started."
        if self.verbosity is not Verbosity.QUIET:
            parts = [f"Route {self.route.name}" if self.route.name else "Route"]
            if self.route.length_m is not None:
                parts.append(f"about {_metres(self.route.length_m)}")
            if self.route.landmarks:
                k = len(self.route.landmarks)
                parts.append(_count(k, "landmark"))
            text += " " + ", ".join(parts) + "."
        return self._emit([Cue(CueKind.STARTED, text, Priority.HIGH, time=t)])

    def update(self, m: MatchResult, fix: GnssFix | None = None) -> list[Cue]:
        """The cues of one matched frame; ``fix``: the walker's GNSS fix at that frame,
        if any (``gnss_gate``)."""
        mem, s = self._m, self.settings
        m = self._gated(m, fix)
        mem.frame = m.query_index
        t = float(m.timestamp)
        obs = None if m.route_index is None else \
            _Obs(m.query_index, int(m.route_index), t, float(m.confidence),
                 s.nn_agree_frames <= 0 or m.best_index is None
                 or abs(m.best_index - m.route_index) <= s.nn_agree_frames)
        if obs is not None and obs.confidence >= s.position_confidence:
            mem.last_confident_t = t
        mem.times.append((m.query_index, t))
        if self._held(m, obs, t):
            cues = []  # standing (the IMU says): not leaving the route, not moving along it
        elif mem.state is _State.ON and obs is None and m.unsure and m.novelty < s.repeat_novelty:
            cues = []  # standing still, most likely: no evidence either way
        elif mem.state is _State.ON:
            cues = self._update_on(obs, t)
        else:
            cues = self._update_searching(obs, t, m)
        if mem.rearmed:
            mem.rearmed = False
            pct = int(round(100.0 * mem.pos / (self.route.n_frames - 1)))
            cues.append(self._cue(CueKind.INFO, f"Not at the end: about {pct} percent along.",
                                  Priority.HIGH, t))
        if mem.arrived:
            # Past the end: leaving the route and coming back are still news; position
            # cues resume only on a fix well before the end (rearm_frames).
            cues = [c for c in cues if c.kind in (CueKind.ARRIVED, CueKind.OFF_ROUTE,
                                                   CueKind.BACK_ON_ROUTE)]
        return self._emit(cues)

    def _held(self, m: MatchResult, obs: _Obs | None, t: float) -> bool:
        """Is this frame neutral because the IMU says the tracked walker stands
        (``imu_hold_s``)? Only a frame that would count against the track is held; the
        rest take their usual course."""
        mem, s = self._m, self.settings
        if mem.state is not _State.ON or not m.standing or s.imu_hold_s <= 0:
            mem.standing_since = None
            return False
        if mem.standing_since is None:
            mem.standing_since = t
        supports = obs is not None and self._consistent(mem.last_accepted, obs, mem.pos)
        return not supports and t - mem.standing_since <= s.imu_hold_s

    def _gated(self, m: MatchResult, fix: GnssFix | None) -> MatchResult:
        """``m`` as the GNSS gate lets it through (``nav/gnss_gate.py``); counts the
        frames it took a position from (``gnss_gated``)."""
        s = self.settings
        if not s.gnss_gate or fix is None or self.route.fixes is None:
            return m
        fps = self.route.frames_per_second or 1.0
        decided = verdict(m.route_index, fix, self.route.fixes, int(round(s.gnss_near_s * fps)),
                          s.gnss_error_m, s.gnss_sigmas, s.gnss_floor_m)
        out = gate(m, decided)
        if out is not m and m.route_index is not None:
            self.gnss_gated += 1
        return out

    def where_am_i(self, t: float) -> list[Cue]:
        mem = self._m
        pos = self.position_at(t)
        if pos is not None:
            text = self._position_words(pos)
        elif mem.state is _State.OFF and not mem.good_run:
            # (with a run of route matches building up, "off route" may already be old)
            last = self._last_passed_label()
            text = "Off route." + (f" Last known position after {last}." if last else "")
        else:
            text = "Position uncertain."
        return self._emit([Cue(CueKind.WHERE_AM_I, text, Priority.HIGH, time=t,
                               frame=mem.frame)])

    def repeat_last(self, t: float) -> list[Cue]:
        last = self._m.last_cue
        if last is None:
            return []
        return [replace(last, time=t, priority=max(last.priority, Priority.NORMAL))]

    def finish(self, t: float) -> list[Cue]:
        if self._m.arrived:
            return []
        return self._emit([Cue(CueKind.INFO, "Navigation ended.", Priority.HIGH, time=t,
                               frame=self._m.frame)])

    def camera_lost(self, t: float) -> list[Cue]:
        """The camera stopped delivering frames: urgent, and forget the position."""
        mem = self._m
        mem.state, mem.searching, mem.notice_said = _State.UNKNOWN, 0, False
        mem.search_start_t = mem.next_notice_t = None
        mem.against, mem.misses, mem.good_run, mem.tight = 0, 0, [], False
        mem.window.clear()
        return self._emit([Cue(CueKind.CAMERA_LOST, "Camera lost.", Priority.URGENT,
                               earcon=EARCONS[CueKind.CAMERA_LOST], time=t, frame=mem.frame)])

    def camera_back(self, t: float) -> list[Cue]:
        return self._emit([Cue(CueKind.CAMERA_BACK, "Camera back. Finding your position.",
                               Priority.HIGH, time=t, frame=self._m.frame)])

    # ----------------------------------------------------------------- state machine
    def _update_searching(self, obs: _Obs | None, t: float, m: MatchResult) -> list[Cue]:
        """UNKNOWN or OFF: wait for a sustained consistent run before trusting a position.

        Only confident matches join the run; a low-confidence match consistent with it is
        neutral, one rejected frame inside the run is tolerated, two end it.
        """
        mem, s = self._m, self.settings
        cues: list[Cue] = []
        if mem.state is _State.UNKNOWN:
            cues.extend(self._not_found_notices(t))
        confident = self._confident(obs)
        if not confident:
            consistent = obs is not None and mem.good_run and \
                self._consistent(mem.good_run[-1], obs)
            if not consistent:
                mem.misses += 1
                if mem.misses >= 2:
                    mem.good_run = []
            if obs is None and mem.state is _State.OFF and self._talks() and not mem.good_run \
                    and not mem.arrived \
                    and s.off_route_reminder_s > 0 and mem.last_off_cue_t is not None \
                    and t - mem.last_off_cue_t >= s.off_route_reminder_s:
                mem.last_off_cue_t = t
                cues.append(self._cue(CueKind.OFF_ROUTE, "Still off route.", Priority.HIGH, t))
            return cues
        path_run = self._path_run(m)
        if len(path_run) > len(mem.good_run) + 1 and self._chain(path_run) \
                and path_run[-1].route_index == obs.route_index:
            mem.good_run = path_run[:-1]  # the window solution already has the run
        self._extend_run(obs)
        mem.misses = 0
        if len(mem.good_run) < s.back_on_frames or \
                not self._run_is_tight(mem.good_run, moving=mem.state is _State.OFF):
            return cues
        # Position fix: trust the run.
        was, told, passed = mem.state, mem.notice_said, set(mem.passed)
        self._fix_position(mem.good_run[-max(s.position_window, s.back_on_frames):])
        if was is _State.OFF:
            missed = [self.route.landmarks[i].label for i in sorted(mem.passed - passed)]
            cues.append(self._cue(CueKind.BACK_ON_ROUTE, "Back on route." + _missed_words(missed),
                                  Priority.HIGH, t))
        elif told:
            # The user heard "not found yet": tell them it now is.
            cues.append(self._cue(CueKind.BACK_ON_ROUTE, "On route.", Priority.HIGH, t))
        elif self.verbosity is Verbosity.DETAILED:
            cues.append(self._cue(CueKind.INFO, "Position found.", Priority.NORMAL, t,
                                  earcon=EARCONS[CueKind.TICK]))
        mem.last_tick_t = t
        cues.extend(self._position_cues(t, quiet_progress=True))
        return cues

    def _update_on(self, obs: _Obs | None, t: float) -> list[Cue]:
        mem, s = self._m, self.settings
        consistent = obs is not None and self._consistent(mem.last_accepted, obs, mem.pos)
        confident = self._confident(obs)
        stale = mem.last_accepted is None or t - mem.last_accepted.t > s.pace_window_s / 2
        if stale and confident:
            # No support for a while: the old position says little about where a new
            # match should be, so re-acquire it from a consistent run, as when rejoining
            # (silently: the user was never told "off route").
            mem.tight = False
            self._extend_run(obs)
            if len(mem.good_run) >= 2:
                mem.against = max(0, mem.against - 2)
            if len(mem.good_run) >= s.back_on_frames and self._run_is_tight(mem.good_run, True):
                self._fix_position(mem.good_run[-max(s.position_window, s.back_on_frames):])
            return []
        if consistent and not confident:
            mem.tight = False
            return []  # neutral: neither moves the position nor counts against it
        if not consistent:
            mem.tight = False
            mem.against += 1
            if confident:
                # A confident match that disagrees with the track: remember it as a
                # possible start of a relocalization run.
                self._extend_run(obs)
                if len(mem.good_run) >= s.back_on_frames and self._run_is_tight(mem.good_run, True):
                    # The matcher consistently puts us elsewhere on the route: follow it.
                    self._fix_position(mem.good_run[-s.position_window:])
                    return []
            elif obs is None:
                mem.good_run = []
            if mem.against >= s.off_route_frames:
                mem.state, mem.good_run, mem.misses, mem.tight = _State.OFF, [], 0, False
                mem.window.clear()
                mem.last_off_cue_t = t
                return [self._cue(CueKind.OFF_ROUTE, self._off_route_words(t), Priority.URGENT, t)]
            return []
        mem.against = max(0, mem.against - 2)
        mem.good_run = []
        mem.window.append(obs)
        mem.last_accepted = obs
        est, resid = self._estimate()
        mem.tight = resid <= s.tight_residual_frames
        recent = [o.route_index for o in list(mem.window)[-s.position_window:]]
        if est >= mem.pos:
            mem.pos = est
        elif len(recent) >= s.position_window and \
                all(r < mem.pos - s.max_step_back for r in recent):
            mem.pos = est  # sustained evidence that we are behind: accept it
        if not mem.tight or mem.against > 0:
            return []  # the matcher disagrees with its own track: say nothing now
        return self._position_cues(t)

    def _fix_position(self, run: list[_Obs]) -> None:
        """Start tracking from a trusted run of matches (first fix, rejoin, relocalize)."""
        mem, s = self._m, self.settings
        mem.state, mem.against, mem.misses, mem.good_run = _State.ON, 0, 0, []
        mem.searching, mem.notice_said = 0, False
        mem.search_start_t = mem.next_notice_t = None
        mem.ever_fixed = True
        mem.window = deque(run, maxlen=64)
        mem.last_accepted = run[-1]
        mem.pos, resid = self._estimate()
        mem.tight = resid <= s.tight_residual_frames
        if mem.arrived and mem.pos < self.route.n_frames - 1 - s.arrive_frames - s.rearm_frames:
            # A mistaken arrival, or round again: guide from here (landmarks ahead anew).
            mem.arrived, mem.rearmed = False, True
            ahead = {i for i, lm in enumerate(self.route.landmarks) if lm.frame_index > mem.pos}
            mem.passed -= ahead
            mem.ahead_said -= ahead
            mem.progress_said = 0.0
        # Landmarks clearly behind the new position were passed while we were not
        # tracking; announcing them now would be old (and maybe wrong) news.
        for i, lm in enumerate(self.route.landmarks):
            if lm.frame_index < mem.pos - s.landmark_reached_frames:
                mem.passed.add(i)
                mem.ahead_said.add(i)
        mem.progress_said = max(mem.progress_said, self._milestone(mem.pos))

    def _run_is_tight(self, run: list[_Obs], moving: bool = False) -> bool:
        """Do the run's matches lie on one forward line (none off it by more than the
        tight residual)? A matcher stuck on one frame while the others move is not.
        ``moving``: the line must also advance at ``min_rejoin_pace`` of the recorded
        pace -- whoever rejoins the route has just walked onto it, while a sequence
        matcher that jumped ahead onto look-alike frames tends to sit on one of them."""
        if len(run) < 3:
            return True
        ts = np.array([o.t for o in run])
        ys = np.array([o.route_index for o in run], dtype=float)
        slope = _theil_sen(ts, ys)
        if slope is None:
            return True
        rate = self.route.frames_per_second
        if moving and rate is not None and slope < self.settings.min_rejoin_pace * rate:
            return False
        resid = ys - (np.median(ys - slope * ts) + slope * ts)
        return bool(np.max(np.abs(resid)) <= self.settings.tight_residual_frames)

    def _estimate(self) -> tuple[int, float]:
        """(position, residual of the newest match): a robust line through the recent
        accepted matches, read at the newest one's time (a plain median would lag half
        a window, and would follow a matcher that sticks on one frame)."""
        mem, s = self._m, self.settings
        win = list(mem.window)
        t_end = win[-1].t
        recent = [o for o in win[-s.position_window:] if t_end - o.t <= s.pace_window_s]
        fps = self._pace_fps() or 0.0
        est = float(np.median([o.route_index + fps * (t_end - o.t) for o in recent]))
        # Fewer than 3 recent matches: a position, but not one to speak.
        resid = abs(win[-1].route_index - est) if len(recent) >= 3 else math.inf
        return int(min(self.route.n_frames - 1, max(0, math.floor(est + 0.5)))), resid

    # ----------------------------------------------------------------- cues from position
    def _position_cues(self, t: float, quiet_progress: bool = False) -> list[Cue]:
        mem, s, r = self._m, self.settings, self.route
        pos = mem.pos
        assert pos is not None
        cues: list[Cue] = []
        if mem.arrived:
            return cues
        if pos >= r.n_frames - 1 - s.arrive_frames:
            mem.arrived = True
            at = [i for i, lm in enumerate(r.landmarks)
                  if i not in mem.passed and lm.frame_index >= pos - s.landmark_reached_frames]
            text = f"Arrived at {r.landmarks[at[-1]].label}." if at else "Arrived."
            return [self._cue(CueKind.ARRIVED, text, Priority.HIGH, t)]
        reached = [i for i, lm in enumerate(r.landmarks)
                   if i not in mem.passed and lm.frame_index <= pos + s.landmark_reached_frames]
        late = [i for i in reached if r.landmarks[i].frame_index < pos - s.landmark_reached_frames - 1]
        for i in late:  # passed while the track was not tight: too late to say "reached"
            mem.passed.add(i)
            mem.ahead_said.add(i)
        reached = [i for i in reached if i not in late]
        if reached:
            for i in reached:
                mem.passed.add(i)
                mem.ahead_said.add(i)
            lm = r.landmarks[reached[-1]]
            text = f"Reached {lm.label}."
            if self.verbosity is Verbosity.DETAILED:
                left = len(r.landmarks) - len(mem.passed)
                text += f" {left} to go." if left else " No more landmarks."
            cues.append(self._cue(CueKind.LANDMARK_REACHED, text, Priority.HIGH, t))
        nxt = self._next_landmark()
        if self._talks():
            if nxt is not None and nxt not in mem.ahead_said and self._is_ahead_soon(nxt, pos):
                mem.ahead_said.add(nxt)
                lm = r.landmarks[nxt]
                d = r.distance_m(pos, lm.frame_index)
                label = lm.label[:1].upper() + lm.label[1:]
                if d is None or d < 4:
                    text = f"{label} ahead."
                else:
                    text = f"{label} in about {_metres(d)}."
                if reached:
                    # Two landmarks close together: one utterance, said at once, rather
                    # than an "ahead" queued behind "reached" that comes too late.
                    cues[-1] = replace(cues[-1], text=f"{cues[-1].text} {text}")
                else:
                    cues.append(self._cue(CueKind.LANDMARK_AHEAD, text, Priority.NORMAL, t,
                                          deadline=self._deadline(nxt, pos, t)))
        milestone = self._milestone(pos)
        if milestone > mem.progress_said:
            mem.progress_said = milestone
            if self._talks() and not cues and not quiet_progress:
                # Not worth saying if it would run into the next landmark's cue.
                cues.append(self._cue(CueKind.PROGRESS, self._progress_words(milestone, pos),
                                      Priority.LOW, t, deadline=self._deadline(nxt, pos, t)))
        if self.verbosity is Verbosity.DETAILED and s.tick_every_s > 0:
            if cues:
                mem.last_tick_t = t
            elif mem.last_tick_t is None or t - mem.last_tick_t >= s.tick_every_s:
                mem.last_tick_t = t
                cues.append(self._cue(CueKind.TICK, "", Priority.LOW, t))
        return cues

    def _next_landmark(self) -> int | None:
        """Index of the first landmark not passed yet (None: all passed)."""
        return next((i for i in range(len(self.route.landmarks)) if i not in self._m.passed), None)

    def _deadline(self, i: int | None, pos: int, t: float) -> float | None:
        """When a cue said at ``t`` must have been heard out: ``reached_gap_s`` before
        landmark ``i`` at the walker's pace (None: no landmark, or no pace known)."""
        secs = None if i is None else self._seconds_to(i, pos)
        return None if secs is None else t + max(0.0, secs - self.settings.reached_gap_s)

    def _is_ahead_soon(self, i: int, pos: int) -> bool:
        secs = self._seconds_to(i, pos)
        if secs is not None:
            return secs <= self.settings.landmark_ahead_s
        return self.route.landmarks[i].frame_index - pos <= self.settings.landmark_ahead_frames

    def _seconds_to(self, i: int, pos: int) -> float | None:
        """Seconds until landmark ``i`` at the walker's pace (the recorded pace while
        their own is not known yet); None when neither is known or they stand still."""
        lm = self.route.landmarks[i]
        fps = self._pace_fps()
        if fps is not None and fps > 0.05:
            return (lm.frame_index - pos) / fps
        ts = self.route.timestamps
        if fps is None and ts is not None:
            return float(ts[lm.frame_index] - ts[pos])
        return None

    def _not_found_notices(self, t: float) -> list[Cue]:
        """Never localized yet (start, camera back): "Route not found yet." after
        ``not_found_notice_frames``, then again at doubling intervals, once with "This
        may be the wrong route." after ``wrong_route_after_s`` without any fix."""
        mem, s = self._m, self.settings
        mem.searching += 1
        if mem.search_start_t is None:
            mem.search_start_t = t
        due = (not mem.notice_said and mem.searching >= s.not_found_notice_frames) or \
            (mem.next_notice_t is not None and t >= mem.next_notice_t)
        wrong = (not mem.ever_fixed and not mem.wrong_route_said and s.wrong_route_after_s > 0
                 and t - mem.search_start_t >= s.wrong_route_after_s)
        if not (due or wrong):
            return []
        first = not mem.notice_said
        mem.notice_said = True
        mem.notice_interval_s = s.not_found_repeat_s if first else 2 * mem.notice_interval_s
        mem.next_notice_t = t + mem.notice_interval_s if s.not_found_repeat_s > 0 else None
        text = "Route not found yet."
        if wrong:
            mem.wrong_route_said = True
            text += " This may be the wrong route."
        return [self._cue(CueKind.INFO, text, Priority.NORMAL, t)]

    def _off_route_words(self, t: float) -> str:
        """"Off route." and what the device still knows: how long ago the walk was last
        on the route, and the last landmark passed."""
        mem = self._m
        parts = []
        if mem.last_accepted is not None and t - mem.last_accepted.t >= 5.0:
            parts.append(f"{_round_s(t - mem.last_accepted.t)} ago")
        last = self._last_passed_label()
        if last:
            parts.append(f"after {last}")
        return "Off route." + (f" Last on route {', '.join(parts)}." if parts else "")

    def _pace_fps(self) -> float | None:
        """Route frames per second over the last ``pace_window_s`` (Theil-Sen slope)."""
        mem = self._m
        if not mem.window:
            return None
        t_end = mem.window[-1].t
        pts = [(o.t, o.route_index) for o in mem.window
               if t_end - o.t <= self.settings.pace_window_s]
        if len(pts) < 3:
            return None
        slope = _theil_sen(np.array([p[0] for p in pts]), np.array([p[1] for p in pts], float))
        return None if slope is None else max(slope, 0.0)

    def _milestone(self, pos: int) -> float:
        step = self._progress_step()
        if step <= 0:
            return 0.0
        pct = 100.0 * pos / (self.route.n_frames - 1)
        m = math.floor(pct / step + 1e-9) * step
        return m if m < 100 else 0.0

    def _progress_step(self) -> float:
        if self.verbosity is Verbosity.DETAILED:
            return self.settings.detailed_progress_step_percent
        return self.settings.progress_step_percent

    def _progress_words(self, milestone: float, pos: int) -> str:
        names = {25.0: "A quarter of the way.", 50.0: "Half way.",
                 75.0: "Three quarters of the way."}
        text = names.get(round(milestone, 6), f"{int(round(milestone))} percent of the way.")
        d = self.route.distance_m(pos, self.route.n_frames - 1)
        if d is not None:
            text += f" About {_metres(d)} to go."
        else:
            left = len(self.route.landmarks) - len(self._m.passed)
            if left:
                text += f" {_count(left, 'landmark')} to go."
        return text

    def _position_words(self, pos: int) -> str:
        r = self.route
        pct = int(round(100.0 * pos / (r.n_frames - 1)))
        text = f"About {pct} percent along."
        last = self._last_passed_label()
        if last:
            text += f" Passed {last}."
        i = self._next_landmark()
        nxt = None if i is None else r.landmarks[i]
        if nxt is not None:
            d = r.distance_m(pos, nxt.frame_index)
            text += f" Next {nxt.label}" + (f", in about {_metres(d)}." if d and d >= 4
                                            else ".")
            left = len(r.landmarks) - len(self._m.passed)
            if left > 1:
                text += f" {left} landmarks to go."
        else:
            d = r.distance_m(pos, r.n_frames - 1)
            text += f" About {_metres(d)} to the end." if d else " Nearly at the end."
        return text

    def _last_passed_label(self) -> str | None:
        passed = sorted(self._m.passed)
        return self.route.landmarks[passed[-1]].label if passed else None

    # ----------------------------------------------------------------- helpers
    def _extend_run(self, obs: _Obs) -> None:
        """Add a confident match to the run of consistent matches (rejoining or
        relocalizing), starting a new run when it does not continue the old one."""
        mem = self._m
        if mem.good_run and not self._consistent(mem.good_run[-1], obs):
            mem.good_run = []
        mem.good_run.append(obs)

    def _path_run(self, m: MatchResult) -> list[_Obs]:
        """The trailing matched run of the window solution (``m.recent``) as observations
        carrying this frame's confidence; [] when the setting is off or none is given."""
        s = self.settings
        if not s.path_evidence or not m.recent or m.recent[-1] is None \
                or m.confidence < s.path_min_confidence:
            return []
        times = dict(self._m.times)
        out: list[_Obs] = []
        for back, ri in enumerate(reversed(m.recent)):
            qi = m.query_index - back
            if ri is None or qi not in times:
                break
            out.append(_Obs(qi, int(ri), times[qi], float(m.confidence)))
        return out[::-1]

    def _chain(self, run: list[_Obs]) -> bool:
        return all(self._consistent(a, b) for a, b in zip(run, run[1:]))

    def _consistent(self, prev: _Obs | None, obs: _Obs, ref: int | None = None) -> bool:
        """Is ``obs`` a plausible next step after ``prev`` (position ``ref`` if given)?"""
        if prev is None:
            return True
        dq = max(1, obs.query_index - prev.query_index)
        step = obs.route_index - (prev.route_index if ref is None else ref)
        return -self.settings.max_step_back <= step <= self.settings.max_step_forward * dq

    def _confident(self, obs: _Obs | None) -> bool:
        """Evidence that may move the position: confident, and the matcher's sequence
        answer agrees with the single-frame nearest neighbour."""
        return obs is not None and obs.confidence >= self.settings.position_confidence and obs.agrees

    def _talks(self) -> bool:
        return self.verbosity is not Verbosity.QUIET

    def _cue(self, kind: CueKind, text: str, priority: Priority, t: float,
             earcon: str | None = None, deadline: float | None = None) -> Cue:
        return Cue(kind, text, priority, earcon=earcon or EARCONS.get(kind), time=t,
                   frame=self._m.frame, deadline=deadline)

    def _emit(self, cues: list[Cue]) -> list[Cue]:
        for c in cues:
            if c.text:
                self._m.last_cue = c
        return cues


def _theil_sen(ts: np.ndarray, ys: np.ndarray) -> float | None:
    """Median of pairwise slopes (pairs at least 0.5 s apart): one stray match does not
    tilt it. None when the points span under 1.5 s."""
    if len(ts) < 3 or ts[-1] - ts[0] < 1.5:
        return None
    i, j = np.triu_indices(len(ts), k=1)
    dt = ts[j] - ts[i]
    keep = dt >= 0.5
    return float(np.median((ys[j] - ys[i])[keep] / dt[keep]))


def _missed_words(labels: list[str]) -> str:
    """" Missed: crossing." for landmarks passed while off the route (at most two named)."""
    if not labels:
        return ""
    named = " and ".join(labels[:2])
    more = len(labels) - 2
    return f" Missed: {named}" + (f" and {more} more." if more > 0 else ".")


def _round_s(secs: float) -> str:
    """"20 seconds", "2 minutes": what a listener can take in at once."""
    if secs < 60:
        return f"{max(5, int(5 * round(secs / 5)))} seconds"
    minutes = int(round(secs / 60))
    return _count(minutes, "minute")


def _metres(d: float) -> str:
    """A distance as it is said: "1 metre", "7 metres", "25 metres" (``_round_m``)."""
    return _count(_round_m(d), "metre")


def _count(n: int, noun: str) -> str:
    """A count as it is said: "1 landmark", "2 landmarks"."""
    return f"{n} {noun}" if n == 1 else f"{n} {noun}s"


def _round_m(d: float) -> int:
    """Calm, not falsely precise: whole metres below 10, then steps of 5."""
    if d < 10:
        return max(1, int(round(d)))
    return int(5 * round(d / 5))
