/* couple_iact: the hot pieces of the liquid–grain coupling, inlined into
 * both gathers (couple.c): the cell ranges within the coupling support and
 * the pair terms. Both sides call the same function with the same operands,
 * so the force on the grain and the one on the liquid are exact negatives. */
#ifndef DEMSPH_COUPLE_IACT_H
#define DEMSPH_COUPLE_IACT_H

#include <math.h>

#include "core_simd.h"
#include "nbr.h"


/* Strips of the cell rows that hold every point within `radius` of x: for
 * each (cy, cz) one contiguous range [begin, end) of a CSR over the grid's
 * cells (start: n_cell + 1 offsets); returns their number (<= max) and in
 * *rows the number of non-empty rows of the block of cells around x (what
 * the callers test: 0, nothing within reach of x's cells). A row's x range
 * is cut to the cells within reach of x at that row's distance in (y, z),
 * and a row out of reach is left out: only candidates that no filter could
 * keep are dropped (by a margin of 1e-6 cells, far beyond round-off), the
 * others keep their order, so the hits and their order are those of the
 * whole block (a third fewer candidates for a support of 2 cells). */
static inline int couple_strips(const struct nbr_grid *g, const uint32_t *start, const double x[3], double radius,
                                uint32_t *begin, uint32_t *end, int max, int *rows) {
  int lo[3], hi[3];
  for (int k = 0; k < 3; k++) {
    const double f_lo = (x[k] - radius - g->lo[k]) * g->inv_cell, f_hi = (x[k] + radius - g->lo[k]) * g->inv_cell;
    lo[k] = f_lo < 0.0 ? 0 : (f_lo >= g->nc[k] - 1 ? g->nc[k] - 1 : (int)f_lo);
    hi[k] = f_hi < 0.0 ? 0 : (f_hi >= g->nc[k] - 1 ? g->nc[k] - 1 : (int)f_hi);
  }
  const double margin = 1e-6 * g->cell, r2 = radius * radius;
  int n = 0, nr = 0;
  for (int cz = lo[2]; cz <= hi[2]; cz++) {
    const double dz = nbr_axis_gap(g->lo[2] + cz * g->cell, g->cell, x[2], margin);
    for (int cy = lo[1]; cy <= hi[1] && n < max; cy++) {
      const int r0[3] = {lo[0], cy, cz}, r1[3] = {hi[0], cy, cz};
      if (start[nbr_cell_index(g, r1) + 1] == start[nbr_cell_index(g, r0)]) continue; /* an empty row */
      nr++;
      const double dy = nbr_axis_gap(g->lo[1] + cy * g->cell, g->cell, x[1], margin);
      const double left = r2 - (dy * dy + dz * dz);
      if (!(left > 0.0)) continue; /* the whole row is beyond the support */
      const double rx = sqrt(left) + margin;
      const double f_lo = (x[0] - rx - g->lo[0]) * g->inv_cell, f_hi = (x[0] + rx - g->lo[0]) * g->inv_cell;
      int x_lo = f_lo < 0.0 ? 0 : (f_lo >= g->nc[0] - 1 ? g->nc[0] - 1 : (int)f_lo);
      int x_hi = f_hi < 0.0 ? 0 : (f_hi >= g->nc[0] - 1 ? g->nc[0] - 1 : (int)f_hi);
      if (x_lo < lo[0]) x_lo = lo[0];
      if (x_hi > hi[0]) x_hi = hi[0];
      if (x_hi < x_lo) continue;
      const int c0[3] = {x_lo, cy, cz}, c1[3] = {x_hi, cy, cz};
      begin[n] = start[nbr_cell_index(g, c0)];
      end[n] = start[nbr_cell_index(g, c1) + 1];
      if (end[n] > begin[n]) n++;
    }
  }
  *rows = nr;
  return n;
}

/* Most strips couple_strips may return: a support of up to 3 cells each side. */
#define COUPLE_MAX_STRIPS 49

/* The coupling kernel (Wendland C2 with h_c) of a candidate at squared
 * distance r2, branch-free so that the lane loops vectorise: W and
 * F = W'(r)/r, both 0 outside the support. */
struct couple_kern {
  double inv_h, sigma, sigma_f;
};
static inline void couple_iact_kernel(const struct couple_kern *k, double r2, double *w, double *f) {
  const double q = sqrt(r2) * k->inv_h;
  double t = 1.0 - 0.5 * q;
  t = q < 2.0 ? t : 0.0;
  const double t2 = t * t;
  *w = k->sigma * t2 * t2 * (2.0 * q + 1.0);
  *f = k->sigma_f * t2 * t;
}

/* Lanes of the gathers: candidate j of a strip goes to lane j % COUPLE_LANES
 * (the tail of a strip to lanes 0, 1, ...), each lane keeps its own partial
 * sums, added in a fixed order at the end: a result depends on the candidate
 * order only, never on the thread count. */
