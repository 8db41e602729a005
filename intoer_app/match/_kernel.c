/* The matcher's per-frame loops (match/kernel.py lists them), compiled; first the
 * streaming step's inner loop (stream._step_columns).
 *
 * Built by the package install when a C compiler is there (setup.py, optional) and
 * loaded with ctypes by match/kernel.py; without it the numpy code runs, with the same
 * answers: every cost is an integer and every tie breaks as the numpy code breaks it,
 * and the two loops in floating point (the query's statistics, its 16-bit vector) do
 * numpy's IEEE operations in numpy's order, built without fused multiply-adds
 * (tests/test_match_kernel.py compares each with numpy). Plain C, no Python headers, so
 * a board without python3-dev still builds it.
 *
 * One query row over P pace tracks and n route columns, in place: m and h (P x n,
 * row-major) hold the previous row's matched and hidden path costs on entry and the new
 * row's on return. Column j of the new row reads only columns j - K + 1 .. j of the
 * old one, so the row is computed in tiles of columns from the right, each written
 * back once it is done (the tile to its left reads only columns left of it). Within a
 * tile every loop runs over columns, one step s at a time, so the compiler vectorizes it.
 */
#include <stdint.h>
#include <limits.h>
#include <stdlib.h>
#include <string.h>
#include <math.h>
#include <float.h>

#define BIG ((int32_t)1 << 29)

/* The vectorized loops are compiled for the baseline CPU and for SSE4.1 and AVX2 (x86-64
 * with GCC or Clang): the loader picks the best clone the CPU has when the library is
 * loaded, so a build runs on any x86-64 and uses what it finds there (SSE4.1's integer
 * minimum made the step 2.3x faster than plain SSE2, AVX2 1.3x more). Elsewhere (a
 * Raspberry Pi's aarch64: NEON is its baseline) one version. The helpers are inlined
 * into each clone. */
#if defined(__x86_64__) && (defined(__GNUC__) || defined(__clang__)) && !defined(INTOER_NO_CLONES)
#define CLONES __attribute__((target_clones("avx2", "sse4.1", "default")))
#else
#define CLONES
#endif
/* The step and the route's cosines also get an AVX-512 clone (x86-64-v4, GCC 11 and
 * newer): on this project's 2-core Xeon the step's replayed calls took 0.106 -> 0.086 ms
 * (200-frame route) and 0.89 -> 0.69 ms (100k), the cosines 0.64 -> 0.58 ms; the off-route
 * row's and the index's loops were no faster (hidden_step 0.84 -> 0.96 ms), so they keep
 * CLONES. */
#if defined(__x86_64__) && defined(__GNUC__) && !defined(__clang__) && __GNUC__ >= 11 && !defined(INTOER_NO_CLONES)
#define WIDE_CLONES __attribute__((target_clones("arch=x86-64-v4", "avx2", "sse4.1", "default")))
#else
#define WIDE_CLONES CLONES
#endif
#define INLINE static inline __attribute__((always_inline))
#define MAX_PACES 16
#define TILE 256

static inline int32_t cap(int32_t v) { return v < BIG ? v : BIG; }
/* x where `take` (0 or 1) else y, without a branch, so that loops of it vectorize */
static inline int32_t pick(int take, int32_t x, int32_t y)
{
    const int32_t mask = -(int32_t)take;
    return (x & mask) | (y & ~mask);
}

/* per pace, one tile's running minima and their steps, then the new costs */
typedef struct {
    int32_t mm[TILE], amm[TILE], hh[TILE], ahh[TILE], mw[TILE], amw[TILE];
    int32_t mv[TILE], hv[TILE], sm[TILE], sh[TILE], fl[TILE];
    int32_t v0[TILE + 256], a0[TILE + 256], v1[TILE + 256], a1[TILE + 256]; /* window_min */
    int32_t om[TILE], oh[TILE], qm[TILE], qh[TILE]; /* after the pace take-over */
    int32_t bm[TILE], bmq[TILE], bh[TILE], bhq[TILE]; /* take_over_line: from faster paces */
} Tile;

/* one doubling pass: the window ending at t joined with the one ending at t - step */
INLINE void merge(const int32_t *restrict vi, const int32_t *restrict ai,
                  int32_t *restrict vo, int32_t *restrict ao, int E, int step)
{
    for (int t = 0; t < step && t < E; t++) {
        vo[t] = vi[t];
        ao[t] = ai[t];
    }
    for (int t = step; t < E; t++) { /* ties keep the nearer window */
        const int32_t cv = vi[t - step], ca = ai[t - step] + step;
        const int lt = cv < vi[t];
        vo[t] = pick(lt, cv, vi[t]);
        ao[t] = pick(lt, ca, ai[t]);
    }
}

/* min over s < kk (and s <= j) of x[j - s], and the smallest such s, for the tile's
 * columns a .. a + L - 1: windows doubled in width (log kk passes over the tile and the
 * kk - 1 columns behind it, instead of kk), as stream.window_min does */
INLINE void window_min(const int32_t *restrict x, int64_t a, int L, int64_t kk,
                       int32_t *restrict out, int32_t *restrict arg, Tile *t)
{
    const int back = (int)(kk - 1), E = L + back; /* buffer index u is column a - back + u */
    const int before = a < back ? (int)(back - a) : 0; /* buffer entries before the route */
    int32_t *v[2] = {t->v0, t->v1}, *g[2] = {t->a0, t->a1};
    for (int u = 0; u < before; u++)
        v[0][u] = INT32_MAX; /* before the route: never the minimum */
    for (int u = before; u < E; u++)
        v[0][u] = x[a - back + u];
    for (int u = 0; u < E; u++)
        g[0][u] = 0;
    int cur = 0;
    for (int64_t w = 1; w < kk; w *= 2) {
        const int step = (int)(2 * w <= kk ? w : kk - w); /* the last merge overlaps */
        merge(v[cur], g[cur], v[1 - cur], g[1 - cur], E, step);
        cur = 1 - cur;
        if (2 * w > kk)
            break;
    }
    for (int i = 0; i < L; i++) {
        out[i] = cap(v[cur][i + back]);
        arg[i] = g[cur][i + back];
    }
}

INLINE void minima(Tile *t, const int32_t *restrict mp, const int32_t *restrict hp,
                   const int32_t *restrict scp, int64_t a, int L, int64_t kk)
{
    int32_t *restrict mm = t->mm, *restrict amm = t->amm;
    for (int i = 0; i < L; i++) {
        mm[i] = cap(mp[a + i] + scp[0]);
        amm[i] = 0;
    }
    for (int64_t s = 1; s < kk; s++) { /* smallest s on ties: only a strictly lower value moves */
        const int i0 = s > a ? (int)(s - a) : 0;
        const int32_t cs = scp[s], ss = (int32_t)s;
        const int32_t *restrict mb = mp + a - s;
        for (int i = i0; i < L; i++) {
            const int32_t v = cap(mb[i] + cs);
            const int lt = v < mm[i];
            mm[i] = pick(lt, v, mm[i]);
            amm[i] = pick(lt, ss, amm[i]);
        }
    }
    window_min(hp, a, L, kk, t->hh, t->ahh, t);
    window_min(mp, a, L, kk, t->mw, t->amw, t);
}

