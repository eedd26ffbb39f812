/* core_simd: the in-register transposes that turn 8 records (one load each)
 * into 8-lane field vectors, for the pair loops' gathers by index (sph, couple).
 * AVX-512 only: CORE_AVX512 says whether they exist; callers keep a scalar path. */
#ifndef DEMSPH_CORE_SIMD_H
#define DEMSPH_CORE_SIMD_H

#include <stddef.h>
#include <stdint.h>

#if defined(__AVX512F__) && defined(__AVX512VL__)
#include <immintrin.h>
#define CORE_AVX512 1
#else
#define CORE_AVX512 0
#endif

#if CORE_AVX512
/* The 8 fields of 8 records of 8 doubles (64-byte aligned, at rec + 8 idx[l])
 * into out[q * ld + l]: an 8 × 8 transpose in registers (each record is one
 * cache line, read once). */
static inline void core_transpose8x8(const double *rec, const uint32_t *idx, double *out, size_t ld) {
  const __m512d r0 = _mm512_load_pd(rec + 8 * (size_t)idx[0]), r1 = _mm512_load_pd(rec + 8 * (size_t)idx[1]);
  const __m512d r2 = _mm512_load_pd(rec + 8 * (size_t)idx[2]), r3 = _mm512_load_pd(rec + 8 * (size_t)idx[3]);
  const __m512d r4 = _mm512_load_pd(rec + 8 * (size_t)idx[4]), r5 = _mm512_load_pd(rec + 8 * (size_t)idx[5]);
  const __m512d r6 = _mm512_load_pd(rec + 8 * (size_t)idx[6]), r7 = _mm512_load_pd(rec + 8 * (size_t)idx[7]);
  /* pairs of records interleaved: even fields (t0, t2, ...) and odd ones */
  const __m512d t0 = _mm512_unpacklo_pd(r0, r1), t1 = _mm512_unpackhi_pd(r0, r1);
  const __m512d t2 = _mm512_unpacklo_pd(r2, r3), t3 = _mm512_unpackhi_pd(r2, r3);
  const __m512d t4 = _mm512_unpacklo_pd(r4, r5), t5 = _mm512_unpackhi_pd(r4, r5);
  const __m512d t6 = _mm512_unpacklo_pd(r6, r7), t7 = _mm512_unpackhi_pd(r6, r7);
  /* fields q | q + 4 of four records */
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  const __m512d u0 = _mm512_permutex2var_pd(t0, lo, t2), u2 = _mm512_permutex2var_pd(t0, hi, t2);
  const __m512d u1 = _mm512_permutex2var_pd(t1, lo, t3), u3 = _mm512_permutex2var_pd(t1, hi, t3);
  const __m512d v0 = _mm512_permutex2var_pd(t4, lo, t6), v2 = _mm512_permutex2var_pd(t4, hi, t6);
  const __m512d v1 = _mm512_permutex2var_pd(t5, lo, t7), v3 = _mm512_permutex2var_pd(t5, hi, t7);
  _mm512_storeu_pd(out + 0 * ld, _mm512_shuffle_f64x2(u0, v0, 0x44));
  _mm512_storeu_pd(out + 1 * ld, _mm512_shuffle_f64x2(u1, v1, 0x44));
  _mm512_storeu_pd(out + 2 * ld, _mm512_shuffle_f64x2(u2, v2, 0x44));
  _mm512_storeu_pd(out + 3 * ld, _mm512_shuffle_f64x2(u3, v3, 0x44));
  _mm512_storeu_pd(out + 4 * ld, _mm512_shuffle_f64x2(u0, v0, 0xee));
  _mm512_storeu_pd(out + 5 * ld, _mm512_shuffle_f64x2(u1, v1, 0xee));
  _mm512_storeu_pd(out + 6 * ld, _mm512_shuffle_f64x2(u2, v2, 0xee));
  _mm512_storeu_pd(out + 7 * ld, _mm512_shuffle_f64x2(u3, v3, 0xee));
}

/* The same for records of 4 doubles (32-byte aligned): out[q * ld + l], q < 4. */
static inline void core_transpose4x8(const double *rec, const uint32_t *idx, double *out, size_t ld) {
  const __m512d z0 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(rec + 4 * (size_t)idx[0])),
                                        _mm256_load_pd(rec + 4 * (size_t)idx[4]), 1);
  const __m512d z1 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(rec + 4 * (size_t)idx[1])),
                                        _mm256_load_pd(rec + 4 * (size_t)idx[5]), 1);
  const __m512d z2 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(rec + 4 * (size_t)idx[2])),
                                        _mm256_load_pd(rec + 4 * (size_t)idx[6]), 1);
  const __m512d z3 = _mm512_insertf64x4(_mm512_castpd256_pd512(_mm256_load_pd(rec + 4 * (size_t)idx[3])),
                                        _mm256_load_pd(rec + 4 * (size_t)idx[7]), 1);
  const __m512d t0 = _mm512_unpacklo_pd(z0, z1), t1 = _mm512_unpackhi_pd(z0, z1);
  const __m512d t2 = _mm512_unpacklo_pd(z2, z3), t3 = _mm512_unpackhi_pd(z2, z3);
  const __m512i lo = _mm512_setr_epi64(0, 1, 8, 9, 4, 5, 12, 13), hi = _mm512_setr_epi64(2, 3, 10, 11, 6, 7, 14, 15);
  /* [r0 r1 r2 r3 | r4 r5 r6 r7] of field q: the halves are records 0-3 and 4-7 */
  _mm512_storeu_pd(out + 0 * ld, _mm512_permutex2var_pd(t0, lo, t2));
  _mm512_storeu_pd(out + 1 * ld, _mm512_permutex2var_pd(t1, lo, t3));
  _mm512_storeu_pd(out + 2 * ld, _mm512_permutex2var_pd(t0, hi, t2));
  _mm512_storeu_pd(out + 3 * ld, _mm512_permutex2var_pd(t1, hi, t3));
}
#endif

#endif
