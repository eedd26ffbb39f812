/* The memory estimate (sim_budget): an upper bound of what sim_setup then
 * allocates for real cases, and a refusal naming the key for absurd ones. */
#define _POSIX_C_SOURCE 200809L
#include <criterion/criterion.h>
#include <math.h>
#include <string.h>

#include "config.h"
#include "geom.h"
#include "sim.h"
#include "sim_budget.h"

#define SRC DEMSPH_SOURCE_DIR

/* The estimate for a case, then what its set-up holds. */
static void expect_bound(const char *path) {
  struct config_case c;
  struct core_err err = {{0}};
  cr_assert_eq(config_load(path, NULL, 0, &c, &err), CORE_OK, "%s", err.msg);
  struct sim s;
  cr_assert_eq(sim_setup(&s, &c, &err), CORE_OK, "%s", err.msg);
  struct sim_budget b;
  sim_budget_estimate(&c, s.domain_lo, s.domain_hi, &b);
  cr_expect(b.bytes >= (double)sim_bytes(&s), "%s: estimate %.3g B below the %zu B the set-up holds", path,
            b.bytes, sim_bytes(&s));
  cr_expect(b.bytes <= 5.0 * (double)sim_bytes(&s) + 1e6, "%s: estimate %.3g B, set-up %zu B: too loose to be useful",
            path, b.bytes, sim_bytes(&s));
  sim_free(&s);
  config_free(&c);
}

Test(budget, bounds_the_setup_liquid) { expect_bound(SRC "/cases/hydrostatic.yaml"); }
Test(budget, bounds_the_setup_grains) { expect_bound(SRC "/tests/cases/bed.yaml"); }
Test(budget, bounds_the_setup_coupled) { expect_bound(SRC "/tests/cases/tiny.yaml"); }

/* walls.vtp as sim_run writes it (at 2Δx with liquid): the surface goes
 * straight to the file, so what the run holds is the extraction's two node
 * layers (geom_surface_work_bytes). The estimate covers them, and it is far
 * below what the surface itself would take in memory (which it counted until
 * 0.12, when the surface was held whole). */
static void expect_surface_bound(const char *path, double dx) {
  struct config_case c;
  struct core_err err = {{0}};
  cr_assert_eq(config_load(path, NULL, 0, &c, &err), CORE_OK, "%s", err.msg);
  struct sim s;
  cr_assert_eq(sim_setup(&s, &c, &err), CORE_OK, "%s", err.msg);
  double lo[3], hi[3];
  for (int a = 0; a < 3; a++) lo[a] = s.domain_lo[a] - 2 * dx, hi[a] = s.domain_hi[a] + 2 * dx;
  size_t n_vert, n_tri;
  const struct geom_surface_sink count = {NULL, NULL, NULL};
  geom_surface_stream(s.walls_now, lo, hi, dx, &count, &n_vert, &n_tri);
  const double held = (double)geom_surface_work_bytes(lo, hi, dx);
  const double whole = (double)n_vert * 3 * sizeof(double) + (double)n_tri * 3 * sizeof(int32_t);
  const double est = sim_budget_surface_bytes(&c, s.domain_lo, s.domain_hi, NULL);
  cr_expect(n_tri > 0, "%s: no surface", path);
  cr_expect(est >= held, "%s: estimate %.3g B below the %.3g B of the extraction's layers", path, est, held);
  cr_expect(est <= 2.0 * held, "%s: estimate %.3g B, layers %.3g B: too loose to be useful", path, est, held);
  cr_expect(est < 0.5 * whole, "%s: estimate %.3g B, the whole surface %.3g B", path, est, whole);
  sim_free(&s);
  config_free(&c);
}

Test(budget, bounds_the_walls_surface) {
  expect_surface_bound(SRC "/cases/dambreak-water.yaml", 2 * 0.0025);
  expect_surface_bound(SRC "/tests/cases/drum_spinup.yaml", 2 * 0.002);
}

/* Each part names its own key; the largest decides the message. */
Test(budget, names_the_largest_part) {
  struct config_case c;
  struct core_err err = {{0}};
  const char *sets[] = {"grains.regions.0.fill=random", "grains.regions.0.count=1000000000000"};
  cr_assert_eq(config_load(SRC "/tests/cases/tiny.yaml", sets, 2, &c, &err), CORE_OK, "%s", err.msg);
  const double lo[3] = {0, 0, 0}, hi[3] = {0.05, 0.05, 0.05};
  struct sim_budget b;
  sim_budget_estimate(&c, lo, hi, &b);
  cr_assert(b.largest >= 0);
  cr_expect_str_eq(b.term[b.largest].key, "grains.regions.0");
  cr_expect_eq(b.term[b.largest].count, 1e12);
  cr_expect_eq(sim_budget_check(&c, lo, hi, &err), CORE_ERR_MEMORY);
  cr_expect(strstr(err.msg, "tiny.yaml: grains.regions.0: the case would need about ") != NULL, "%s", err.msg);
  config_free(&c);
}