INLINE void combine(Tile *t, const int32_t *restrict d, const int32_t *restrict c,
                    const int32_t *restrict entry, int32_t sw, int L)
{
    for (int i = 0; i < L; i++) {
        const int32_t hh = cap(t->hh[i]), mw = cap(t->mw[i]);
        /* matched: from matched, or joining from hidden (ties: from matched) */
        const int32_t hm = cap(hh + sw) + entry[i];
        const int fm = t->mm[i] <= hm;
        t->mv[i] = cap(pick(fm, t->mm[i], hm) + d[i]);
        t->sm[i] = pick(fm, t->amm[i], t->ahh[i]);
        /* hidden: staying off route, or leaving a matched node (ties: stay) */
        const int32_t mh = cap(mw + sw);
        const int fh = mh < hh;
        t->hv[i] = cap(pick(fh, mh, hh) + c[i]);
        t->sh[i] = pick(fh, t->amw[i], t->ahh[i]);
        t->fl[i] = fm | (fh << 1);
    }
}

/* Whether changing pace costs the sum of the steps between neighbouring paces (the
 * shipped |dv| x price on paces in order: 0.5 -> 1.5 costs 0.5 -> 0.67 + ... + 1.33 ->
 * 1.5), both ways; then adj[p] is the price of p <-> p + 1 and the cheapest take-over
 * is found in two sweeps over the paces (take_over_line) instead of a pass per pair. */
static int line_costs(int P, const int32_t *sw, int32_t *adj)
{
    for (int p = 0; p + 1 < P; p++)
        adj[p] = sw[p * P + p + 1];
    for (int q = 0; q < P; q++)
        for (int p = 0; p < P; p++) {
            int64_t along = 0;
            for (int r = q < p ? q : p; r < (q < p ? p : q); r++)
                along += adj[r];
            if ((int64_t)sw[q * P + p] != along)
                return 0;
        }
    return 1;
}

/* every pair of paces: pace p's node takes pace q's cost plus pace_switch[q * P + p] where
 * that is lower (ties: its own, then the lowest pace) */
INLINE void take_over_all(const Tile *tiles, int P, int p, int L, const int32_t *pace_switch,
                          int32_t *restrict om, int32_t *restrict oh, int32_t *restrict qm,
                          int32_t *restrict qh)
{
    for (int q = 0; q < P; q++) {
        const int32_t w = pace_switch[q * P + p];
        const int32_t *restrict xm = tiles[q].mv, *restrict xh = tiles[q].hv;
        for (int i = 0; i < L; i++) {
            const int32_t cm = xm[i] + w, ch = xh[i] + w;
            const int lm = cm < om[i], lh = ch < oh[i];
            om[i] = pick(lm, cm, om[i]);
            qm[i] = pick(lm, q, qm[i]);
            oh[i] = pick(lh, ch, oh[i]);
            qh[i] = pick(lh, q, qh[i]);
        }
    }
}

/* one sweep step: the best of the paces behind (value v, pace q) or pace r itself
 * (value x), plus the price a of the next step; ties go to `prefer_behind` */
INLINE void sweep(int32_t *restrict v, int32_t *restrict q, const int32_t *restrict x, int r,
                  int32_t a, int prefer_behind, int L)
{
    for (int i = 0; i < L; i++) {
        const int behind = prefer_behind ? v[i] <= x[i] : v[i] < x[i];
        v[i] = pick(behind, v[i], x[i]) + a;
        q[i] = pick(behind, q[i], r);
    }
}

/* take_over_all for every pace when the prices lie on a line (line_costs): the lowest
 * price from a slower pace is carried up the paces, from a faster one down, so each
 * node's best is the lower of the two (ties to the slower, the lower pace) against its
 * own (ties to its own); the same values and paces, in 4 P passes instead of P x P */
INLINE void take_over_line(Tile *tiles, int P, int L, const int32_t *adj)
{
    Tile *top = &tiles[P - 1];
    for (int i = 0; i < L; i++) { /* nothing faster than the fastest pace */
        top->bm[i] = top->bh[i] = INT32_MAX;
        top->bmq[i] = top->bhq[i] = P - 1;
    }
    for (int p = P - 2; p >= 0; p--) {
        Tile *t = &tiles[p];
        const Tile *u = &tiles[p + 1];
        memcpy(t->bm, u->bm, sizeof(int32_t) * (size_t)L);
        memcpy(t->bmq, u->bmq, sizeof(int32_t) * (size_t)L);
        memcpy(t->bh, u->bh, sizeof(int32_t) * (size_t)L);
        memcpy(t->bhq, u->bhq, sizeof(int32_t) * (size_t)L);
        sweep(t->bm, t->bmq, u->mv, p + 1, adj[p], 0, L);
        sweep(t->bh, t->bhq, u->hv, p + 1, adj[p], 0, L);
    }
    int32_t fm[TILE], fmq[TILE], fh[TILE], fhq[TILE]; /* from slower paces */
    for (int i = 0; i < L; i++) {
        fm[i] = fh[i] = INT32_MAX;
        fmq[i] = fhq[i] = 0;
    }
    for (int p = 0; p < P; p++) {
        Tile *t = &tiles[p];
        if (p > 0) {
            sweep(fm, fmq, tiles[p - 1].mv, p - 1, adj[p - 1], 1, L);
            sweep(fh, fhq, tiles[p - 1].hv, p - 1, adj[p - 1], 1, L);
        }
        for (int i = 0; i < L; i++) {
            const int slow_m = fm[i] <= t->bm[i], slow_h = fh[i] <= t->bh[i];
            const int32_t cm = pick(slow_m, fm[i], t->bm[i]), ch = pick(slow_h, fh[i], t->bh[i]);
            const int32_t am = pick(slow_m, fmq[i], t->bmq[i]), ah = pick(slow_h, fhq[i], t->bhq[i]);
            const int lm = cm < t->mv[i], lh = ch < t->hv[i];
            t->om[i] = pick(lm, cm, t->mv[i]);
            t->qm[i] = pick(lm, am, p);
            t->oh[i] = pick(lh, ch, t->hv[i]);
            t->qh[i] = pick(lh, ah, p);
        }
    }
}

/* sc: (P, K) motion prior; d, c, entry: (n,) matching, hidden and joining costs;
 * pace_cost: (P,); pace_switch: (P, P) [from * P + to], or 0 = paces never exchange.
 * Out: s_m, s_h (advances), flags (bit 0 matched node came from a matched one, bit 1 the
 * hidden node did), paces (pace taken over: matched node low 4 bits, hidden high 4).
 * Returns 0, -1 when P or K is out of the range the outputs can hold, -2 out of memory. */
WIDE_CLONES int intoer_step_columns(int P, int64_t n, int K, int32_t *m, int32_t *h,
                        const int32_t *d, const int32_t *c, const int32_t *sc, int32_t sw,
                        const int32_t *entry, const int32_t *pace_cost,
                        const int32_t *pace_switch, uint8_t *s_m, uint8_t *s_h,
                        uint8_t *flags, uint8_t *paces)
{
    if (P < 1 || P > MAX_PACES || K < 1 || K > 256)
        return -1;
    Tile *tiles = malloc(sizeof(Tile) * (size_t)P);
    if (!tiles)
        return -2;
    const int64_t kk = K < n ? K : n; /* steps s < kk, and s <= j */
    int32_t adj[MAX_PACES];
    const int32_t *line = pace_switch && P > 1 && line_costs(P, pace_switch, adj) ? adj : 0;
    for (int64_t b = n; b > 0; b -= TILE) {
        const int64_t a = b > TILE ? b - TILE : 0;
        const int L = (int)(b - a);
        for (int p = 0; p < P; p++) {
            minima(&tiles[p], m + (int64_t)p * n, h + (int64_t)p * n, sc + (int64_t)p * K, a, L, kk);
            combine(&tiles[p], d + a, c + a, entry + a, sw, L);
        }
        if (line) /* only set for two paces or more */
            take_over_line(tiles, P, L, line);
        for (int p = 0; p < P; p++) {
            /* each pace may take another's cost at the same node (ties: its own, then the
             * lowest pace); a node keeps its own advance and origin, which a backtrace
             * reads at the pace it took over (stream.backtrace) */
            Tile *own = &tiles[p];
            int32_t *om = own->om, *oh = own->oh, *qm = own->qm, *qh = own->qh;
            if (!line) {
                for (int i = 0; i < L; i++) {
                    om[i] = own->mv[i];
                    oh[i] = own->hv[i];
                    qm[i] = qh[i] = p;
                }
                if (pace_switch && P > 1)
                    take_over_all(tiles, P, p, L, pace_switch, om, oh, qm, qh);
            }
            const int64_t at = (int64_t)p * n + a;
            const int32_t pc = pace_cost[p];
            int32_t *restrict mo = m + at, *restrict ho = h + at;
            for (int i = 0; i < L; i++) {
                mo[i] = om[i] + pc;
                ho[i] = oh[i] + pc;
            }
            uint8_t *restrict so = s_m + at, *restrict to = s_h + at;
            uint8_t *restrict fo = flags + at, *restrict po = paces + at;
            for (int i = 0; i < L; i++) {
                so[i] = (uint8_t)own->sm[i];
                to[i] = (uint8_t)own->sh[i];
                fo[i] = (uint8_t)own->fl[i];
                po[i] = (uint8_t)(qm[i] | (qh[i] << 4));
            }
        }
    }
    free(tiles);
    return 0;
}

