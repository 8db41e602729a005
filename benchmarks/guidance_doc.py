"""The text of docs/guidance.md around the numbers that benchmarks/guidance_walks.py measures."""

from __future__ import annotations

from dataclasses import fields

import guidance_walks as gw


def _defaults(settings) -> str:
    rows = ["| setting | default |", "|---|---|"]
    for f in fields(settings):
        rows.append(f"| `{f.name}` | `{getattr(settings, f.name)!r}` |")
    return "\n".join(rows)


def _walk_rows(results) -> str:
    rows = ["| walk | route (kept frames of the route traverse) | query | GT (tolerance) | truly off-route queries |",
            "|---|---|---|---|---|"]
    for r in results:
        w = r.walk
        if w.route_end is not None:
            route = f"`{w.route_dir.name}` {w.seg[0]}..{w.route_end - 1}"
        elif w.drop:
            route = f"`{w.route_dir.name}` {w.seg[0]}..{w.seg[1] - 1} without {w.drop[0]}..{w.drop[1] - 1}"
        else:
            route = f"`{w.route_dir.name}` {w.seg[0]}..{w.seg[1] - 1}"
        tol = "±1" if "nordland" in w.name else "±2"
        off = int((r.gt_lo < 0).sum())
        rows.append(f"| {w.name} | {route} ({r.n_route}) | `{w.query_dir.name}` {w.seg[0]}..{w.seg[1] - 1} "
                    f"| `{w.gt_csv.name}` ({tol}) | {off} |")
    return "\n".join(rows)


