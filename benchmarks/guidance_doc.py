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
    pos, off, back, join = tot["position"], tot["off_within"], tot["back_within"], tot["join_within"]
    parts = [
        f"position claims {'met' if pos[0] == pos[1] else 'not met'} ({pos[0]}/{pos[1]})",
        f"off route within {gw.TARGET_OFF} {'met' if off[0] == off[1] else 'not met'} ({off[0]}/{off[1]})",
        f"back on route within {gw.TARGET_BACK} of rejoining {'met' if back[0] == back[1] else 'not met'} "
        f"({back[0]}/{back[1]})",
    ]
    first = (f" The issue's target reads \"from rejoining\"; a walk that starts off the route "
             f"rejoins nothing, and its first fix is reported beside the targets: within "
             f"{gw.TARGET_BACK} frames on {join[0]} of {join[1]} walks (slowest {tot['join_max']}"
             + ("; see \"What is still missed\")." if join[0] < join[1] else ")."))
    return "; ".join(parts) + "." + first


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
  "off route"; from the first truly-on frame after an off part to the first "back on
  route" (a *rejoining*: the issue's "from rejoining to back on route"); and, on the walks
  that start off the route (`*_first_third`), from the first truly-on frame to "On
  route." (the walk's *first fix*: it has never been on the route, so nothing is
  rejoined; reported against the same 10 frames). `0 f` = announced on that very frame;
  "never" = not announced before the truth changed again. (Until this round the first
  fixes were counted together with the rejoinings.)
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
(slowest {tot['back_max']} frames), first fix within {gw.TARGET_BACK} frames of reaching the route
(walks that start off it): **{tot['join_within'][0]}/{tot['join_within'][1]}** (slowest {tot['join_max']}
frames), false "off route" while truly on route: **{tot['false_off']}**.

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

## What changed in the last rounds, and what each part bought

Replayed through the policy (it is pure, so a replay is exactly what the pipeline says)
on the recorded matcher answers of each version; same 12 walks, same scoring.

| matcher | policy | position claims correct | landmark cues correct | off route within 5 f (slowest) | back on route or first fix within 10 f, counted together (slowest) | false off route |
|---|---|---|---|---|---|---|
| free-start window (three rounds ago) | three rounds ago | 194/214 (91 %) | 79/82 | 2/6 (34) | 1/8 (35) | 2 |
| free-start window | two rounds ago | 196/211 (93 %) | 79/82 | 3/6 (31) | 2/8 (35) | 3 |
| window memory + route time axis (two rounds ago) | three rounds ago | 206/212 (97 %) | 82/82 | 5/6 (6) | 4/8 (36) | 1 |
| window memory + route time axis (two rounds ago) | two rounds ago | 209/209 (100 %) | 81/81 | 6/6 (5) | 6/8 (36) | 1 |
| + repeated views are not new evidence (last round) | two rounds ago | 208/208 (100 %) | 81/81 | 6/6 (5) | 7/8 (36) | 1 |
| + a walk that began off the route enters at its start (this round) | two rounds ago | 210/210 (100 %) | 82/82 | 6/6 (5) | 7/8 (20) | 1 |

**This round: a walk that began away from the route enters it at its start**
(`FlowParams.entry_prior` = 0.5, `entry_free` = 10, `entry_after` = 10;
`match/route_entry.py`). On `gp_first_third_night` the matcher's window held a
look-alike track 40 route frames past the truth at queries 81-89 (the night frames there
are nearer to route frames 50-60 than to the true 13-25), and the true track only won at
query 95. A walker who starts navigating before reaching the route is heading for the
place where the recording began, and the matcher can tell that this is such a walk: it
answered "off route" with confidence >= 0.5 for 18-69 frames in a row before its first
fix on all four first-third walks, and at most 2 in a row before the first fix on any
walk that starts on the route (the eight here, and Gardens Point day and night and the
corridor started at 7-8 different places along each route). So after 10 such answers, joining the route beyond its first 10
columns costs up to 0.5 (rising over the next 10), until one window after the first
confident fix; it never returns after that (someone who leaves the route later rejoins it
wherever they are). `gp_first_third_night`: "On route." 36 -> 20 frames after reaching
the route, matcher precision 0.97 -> 1.00; nothing else here changes (the same 20 frames
with `entry_prior` 0.3 or 1.0, `entry_free` 5 or 20, `entry_after` 5 or 20);
Nordland first third dropped (`benchmarks/match_accuracy.py`): precision at the
operating point 0.941 -> 0.971, F1 0.950 -> 0.965. Walks that start on the route,
anywhere along it: every answer identical (a test checks it; first fixes at 8 starting
places per route unchanged). The price: someone who begins off the route and cuts onto
it half-way is found later than before.