/* ---- the motion prior of one frame (OnlineFlowMatcher._steps) ----
 * Pace p expects e = paces[p] * max(dt, 0) / spacing columns (stream.expected_steps);
 * advances s = 0 .. K - 1 with K = max(min(max_step, ceil(max e) + 2), 2) cost
 * penalty * (|s - e| - min_s |s - e|), blended with the stand-still prior by still
 * (stream.step_costs), times scale, rounded half to even; then columns up to k_min
 * repeat the last one. out holds P x max(K, k_min) (room for P x max(max_step, k_min,
 * 2)); returns that width. */
int64_t intoer_step_costs(int P, const double *paces, double dt, double spacing, double penalty, double still,
                          double stand, double scale, int64_t max_step, int64_t k_min, int32_t *out)
{
    double e[MAX_PACES], emax = -INFINITY;
    if (P < 1 || P > MAX_PACES)
        return -1;
    const double dtc = dt > 0.0 ? dt : 0.0;
    for (int p = 0; p < P; p++) {
        e[p] = paces[p] * dtc / spacing;
        emax = e[p] > emax ? e[p] : emax;
    }
    const double top = ceil(emax) + 2.0;
    int64_t k = top < (double)max_step ? (int64_t)top : max_step; /* Python's min(max_step, top) */
    k = k > 2 ? k : 2;
    const int64_t width = k > k_min ? k : k_min;
    for (int p = 0; p < P; p++) {
        int32_t *row = out + (int64_t)p * width;
        double lo = INFINITY;
        for (int64_t j = 0; j < k; j++) {
            const double d = fabs((double)j - e[p]);
            lo = d < lo ? d : lo;
        }
        for (int64_t j = 0; j < k; j++) {
            double cost = penalty * (fabs((double)j - e[p]) - lo);
            if (still > 0.0) {
                const double prior = penalty * (double)j;
                const double repeat = stand * prior + (1.0 - stand) * (cost < prior ? cost : prior);
                cost = (1.0 - still) * cost + still * repeat;
            }
            row[j] = (int32_t)nearbyint(cost * scale);
        }
        for (int64_t j = k; j < width; j++)
            row[j] = row[k - 1];
    }
    return width;
}

/* ---- after the step (stream.advance): the row made relative, the relocalization cap ----
 * m and h (P x n) less their least value, which is returned; then with has_cap every
 * node above cap is set to it and flagged (JUMP_M 4 for m, JUMP_H 8 for h, in flags). */
CLONES int64_t intoer_settle(int P, int64_t n, int32_t *m, int32_t *h, uint8_t *flags, int has_cap, int32_t cap)
{
    const int64_t size = (int64_t)P * n;
    int32_t lo = INT32_MAX;
    for (int64_t i = 0; i < size; i++)
        lo = m[i] < lo ? m[i] : lo;
    for (int64_t i = 0; i < size; i++)
        lo = h[i] < lo ? h[i] : lo;
    if (size == 0)
        return 0;
    for (int64_t i = 0; i < size; i++) {
        m[i] -= lo;
        h[i] -= lo;
    }
    if (has_cap)
        for (int64_t i = 0; i < size; i++) {
            flags[i] |= (uint8_t)(((m[i] > cap) << 2) | ((h[i] > cap) << 3));
            m[i] = m[i] > cap ? cap : m[i];
            h[i] = h[i] > cap ? cap : h[i];
        }
    return lo;
}

/* ---- integer dot products: the route's codes and its index against a query ----
 * The query side is quantized to int16 by the caller (route_vectors.quantize16), so
 * every sum here is an exact integer: the numpy path computes the same integers (float64
 * sums of integers below 2^53 are exact in any order), and the two agree to the bit.
 * With |w| <= 32767, 256 products of a uint8 (or int8) value fit an int32 (256 x 255 x
 * 32767 < 2^31), so each block of 256 is summed in 32 bits, where the compiler uses the
 * CPU's multiply-add of 16-bit pairs (AVX2 vpmaddwd: 16 values an instruction), and the
 * blocks in 64. Against the float sums this replaced (8-bit codes converted to float,
 * 64 partial sums): 1,500 rows of 8192 codes 1.2 -> 0.68 ms, 200 rows 0.15 -> 0.06 ms. */
#define DOT_BLOCK 256
/* `next` (or 0): the row read after this one, asked of memory block by block while this
 * one is summed. The route's rows a frame needs are scattered over its codes, and the
 * CPU's own prefetcher stops at each 4 KB page: 458 scattered rows of 8192 codes 0.19 ->
 * 0.16 ms, 1,500 rows 0.64 -> 0.56 ms. */
#define DOT_OF(name, T)                                                                  \
    INLINE int64_t name(const T *restrict x, const int16_t *restrict w, int64_t D,    \
                        const T *next)                                                \
    {                                                                                 \
        int64_t total = 0;                                                            \
        for (int64_t k0 = 0; k0 < D; k0 += DOT_BLOCK) {                               \
            int64_t k1 = k0 + DOT_BLOCK < D ? k0 + DOT_BLOCK : D;                     \
            if (next)                                                                 \
                for (int64_t l = k0; l < k1; l += 64)                                 \
                    __builtin_prefetch(next + l);                                     \
            int32_t acc = 0;                                                          \
            for (int64_t k = k0; k < k1; k++)                                         \
                acc += (int32_t)x[k] * (int32_t)w[k];                                 \
            total += acc;                                                             \
        }                                                                             \
        return total;                                                                 \
    }
DOT_OF(dot_u8, uint8_t)
DOT_OF(dot_i8, int8_t)

/* out[i] = rows[at[i]] . w for uint8 rows of D values (at = 0: rows 0 .. count - 1): the
 * route's 8-bit codes against the query (route_vectors.cos), read once, never converted
 * to a float copy. */
WIDE_CLONES void intoer_dot_u8(const uint8_t *rows, int64_t D, const int64_t *at, int64_t count,
                          const int16_t *w, int64_t *out)
{
    for (int64_t i = 0; i < count; i++)
        out[i] = dot_u8(rows + (at ? at[i] : i) * D, w, D,
                        at && i + 1 < count ? rows + at[i + 1] * D : 0);
}

