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


def target_words(tot: dict) -> str:
    """Which of the issue's three targets this run meets, in words."""
    pos, off, back = tot["position"], tot["off_within"], tot["back_within"]
    parts = [
        f"position claims {'met' if pos[0] == pos[1] else 'not met'} ({pos[0]}/{pos[1]})",
        f"off route within {gw.TARGET_OFF} {'met' if off[0] == off[1] else 'not met'} ({off[0]}/{off[1]})",
        f"back on route within {gw.TARGET_BACK} {'met' if back[0] == back[1] else 'not met'} "
        f"({back[0]}/{back[1]}; see \"What is still missed\")",
    ]
    return "; ".join(parts) + "."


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
within 10. This run: {target_words(tot)}

Every wrong cue of this run:

| walk | query frame | cue | text | why wrong |
|---|---|---|---|---|
{wrong_rows}

Figures (x = query frame, y = route frame; green = true range, grey columns = truly off
route, red dots = confident matches, pink = low-confidence matches, blue = the policy's
position, red/green vertical lines = "off route"/"back on route" cues, cyan lines =
landmarks): `docs/img/guidance_gp_detour_day.png`, `guidance_gp_detour_night.png`,
`guidance_gp_offroute_night.png`, `guidance_gp_first_third_night.png`.

## What changed in the last two rounds, and what each part bought

Replayed through the policy (it is pure, so a replay is exactly what the pipeline says)
on the recorded matcher answers of each version; same 12 walks, same scoring.

| matcher | policy | position claims correct | landmark cues correct | off route within 5 f (slowest) | back on route within 10 f (slowest) | false off route |
|---|---|---|---|---|---|---|
| free-start window (two rounds ago) | two rounds ago | 194/214 (91 %) | 79/82 | 2/6 (34) | 1/8 (35) | 2 |
| free-start window | last round | 196/211 (93 %) | 79/82 | 3/6 (31) | 2/8 (35) | 3 |
| window memory + route time axis (last round) | two rounds ago | 206/212 (97 %) | 82/82 | 5/6 (6) | 4/8 (36) | 1 |
| window memory + route time axis (last round) | last round | 209/209 (100 %) | 81/81 | 6/6 (5) | 6/8 (36) | 1 |
| + repeated views are not new evidence (this round) | last round | see "Results" | | | | |

