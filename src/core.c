/* core: status names, error formatting, checked allocation, timers. */
#define _POSIX_C_SOURCE 200809L
#include "core.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/resource.h>
#include <time.h>
#include <unistd.h>

const char *core_status_name(int status) {
  switch (status) {
  case CORE_OK: return "ok";
  case CORE_ERR_USAGE: return "usage error";
  case CORE_ERR_INPUT: return "input error";
  case CORE_ERR_UNSTABLE: return "unstable run";
  case CORE_ERR_IO: return "i/o error";
  case CORE_ERR_MEMORY: return "out of memory";
  case CORE_STOPPED: return "stopped by a signal";
  default: return "unknown status";
  }
}

int core_fail(struct core_err *err, int status, const char *fmt, ...) {
  if (err) {
    va_list ap;
    va_start(ap, fmt);
    vsnprintf(err->msg, sizeof err->msg, fmt, ap);
    va_end(ap);
  }
  return status;
}

_Noreturn void core_fatal(const char *file, const char *func, int line, const char *fmt, ...) {
  va_list ap;
  fprintf(stderr, "demsph: internal error at %s:%s:%d: ", file, func, line);
  va_start(ap, fmt);
  vfprintf(stderr, fmt, ap);
  va_end(ap);
  fputc('\n', stderr);
  abort();
}

void *core_alloc(size_t bytes) {
  void *p = malloc(bytes ? bytes : 1);
  if (!p) core_fatal(__FILE__, __func__, __LINE__, "out of memory allocating %zu bytes", bytes);
  return p;
}

void *core_calloc(size_t n, size_t size) {
  void *p = calloc(n ? n : 1, size ? size : 1);
  if (!p) core_fatal(__FILE__, __func__, __LINE__, "out of memory allocating %zu x %zu bytes", n, size);
  return p;
}

void *core_realloc(void *p, size_t bytes) {
  void *q = realloc(p, bytes ? bytes : 1);
  if (!q) core_fatal(__FILE__, __func__, __LINE__, "out of memory reallocating %zu bytes", bytes);
  return q;
}

void *core_alloc_lines(size_t bytes) {
  const size_t whole = (bytes + 63) / 64 * 64;
  void *p = aligned_alloc(64, whole ? whole : 64);
  if (!p) core_fatal(__FILE__, __func__, __LINE__, "out of memory allocating %zu bytes", whole);
  return p;
}

double core_time(void) {
  struct timespec ts;
  clock_gettime(CLOCK_MONOTONIC, &ts);
  return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

size_t core_peak_rss(void) {
  struct rusage ru;
  if (getrusage(RUSAGE_SELF, &ru) != 0) return 0;
  return (size_t)ru.ru_maxrss * 1024u; /* Linux reports kilobytes */
}

double core_physical_memory(void) {
  const long pages = sysconf(_SC_PHYS_PAGES), size = sysconf(_SC_PAGE_SIZE);
  return pages > 0 && size > 0 ? (double)pages * (double)size : 0.0;
}

int core_write_whole(const char *path, int n, const void *const *p, const size_t *bytes, char *why, size_t cap) {
  char tmp[4096 + 64];
  snprintf(tmp, sizeof tmp, "%s.tmp%ld", path, (long)getpid());
  FILE *f = fopen(tmp, "wb");
  int ok = f != NULL;
  for (int q = 0; q < n && ok; q++) ok = fwrite(p[q], 1, bytes[q], f) == bytes[q];
  int e = errno;
  if (f && fclose(f) != 0) ok = 0, e = errno;
  if (ok && rename(tmp, path) != 0) ok = 0, e = errno;
  if (!ok) {
    remove(tmp);
    snprintf(why, cap, "%s", strerror(e));
  }
  return ok ? 0 : -1;
}