/* ---- one frame's matching costs (OnlineFlowMatcher._matching_costs) ----
 * The route frames `frames` (F of them, sorted; 0: every frame) against the query's
 * 16-bit vector w (scale s, the affine part base): sim[i] = (dot / s + base) / norm, in
 * float; cost = clip(1 - sim, 0, 2) in float, moved towards the hidden cost c by the
 * evidence weight (discount_evidence: (c - cost) in float, times the weight and
 * subtracted from c in double, back to float) when it is below 1. col_cost (n_cols
 * doubles) is c everywhere but at col_of_frame[frame], where it is that cost. Then the
 * layout's matched costs: for position i at sub-column at = real[i] (real 0: position
 * i is sub-column i; a negative entry is a blocker), the blend of its two frames'
 * columns lo[at], hi[at] by fr[at] (u 1: the column itself), times scale, rounded half
 * to even; BIG where the off-route node hid[at] plus sw2 is no dearer, or a blocker;
 * hid_out[i] = hid[at] (BIG at a blocker), when asked. numpy's operations in numpy's
 * order, so the same bits (tests/test_match_kernel.py). */
/* the route's side of a frame's matching costs, the same every frame: set once by
 * kernel.RouteCosts, so a frame passes only its own arrays */
typedef struct {
    const uint8_t *rows;
    int64_t D, n;
    const float *norm;
    const int64_t *col_of_frame;
    int64_t n_cols;
    const int64_t *lo, *hi;
    const double *fr;
    int64_t u;
    const int32_t *hid;
    double c, scale;
    int64_t sw2;
} CostsRoute;

WIDE_CLONES void intoer_matching_costs(const CostsRoute *r, const int64_t *frames, int64_t F,
                                       const int16_t *w, double s, double base, double weight,
                                       const int64_t *real, int64_t L, double *col_cost, float *sim,
                                       int32_t *d, int32_t *hid_out)
{
    const uint8_t *rows = r->rows;
    const int64_t D = r->D, n_cols = r->n_cols, u = r->u, *col_of_frame = r->col_of_frame, *lo = r->lo,
                  *hi = r->hi;
    const float *norm = r->norm;
    const double *fr = r->fr, c = r->c, scale = r->scale;
    const int32_t *hid = r->hid, sw2 = (int32_t)r->sw2;
    for (int64_t i = 0; i < F; i++) {
        const int64_t f = frames ? frames[i] : i;
        const int64_t dot = dot_u8(rows + f * D, w, D, frames && i + 1 < F ? rows + frames[i + 1] * D : 0);
        sim[i] = (float)(((double)dot / s + base) / (double)norm[f]);
    }
    for (int64_t j = 0; j < n_cols; j++)
        col_cost[j] = c;
    const float c32 = (float)c;
    for (int64_t i = 0; i < F; i++) {
        float v = 1.0f - sim[i];
        v = v < 0.0f ? 0.0f : v; /* np.clip: a NaN stays NaN */
        v = v > 2.0f ? 2.0f : v;
        if (!(weight >= 1.0))
            v = (float)(c - (double)(c32 - v) * weight);
        col_cost[col_of_frame[frames ? frames[i] : i]] = (double)v;
    }
    for (int64_t i = 0; i < L; i++) {
        const int64_t at = real ? (real[i] >= 0 ? real[i] : 0) : i;
        const double x = u == 1 ? col_cost[at] : col_cost[lo[at]] * (1.0 - fr[at]) + col_cost[hi[at]] * fr[at];
        const int32_t v = (int32_t)nearbyint(x * scale), hv = hid[at];
        const int blocker = real && real[i] < 0;
        d[i] = !blocker && v < hv + sw2 ? v : BIG;
        if (hid_out)
            hid_out[i] = blocker ? BIG : hv;
    }
}

/* out[i] = rows[i] . w for count int8 rows of D values (the route's principal axes,
 * transposed, against the query: route_vectors.project) */
CLONES void intoer_dot_i8(const int8_t *rows, int64_t D, int64_t count, const int16_t *w, int64_t *out)
{
    for (int64_t i = 0; i < count; i++)
        out[i] = dot_i8(rows + i * D, w, D, 0);
}

/* the kept entry that goes first when a better row comes: the lowest sum, and of equal
 * sums the later row (so the kept set is the first k rows by sum descending, then row
 * ascending: numpy's stable argsort of -sums) */
static int64_t worst_of(const int64_t *idx, const int64_t *val, int64_t k)
{
    int64_t w = 0;
    for (int64_t q = 1; q < k; q++)
        if (val[q] < val[w] || (val[q] == val[w] && idx[q] > idx[w]))
            w = q;
    return w;
}

/* The k rows (of n int8 rows of D values: the route's index) whose dot product with w is
 * largest, in best[] in ascending row order; returns how many (min(k, n)). One pass over
 * the index, no array of n sums: route_vectors.nearest. */
CLONES int64_t intoer_top_i8(const int8_t *rows, int64_t n, int64_t D, const int16_t *w, int64_t k,
                             int64_t *best, int64_t *val)
{
    int64_t have = 0, worst = 0;
    if (k <= 0)
        return 0;
    for (int64_t i = 0; i < n; i++) {
        int64_t v = dot_i8(rows + i * D, w, D, 0);
        if (have < k) {
            best[have] = i;
            val[have++] = v;
            if (have == k)
                worst = worst_of(best, val, k);
        } else if (v > val[worst]) {  /* a later row never wins a tie */
            best[worst] = i;
            val[worst] = v;
            worst = worst_of(best, val, k);
        }
    }
    for (int64_t a = 1; a < have; a++) {  /* insertion sort by row: k is small */
        int64_t x = best[a], y = val[a], b = a - 1;
        for (; b >= 0 && best[b] > x; b--) {
            best[b + 1] = best[b];
            val[b + 1] = val[b];
        }
        best[b + 1] = x;
        val[b + 1] = y;
    }
    return have;
}

/* ---- the off-route row of every column as pieces (match/hidden_row.py) ----
 * A row is S pieces: piece i covers columns starts[i] .. starts[i + 1] - 1 (the last up
 * to n) at values[p * stride + i] for pace p. The functions below are HiddenRow.step,
 * HiddenRow.fold and the merge of OnlineFlowMatcher._with_background, with the same
 * integer arithmetic (int32 sums wrap as numpy's do) and the same pieces out. */

static inline int32_t wrap_add(int32_t a, int32_t b) { return (int32_t)((uint32_t)a + (uint32_t)b); }

/* the piece holding column c, searched on from piece `from` (columns asked in order) */
static inline int64_t piece_of(const int64_t *starts, int64_t S, int64_t from, int64_t c)
{
    while (from + 1 < S && starts[from + 1] <= c)
        from++;
    return from;
}

/* a P x L array's columns at[0 .. K - 1] moved to the front as P x K, in place (o and i
 * are the same array: no column moves right) */
#define COMPACT_OF(name, T)                                                              \
    INLINE void name(int P, int64_t L, int64_t K, const int32_t *at, T *a)            \
    {                                                                                 \
        for (int p = 0; p < P; p++) {                                                 \
            T *o = a + (int64_t)p * K;                                                \
            const T *i = a + (int64_t)p * L;                                          \
            for (int64_t q = 0; q < K; q++)                                           \
                o[q] = i[at[q]];                                                      \
        }                                                                             \
    }
COMPACT_OF(compact_u8, uint8_t)
COMPACT_OF(compact_i32, int32_t)

/* equal neighbouring pieces joined (HiddenRow._merged), in place; returns the count (-2
 * out of memory, -1 for more pieces than int32 counts). The rows of v are then moved
 * together (row p from p * stride to p * count), so the caller takes the first P x count
 * values as the new row without a copy (copying both outputs was 0.15 ms a frame at 100k
 * route frames). A piece is kept where any pace's value differs from the piece before it
 * (the same as from the last piece kept: the pieces joined into it equal it), marked one
 * row at a time with no branch on the values, then the rows are compacted to the kept
 * positions as the prune compacts its own (0.93 -> 0.86 ms a step at 100k; writing every
 * value and moving on past kept ones was 0.93: each write waited for the one before). */