#define COUPLE_LANES 8
static inline double couple_lane_sum(const double v[COUPLE_LANES]) {
  return ((v[0] + v[1]) + (v[2] + v[3])) + ((v[4] + v[5]) + (v[6] + v[7]));
}

/* Candidates within the support, compacted in their order: index, d =
 * candidate − x and r2 (the filter stores every candidate and advances the
 * count only for hits, so it has no branch). */
#define COUPLE_BUF 256
struct couple_hits {
  uint32_t idx[COUPLE_BUF + COUPLE_LANES];
  double d0[COUPLE_BUF + COUPLE_LANES], d1[COUPLE_BUF + COUPLE_LANES], d2[COUPLE_BUF + COUPLE_LANES];
  double r2[COUPLE_BUF + COUPLE_LANES];
};

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#define COUPLE_AVX512 1
#else
#define COUPLE_AVX512 0
#endif

/* Filters candidates *j.. of [*j, end) into h after its m hits, until the
 * buffer is (nearly) full or the range done; returns the new count (*j
 * advanced). With AVX-512, 8 candidates at a time with the same arithmetic
 * as the scalar loop, the hits compacted in order by a register compress.
 * with_d = 0 (a constant at the call site): d is not kept, only index and r2
 * (the liquid's drag gather needs no more; the compresses are its cost). */
static inline __attribute__((always_inline)) size_t couple_filter(const double *px, const double *py,
                                                                  const double *pz, uint32_t *j, uint32_t end,
                                                                  const double x[3], double supp2,
                                                                  struct couple_hits *h, size_t m, const int with_d) {
  uint32_t i = *j;
#if COUPLE_AVX512
  const __m512d vx = _mm512_set1_pd(x[0]), vy = _mm512_set1_pd(x[1]), vz = _mm512_set1_pd(x[2]);
  const __m512d vs2 = _mm512_set1_pd(supp2);
  const __m256i step = _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7);
  for (; i < end && m + 8 <= COUPLE_BUF; i += 8) {
    const uint32_t left = end - i;
    const __mmask8 live = left >= 8 ? (__mmask8)0xff : (__mmask8)((1u << left) - 1u);
    const __m512d d0 = _mm512_sub_pd(_mm512_maskz_loadu_pd(live, px + i), vx);
    const __m512d d1 = _mm512_sub_pd(_mm512_maskz_loadu_pd(live, py + i), vy);
    const __m512d d2 = _mm512_sub_pd(_mm512_maskz_loadu_pd(live, pz + i), vz);
    const __m512d r2 = _mm512_add_pd(_mm512_add_pd(_mm512_mul_pd(d0, d0), _mm512_mul_pd(d1, d1)), _mm512_mul_pd(d2, d2));
    const __mmask8 hit = _mm512_mask_cmp_pd_mask(live, r2, vs2, _CMP_LT_OQ);
    const __m256i vi = _mm256_add_epi32(_mm256_set1_epi32((int)i), step);
    if (with_d) {
      _mm512_storeu_pd(h->d0 + m, _mm512_maskz_compress_pd(hit, d0));
      _mm512_storeu_pd(h->d1 + m, _mm512_maskz_compress_pd(hit, d1));
      _mm512_storeu_pd(h->d2 + m, _mm512_maskz_compress_pd(hit, d2));
    }
    _mm512_storeu_pd(h->r2 + m, _mm512_maskz_compress_pd(hit, r2));
    _mm256_storeu_si256((__m256i *)(void *)(h->idx + m), _mm256_maskz_compress_epi32(hit, vi));
    m += (size_t)__builtin_popcount((unsigned)hit);
  }
  if (i > end) i = end;
#endif
  for (; i < end && m < COUPLE_BUF; i++) {
    const double d0 = px[i] - x[0], d1 = py[i] - x[1], d2 = pz[i] - x[2];
    const double r2 = d0 * d0 + d1 * d1 + d2 * d2;
    h->idx[m] = i;
    if (with_d) {
      h->d0[m] = d0;
      h->d1[m] = d1;
      h->d2[m] = d2;
    }
    h->r2[m] = r2;
    m += (size_t)(r2 < supp2);
  }
  *j = i;
  return m;
}


/* Pads the m hits to whole lanes with entries whose kernel is 0 (r2 beyond
 * any support) and whose index is a valid one; returns the padded count. */
static inline size_t couple_hits_pad(struct couple_hits *h, size_t m) {
  const size_t mp = (m + COUPLE_LANES - 1) / COUPLE_LANES * COUPLE_LANES;
  for (size_t j = m; j < mp; j++) {
    h->idx[j] = h->idx[0];
    h->d0[j] = h->d1[j] = h->d2[j] = 0.0;
    h->r2[j] = 1e300; /* finite: the kernel is then 0 × finite = 0 */
  }
  return mp;
}

#endif
