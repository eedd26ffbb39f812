/* fuzz_common: what the libFuzzer harnesses share: their private scratch
 * directory, their way of failing, and the case harnesses' input (a case file
 * followed by --set overrides) and domain box. */
#ifndef DEMSPH_FUZZ_COMMON_H
#define DEMSPH_FUZZ_COMMON_H

#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "config.h"
#include "geom.h"

#define FUZZ_MAX_SETS 8

/* The private scratch directory, made once per process under $TMPDIR (or
 * /tmp) as demsph-TAG-XXXXXX; aborts with the harness's name if it cannot be
 * made (a harness without its files would test nothing). */
static inline void fuzz_scratch_make(const char *harness, const char *tag, char *dir, size_t len) {
  const char *tmp = getenv("TMPDIR");
  snprintf(dir, len, "%s/demsph-%s-XXXXXX", tmp && *tmp ? tmp : "/tmp", tag);
  if (!mkdtemp(dir)) {
    fprintf(stderr, "%s: ", harness);
    perror("mkdtemp");
    abort();
  }
}

/* A broken promise: what and the detail on stderr, then abort (libFuzzer
 * keeps the input that did it). */
_Noreturn static inline void fuzz_fail(const char *harness, const char *what, const char *detail) {
  fprintf(stderr, "%s: %s\n  %s\n", harness, what, detail);
  abort();
}

static inline void fuzz_write_file(const char *harness, const char *path, const void *data, size_t len) {
  FILE *f = fopen(path, "wb");
  if (!f || fwrite(data, 1, len, f) != len || fclose(f) != 0) fuzz_fail(harness, "writing the input", path);
}

/* A case harness's input: the bytes up to the first NUL are the case file,
 * each further NUL-separated chunk one "key.path=value" (at most
 * FUZZ_MAX_SETS). A NUL cannot occur in a YAML file, so the split never
 * hides a case the loader would have read. */
struct fuzz_case_input {
  char *buf; /* a private, NUL-terminated copy: the sets point into it */
  const char *sets[FUZZ_MAX_SETS];
  int n_sets;
};

/* Splits the input and writes its case file to case_path. */
static inline void fuzz_case_input_open(const char *harness, const char *case_path, const uint8_t *data, size_t size,
                                        struct fuzz_case_input *in) {
  in->buf = malloc(size + 1);
  memcpy(in->buf, data, size);
  in->buf[size] = '\0';
  const size_t file_len = strlen(in->buf);
  in->n_sets = 0;
  for (size_t at = file_len + 1; at < size && in->n_sets < FUZZ_MAX_SETS; at += strlen(in->buf + at) + 1)
    in->sets[in->n_sets++] = in->buf + at;
  fuzz_write_file(harness, case_path, in->buf, file_len);
}

static inline void fuzz_case_input_close(struct fuzz_case_input *in) { free(in->buf); }

/* The domain box of a loaded case (its domain:, else its walls' bounds); -1
 * if it has none (unbounded walls: sim_setup refuses it before any estimate
 * or allocation of its size). */
static inline int fuzz_case_box(const struct config_case *c, double lo[3], double hi[3]) {
  if (c->has_domain) {
    memcpy(lo, c->domain_lo, 3 * sizeof(double));
    memcpy(hi, c->domain_hi, 3 * sizeof(double));
    return 0;
  }
  return geom_bounds(&c->walls, lo, hi) != 0 ? -1 : 0;
}

#endif