static int64_t join_equal(int P, int64_t X, int64_t *x, int32_t *v, int64_t stride)
{
    if (X > INT32_MAX)
        return -1; /* positions are kept as int32, as the prune keeps them */
    uint8_t *keep = malloc((size_t)(X > 0 ? X : 1));
    int32_t *kept = malloc(sizeof(int32_t) * (size_t)(X > 0 ? X : 1));
    if (!keep || !kept) {
        free(keep);
        free(kept);
        return -2;
    }
    memset(keep, 0, (size_t)(X > 0 ? X : 1));
    keep[0] = 1;
    for (int p = 0; p < P; p++) {
        const int32_t *restrict row = v + (int64_t)p * stride;
        for (int64_t i = 1; i < X; i++)
            keep[i] |= row[i] != row[i - 1];
    }
    int64_t out = 0;
    for (int64_t i = 0; i < X; i++)
        if (keep[i]) {
            kept[out] = (int32_t)i;
            x[out++] = x[i];
        }
    compact_i32(P, stride, out, kept, v);
    free(keep);
    free(kept);
    return out;
}

/* HiddenRow.step: every column takes the cheapest of the k columns at or behind it, plus
 * add[p], then each pace may take another's cost plus sw[from * P + to] (0: none), then
 * the cap (has_cap). Out: up to 2 S - 1 pieces in xo / vo (room: stride ostride), returns
 * how many (vo's rows then of that length, join_equal), -1 on a bad argument, -2 out of memory. */
CLONES int64_t intoer_hidden_step(int P, int64_t S, const int64_t *starts, const int32_t *values,
                           int64_t n, int64_t k, const int32_t *add, int has_cap, int32_t cap,
                           const int32_t *sw, int64_t *xo, int32_t *vo, int64_t ostride)
{
    if (P < 1 || P > MAX_PACES || S < 1 || k < 1 || ostride < 2 * S - 1)
        return -1;
    /* breakpoints: every piece start, and every piece end moved k - 1 on (inside the row) */
    int64_t X = 0, a = 0, b = 0;
    while (a < S || b < S - 1) {
        const int64_t sa = a < S ? starts[a] : INT64_MAX;
        const int64_t eb = b < S - 1 ? starts[b + 1] + k - 1 : INT64_MAX;
        int64_t next;
        if (sa <= eb) { next = sa; a++; if (sa == eb) b++; }
        else { next = eb; b++; }
        if (next >= n)
            continue;
        if (X == 0 || xo[X - 1] != next)
            xo[X++] = next;
    }
    /* each breakpoint's window of pieces, per pace: the minimum plus add, from a table of
     * minima over 1, 2, 4, ... pieces built for the widest window (two looks a window and
     * no branch on the values, as HiddenRow.step's numpy does; a queue of the window's
     * pieces in increasing cost took 0.83 of a 1.6 ms call at 100k route frames, the
     * table 0.52) */
    int32_t *w = malloc(sizeof(int32_t) * (size_t)P * (size_t)(X > 0 ? X : 1));
    int64_t *span = malloc(sizeof(int64_t) * (size_t)(2 * (X > 0 ? X : 1)));
    if (!w || !span) {
        free(w);
        free(span);
        return -2;
    }
    int64_t lo = 0, hi = 0, widest = 1;
    for (int64_t i = 0; i < X; i++) {
        const int64_t from = xo[i] - (k - 1) > 0 ? xo[i] - (k - 1) : 0;
        span[2 * i] = lo = piece_of(starts, S, lo, from);
        span[2 * i + 1] = hi = piece_of(starts, S, hi, xo[i]);
        widest = hi - lo + 1 > widest ? hi - lo + 1 : widest;
    }
    int levels = 1;
    while (((int64_t)1 << levels) <= widest)
        levels++;
    if ((int64_t)levels * S > (int64_t)UINT32_MAX) {
        free(w);
        free(span);
        return -1;
    }
    int32_t *table = malloc(sizeof(int32_t) * (size_t)levels * (size_t)S);
    uint32_t *look = malloc(sizeof(uint32_t) * 2 * (size_t)(X > 0 ? X : 1)); /* two entries a window */
    if (!table || !look) {
        free(table);
        free(look);
        free(w);
        free(span);
        return -2;
    }
    for (int64_t i = 0; i < X; i++) {
        const int64_t a0 = span[2 * i], b0 = span[2 * i + 1];
        const int L = 63 - __builtin_clzll((unsigned long long)(b0 - a0 + 1));
        look[2 * i] = (uint32_t)(L * S + a0);
        look[2 * i + 1] = (uint32_t)(L * S + b0 - ((int64_t)1 << L) + 1);
    }
    for (int p = 0; p < P; p++) {
        memcpy(table, values + (int64_t)p * S, sizeof(int32_t) * (size_t)S);
        for (int L = 1; L < levels; L++) {
            const int64_t h = (int64_t)1 << (L - 1);
            const int32_t *restrict prev = table + (int64_t)(L - 1) * S;
            int32_t *restrict cur = table + (int64_t)L * S;
            for (int64_t j = 0; j + h < S; j++)
                cur[j] = prev[j] < prev[j + h] ? prev[j] : prev[j + h];
            for (int64_t j = S - h > 0 ? S - h : 0; j < S; j++)
                cur[j] = prev[j];
        }
        int32_t *restrict wp = w + (int64_t)p * X;
        const int32_t ap = add[p];
        for (int64_t i = 0; i < X; i++) {
            const int32_t x = table[look[2 * i]], y = table[look[2 * i + 1]];
            wp[i] = wrap_add(x < y ? x : y, ap);
        }
    }
    free(table);
    free(look);
    free(span);
    /* the pace take-over (one pass per pair of paces, or two sweeps when the prices lie
     * on a line: line_costs), then the cap */
    int32_t adj[MAX_PACES];
    const int line = sw && P > 1 && line_costs(P, sw, adj);
    if (line) {
        /* down from the fastest: o[p] = min over q >= p of w[q] + sw(q, p) */
        memcpy(vo + (int64_t)(P - 1) * ostride, w + (int64_t)(P - 1) * X, sizeof(int32_t) * (size_t)X);
        for (int p = P - 2; p >= 0; p--) {
            int32_t *restrict o = vo + (int64_t)p * ostride;
            const int32_t *restrict up = vo + (int64_t)(p + 1) * ostride, *restrict wp = w + (int64_t)p * X;
            const int32_t a = adj[p];
            for (int64_t i = 0; i < X; i++) {
                const int32_t c = wrap_add(up[i], a);
                o[i] = c < wp[i] ? c : wp[i];
            }
        }
        /* up from the slowest, carried in w's row 0: w[0] <- min over q <= p */
        int32_t *restrict f = w;
        for (int p = 1; p < P; p++) {
            int32_t *restrict o = vo + (int64_t)p * ostride;
            const int32_t *restrict wp = w + (int64_t)p * X;
            const int32_t a = adj[p - 1];
            for (int64_t i = 0; i < X; i++) {
                const int32_t c = wrap_add(f[i], a);
                f[i] = c < wp[i] ? c : wp[i];
                o[i] = f[i] < o[i] ? f[i] : o[i];
            }
        }
    }
    for (int p = 0; p < P; p++) {
        int32_t *restrict o = vo + (int64_t)p * ostride;
        if (line) {
            /* done above */
        } else if (sw && P > 1) {
            const int32_t s0 = sw[0 * P + p];
            for (int64_t i = 0; i < X; i++)
                o[i] = wrap_add(w[i], s0);
            for (int q = 1; q < P; q++) {
                const int32_t *restrict wq = w + (int64_t)q * X;
                const int32_t sq = sw[q * P + p];
                for (int64_t i = 0; i < X; i++) {
                    const int32_t c = wrap_add(wq[i], sq);
                    o[i] = c < o[i] ? c : o[i];
                }
            }
        } else {
            memcpy(o, w + (int64_t)p * X, sizeof(int32_t) * (size_t)X);
        }
        if (has_cap)
            for (int64_t i = 0; i < X; i++)
                o[i] = o[i] > cap ? cap : o[i];
    }
    free(w);
    return join_equal(P, X, xo, vo, ostride);
}

