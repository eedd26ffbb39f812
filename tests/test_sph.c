/* SPH physics checks against conservation laws and closed-form answers. */
#include <criterion/criterion.h>
#include <string.h>

#include "config.h"
#include "sim.h"

#define CASE(name) DEMSPH_SOURCE_DIR "/tests/cases/" name

static void load(struct config_case *c, const char *path, const char *const *sets, int n) {
  struct core_err err;
  int rc = config_load(path, sets, n, c, &err);
  cr_assert_eq(rc, CORE_OK, "%s", err.msg);
}

static void total_momentum(const struct part_fluid *p, double mom[3], double *scale) {
  mom[0] = mom[1] = mom[2] = 0.0;
  *scale = 0.0;
  for (size_t a = 0; a < p->n_local; a++) {
    mom[0] += p->mass[a] * p->vx[a];
    mom[1] += p->mass[a] * p->vy[a];
    mom[2] += p->mass[a] * p->vz[a];
    *scale += p->mass[a] * sqrt(p->vx[a] * p->vx[a] + p->vy[a] * p->vy[a] + p->vz[a] * p->vz[a]);
  }
}

/* Newton's third law pair by pair (method.md §3: "walls and gravity off,
 * total momentum conserved to round-off"): 1000 steps of two colliding blocks. */
Test(sph, momentum_is_conserved_without_gravity_and_walls, .timeout = 300) {
  struct config_case c;
  load(&c, CASE("momentum.yaml"), NULL, 0);
  struct sim s;
  struct core_err err;
  cr_assert_eq(sim_setup(&s, &c, &err), CORE_OK, "%s", err.msg);
  double p0[3], scale;
  total_momentum(&s.fluid, p0, &scale);
  cr_assert_gt(scale, 0.0);
  struct sim_failure fail;
  for (int k = 0; k < 1000; k++)
    cr_assert_eq(sim_step(&s, INFINITY, &fail), CORE_OK, "step %d: %s", k, fail.cause);
  double p1[3], scale1;
  total_momentum(&s.fluid, p1, &scale1);
  for (int d = 0; d < 3; d++)
    cr_assert_leq(fabs(p1[d] - p0[d]), 1e-12 * scale, "momentum[%d]: %.17g -> %.17g (scale %.3g)", d, p0[d], p1[d],
                  scale);
  /* the blocks did collide: kinetic energy went into pressure and heat */
  cr_assert_lt(scale1, 0.99 * scale, "the test must exercise the pair forces");
  sim_free(&s);
  config_free(&c);
}

Test(sph, tait_equation_of_state_inverts) {
  struct sph_params prm = {.rho0 = 1000.0, .eos_gamma = 7.0, .eos_b = 1000.0 * 20.0 * 20.0 / 7.0};
  for (double p = -1e4; p <= 1e5; p += 997.0) {
    double rho = sph_eos_density(&prm, p);
    cr_assert_float_eq(sph_eos_pressure(&prm, rho), p, 1e-9 * prm.eos_b);
  }
}

/* The wall barrier (sph.c, wall_terms; docs/physics-notes.md): on a lattice
 * the first layer's pair sum exceeds the continuum ∇γ, so in the edges and
 * corners of a resting tank a particle's equilibrium lies below the
 * last-line guard (0.25 Δx), which then clamps particles every step. With
 * the barrier the tank of cases/hydrostatic.yaml settles (its 0.3 s settling
 * stage) and stands for 0.1 s more with no clamp at all, every particle at
 * least 0.35 Δx from its walls (the barrier's equilibrium, ~0.42 Δx); the
 * control without it (`fluid.wall_barrier=0`, the same settling stage)
 * clamps (926 times by 0.2 s, 13 224 by 0.3 s; none in the first 0.15 s
 * since 0.12's γ grid, whose edges are accurate: with 0.11's the clamps
 * began within 0.1 s), so this test can fail. Reference: hydrostatics, where the liquid
 * must come to rest inside its walls with no guard needed (issue 2). */
static uint64_t settled_tank(const char *barrier, const char *settle, double stand, double *min_phi_dx) {
  const char *sets[] = {barrier, settle};
  struct config_case c;
  load(&c, DEMSPH_SOURCE_DIR "/cases/hydrostatic.yaml", sets, 2);
  struct sim s;
  struct core_err err;
  cr_assert_eq(sim_setup(&s, &c, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(sim_settle(&s, &err), CORE_OK, "%s", err.msg);
  struct sim_failure fail;
  while (s.t < stand - 1e-12)
    cr_assert_eq(sim_step(&s, stand - s.t, &fail), CORE_OK, "step %lld: %s", (long long)fail.step, fail.cause);
  double m = INFINITY;
  for (size_t a = 0; a < s.fluid.n_local; a++) m = fmin(m, s.fluid.phi[a] / c.fluid.dx);
  *min_phi_dx = m;
  const uint64_t clamps = s.settle_clamps + s.wall_clamps; /* the settling stage's and those since */
  sim_free(&s);
  config_free(&c);
  return clamps;
}

Test(sph, wall_barrier_keeps_a_resting_tank_off_the_guard, .timeout = 600) {
  double phi_on, phi_off;
  const uint64_t on = settled_tank("fluid.wall_barrier=0.45", "time.settle=0.3", 0.1, &phi_on);
  const uint64_t off = settled_tank("fluid.wall_barrier=0", "time.settle=0.3", 0.0, &phi_off);
  cr_log_info("resting tank: %llu clamps with the barrier (nearest particle %.3f dx), %llu in the settling "
              "stage without (%.3f dx)", (unsigned long long)on, phi_on, (unsigned long long)off, phi_off);
  cr_expect_eq(on, 0, "wall clamps with the barrier: %llu", (unsigned long long)on);
  cr_expect_geq(phi_on, 0.35, "a particle at %.3f dx from its wall", phi_on);
  cr_expect_gt(off, 0, "without the barrier the guard should have had to act (%llu clamps)", (unsigned long long)off);
}
