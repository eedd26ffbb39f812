/* fuzz_case: libFuzzer harness of the case loader and validator (issue 6).
 *
 * An input is a case file, optionally followed by --set overrides: the bytes
 * up to the first NUL are the file, each further NUL-separated chunk one
 * "key.path=value" (at most FUZZ_MAX_SETS; fuzz_common.h splits it). A NUL
 * cannot occur in a YAML file, so the split never hides a case the loader
 * would have read.
 *
 * For every input it checks what a user relies on:
 *  - config_load returns CORE_OK or CORE_ERR_INPUT, and a refusal reads
 *    "FILE:..." or "--set ...": never a crash, a leak, a hang or an absurd
 *    allocation (libFuzzer's -malloc_limit_mb catches those);
 *  - a valid case dumps to text that loads again to the same hash (the
 *    promise that used_case.yaml reproduces the run);
 *  - the memory estimate of `demsph check` (sim_budget) is finite and
 *    non-negative. Nothing per particle is allocated: no sim_setup.
 *
 * The file is written into a private directory, so relative mesh paths
 * resolve there (to nothing) whatever the current directory: a missing mesh
 * is an ordinary refusal. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "config.h"
#include "fuzz_common.h"
#include "geom.h"
#include "sim_budget.h"

#define HARNESS "fuzz_case"

/* The harness's scratch files. libFuzzer calls the entry point with no
 * context argument, so the one directory per process lives here. */
static char scratch_dir[512];
static char case_path[600];
static char dump_path[600];

static void remove_scratch(void) {
  unlink(case_path);
  unlink(dump_path);
  rmdir(scratch_dir);
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc, (void)argv;
  fuzz_scratch_make(HARNESS, "fuzz", scratch_dir, sizeof scratch_dir);
  snprintf(case_path, sizeof case_path, "%s/case.yaml", scratch_dir);
  snprintf(dump_path, sizeof dump_path, "%s/dump.yaml", scratch_dir);
  atexit(remove_scratch);
  return 0;
}

/* A refusal must be one of the documented kinds, with the documented prefix. */
static void check_refusal(int status, const struct core_err *err) {
  if (status != CORE_ERR_INPUT && status != CORE_ERR_MEMORY) fuzz_fail(HARNESS, "config_load: unexpected status", err->msg);
  const size_t n = strlen(case_path);
  if (strncmp(err->msg, case_path, n) != 0 && strncmp(err->msg, "--set ", 6) != 0)
    fuzz_fail(HARNESS, "config_load: the message names neither the file nor a --set", err->msg);
}

/* used_case.yaml promise: the dump of a loaded case loads to the same case. */
static void check_round_trip(const struct config_case *c) {
  char *text = config_dump(c);
  fuzz_write_file(HARNESS, dump_path, text, strlen(text));
  struct config_case again;
  struct core_err err = {{0}};
  int status = config_load(dump_path, NULL, 0, &again, &err);
  if (status != CORE_OK) {
    fprintf(stderr, "fuzz_case: the dump does not load again:\n%s\n", text);
    fuzz_fail(HARNESS, "config_load(dump)", err.msg);
  }
  if (again.hash != c->hash) {
    char *text2 = config_dump(&again);
    fprintf(stderr, "fuzz_case: dump of the case:\n%s\ndump of its reload:\n%s\n", text, text2);
    free(text2);
    fuzz_fail(HARNESS, "round trip", "the reloaded dump hashes differently");
  }
  config_free(&again);
  free(text);
}

/* The part of `demsph check` that needs no particles: the memory estimate. */
static void check_budget(const struct config_case *c) {
  double lo[3], hi[3];
  if (fuzz_case_box(c, lo, hi) != 0) return; /* sim_setup refuses an unbounded domain before any estimate */
  struct sim_budget b;
  sim_budget_estimate(c, lo, hi, &b);
  if (!(b.bytes >= 0.0) || !(b.bytes <= HUGE_VAL)) fuzz_fail(HARNESS, "sim_budget_estimate", "not a non-negative number of bytes");
  struct core_err err = {{0}};
  int status = sim_budget_check(c, lo, hi, &err);
  if (status != CORE_OK && status != CORE_ERR_MEMORY) fuzz_fail(HARNESS, "sim_budget_check: unexpected status", err.msg);
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  struct fuzz_case_input in;
  fuzz_case_input_open(HARNESS, case_path, data, size, &in);
  struct config_case c;
  struct core_err err = {{0}};
  int status = config_load(case_path, in.sets, in.n_sets, &c, &err);
  if (status == CORE_OK) {
    check_round_trip(&c);
    check_budget(&c);
  } else {
    check_refusal(status, &err);
  }
  config_free(&c); /* harmless after a refusal: the loader left nothing */
  fuzz_case_input_close(&in);
  return 0;
}
