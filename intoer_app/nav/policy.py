"""The cue policy: what the user hears, decided from the matcher's answers alone.

Pure and deterministic: no clocks, no I/O. Time comes from the ``MatchResult``
timestamps and the ``t`` arguments, so a replayed walk produces exactly the cues of the
live walk. A wrong confident cue is worse than silence, hence the hysteresis: one odd
frame never flips on/off route, nothing about position is said while confidence is low,
and the position estimate is a median that never steps backwards on one frame.
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field, replace
from enum import Enum

import numpy as np

from intoer_app.errors import ConfigError, RouteFileError
from intoer_app.match.result import MatchResult
from intoer_app.route.model import Landmark
from intoer_app.speak.cue import Cue, CueKind, Priority

# Earcon names (see speak/earcons.py) attached to cue kinds.
EARCONS: dict[CueKind, str] = {
    CueKind.TICK: "tick",
    CueKind.OFF_ROUTE: "off_route",
    CueKind.BACK_ON_ROUTE: "back_on_route",
    CueKind.LANDMARK_AHEAD: "landmark",
    CueKind.LANDMARK_REACHED: "landmark",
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


@dataclass(frozen=True)
class PolicySettings:
    """Cue policy knobs (TOML table ``[policy]``). Frame counts are query frames."""

    verbosity: str = "normal"  # quiet | normal | detailed
    # A match below this confidence counts like a rejected (off-route) frame and never
    # moves the position.
    min_confidence: float = 0.5
    # Consecutive rejected / low-confidence / inconsistent frames before "off route":
    # announced on the 4th, i.e. within 5 frames of leaving the route.
    off_route_frames: int = 4
    # Extra rejected frames tolerated before the first position fix (the matcher's
    # running statistics settle during the first frames of a walk).
    start_grace_frames: int = 5
    # Consecutive confident, mutually consistent matches before "back on route"
    # (announced on the 5th, within 10 frames of rejoining).
    back_on_frames: int = 5
    # Per query frame, how far the route index may step back / forward and still be
    # consistent. Forward 4 = walking up to 4x faster than recorded when the walk is
    # processed at the recording's frame rate; raise it if queries are sparser.
    max_step_back: int = 3
    max_step_forward: int = 4
    # Position = median of the last ``position_window`` confident matches.
    position_window: int = 5
    # Own pace along the route from the confident matches of the last seconds.
    pace_window_s: float = 6.0
    # Progress cadence in percent of the route (0 disables); detailed uses its own.
    progress_step_percent: float = 25.0
    detailed_progress_step_percent: float = 10.0
    # Announce a landmark when it is this many seconds ahead at the current pace...
    landmark_ahead_s: float = 8.0
    # ...or, when no pace is known (no timestamps, standing still), this many frames.
    landmark_ahead_frames: int = 8
    # Within this many route frames of a landmark counts as reached.
    landmark_reached_frames: int = 1
    # "Arrived" once the position is within this many frames of the last route frame.
    arrive_frames: int = 2
    # Repeat "still off route" this often while off route (0 disables; not in quiet).
    off_route_reminder_s: float = 30.0
    # Detailed only: a soft tick this often while confidently on route (0 disables).
    tick_every_s: float = 10.0
    # where_am_i answers with a position only if a confident match is this recent.
    position_fresh_s: float = 3.0

    def __post_init__(self) -> None:
        try:
            Verbosity(self.verbosity)
        except ValueError:
            raise ConfigError(f"policy: verbosity must be quiet, normal or detailed, "
                              f"not {self.verbosity!r}") from None
        if not 0.0 <= self.min_confidence <= 1.0:
            raise ConfigError(f"policy: min_confidence {self.min_confidence} not in [0, 1]")
        for name in ("off_route_frames", "back_on_frames", "position_window"):
            if getattr(self, name) < 1:
                raise ConfigError(f"policy: {name} must be >= 1")
        for name in ("start_grace_frames", "max_step_back", "landmark_ahead_frames",
                     "landmark_reached_frames", "arrive_frames"):
            if getattr(self, name) < 0:
                raise ConfigError(f"policy: {name} must be >= 0")
        if self.max_step_forward < 1:
            raise ConfigError("policy: max_step_forward must be >= 1")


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
                   timestamps=ts, frame_spacing_m=frame_spacing_m, cum_dist_m=cum)

    def distance_m(self, a: float, b: float) -> float | None:
        """Route distance from frame ``a`` to frame ``b`` (fractional frames allowed)."""
        if self.cum_dist_m is None:
            return None
        idx = np.arange(self.n_frames)
        return float(np.interp(b, idx, self.cum_dist_m) - np.interp(a, idx, self.cum_dist_m))

    @property
    def length_m(self) -> float | None:
        return None if self.cum_dist_m is None else float(self.cum_dist_m[-1])


def gnss_cumulative_m(gnss, n_frames: int, smooth: int = 5) -> tuple[float, ...] | None:
    """Cumulative walked distance per frame from per-frame fixes (None entries allowed).

    Fixes are smoothed with a centred moving average of ``smooth`` fixes first, because
    GNSS jitter while standing would otherwise add metres that were never walked.
    Frames without a fix get their distance interpolated between neighbouring fixes.
    """
    have = [(i, f) for i, f in enumerate(gnss[:n_frames]) if f is not None]
    if len(have) < 2:
        return None
    lat = np.array([f.lat for _, f in have], dtype=float)
    lon = np.array([f.lon for _, f in have], dtype=float)
    if smooth > 1:
        lat, lon = _symmetric_mean(lat, smooth // 2), _symmetric_mean(lon, smooth // 2)
    r = 6371008.8
    p1, p2 = np.radians(lat[:-1]), np.radians(lat[1:])
    dphi, dlmb = p2 - p1, np.radians(lon[1:] - lon[:-1])
    a = np.sin(dphi / 2) ** 2 + np.cos(p1) * np.cos(p2) * np.sin(dlmb / 2) ** 2
    steps = 2 * r * np.arcsin(np.sqrt(np.clip(a, 0.0, 1.0)))
    cum_at_fix = np.concatenate([[0.0], np.cumsum(steps)])
    if cum_at_fix[-1] <= 0:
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


@dataclass
class _Memory:
    """Everything the policy remembers between updates (mutable, private)."""

    state: _State = _State.UNKNOWN
    grace: int = 0
    bad_run: int = 0
    good_run: list[_Obs] = field(default_factory=list)
    window: deque = field(default_factory=deque)  # accepted _Obs while ON
    bad_hist: deque = field(default_factory=deque)  # recent frames: True = not supporting
    pos: int | None = None
    last_accepted: _Obs | None = None
    last_confident_t: float | None = None
    passed: set = field(default_factory=set)  # indices into RouteFacts.landmarks
    ahead_said: set = field(default_factory=set)
    progress_said: float = 0.0
    last_off_cue_t: float | None = None
    last_tick_t: float | None = None
    last_cue: Cue | None = None
    arrived: bool = False
    frame: int = -1


class CuePolicy:
    """Turns ``MatchResult``s into ``Cue``s; see the module docstring for the rules."""

    def __init__(self, route: RouteFacts, settings: PolicySettings | None = None) -> None:
        self.route = route
        self.settings = settings or PolicySettings()
        self.verbosity = Verbosity(self.settings.verbosity)
        self._m = _Memory(grace=self.settings.start_grace_frames)

    # ----------------------------------------------------------------- public API
    @property
    def position(self) -> int | None:
        """Current robust route-frame estimate, or None while not on route."""
        return self._m.pos if self._m.state is _State.ON else None

    @property
    def state(self) -> str:
        return self._m.state.value

    def start(self, t: float) -> list[Cue]:
        text = "Navigation started."
        if self.verbosity is not Verbosity.QUIET:
            parts = [f"Route {self.route.name}" if self.route.name else "Route"]
            if self.route.length_m is not None:
                parts.append(f"about {_round_m(self.route.length_m)} metres")
            if self.route.landmarks:
                k = len(self.route.landmarks)
                parts.append(f"{k} landmark{'s' if k != 1 else ''}")
            text += " " + ", ".join(parts) + "."
        return self._emit([Cue(CueKind.STARTED, text, Priority.HIGH, time=t)])

    def update(self, m: MatchResult) -> list[Cue]:
        mem, s = self._m, self.settings
        mem.frame = m.query_index
        if mem.arrived:
            return []
        t = float(m.timestamp)
        confident = m.route_index is not None and m.confidence >= s.min_confidence
        if confident:
            mem.last_confident_t = t
        obs = _Obs(m.query_index, int(m.route_index), t) if confident else None
        if mem.state is _State.ON:
            return self._emit(self._update_on(obs, t))
        return self._emit(self._update_searching(obs, t))

    def where_am_i(self, t: float) -> list[Cue]:
        mem = self._m
        fresh = (mem.last_confident_t is not None
                 and t - mem.last_confident_t <= self.settings.position_fresh_s)
        if mem.state is _State.ON and fresh and sum(mem.bad_hist) < 2 and mem.pos is not None:
            text = self._position_words(mem.pos)
        elif mem.state is _State.OFF:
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
        mem.state, mem.grace = _State.UNKNOWN, 0
        mem.bad_run, mem.good_run = 0, []
        mem.window.clear()
        mem.bad_hist.clear()
        return self._emit([Cue(CueKind.CAMERA_LOST, "Camera lost.", Priority.URGENT,
                               earcon=EARCONS[CueKind.CAMERA_LOST], time=t, frame=mem.frame)])

    def camera_back(self, t: float) -> list[Cue]:
        return self._emit([Cue(CueKind.CAMERA_BACK, "Camera back. Finding your position.",
                               Priority.HIGH, time=t, frame=self._m.frame)])

    # ----------------------------------------------------------------- state machine
    def _update_searching(self, obs: _Obs | None, t: float) -> list[Cue]:
        """UNKNOWN or OFF: wait for a sustained consistent run before trusting a position."""
        mem, s = self._m, self.settings
        cues: list[Cue] = []
        if obs is None:
            mem.good_run = []
            mem.bad_run += 1
            if mem.state is _State.UNKNOWN and mem.bad_run >= s.off_route_frames + mem.grace:
                mem.state = _State.OFF
                mem.last_off_cue_t = t
                cues.append(self._cue(CueKind.OFF_ROUTE, "Off route.", Priority.URGENT, t))
            elif mem.state is _State.OFF and self._talks() and s.off_route_reminder_s > 0 \
                    and mem.last_off_cue_t is not None \
                    and t - mem.last_off_cue_t >= s.off_route_reminder_s:
                mem.last_off_cue_t = t
                cues.append(self._cue(CueKind.OFF_ROUTE, "Still off route.", Priority.HIGH, t))
            return cues
        if mem.good_run and not self._consistent(mem.good_run[-1], obs):
            mem.good_run = []
        mem.good_run.append(obs)
        if len(mem.good_run) >= 2:
            mem.bad_run = 0  # a single random confident match does not end a bad run
        if len(mem.good_run) < s.back_on_frames:
            return cues
        # Position fix: trust the run.
        was = mem.state
        self._fix_position(mem.good_run[-s.position_window:])
        if was is _State.OFF:
            cues.append(self._cue(CueKind.BACK_ON_ROUTE, "Back on route.", Priority.HIGH, t))
        elif self.verbosity is Verbosity.DETAILED:
            cues.append(self._cue(CueKind.INFO, "Position found.", Priority.NORMAL, t,
                                  earcon=EARCONS[CueKind.TICK]))
        mem.last_tick_t = t
        cues.extend(self._position_cues(t, quiet_progress=True))
        return cues

    def _update_on(self, obs: _Obs | None, t: float) -> list[Cue]:
        mem, s = self._m, self.settings
        supports = obs is not None and self._consistent(mem.last_accepted, obs, mem.pos)
        mem.bad_hist.append(not supports)
        if not supports:
            if obs is not None:
                # A confident match that disagrees with the track: remember it as a
                # possible start of a relocalization run.
                if mem.good_run and not self._consistent(mem.good_run[-1], obs):
                    mem.good_run = []
                mem.good_run.append(obs)
            else:
                mem.good_run = []
            if len(mem.good_run) >= s.back_on_frames:
                # The matcher consistently puts us elsewhere on the route: follow it.
                self._fix_position(mem.good_run[-s.position_window:])
                return []
            # "Sustained": all but at most one of the last off_route_frames + 1 frames.
            if sum(mem.bad_hist) >= s.off_route_frames:
                mem.state, mem.good_run, mem.bad_run = _State.OFF, [], 0
                mem.window.clear()
                mem.last_off_cue_t = t
                return [self._cue(CueKind.OFF_ROUTE, "Off route.", Priority.URGENT, t)]
            return []
        mem.good_run = []
        mem.window.append(obs)
        mem.last_accepted = obs
        est = self._estimate()
        recent = [o.route_index for o in list(mem.window)[-s.position_window:]]
        if est >= mem.pos:
            mem.pos = est
        elif len(recent) >= s.position_window and \
                all(r < mem.pos - s.max_step_back for r in recent):
            mem.pos = est  # sustained evidence that we are behind: accept it
        return self._position_cues(t)

    def _fix_position(self, run: list[_Obs]) -> None:
        """Start tracking from a trusted run of matches (first fix, rejoin, relocalize)."""
        mem, s = self._m, self.settings
        mem.state, mem.bad_run, mem.good_run, mem.grace = _State.ON, 0, [], 0
        mem.bad_hist = deque(maxlen=s.off_route_frames + 1)
        mem.window = deque(run, maxlen=64)
        mem.last_accepted = run[-1]
        mem.pos = self._estimate()
        # Landmarks clearly behind the new position were passed while we were not
        # tracking; announcing them now would be old (and maybe wrong) news.
        for i, lm in enumerate(self.route.landmarks):
            if lm.frame_index < mem.pos - s.landmark_reached_frames:
                mem.passed.add(i)
                mem.ahead_said.add(i)
        mem.progress_said = max(mem.progress_said, self._milestone(mem.pos))

    def _estimate(self) -> int:
        """Median of the recent accepted matches, each moved forward by the current pace
        to the time of the newest one (a plain median would lag half a window)."""
        mem, s = self._m, self.settings
        recent = list(mem.window)[-s.position_window:]
        fps = self._pace_fps() or 0.0
        t_end = recent[-1].t
        est = float(np.median([o.route_index + fps * (t_end - o.t) for o in recent]))
        return int(min(self.route.n_frames - 1, max(0, math.floor(est + 0.5))))

    # ----------------------------------------------------------------- cues from position
    def _position_cues(self, t: float, quiet_progress: bool = False) -> list[Cue]:
        mem, s, r = self._m, self.settings, self.route
        pos = mem.pos
        assert pos is not None
        cues: list[Cue] = []
        if pos >= r.n_frames - 1 - s.arrive_frames:
            mem.arrived = True
            at = [i for i, lm in enumerate(r.landmarks)
                  if i not in mem.passed and lm.frame_index >= pos - s.landmark_reached_frames]
            text = f"Arrived at {r.landmarks[at[-1]].label}." if at else "Arrived."
            return [self._cue(CueKind.ARRIVED, text, Priority.HIGH, t)]
        reached = [i for i, lm in enumerate(r.landmarks)
                   if i not in mem.passed and lm.frame_index <= pos + s.landmark_reached_frames]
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
        if self._talks():
            nxt = next((i for i, lm in enumerate(r.landmarks) if i not in mem.passed), None)
            if nxt is not None and nxt not in mem.ahead_said and self._is_ahead_soon(nxt, pos):
                mem.ahead_said.add(nxt)
                lm = r.landmarks[nxt]
                d = r.distance_m(pos, lm.frame_index)
                label = lm.label[:1].upper() + lm.label[1:]
                if d is None or d < 4:
                    text = f"{label} ahead."
                else:
                    text = f"{label} in about {_round_m(d)} metres."
                cues.append(self._cue(CueKind.LANDMARK_AHEAD, text, Priority.NORMAL, t))
        milestone = self._milestone(pos)
        if milestone > mem.progress_said:
            mem.progress_said = milestone
            if self._talks() and not cues and not quiet_progress:
                cues.append(self._cue(CueKind.PROGRESS, self._progress_words(milestone, pos),
                                      Priority.LOW, t))
        if self.verbosity is Verbosity.DETAILED and s.tick_every_s > 0:
            if cues:
                mem.last_tick_t = t
            elif mem.last_tick_t is None or t - mem.last_tick_t >= s.tick_every_s:
                mem.last_tick_t = t
                cues.append(self._cue(CueKind.TICK, "", Priority.LOW, t))
        return cues

    def _is_ahead_soon(self, i: int, pos: int) -> bool:
        s, lm = self.settings, self.route.landmarks[i]
        frames_left = lm.frame_index - pos
        fps = self._pace_fps()
        if fps is not None and fps > 0.05:
            return frames_left / fps <= s.landmark_ahead_s
        ts = self.route.timestamps
        if fps is None and ts is not None:  # no own pace yet: assume the recorded pace
            return ts[lm.frame_index] - ts[pos] <= s.landmark_ahead_s
        return frames_left <= s.landmark_ahead_frames

    def _pace_fps(self) -> float | None:
        """Route frames per second over the last ``pace_window_s`` (least squares)."""
        mem = self._m
        if not mem.window:
            return None
        t_end = mem.window[-1].t
        pts = [(o.t, o.route_index) for o in mem.window
               if t_end - o.t <= self.settings.pace_window_s]
        if len(pts) < 3:
            return None
        ts = np.array([p[0] for p in pts])
        ys = np.array([p[1] for p in pts], dtype=float)
        if ts[-1] - ts[0] < 1.5:
            return None
        # Theil-Sen slope: the median of pairwise slopes ignores a stray match.
        i, j = np.triu_indices(len(ts), k=1)
        dt = ts[j] - ts[i]
        keep = dt >= 0.5
        slope = float(np.median((ys[j] - ys[i])[keep] / dt[keep]))
        return max(slope, 0.0)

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
            text += f" About {_round_m(d)} metres to go."
        else:
            left = len(self.route.landmarks) - len(self._m.passed)
            if left:
                text += f" {left} landmark{'s' if left != 1 else ''} to go."
        return text

    def _position_words(self, pos: int) -> str:
        r = self.route
        pct = int(round(100.0 * pos / (r.n_frames - 1)))
        text = f"About {pct} percent along."
        last = self._last_passed_label()
        if last:
            text += f" Passed {last}."
        nxt = next((lm for i, lm in enumerate(r.landmarks) if i not in self._m.passed), None)
        if nxt is not None:
            d = r.distance_m(pos, nxt.frame_index)
            text += f" Next {nxt.label}" + (f", in about {_round_m(d)} metres." if d and d >= 4
                                            else ".")
            left = len(r.landmarks) - len(self._m.passed)
            if left > 1:
                text += f" {left} landmarks to go."
        else:
            d = r.distance_m(pos, r.n_frames - 1)
            text += f" About {_round_m(d)} metres to the end." if d else " Nearly at the end."
        return text

    def _last_passed_label(self) -> str | None:
        passed = sorted(self._m.passed)
        return self.route.landmarks[passed[-1]].label if passed else None

    # ----------------------------------------------------------------- helpers
    def _consistent(self, prev: _Obs | None, obs: _Obs, ref: int | None = None) -> bool:
        """Is ``obs`` a plausible next step after ``prev`` (position ``ref`` if given)?"""
        if prev is None:
            return True
        dq = max(1, obs.query_index - prev.query_index)
        step = obs.route_index - (prev.route_index if ref is None else ref)
        return -self.settings.max_step_back <= step <= self.settings.max_step_forward * dq

    def _talks(self) -> bool:
        return self.verbosity is not Verbosity.QUIET

    def _cue(self, kind: CueKind, text: str, priority: Priority, t: float,
             earcon: str | None = None) -> Cue:
        return Cue(kind, text, priority, earcon=earcon or EARCONS.get(kind), time=t,
                   frame=self._m.frame)

    def _emit(self, cues: list[Cue]) -> list[Cue]:
        for c in cues:
            if c.text:
                self._m.last_cue = c
        return cues


def _lower_median(values: list[int]) -> int:
    v = sorted(values)
    return v[(len(v) - 1) // 2]


def _round_m(d: float) -> int:
    """Calm, not falsely precise: whole metres below 10, then steps of 5."""
    if d < 10:
        return max(1, int(round(d)))
    return int(5 * round(d / 5))