def render(results, tab: str, tot: dict, settings, sweep: str, matcher: str, matcher_id: str) -> str:
    pct = gw._pct
    wrong = [(r.walk.name, *x) for r in results for x in r.scores["wrong"]]
    wrong_rows = "\n".join(f"| {n} | {q} | {k} | {t} | {why} |" for n, q, k, t, why in wrong) or "| – | | | | |"
    return f"""# Guidance: what the user hears on real walks that leave the route

Measured by one command (about 3 minutes on 2 CPU cores; it rewrites this page's numbers
and the figures `docs/img/guidance_*.png`):

    nice .venv/bin/python benchmarks/guidance_walks.py

Every walk runs the real pipeline: `record_route` writes a SQLite route file (in a
temporary folder) from the kept frames of one traverse, with synthetic landmarks
"door 1", "door 2", ... every {gw.LANDMARK_EVERY} original frames starting at frame
{gw.LANDMARK_FIRST} (landmarks falling in a removed part are left out); `build_pipeline`
+ `run_walk` then navigate another traverse with the shipped model, matcher
(`FlowParams()` defaults, online) and cue policy (`PolicySettings()` defaults, below).
Matcher of this run: {matcher_id} (the matcher is tuned separately; rerun the command
after it changes).
"Where am I?" is pressed every {gw.WHERE_EVERY} query frames. Frames are assumed
**{1 / gw.FPS:.0f} s apart** (`FPS = {gw.FPS}`; Gardens Point frames are about 1 s apart in
reality; the corridor's rate is not published; a Nordland step is really about 10 s of a
train ride, replayed here at the pedestrian rate so that the policy's seconds-based
horizons mean the same on every set). Delays are given in frames and in seconds at that
rate. One set of defaults for every walk: nothing is tuned per dataset.

## Walks (data in `../shared/datasets/`)

{_walk_rows(results)}

(a) = `gp_detour_*`: a middle segment (frames 80..119) removed from the route, so the
walk leaves the route and rejoins it; (b) = `gp_offroute_*`: the dataset's off-route file
(route = first 100 frames; queries 102..199 have left it, walking past its end);
(c) = `*_first_third` (seed 002 Fig. 18: the first third of the route removed; the walk
starts off the route) and `*_detour` on the corridor and Nordland (bounded to 300 frames
202..501 of Nordland). `gp_full_*` walk the whole route (nothing removed). Ground truth is
remapped onto the kept route frames with `GroundTruth.restrict` / `drop_db`.

## How a cue is scored

* **Position claims** (progress, where-am-I answers that state a position, "back on
  route", "on route" after "route not found yet", "arrived"): correct when the policy's
  position at that moment lies in the query's true route range. The range already holds
  the dataset's tolerance (±2 frames Gardens Point and corridor, ±1 step Nordland). A
  where-am-I "Off route." answer is correct when the query is truly off; "Position
  uncertain." states nothing and is not scored.
* **Landmark "reached"**: the landmark frame lies in the query's true range. **"ahead"**:
  the landmark is not behind the true range and at most `landmark_ahead_s` x FPS +
  `landmark_ahead_frames` route frames ahead of it (the announced horizon).
* **"Off route"** (and "Still off route"): correct when the query truly has no match.
  "False off route" counts the wrong ones.
* **Delays**: from the first truly-off query frame (after being truly on) to the first
  "off route", and from the first truly-on frame after an off part (or the walk's start,
  when it starts off route) to the first "back on route"/"on route"; `0 f` = announced on
  that very frame; "never" = not announced before the truth changed again.
* **"off route" / "back on route" cues**: how often the state was announced (reminders
  not counted); with one truly-off part per walk, 1 / 1 is a calm stream, more is
  flip-flopping.
* **Longest silence on route**: the longest run of truly-on frames without any spoken
  cue (where-am-I answers excluded). **Longest unlocalized**: truly-on frames while the
  policy had no position (it says nothing about position then).

## Results (current defaults)

{tab}

All walks together: position claims correct **{pct(tot['position'])}**, landmark cues correct
**{pct(tot['landmark'])}**, "off route" within {gw.TARGET_OFF} frames of leaving:
**{tot['off_within'][0]}/{tot['off_within'][1]}** (slowest {tot['off_max']} frames), "back on route"
within {gw.TARGET_BACK} frames of rejoining: **{tot['back_within'][0]}/{tot['back_within'][1]}**
(slowest {tot['back_max']} frames), false "off route" while truly on route: **{tot['false_off']}**.

Targets: 100 % of position claims correct, "off route" within 5 frames, "back on route"
within 10. **They are not all met with the matcher as it is** (see "What the matcher would
need"); the policy is tuned so that what it does say is right as often as the matcher
allows, and it stays silent rather than guess.

Every wrong cue of this run:

| walk | query frame | cue | text | why wrong |
|---|---|---|---|---|
{wrong_rows}

Figures (x = query frame, y = route frame; green = true range, grey columns = truly off
route, red dots = confident matches, pink = low-confidence matches, blue = the policy's
position, red/green vertical lines = "off route"/"back on route" cues, cyan lines =
landmarks): `docs/img/guidance_gp_detour_day.png`, `guidance_gp_detour_night.png`,
`guidance_gp_offroute_night.png`, `guidance_gp_first_third_night.png`.

## Before this tuning

The previous policy (`intoer_app/nav/policy.py` of commit 13fb2b2), replayed through the
same matcher answers (the policy is pure), with three matcher versions of that day:

| matcher | policy | position claims correct | landmark cues correct | off route within 5 f (slowest) | back on route within 10 f | false off route |
|---|---|---|---|---|---|---|
| 20:30 (window 10, no switch cost) | previous | 78/104 (75 %) | 34/36 | 1/6 (23) | 3/8 | 55 |
| 20:30 | this one | 82/96 (85 %) | 34/34 | 3/6 (11) | 2/8 | 10 |
| 20:55 (window 20, switch cost 0.2) | previous | 196/217 (90 %) | 71/77 | 1/6 (20) | 5/8 | 21 |
| 20:55 | this one | 173/186 (93 %) | 70/74 | 2/6 (35) | 5/8 | 3 |
| 21:20 (paces, window 30) | previous | 203/224 (91 %) | 77/83 | 1/6 (23) | 2/8 | 13 |
| 21:20 | this one | 194/214 (91 %) | 79/82 | 2/6 (34) | 1/8 | 2 |

The previous policy also said "Off route." at frame 8-9 of every walk whose first frames
the matcher rejected (all night walks with the 20:30 matcher), before any position fix,
and flip-flopped: `gp_full_day` (a walk that never leaves the route) got 9 false "off
route" with the 20:30 matcher.

## The "off route at 0.9 s, then flip-flop" report

Both parts contributed; the policy's part is fixed.

* **Policy**: before the first position fix it said "Off route." after
  `off_route_frames + start_grace_frames` = 9 rejected frames, i.e. 0.9 s at the CLI's
  default 10 fps for folder cameras. A matcher whose running statistics have not settled
  (or a night walk it cannot match) rejects those frames although the user stands on the
  route. Now the policy never says "off route" before it has had a position: after
  `not_found_notice_frames` frames it says once "Route not found yet." and, when it finds
  the route, "On route.".
* **Policy**: it counted a low-confidence match as evidence of having left, and went off
  route on 4 such frames out of 5, while "back on route" took 5 matches; the matcher
  answers the right place with low confidence often (see the precision table below), so
  the two thresholds alternated every few frames. Now a low-confidence match consistent
  with the track is neutral, "off route" needs `off_route_frames` frames against the track
  (a supporting frame takes 2 off the count), a single rejected frame inside a "back on
  route" run is tolerated, and after some seconds without support the position is
  re-acquired from a consistent run instead of judging new matches against a stale
  position (which had turned correct matches after a gap into "evidence" of leaving).
* **Matcher**: it rejects runs of consecutive frames while truly on route (first column
  below; the window-10 matcher of earlier that day: up to 8-9 on Gardens Point day, with
  rejection confidence 1.00). No policy can tell those from truly leaving within 5 frames.

## What the matcher would need

The matcher's answers on these walks, as the policy sees them:

{matcher}

* **Informative rejections, quickly.** "Off route within 5 frames" with no false alarm
  needs on-route rejection runs shorter than 5 frames (first column) and a rejection within
  1-2 frames of truly leaving. On the detour walks the matcher instead carries its path
  along the route past the removed part (second column: truly-off frames it matched
  confidently) -- with the matcher of 20:55 that day, on `gp_detour_day` it answered route
  frames 81..103 for the 36 frames of the removed segment, moving forward at a plausible
  pace with confidence 0.55-0.8, while its single-frame nearest neighbour pointed
  elsewhere (see `docs/img/guidance_gp_detour_day.png` for this run). From the answers alone that is
  indistinguishable from walking on; it causes the "never" in the delay column and most
  wrong position claims. The motion prior and switch cost make leaving costly; the hidden
  cost should win once the frames stop looking like the route.
* **No lag or stick.** Several wrong positions are the matcher sticking on one route frame
  for 3-6 frames while the walker moves on, or running 3-4 frames ahead, with confidence
  0.75-0.9 (e.g. `gp_full_day` queries 153-155 and 167-169 answered 149 and 162-163 with
  the matcher of 21:12). The policy reads a robust line through recent matches and speaks no
  position on a frame whose match is off that line, which absorbs short sticks, not long
  ones.
* **Calibrated confidence.** A confidence where >= `min_confidence` means "within
  tolerance" in >= 99 % of frames (third column) would let the policy speak earlier and be
  right every time.

## Defaults (`PolicySettings`, TOML table `[policy]`)

{_defaults(settings)}

Changed in this tuning (previous value in brackets): `off_route_frames` 6 [4] with the
new neutral low-confidence rule; `not_found_notice_frames` 10 (new; replaces
`start_grace_frames`, which only delayed a start-of-walk "off route" that is no longer
said); `pace_window_s` 10 [6] (with the stuck matcher of the earlier run: 82/96 position
claims correct vs 77/93 with 6 s); `tight_residual_frames` 2.0 (new);
`landmark_reached_frames` 0 [1] ("reached" at, not one frame before, the landmark: 1 was
early on Nordland's ±1 tolerance); `nn_agree_frames` 0 (new, off: requiring the
single-frame nearest neighbour to agree removed a few wrong claims but about a fifth of
the right ones, mostly at night; see the sweep).

One knob at a time around the defaults, replayed through the policy on this run's matcher
answers (the policy is pure, so this is what the pipeline would have said):

{sweep}

## Behaviour added to the policy

* No "off route" before the first fix; "Route not found yet." once, then "On route.".
* Low-confidence matches consistent with the track are neutral while on route.
* Position cues (progress, landmarks, arrival) are spoken only on a frame whose match lies
  within `tight_residual_frames` of the robust line; a landmark passed while the track was
  not tight is not announced late as "reached". Where-am-I states a position only when the
  track is tight and fresh, dead-reckoned at the walker's pace to the moment of asking.
* "Back on route" / relocalization need a run whose matches lie on one forward line.
* After `pace_window_s / 2` seconds without a supporting match the position is
  re-acquired from a consistent run (silently), not judged against the stale position.
* `nn_agree_frames` (off by default): optionally ignore matches whose single-frame
  nearest neighbour disagrees.
* After "Arrived", walking on off the end of the route gives one "Off route." (the
  off-route file (b) walks 98 frames past the end), then nothing more.
"""