**This round: a view that stands still is not new evidence** (`FlowParams.still_cosine`,
`match/similarity.py: novelty`, `docs/accuracy.md` study (h)). On `nordland_detour` the
winter train crosses a featureless stretch: 26 consecutive winter frames alike to cosine
0.97-0.99, all nearest to one summer frame (d = 0.80 against c = 0.93). Counted as 26
independent looks, they "proved" that frame: the matcher held it for 40 steps with
confidence 0.7-0.9 and let go 11 frames after the train was back on the route. Now a
frame that repeats the view before it counts less (not at all when identical): its
distances move towards `c`, and standing still is free for it under every pace
hypothesis (a walker whose view does not change is most likely waiting, at a crossing
say; walking on at the hypothesis' pace stays free too). `nordland_detour`: matcher
precision 0.84 -> 1.00, "back on route" 15 -> 5 frames after rejoining; the demo walk's
5-frame stop is still held in place (matcher precision 0.982, unchanged). Nothing on
Gardens Point or the corridor changes: their walking frames are alike to at most 0.79.
Charging the pace-0.5 hypothesis for standing still instead (`lower_step_repeat` = 1,
commit `a168ac8`, since removed)
fixed the same walk but made a real stop creep ahead (demo precision 0.938): not
shipped.

**The last round:**

*The matcher* (`intoer_app/match/`, details in `docs/accuracy.md`, study (g)):

* *The window remembers.* The paper's sliding window starts every frame from scratch:
  any route frame may begin the 30-frame explanation for free. On the night detour that
  let a window explain itself as "off route for 25 frames, then the look-alike frames
  after the cut", because night matches are barely cheaper than the hidden cost, and on
  day walks it let each window re-pick its pace and stick on look-alike frames. Now a slid
  window's first row starts from what the previous window said about that frame, per
  pace hypothesis, capped at `window_memory` = 3.0 (the price of relocalizing anywhere
  else), and another pace takes over at `pace_switch_cost` = 1.5. Matcher precision on
  `gp_full_day` 0.92 -> 0.99, `gp_offroute_day` 0.83 -> 0.98.
* *The route has a time axis.* Where the recording's timestamps jump, the graph gets as
  many unrecorded columns as frames would have been taken (cost `c`, no hidden node,
  motion prior kept), so a path crosses the hole at walking pace and the frames meanwhile
  are "off route". On the detour walks below the route files keep the original times, so
  the matcher knows 40 s (Gardens Point), 22 s (corridor) or 60 steps (Nordland) are
  missing; before, it stepped across the cut onto the look-alike frames after it and
  answered them confidently for up to 20 frames (`gp_detour_day` "off route" delay 34 ->
  3 frames). **This is information a real detour does not give:** a walker who leaves a
  route recorded without a hole gets no help from it. Walks (b) and the first-third
  walks have no hole, and their "off route" / "back on route" delays come from the
  descriptors and window memory alone.
* *The window solution is reported.* `MatchResult.recent` holds the current solution's
  answers for the last 10 frames; when the walker rejoins, it already shows the
  rejoining several frames back.

*The policy*:

* `path_evidence` (new): a rejoining run may be taken from `MatchResult.recent` when the
  newest answer has `path_min_confidence` = 0.7 (with 0.5 look-alike stretches at the
  start of the first-third walks were trusted too: 5 wrong claims). "Back on route"
  within 10 frames: 4/8 -> 6/8.
* `min_rejoin_pace` (new, 0.3): "back on route" (and relocalizing while on route) needs
  the run to advance at 0.3 of the recorded pace. On `nordland_detour` the matcher sat on
  one look-alike route frame for 16 frames with confidence 0.9 while the train was still
  on the cut-out part; whoever rejoins a route has just walked onto it. The first fix of
  a walk may stand still.
* `off_route_frames` 6 -> 5: the matcher's longest run of rejections while truly on route
  (first column below) is now short enough outside Nordland's winter tunnel stretch.
* While off route and confident route matches are arriving, "Where am I?" answers
  "Position uncertain." instead of "Off route." and the 30 s reminder waits: "off route"
  may already be old news.

## What is still missed

The matcher's answers on these walks, as the policy sees them:

{matcher}

* `gp_first_third_night`: the night walk reaches the start of the route at query 64; the
  matcher answers "off route" for 30 of the next 31 frames (17 in a row, first column;
  night against day has recall@1 0.43, and a first fix has no earlier track to lean on),
  with a 3-frame look-alike 40 route frames on at 81-83 (confidence <= 0.55, which the
  policy ignores); its matches are right from query 95 and confident from 100, where
  "On route." is said. Nothing in the answers says "on route" earlier: at queries 66-79
  the true route frames beat the hidden cost by 0.00-0.06 a frame (less than the switch
  cost over a few frames), and from 90 the window's solution holds the right track but
  with confidence 0.12-0.23, because the look-alike track 40 frames on costs nearly as
  much. Tried this round and not kept: a route-start prior (joining at the first 10 route frames
  without the switch cost: 36 -> 13 frames, but the day walk sees look-alikes of the
  route's start before it gets there and heard 4 wrong position claims) and a hidden
  cost per query frame from the spread of its own row (night rows scatter less than the
  route's day frames, 0.028 against 0.038: 36 -> 30 frames, with 2 wrong claims
  elsewhere). This is the descriptor's limit at night, not something the policy can see.
* `nordland_detour`: the matcher rejects 10 on-route frames in a row (steps 22-31,
  confidence up to 0.7 for "off"; the winter frames from step 18 on all have summer
  frame 39 as nearest neighbour, nowhere near the truth, then scattered ones): one false
  "off route". Since
  this round the rejoining at step 180 is matched from step 180 on, and "back on route"
  follows after `back_on_frames`.
* Where-am-I at the first frame after rejoining still says "Off route." (scored wrong:
  the truth changed one frame earlier).
* Confidence is calibrated: on every walk but the corridor's, every match with
  confidence >= 0.7 lies within tolerance (last column; on Nordland it was 85 % before
  this round), which is why the policy asks 0.7 of the window solution before it takes a
  rejoining from it.

## Defaults (`PolicySettings`, TOML table `[policy]`)

{_defaults(settings)}

Earlier rounds set `off_route_frames` (now 5), `not_found_notice_frames` 10,
`pace_window_s` 10, `tight_residual_frames` 2.0, `landmark_reached_frames` 0 ("reached"
at, not one frame before, the landmark: 1 was early on Nordland's ±1 tolerance) and
`nn_agree_frames` 0 (requiring the single-frame nearest neighbour to agree removed about
a fifth of the right claims, mostly at night).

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
* "Back on route" / relocalization need a run whose matches lie on one forward line,
  advancing at `min_rejoin_pace` of the recorded pace; the run may come from the
  matcher's window solution (`path_evidence`) when the newest answer is confident.
* While off route with route matches arriving, where-am-I says "Position uncertain." and
  the off-route reminder waits.
* After `pace_window_s / 2` seconds without a supporting match the position is
  re-acquired from a consistent run (silently), not judged against the stale position.
* `nn_agree_frames` (off by default): optionally ignore matches whose single-frame
  nearest neighbour disagrees.
* After "Arrived", walking on off the end of the route gives one "Off route." (the
  off-route file (b) walks 98 frames past the end), then nothing more.
"""