/* HiddenRow.fold, first half: which of the sorted columns cols (C) have a value in vals
 * (P x C, stride C) below the row's, at the columns `where` marks (0: all; a column below
 * 0, a layout's blocker, is skipped); their indices go to lowered, in order, and their
 * count is returned (0: the row is unchanged). */
int64_t intoer_hidden_lowered(int P, int64_t S, const int64_t *starts, const int32_t *values,
                              int64_t C, const int64_t *cols, const int32_t *vals,
                              const uint8_t *where, int64_t *lowered)
{
    int64_t L = 0, pc = 0;
    for (int64_t i = 0; i < C; i++) {
        if (cols[i] < 0 || (where && !where[i]))
            continue;
        pc = piece_of(starts, S, pc, cols[i]);
        int lower = 0;
        for (int p = 0; p < P && !lower; p++)
            lower = vals[p * C + i] < values[p * S + pc];
        if (lower)
            lowered[L++] = i;
    }
    return L;
}

/* HiddenRow.fold, second half: the row with the L lowered columns' values where they are
 * cheaper. Out: up to S + 2 L pieces (room: stride ostride); returns how many (vo's rows
 * then of that length, join_equal), -1 on a bad argument, -2 out of memory. */
int64_t intoer_hidden_fold(int P, int64_t S, const int64_t *starts, const int32_t *values,
                           int64_t n, int64_t C, const int64_t *cols, const int32_t *vals,
                           int64_t L, const int64_t *lowered, int64_t *xo, int32_t *vo,
                           int64_t ostride)
{
    if (P < 1 || P > MAX_PACES || S < 1 || L < 1 || ostride < S + 2 * L)
        return -1;
    /* breakpoints: the piece starts, each lowered column and the one after it */
    int64_t X = 0, a = 0, b = 0, e = 0; /* b: lowered column c, e: its c + 1 */
    while (a < S || b < L || e < L) {
        const int64_t sa = a < S ? starts[a] : INT64_MAX;
        const int64_t cb = b < L ? cols[lowered[b]] : INT64_MAX;
        const int64_t ce = e < L ? cols[lowered[e]] + 1 : INT64_MAX;
        int64_t next = sa < cb ? sa : cb;
        next = ce < next ? ce : next;
        if (sa == next) a++;
        if (cb == next) b++;
        if (ce == next) e++;
        if (next >= n)
            continue;
        if (X == 0 || xo[X - 1] != next)
            xo[X++] = next;
    }
    int64_t piece = 0, t = 0;
    for (int64_t i = 0; i < X; i++) {
        piece = piece_of(starts, S, piece, xo[i]);
        for (int p = 0; p < P; p++)
            vo[p * ostride + i] = values[p * S + piece];
        while (t < L && cols[lowered[t]] < xo[i]) t++;
        if (t < L && cols[lowered[t]] == xo[i])
            for (int p = 0; p < P; p++) {
                const int32_t v = vals[p * C + lowered[t]];
                vo[p * ostride + i] = v < vo[p * ostride + i] ? v : vo[p * ostride + i];
            }
    }
    return join_equal(P, X, xo, vo, ostride);
}

/* OnlineFlowMatcher._with_background's merge: each stepped column's hidden node (h, P x
 * L, in place) takes the row's cost where it is lower (a blocker, cols < 0, offers BIG),
 * and such a node is flagged a jump (flags |= jump). */
void intoer_hidden_offer(int P, int64_t S, const int64_t *starts, const int32_t *values,
                         int64_t L, const int64_t *cols, int32_t *h, uint8_t *flags, uint8_t jump)
{
    int64_t piece = 0;
    for (int64_t i = 0; i < L; i++) {
        const int blocker = cols[i] < 0;
        if (!blocker)
            piece = piece_of(starts, S, piece, cols[i]);
        for (int p = 0; p < P; p++) {
            const int32_t hb = blocker ? BIG : values[p * S + piece];
            if (hb < h[p * L + i]) {
                h[p * L + i] = hb;
                flags[p * L + i] |= jump;
            }
        }
    }
}

/* OnlineFlowMatcher._gather: the previous row's costs (pm, ph: P x H at the sorted columns
 * have) laid out on this step's columns real (L, -1 = a blocker): a held column keeps its
 * costs, a matched node not held costs cap, a hidden node not held what the off-route row
 * (starts, values: P x S) says, capped; a blocker is out of reach (BIG). held[i]: column i
 * was held. Returns 0, -2 out of memory. */
CLONES int intoer_gather(int P, int64_t L, const int64_t *real, int64_t S, const int64_t *starts,
                         const int32_t *values, int64_t H, const int64_t *have, const int32_t *pm,
                         const int32_t *ph, int32_t cap, int32_t *m, int32_t *h, uint8_t *held)
{
    /* where each position's costs come from (the held node t, -1: the off-route row's
     * piece, -2: a blocker), then each pace's row written in order */
    int64_t *src = malloc(sizeof(int64_t) * 2 * (size_t)(L > 0 ? L : 1)), *pc = src + L;
    if (!src)
        return -2;
    int64_t piece = 0, t = 0;
    for (int64_t i = 0; i < L; i++) {
        const int64_t c = real[i];
        pc[i] = 0;
        if (c < 0) {
            src[i] = -2;
            held[i] = 0;
            continue;
        }
        piece = piece_of(starts, S, piece, c);
        while (t < H && have[t] < c) t++;
        const int found = t < H && have[t] == c;
        src[i] = found ? t : -1;
        pc[i] = piece;
        held[i] = (uint8_t)found;
    }
    for (int p = 0; p < P; p++) {
        int32_t *restrict mo = m + (int64_t)p * L, *restrict ho = h + (int64_t)p * L;
        const int32_t *restrict mi = pm + (int64_t)p * H, *restrict hi = ph + (int64_t)p * H;
        const int32_t *restrict vi = values + (int64_t)p * S;
        for (int64_t i = 0; i < L; i++) {
            const int64_t f = src[i];
            if (f >= 0) {
                mo[i] = mi[f];
                ho[i] = hi[f];
            } else if (f == -1) {
                const int32_t v = vi[pc[i]];
                mo[i] = cap;
                ho[i] = v < cap ? v : cap;
            } else {
                mo[i] = ho[i] = BIG;
            }
        }
    }
    free(src);
    return 0;
}

/* ---- the columns worth keeping (OnlineFlowMatcher._prune, Pointers.kept) ----
 * keep[j]: column j is a route column (cols[j] >= 0) whose matched node, at some pace,
 * costs less than the hidden node beside it plus sw plus ahead[j] (and less than the cap,
 * when there is one). The kept positions' m and h (P x L) are moved to the front of
 * their arrays as P x K, in place (no position moves right, so nothing is read after it
 * is written), their columns into cols_out; with s_m (not 0) the row's pointers (four
 * P x L uint8 arrays) likewise, and slot[j] the kept position of j (-1: none). Returns K,
 * -1 for a row too wide, -2 out of memory. */
