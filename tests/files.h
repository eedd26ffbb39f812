/* Shared by the tests: small file helpers. */
#ifndef DEMSPH_TESTS_FILES_H
#define DEMSPH_TESTS_FILES_H

#include <criterion/criterion.h>
#include <stdio.h>
#include <stdlib.h>

/* Whole file into memory (NUL-terminated; *len without the NUL, may be NULL). */
static inline char *slurp(const char *path, size_t *len) {
  FILE *fp = fopen(path, "rb");
  cr_assert_not_null(fp, "cannot open %s", path);
  fseek(fp, 0, SEEK_END);
  long sz = ftell(fp);
  fseek(fp, 0, SEEK_SET);
  char *buf = malloc((size_t)sz + 1);
  cr_assert_eq(fread(buf, 1, (size_t)sz, fp), (size_t)sz);
  buf[sz] = '\0';
  fclose(fp);
  if (len) *len = (size_t)sz;
  return buf;
}

#endif
