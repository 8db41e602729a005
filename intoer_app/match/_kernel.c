/* The streaming step's inner loop (stream._step_columns), compiled.
 *
 * Built by the package install when a C compiler is there (setup.py, optional) and
 * loaded with ctypes by match/kernel.py; without it the numpy step runs, with the same
 * answers: every cost is an integer and every tie breaks as the numpy code breaks it
 * (tests/test_match_kernel.py compares the two on random rows). Plain C, no Python
 * headers, so a board without python3-dev still builds it.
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

#define BIG ((int32_t)1 << 29)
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
} Tile;

/* one doubling pass: the window ending at t joined with the one ending at t - step */
static void merge(const int32_t *restrict vi, const int32_t *restrict ai,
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
static void window_min(const int32_t *restrict x, int64_t a, int L, int64_t kk,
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

static void minima(Tile *t, const int32_t *restrict mp, const int32_t *restrict hp,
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

static void combine(Tile *t, const int32_t *restrict d, const int32_t *restrict c,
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

/* sc: (P, K) motion prior; d, c, entry: (n,) matching, hidden and joining costs;
 * pace_cost: (P,); pace_switch: (P, P) [from * P + to], or 0 = paces never exchange.
 * Out: s_m, s_h (advances), flags (bit 0 matched node came from a matched one, bit 1 the
 * hidden node did), paces (pace taken over: matched node low 4 bits, hidden high 4).
 * Returns 0, -1 when P or K is out of the range the outputs can hold, -2 out of memory. */
int intoer_step_columns(int P, int64_t n, int K, int32_t *m, int32_t *h,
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
    for (int64_t b = n; b > 0; b -= TILE) {
        const int64_t a = b > TILE ? b - TILE : 0;
        const int L = (int)(b - a);
        for (int p = 0; p < P; p++) {
            minima(&tiles[p], m + (int64_t)p * n, h + (int64_t)p * n, sc + (int64_t)p * K, a, L, kk);
            combine(&tiles[p], d + a, c + a, entry + a, sw, L);
        }
        for (int p = 0; p < P; p++) {
            /* each pace may take another's cost at the same node (ties: its own, then the
             * lowest pace); a node keeps its own advance and origin, which a backtrace
             * reads at the pace it took over (stream.backtrace) */
            int32_t om[TILE], oh[TILE], qm[TILE], qh[TILE];
            const Tile *own = &tiles[p];
            for (int i = 0; i < L; i++) {
                om[i] = own->mv[i];
                oh[i] = own->hv[i];
                qm[i] = qh[i] = p;
            }
            if (pace_switch && P > 1) {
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

/* out[i] = sum_k rows[at[i]][k] * w[k] for uint8 rows of D values (at = 0: rows 0 ..
 * count - 1): the route's 8-bit codes against a per-query vector (route_vectors.cos),
 * read once, never converted to a float copy. Eight partial sums, so the loop
 * vectorizes without reordering a single sum (the total differs from a BLAS float32
 * sum in the last bits). */
void intoer_dot_u8(const uint8_t *rows, int64_t D, const int64_t *at, int64_t count,
                   const float *w, float *out)
{
    for (int64_t i = 0; i < count; i++) {
        const uint8_t *restrict r = rows + (at ? at[i] : i) * D;
        float acc[16] = {0};
        int64_t k = 0;
        for (; k + 16 <= D; k += 16)
            for (int l = 0; l < 16; l++)
                acc[l] += (float)r[k + l] * w[k + l];
        float total = 0.0f;
        for (int l = 0; l < 16; l++)
            total += acc[l];
        for (; k < D; k++)
            total += (float)r[k] * w[k];
        out[i] = total;
    }
}