/* An explicit run.max_memory replaces the share of physical memory, both ways. */
static int check_with(const char *max_memory, double dx, struct sim_budget *b, struct core_err *err) {
  struct config_case c;
  char set[64];
  snprintf(set, sizeof set, "run.max_memory=%s", max_memory);
  const char *sets[] = {set};
  cr_assert_eq(config_load(SRC "/cases/dambreak-water.yaml", sets, 1, &c, err), CORE_OK, "%s", err->msg);
  c.fluid.dx = dx;
  const double lo[3] = {0, 0, 0}, hi[3] = {0.45, 0.05715, 0.15}; /* the tank */
  sim_budget_estimate(&c, lo, hi, b);
  int rc = sim_budget_check(&c, lo, hi, err);
  config_free(&c);
  return rc;
}

Test(budget, max_memory_sets_the_limit) {
  struct sim_budget b;
  struct core_err err = {{0}};
  cr_expect_eq(check_with("1e15", 1e-4, &b, &err), CORE_OK, "%s", err.msg);
  cr_expect_eq(b.limit, 1e15);
  cr_expect(b.bytes > 0.8 * b.physical, "Δx = 0.1 mm needs more than this machine (%.3g B): the test means that",
            b.bytes);
  cr_expect_eq(check_with("1e6", 0.005, &b, &err), CORE_ERR_MEMORY);
  cr_expect(strstr(err.msg, "more than run.max_memory = 1 MB; give a larger fluid.dx, or raise run.max_memory") != NULL,
            "%s", err.msg);
}

/* Contact constants grow with the square of the materials: 40 000 of them
 * (a 1 MB file) once asked for 237 GB before any check. */
Test(budget, counts_material_pairs) {
  struct config_case c;
  struct core_err err = {{0}};
  const char *sets[] = {"run.max_memory=2e6"};
  cr_assert_eq(config_load(SRC "/tests/cases/tiny.yaml", sets, 1, &c, &err), CORE_OK, "%s", err.msg);
  const double lo[3] = {0, 0, 0}, hi[3] = {0.05, 0.05, 0.05};
  cr_expect_eq(sim_budget_check(&c, lo, hi, &err), CORE_OK, "%s", err.msg);
  const int n_mat = c.grains.n_materials;
  c.grains.n_materials = 200; /* only counted: the estimate reads no material */
  cr_expect_eq(sim_budget_check(&c, lo, hi, &err), CORE_ERR_MEMORY);
  cr_expect(strstr(err.msg, "tiny.yaml: grains.materials: the case would need about ") != NULL, "%s", err.msg);
  cr_expect(strstr(err.msg, "4.02e+04 material pairs), more than run.max_memory = 2 MB; use fewer materials") != NULL,
            "%s", err.msg);
  c.grains.n_materials = n_mat;
  config_free(&c);
}

/* γ nodes of a wall in motion: its grid covers the domain swept back over
 * the motion (geom_motion_reach), here the ball about a centre 5 m off for
 * the drum's end walls; the estimate must count that grid, not the domain's
 * (fuzz_setup found such a case taking 22 s to set up while the estimate
 * said ~1 000 nodes). The count is grid_shape's for each body's box. */
Test(budget, counts_the_swept_grid_of_a_moving_body) {
  struct config_case c;
  struct core_err err = {{0}};
  const char *near[] = {"fluid.dx=0.02", "fluid.gamma_grid_dx=0.02"};
  const char *far[] = {"fluid.dx=0.02", "fluid.gamma_grid_dx=0.02", "walls.1.motion.centre=[5, 0, 0]"};
  double nodes[2] = {0, 0};
  for (int k = 0; k < 2; k++) {
    cr_assert_eq(config_load(SRC "/cases/rotating-tank.yaml", k ? far : near, k ? 3 : 2, &c, &err), CORE_OK, "%s",
                 err.msg);
    const double lo[3] = {-0.05, 0, -0.05}, hi[3] = {0.05, 0.03, 0.05}; /* the drum's box */
    struct sim_budget b;
    sim_budget_estimate(&c, lo, hi, &b);
    for (int t = 0; t < b.n_term; t++)
      if (!strcmp(b.term[t].key, "fluid.gamma_grid_dx")) nodes[k] = b.term[t].count;
    config_free(&c);
  }
  /* near: mantle and end walls turn together, one body built over the box
   * itself (padded by 2h = 0.06 m): 13 x 10 x 13 nodes at 0.02 m */
  cr_expect_eq(nodes[0], 13.0 * 10 * 13, "%g", nodes[0]);
  /* far: two bodies, each over the ball about its centre through the box's
   * farthest corner: the mantle's radius 0.0768 m (16^3 nodes), the end
   * walls' |(5, 0, 0) - (-0.05, 0.03, 0.05)| = 5.0503 m (514^3) */
  const double want = 16.0 * 16 * 16 + 514.0 * 514 * 514;
  cr_expect(fabs(nodes[1] - want) <= 0.01 * want, "%g, want %g", nodes[1], want);
  cr_expect_gt(nodes[1], 1e8, "%g", nodes[1]);
}
