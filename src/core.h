/* core: status codes, error messages, small vector math, timers.
 * The lowest layer: everything may include it, it includes nothing of ours. */
#ifndef DEMSPH_CORE_H
#define DEMSPH_CORE_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <math.h>

/* Exit statuses of the program; one list so that code and docs cannot drift apart. */
enum core_status {
  CORE_OK = 0,          /* success */
  CORE_ERR_USAGE = 1,   /* bad command line */
  CORE_ERR_INPUT = 2,   /* bad case file or --set value; nothing was written */
  CORE_ERR_UNSTABLE = 3,/* the run went unstable; last state written */
  CORE_ERR_IO = 4,      /* a file could not be read or written */
  CORE_ERR_MEMORY = 5,  /* an allocation failed or the case needs too much memory */
  /* not an exit status: a run stopped by SIGINT / SIGTERM after writing its
   * checkpoint; the program exits with 128 + the signal (130, 143) */
  CORE_STOPPED = 6,
};

/* Human-readable name of a status, for logs. */
const char *core_status_name(int status);

/* A message buffer that functions failing on user input fill in. */
#define CORE_ERRLEN 1024
struct core_err {
  char msg[CORE_ERRLEN];
};

/* printf-style fill of an error message; returns `status` so callers can
 * write `return core_fail(err, CORE_ERR_INPUT, "...", ...);`. err may be NULL. */
int core_fail(struct core_err *err, int status, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));

/* A broken internal invariant: prints file:function:line and aborts. */
#define CORE_ASSERT(cond)                                                     \
  do {                                                                        \
    if (!(cond))                                                              \
      core_fatal(__FILE__, __func__, __LINE__, "assertion failed: %s", #cond); \
  } while (0)
_Noreturn void core_fatal(const char *file, const char *func, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));

/* malloc that aborts with a message on failure (internal sizes only; sizes
 * derived from user input are checked against the memory estimate first). */
void *core_alloc(size_t bytes);
void *core_calloc(size_t n, size_t size);
void *core_realloc(void *p, size_t bytes);
/* bytes (rounded up to whole 64-byte lines) on a 64-byte boundary, for
 * records that SIMD loads read whole; free() releases it. */
void *core_alloc_lines(size_t bytes);

/* Wall-clock seconds since an arbitrary epoch (monotonic). */
double core_time(void);

/* Peak resident set size of this process in bytes (0 if unknown). */
size_t core_peak_rss(void);

/* Physical memory of the machine in bytes (0 if unknown): what a case's
 * memory estimate is checked against. */
double core_physical_memory(void);
/* Writes n pieces (p[i], bytes[i]) one after the other to path, whole or
 * not at all: to "<path>.tmp<pid>" first, renamed onto path once closed (a
 * reader sees the old file or the whole new one; the caches of geom). 0, or
 * -1 with the reason (strerror) in why. */
int core_write_whole(const char *path, int n, const void *const *p, const size_t *bytes, char *why, size_t cap);

/* max of two finite doubles, inlined. libm's fmax is a call (gcc may not
 * expand it inline while NaNs and signed zeros are honoured), and the signed
 * distance's primitives and the γ grid's ray march call it millions of times
 * per build; this one does not order NaNs or signed zeros (a NaN argument
 * gives b), so use it only where the inputs are finite. */
static inline double core_max(double a, double b) { return a > b ? a : b; }

/* --- 3-vectors as plain arrays: double v[3] --- */
static inline double vec3_dot(const double a[3], const double b[3]) {
  return a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
}
static inline double vec3_norm(const double a[3]) { return sqrt(vec3_dot(a, a)); }
static inline void vec3_sub(const double a[3], const double b[3], double out[3]) {
  out[0] = a[0] - b[0];
  out[1] = a[1] - b[1];
  out[2] = a[2] - b[2];
}
static inline void vec3_cross(const double a[3], const double b[3], double out[3]) {
  double c0 = a[1] * b[2] - a[2] * b[1];
  double c1 = a[2] * b[0] - a[0] * b[2];
  double c2 = a[0] * b[1] - a[1] * b[0];
  out[0] = c0;
  out[1] = c1;
  out[2] = c2;
}
/* 3x3 row-major matrix times vector, and its transpose times vector. */
static inline void mat3_mul(const double m[9], const double v[3], double out[3]) {
  double o0 = m[0] * v[0] + m[1] * v[1] + m[2] * v[2];
  double o1 = m[3] * v[0] + m[4] * v[1] + m[5] * v[2];
  double o2 = m[6] * v[0] + m[7] * v[1] + m[8] * v[2];
  out[0] = o0;
  out[1] = o1;
  out[2] = o2;
}
static inline void mat3_tmul(const double m[9], const double v[3], double out[3]) {
  double o0 = m[0] * v[0] + m[3] * v[1] + m[6] * v[2];
  double o1 = m[1] * v[0] + m[4] * v[1] + m[7] * v[2];
  double o2 = m[2] * v[0] + m[5] * v[1] + m[8] * v[2];
  out[0] = o0;
  out[1] = o1;
  out[2] = o2;
}

#endif
