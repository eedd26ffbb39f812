/* fuzz_stl: libFuzzer harness of the STL reader behind `mesh: {file: ...}`.
 *
 * The case-loader harness (fuzz_case.c) cannot reach a mesh: its cases name
 * files that do not exist. Here an input is the STL file itself, ASCII or
 * binary: geom_mesh_read_stl must load it or refuse it as bad input (never
 * crash, leak, hang or allocate absurdly), and a mesh it accepts must sample
 * on a coarse grid (16 cells along its longest side: cheap) without the
 * cache, so that nothing is written beside the scratch file. */
#define _POSIX_C_SOURCE 200809L
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "fuzz_common.h"
#include "geom.h"

#define HARNESS "fuzz_stl"

/* libFuzzer's entry point has no context argument: the scratch file's
 * name lives here, one per process. */
static char scratch_dir[512];
static char stl_path[600];

static void remove_scratch(void) {
  unlink(stl_path);
  rmdir(scratch_dir);
}

int LLVMFuzzerInitialize(int *argc, char ***argv) {
  (void)argc, (void)argv;
  fuzz_scratch_make(HARNESS, "fuzz-stl", scratch_dir, sizeof scratch_dir);
  snprintf(stl_path, sizeof stl_path, "%s/mesh.stl", scratch_dir);
  atexit(remove_scratch);
  return 0;
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size) {
  fuzz_write_file(HARNESS, stl_path, data, size);
  struct geom_mesh m;
  struct core_err err = {{0}};
  int rc = geom_mesh_read_stl(&m, stl_path, 1.0, &err);
  if (rc != CORE_OK && rc != CORE_ERR_INPUT) fuzz_fail(HARNESS, "geom_mesh_read_stl: unexpected status", err.msg);
  if (rc == CORE_OK) {
    if (!(m.n_tri > 0) || !(m.size > 0.0)) fuzz_fail(HARNESS, "an accepted mesh without triangles or size", m.source);
    rc = geom_mesh_sample(&m, m.size / 16.0, 0.0, NULL, &err);
    if (rc != CORE_OK && rc != CORE_ERR_INPUT && rc != CORE_ERR_MEMORY)
      fuzz_fail(HARNESS, "geom_mesh_sample: unexpected status", err.msg);
  }
  geom_mesh_free(&m);
  return 0;
}