CLONES int64_t intoer_prune(int P, int64_t L, int32_t *m, int32_t *h, const int64_t *cols, const int32_t *ahead,
                            int32_t sw, int has_cap, int32_t cap, int64_t *cols_out, uint8_t *keep,
                            uint8_t *s_m, uint8_t *s_h, uint8_t *flags, uint8_t *paces, int32_t *slot)
{
    if (L > INT32_MAX)
        return -1;
    int32_t *at = malloc(sizeof(int32_t) * (size_t)(L > 0 ? L : 1));
    if (!at)
        return -2;
    memset(keep, 0, (size_t)L);
    for (int p = 0; p < P; p++) {
        const int32_t *restrict mp = m + (int64_t)p * L, *restrict hp = h + (int64_t)p * L;
        uint8_t *restrict kp = keep;
        for (int64_t j = 0; j < L; j++) {
            /* numpy's int32 sum, wrapping as it does */
            const int32_t bar = (int32_t)((uint32_t)hp[j] + (uint32_t)sw + (uint32_t)ahead[j]);
            kp[j] |= (uint8_t)((mp[j] < bar) & (!has_cap | (mp[j] < cap)));
        }
    }
    int64_t K = 0;
    for (int64_t j = 0; j < L; j++) {
        keep[j] &= (uint8_t)(cols[j] >= 0);
        if (slot)
            slot[j] = keep[j] ? (int32_t)K : -1;
        if (keep[j]) {
            cols_out[K] = cols[j];
            at[K++] = (int32_t)j;
        }
    }
    compact_i32(P, L, K, at, m);
    compact_i32(P, L, K, at, h);
    if (s_m) {
        compact_u8(P, L, K, at, s_m);
        compact_u8(P, L, K, at, s_h);
        compact_u8(P, L, K, at, flags);
        compact_u8(P, L, K, at, paces);
    }
    free(at);
    return K;
}

/* ---- the answer's confidence terms (online.margin_terms) ----
 * Over the newest row's P x L matched (m) and hidden (h) costs, each column's cheapest
 * pace: out[0] the cheapest matched node of a recorded column, out[1] the cheapest
 * hidden one (a matched node of an unrecorded column counts as hidden), out[2] the
 * cheapest matched node of a recorded column more than reach columns from the answer's,
 * out[3] the answer's own matched cost (position col); INT64_MAX: none. cols (or 0: the
 * positions are the columns) gives each position's route column, -1 a blocker, which
 * counts for nothing; real (or 0: all) whether a position is a recorded column. Returns
 * whether the answer's column is recorded, -2 out of memory. */
int intoer_margin_terms(int P, int64_t L, const int32_t *m, const int32_t *h, const int64_t *cols,
                        const uint8_t *real, int64_t col, int64_t reach, int64_t *out)
{
    int32_t *bm = malloc(sizeof(int32_t) * 2 * (size_t)(L > 0 ? L : 1)), *bh = bm + L;
    if (!bm)
        return -2;
    memcpy(bm, m, sizeof(int32_t) * (size_t)L); /* each column's cheapest pace, row by row */
    memcpy(bh, h, sizeof(int32_t) * (size_t)L);
    for (int p = 1; p < P; p++) {
        const int32_t *restrict mp = m + (int64_t)p * L, *restrict hp = h + (int64_t)p * L;
        int32_t *restrict a = bm, *restrict b = bh;
        for (int64_t j = 0; j < L; j++) {
            a[j] = mp[j] < a[j] ? mp[j] : a[j];
            b[j] = hp[j] < b[j] ? hp[j] : b[j];
        }
    }
    int64_t cm = INT64_MAX, ch = INT64_MAX, far = INT64_MAX, own = INT64_MAX;
    const int64_t at_col = cols ? cols[col] : col;
    for (int64_t j = 0; j < L; j++) {
        if (cols && cols[j] < 0)
            continue;
        ch = bh[j] < ch ? bh[j] : ch;
        if (real && !real[j]) {
            ch = bm[j] < ch ? bm[j] : ch;
            continue;
        }
        cm = bm[j] < cm ? bm[j] : cm;
        const int64_t c = cols ? cols[j] : j, d = c > at_col ? c - at_col : at_col - c;
        if (d > reach && bm[j] < far)
            far = bm[j];
    }
    if (!(cols && cols[col] < 0) && !(real && !real[col]))
        own = bm[col];
    free(bm);
    out[0] = cm;
    out[1] = ch;
    out[2] = far;
    out[3] = own;
    return !real || real[col];
}

/* ---- the query's running statistics (similarity.RunningStandardizer.push) ----
 * One frame x (D floats): standardized with the statistics of the frames before it (the
 * prior's n0 pseudo-frames pooled with the n frames seen), then learnt from (Welford).
 * Every value is computed with the operations numpy's code does, in its order, in IEEE
 * double and float (the library is built with -ffp-contract=off, so no fused
 * multiply-add changes a rounding), so the two agree to the bit (tests/test_match_kernel
 * .py). Out: zu = (x - mean) / max(std, eps), then divided by max(|zu|, eps), its length
 * summed as numpy's float32 reduction sums (pairwise_sum; sq: room for the D squares).
 * mean, m2 (the Welford state) are updated in place; n is the count before this frame. */
INLINE void standardize_learn(int64_t D, const float *restrict x, const float *restrict mu,
                              const float *restrict sd, float eps, double inv_n1, double *restrict mean,
                              double *restrict m2, float *restrict zu)
{
    for (int64_t i = 0; i < D; i++) {
        const float s = sd[i];
        zu[i] = (x[i] - mu[i]) / (s != s || s > eps ? s : eps); /* np.maximum keeps a NaN */
        const double xi = (double)x[i], d = xi - mean[i];
        const double after = mean[i] + d * inv_n1;
        mean[i] = after;
        m2[i] += (xi - after) * d;
    }
}

/* numpy's sum of n floats (its add.reduce of a contiguous float32 row: pairwise_sum in
 * numpy/_core/src/umath/loops_utils.h.src, from 0): runs of up to 128 in 8 accumulators
 * joined as a tree, longer ones split in two at a multiple of 8 */
static float pairwise_sum(const float *a, int64_t n)
{
    if (n < 8) {
        float res = 0.0f;
        for (int64_t i = 0; i < n; i++)
            res += a[i];
        return res;
    }
    if (n <= 128) {
        float r[8];
        for (int j = 0; j < 8; j++)
            r[j] = a[j];
        int64_t i = 8;
        for (; i < n - (n % 8); i += 8)
            for (int j = 0; j < 8; j++)
                r[j] += a[i + j];
        float res = ((r[0] + r[1]) + (r[2] + r[3])) + ((r[4] + r[5]) + (r[6] + r[7]));
        for (; i < n; i++)
            res += a[i];
        return res;
    }
    int64_t n2 = n / 2;
    n2 -= n2 % 8;
    return pairwise_sum(a, n2) + pairwise_sum(a + n2, n - n2);
}