**The last round: a view that stands still is not new evidence** (`FlowParams.still_cosine`,
`match/similarity.py: novelty`, `docs/accuracy.md` study (h)). On `nordland_detour` the
winter train crosses a featureless stretch: 26 consecutive winter frames alike to cosine
0.97-0.99, all nearest to one summer frame. Counted as 26 independent looks, they
"proved" that frame: the matcher held it for 40 steps and let go 11 frames after the
train was back on the route. Now a frame that repeats the view before it counts less (not
at all when identical), and standing still is free for it under every pace hypothesis.
`nordland_detour`: "back on route" 15 -> 5 frames; the demo walk's 5-frame stop is still
held in place. Charging the pace-0.5 hypothesis for standing still instead
(`lower_step_repeat`, commit `a168ac8`, since removed) made a real stop creep ahead.

**Two rounds ago:**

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

* `gp_first_third_night`: its first fix, "On route.", comes 20 frames after the night walk
  reaches the start of the route (query 64; 10 wanted). The matcher answers "off route" until query 81; from
  82 it holds the true track, confident from 84. Before that there is nothing to find:
  at queries 64-76 the true route frames beat the hidden cost by 0.02 a frame on
  average, at most 0.06 (against the 0.3 it costs to join the route), while the same
  walk by day already sees the route's first frames 0.07-0.10 under the hidden cost at
  least 4 frames *before* reaching the route; anything that lets a night walk join
  sooner makes a day walk claim the route before it is there. Tried and not kept (with
  the shipped policy, and the last round's matcher unless said; position claims are the
  100 % target):
  - joining the route's first frames without the switch cost (a start bonus), on top of
    the entry prior: 20 -> 18 frames, 2 wrong position claims on the day walk; an earlier
    version without the entry prior: 36 -> 13 frames, 4 wrong claims;
  - a hidden cost per query frame from the spread of its own row: 36 -> 30 frames, 2
    wrong claims;
  - an illumination step before the network (gamma so that the frame's mean grey is
    0.45): single-frame recall@1 night against day 0.43 -> 0.52, first fix 36 -> 24
    frames, but the corridor's first fix 9 -> 14 frames and 1 wrong claim on the day walk;
  - descriptors that tolerate a sideways step (the route is walked on the left, the
    query on the right): averaging each feature map over 5 columns before the selection
    (single-frame recall@1 day 0.68 -> 0.90, night 0.43 -> 0.66, Nordland 0.62 ->
    0.46), or keeping each route frame also as its left and right 85 % crops, the
    nearest of the three counting (recall@1 day 0.84, night 0.64, Nordland 0.60). They
    find the night walk in 8 and 10 frames, and both make off-route Gardens Point frames
    look like route frames: matcher precision on the off-route day walk 0.98 -> 0.84 /
    0.87, and 8 / 6 wrong position claims on the day walks, among them "Arrived." at
    query 56 of the first-third day walk, before it has reached the route at all;
  - a bigger network slice (EfficientNet-Lite2 from PyPI, block 18, 7x7 maps): recall@1
    day 0.80, night 0.62, corridor 0.91, Nordland 0.51: the same trade as the pooling,
    not carried further.
  So the night first fix waits for a descriptor that is robust to darkness without
  being loose about place; we found none that installs from PyPI (descriptors trained
  for place recognition -- NetVLAD, CosPlace, MixVPR and the like -- download their
  weights at run time from their authors' hosts; the `patchnetvlad` wheel carries none).
* `nordland_detour`: the matcher rejects 10 on-route frames in a row (steps 22-31,
  confidence up to 0.7 for "off"; the winter frames from step 18 on all have summer
  frame 39 as nearest neighbour, nowhere near the truth, then scattered ones): one false
  "off route". Since
  the last round the rejoining at step 180 is matched from step 180 on, and "back on route"
  follows after `back_on_frames`.
* Where-am-I at the first frame after rejoining still says "Off route." (scored wrong:
  the truth changed one frame earlier).
* Confidence is calibrated: on every walk but the corridor's, every match with
  confidence >= 0.7 lies within tolerance (last column; on Nordland it was 85 % two rounds
  ago), which is why the policy asks 0.7 of the window solution before it takes a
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