/* mean and std of the pooled prior and frames, per dimension, as numpy computes them */
CLONES void intoer_standardize(int64_t D, const float *x, double n0, int64_t n, const double *prior_mean,
                               const double *prior_var, const double *n0_mean, const double *n0_var,
                               double *mean, double *m2, float eps, float *zu, float *sq)
{
    /* one division each, then products, as similarity.py does (the divisions by tot and
     * n + 1 of every value were a third of the pass: 31 -> 14 us for 8192 values) */
    const double dn = (double)n, tot = n0 + dn, inv_tot = 1.0 / tot, inv_n1 = 1.0 / (double)(n + 1);
    float mu[1024], sd[1024]; /* a block of the frame's statistics, as float */
    for (int64_t a = 0; a < D; a += 1024) {
        const int64_t L = D - a < 1024 ? D - a : 1024;
        const double *pm = prior_mean + a, *pv = prior_var + a, *nm = n0_mean + a, *nv = n0_var + a;
        const double *me = mean + a, *mm = m2 + a;
        if (n == 0) {
            for (int64_t i = 0; i < L; i++) {
                mu[i] = (float)pm[i];
                sd[i] = (float)sqrt(pv[i]);
            }
        } else if (n0 == 0.0) {
            for (int64_t i = 0; i < L; i++) {
                mu[i] = (float)me[i];
                sd[i] = (float)sqrt(mm[i] / dn);
            }
        } else {
            for (int64_t i = 0; i < L; i++) {
                const double delta = me[i] - pm[i];
                const double between = ((delta * delta) * n0) * dn * inv_tot;
                mu[i] = (float)((nm[i] + me[i] * dn) * inv_tot);
                sd[i] = (float)sqrt(((nv[i] + mm[i]) + between) * inv_tot);
            }
        }
        standardize_learn(L, x + a, mu, sd, eps, inv_n1, mean + a, m2 + a, zu + a);
    }
    /* unit length (similarity.l2_normalize): the squares (in sq, D floats), summed as numpy
     * sums them; a NaN length stays NaN, as np.maximum keeps it */
    for (int64_t i = 0; i < D; i++)
        sq[i] = zu[i] * zu[i];
    float len = pairwise_sum(sq, D);
    len = sqrtf(len);
    len = len != len || len > eps ? len : eps;
    for (int64_t i = 0; i < D; i++)
        zu[i] /= len;
}

/* ---- the step's layout (online.spans_layout) ----
 * Column spans [a[i], b[i]) sorted by a (clipped, none empty) -> the compact layout: spans
 * less than k columns apart joined into runs, each run's columns in order, k blockers
 * (-1) between runs. Writes out (at most cap values) and returns its length. */
/* the run-joining of spans_layout over spans fed in order of their starts */
typedef struct {
    int64_t lo, hi, total, cap, k;
    int open;
    int64_t *out;
} Runs;

static int runs_close(Runs *r)
{
    if (!r->open)
        return 0;
    if (r->total > 0) {
        if (r->total + r->k > r->cap)
            return -1;
        for (int64_t j = 0; j < r->k; j++)
            r->out[r->total++] = -1;
    }
    if (r->total + (r->hi - r->lo) > r->cap)
        return -1;
    for (int64_t c = r->lo; c < r->hi; c++)
        r->out[r->total++] = c;
    r->open = 0;
    return 0;
}

static int runs_add(Runs *r, int64_t a, int64_t b)
{
    if (r->open && a - r->hi < r->k) { /* a gap of k or more columns: a separate run */
        r->hi = b > r->hi ? b : r->hi;
        return 0;
    }
    if (runs_close(r) < 0)
        return -1;
    r->lo = a;
    r->hi = b;
    r->open = 1;
    return 0;
}

int64_t intoer_spans_layout(int64_t S, const int64_t *a, const int64_t *b, int64_t k, int64_t *out,
                            int64_t cap)
{
    Runs r = {0, 0, 0, cap, k, 0, out};
    for (int64_t i = 0; i < S; i++)
        if (runs_add(&r, a[i], b[i]) < 0)
            return -1;
    return runs_close(&r) < 0 ? -1 : r.total;
}

static int by_start(const void *x, const void *y)
{
    const int64_t a = ((const int64_t *)x)[0], b = ((const int64_t *)y)[0];
    return (a > b) - (a < b);
}

/* spans_layout of the held columns' spans [held[i], held[i] + width) (sorted, inside
 * 0 .. n - 1) and E more spans [ea[i], eb[i]) in any order, clipped to 0 .. n: the
 * step's layout (online.OnlineFlowMatcher._candidates) without sorting the held ones.
 * Returns the length, -1 when out (cap values) is too small, -2 out of memory, -3 when
 * the held columns are not sorted inside 0 .. n - 1. */
int64_t intoer_held_layout(int64_t H, const int64_t *held, int64_t width, int64_t E, const int64_t *ea,
                           const int64_t *eb, int64_t k, int64_t n, int64_t *out, int64_t cap)
{
    int64_t *extra = malloc(sizeof(int64_t) * 2 * (size_t)(E > 0 ? E : 1)), X = 0;
    if (!extra)
        return -2;
    for (int64_t i = 0; i < E; i++) {
        const int64_t a = ea[i] < 0 ? 0 : (ea[i] > n ? n : ea[i]), b = eb[i] < 0 ? 0 : (eb[i] > n ? n : eb[i]);
        if (b > a) {
            extra[2 * X] = a;
            extra[2 * X + 1] = b;
            X++;
        }
    }
    qsort(extra, (size_t)X, 2 * sizeof(int64_t), by_start);
    Runs r = {0, 0, 0, cap, k, 0, out};
    int64_t i = 0, x = 0;
    while (i < H || x < X) {
        int bad;
        if (x >= X || (i < H && held[i] <= extra[2 * x])) {
            if (held[i] < 0 || held[i] >= n || (i > 0 && held[i] < held[i - 1])) {
                free(extra);
                return -3; /* the held columns are not sorted inside the route */
            }
            const int64_t a = held[i++], b = a + width < n ? a + width : n;
            bad = b > a ? runs_add(&r, a, b) : 0;
        } else {
            bad = runs_add(&r, extra[2 * x], extra[2 * x + 1]);
            x++;
        }
        if (bad < 0) {
            free(extra);
            return -1;
        }
    }
    free(extra);
    return runs_close(&r) < 0 ? -1 : r.total;
}

/* ---- a query vector in 16 bits (route_vectors.quantize16) ----
 * v = x (float), or scale[i] * x[i] as a float product when scale is given, read as
 * doubles: q = rint(v * s) with s = 32767 / max |v| (1 when that is 0 or not finite), as
 * numpy's float64 arithmetic has it (rint: to nearest, ties to even). Returns s. */
/* the largest |v| (exact in float: a float's double is the same number) in 16 lanes, so
 * the loop is vectorized (a running maximum of one variable is not: the whole call 15 -> 9
 * us for 8192 values with a scale, 5 without); bad when one is not finite. The maximum
 * does not depend on the order. */
INLINE float abs_max(int64_t D, const float *restrict x, const float *restrict scale, int *bad)
{
    float lane[16] = {0.0f};
    int nf = 0;
    int64_t i = 0;
    for (; i + 16 <= D; i += 16)
        for (int j = 0; j < 16; j++) {
            const float a = fabsf(scale ? scale[i + j] * x[i + j] : x[i + j]);
            nf |= !(a <= FLT_MAX);
            lane[j] = a > lane[j] ? a : lane[j];
        }
    for (; i < D; i++) {
        const float a = fabsf(scale ? scale[i] * x[i] : x[i]);
        nf |= !(a <= FLT_MAX);
        lane[0] = a > lane[0] ? a : lane[0];
    }
    float top = 0.0f;
    for (int j = 0; j < 16; j++)
        top = lane[j] > top ? lane[j] : top;
    *bad = nf;
    return top;
}

CLONES double intoer_quantize16(int64_t D, const float *x, const float *scale, int16_t *q)
{
    int bad;
    /* two calls, so that each inlined copy knows whether there is a scale */
    const double top = scale ? (double)abs_max(D, x, scale, &bad) : (double)abs_max(D, x, 0, &bad);
    const int finite = !bad;
    const double s = finite && top > 0.0 ? 32767.0 / top : 1.0;
    for (int64_t i = 0; i < D; i++) {
        const double v = scale ? (double)(scale[i] * x[i]) : (double)x[i];
        q[i] = (int16_t)rint(v * s); /* to nearest, ties to even: the default mode */
    }
    return s;
}
