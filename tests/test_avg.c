/* Time averages and the rotating drum's analysis (diag_avg, issue 5) on
 * synthetic particles whose answers are known: a bed of grains on a lattice
 * filling a drum (axis y, radius 50 mm) below a plane surface tilted by a
 * known angle, moving as a solid body below a known depth δ and flowing
 * downhill above it; liquid on a lattice filled to a known height. The grid
 * is 50 × 1 × 50 cells of 2 mm. Then the case-file keys, and the hooks of a
 * run (files written at the window's end, or cut short at the run's). */
#define _POSIX_C_SOURCE 200809L
#include <criterion/criterion.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "config.h"
#include "diag_avg.h"
#include "files.h"
#include "sim.h"

#define PI 3.14159265358979323846
#define R_DRUM 0.05
#define CELL 0.002
#define DEPTH_Y 0.006 /* the drum's slice along its axis: three grain layers */
#define DIAM 0.002
#define SPACING 0.0021 /* grain lattice: not a multiple of the cell, so cells and lattice beat */
#define SAMPLES 4

static const double CENTRE[3] = {0.0, 0.5 * DEPTH_Y, 0.0};

/* The synthetic bed: surface height z = z0 + tan θ x (the bed rises towards
 * +x, where the drum carries it up); below depth δ (normal to the surface)
 * solid-body rotation Ω = (0, −ω, 0) about the centre, above it a downhill
 * flow u0 (1 − depth/δ). */
struct bed {
  double theta_deg, z0, delta, u0, omega;
};

static double depth_below(const struct bed *b, const double p[3]) {
  const double t = b->theta_deg * PI / 180.0;
  return sin(t) * p[0] - cos(t) * (p[2] - b->z0);
}

static void bed_velocity(const struct bed *b, const double p[3], double v[3]) {
  const double t = b->theta_deg * PI / 180.0, depth = depth_below(b, p);
  if (depth >= b->delta) { /* Ω × (p − c), Ω = (0, −ω, 0) */
    v[0] = -b->omega * (p[2] - CENTRE[2]);
    v[1] = 0.0;
    v[2] = b->omega * (p[0] - CENTRE[0]);
    return;
  }
  const double u = b->u0 * (1.0 - depth / b->delta);
  v[0] = -u * cos(t), v[1] = 0.0, v[2] = -u * sin(t);
}

/* Lattice points (offset ox, oz) whose sphere lies inside the drum, below
 * the surface; the store is refilled, its capacity kept. */
static void fill_bed(struct part_solid *s, const struct bed *b, double ox, double oz) {
  s->n = s->n_local = 0;
  const int n = (int)(R_DRUM / SPACING) + 2;
  for (int k = 0; k < 3; k++)
    for (int j = -n; j <= n; j++)
      for (int i = -n; i <= n; i++) {
        const double p[3] = {ox + i * SPACING, (k + 0.5) * DEPTH_Y / 3, oz + j * SPACING};
        if (hypot(p[0] - CENTRE[0], p[2] - CENTRE[2]) > R_DRUM - 0.5 * DIAM || depth_below(b, p) < 0) continue;
        const size_t g = part_solid_add(s, p, DIAM, 2500.0, 0);
        double v[3];
        bed_velocity(b, p, v);
        s->vx[g] = v[0], s->vy[g] = v[1], s->vz[g] = v[2];
      }
}

static struct diag_avg_params grid_params(void) {
  struct diag_avg_params p;
  memset(&p, 0, sizeof p);
  snprintf(p.name, sizeof p.name, "drum");
  p.kind = DIAG_AVG_GRID;
  const double lo[3] = {-R_DRUM, 0.0, -R_DRUM}, hi[3] = {R_DRUM, DEPTH_Y, R_DRUM};
  memcpy(p.lo, lo, sizeof lo);
  memcpy(p.hi, hi, sizeof hi);
  p.cells[0] = p.cells[2] = (int)(2 * R_DRUM / CELL + 0.5);
  p.cells[1] = 1;
  p.start = 0.0, p.end = 1.0, p.every = 0.0;
  return p;
}

static struct diag_avg_drum_params drum_params(void) {
  struct diag_avg_drum_params p = {{CENTRE[0], CENTRE[1], CENTRE[2]}, 1, 2, 1, R_DRUM, 0.6};
  return p;
}

/* SAMPLES samples of the bed, the lattice shifted between them as the
 * grains of a real bed move: the staircase of one lattice averages out. */
static void sample_bed(struct diag_avg *a, const struct bed *b, const struct part_fluid *liquid) {
  struct part_solid s;
  part_solid_init(&s);
  for (int j = 0; j < SAMPLES; j++) {
    fill_bed(&s, b, (j + 0.5) / SAMPLES * SPACING, ((3 * j) % SAMPLES + 0.5) / SAMPLES * SPACING);
    diag_avg_sample(a, &s, liquid, 0.1 * j);
  }
  part_solid_free(&s);
}

static void analyse_bed(const struct bed *b, struct diag_avg *a, struct diag_avg_drum *d) {
  struct core_err err;
  struct diag_avg_params p = grid_params();
  struct diag_avg_drum_params dp = drum_params();
  cr_assert_eq(diag_avg_init(a, &p, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(diag_avg_drum_init(d, a, &dp, &err), CORE_OK, "%s", err.msg);
  sample_bed(a, b, NULL);
  diag_avg_drum_analyse(d, a);
}

/* The fitted angle within 1°: the surface points carry the lattice's
 * staircase (steps of 2.1 mm, shifted between samples) and the cells' 2 mm;
 * over the fitted band (~50 mm) an error of a few tenths of a mm in the
 * points' heights tilts the line by a few tenths of a degree. The active
 * layer within one cell: the cell that straddles δ mixes the flowing layer
 * and the solid body, so the sign change can fall anywhere in it. The
 * surface velocity: the grains' mass around depth 0 lies within a cell of
 * it, where the flow is u0 (1 − depth/δ): within u0 · cell/δ of u0. */
static void check_bed(const struct bed *b) {
  struct diag_avg a;
  struct diag_avg_drum d;
  analyse_bed(b, &a, &d);
  cr_log_info("theta %g: angle %.3f deg (%d points, residual %.3g m), bed fraction %.4f, active layer %.5f m "
              "(delta %g), surface velocity %.4f m/s (u0 %g)",
              b->theta_deg, d.angle_deg, d.n_fit, d.residual, d.bed_fraction, d.active_layer, b->delta,
              d.surface_velocity, b->u0);
  cr_expect_eq(a.n_samples, SAMPLES);
  cr_expect(fabs(d.angle_deg - b->theta_deg) < 1.0, "angle %.3f°, expected %.3f° (fit over %d points, residual %.3g m)",
            d.angle_deg, b->theta_deg, d.n_fit, d.residual);
  cr_expect_gt(d.n_fit, 15, "only %d surface points fitted", d.n_fit);
  cr_expect(d.slope > 0, "the bed rises towards +x; slope %g", d.slope);
  /* the lattice (S × DEPTH_Y/3 × S) holds π d³/6 per point; the median of
   * cells that the lattice does not divide evenly, within 1 % */
  const double phi = PI / 6.0 * DIAM * DIAM * DIAM / (SPACING * SPACING * DEPTH_Y / 3);
  cr_expect(fabs(d.bed_fraction - phi) < 0.01 * phi, "bed fraction %g, lattice %g", d.bed_fraction, phi);
  cr_expect(fabs(d.active_layer - b->delta) <= CELL, "active layer %.4g m, expected %.4g m ± %g", d.active_layer,
            b->delta, CELL);
  cr_expect(fabs(d.surface_velocity - b->u0) <= b->u0 * CELL / b->delta, "surface velocity %g, expected %g",
            d.surface_velocity, b->u0);
  /* the normal through the centre meets the surface λ = z0 cos θ above it */
  const double t = b->theta_deg * PI / 180.0;
  cr_expect(fabs(d.surface_point[2] - b->z0 * cos(t) * cos(t)) < CELL, "surface point z %g", d.surface_point[2]);
  cr_expect(fabs(d.downhill[0] + cos(t)) < 0.02 && fabs(d.downhill[2] + sin(t)) < 0.02, "downhill (%g, %g, %g)",
            d.downhill[0], d.downhill[1], d.downhill[2]);
  /* deep in the bed the profile is the solid body: u = ω (λ − depth) */
  for (int j = 0; j < d.n_prof; j++)
    if (d.depth[j] > b->delta + 2 * CELL && d.depth[j] < 0.03)
      cr_expect(fabs(d.u_stream[j] - b->omega * (b->z0 * cos(t) - d.depth[j])) < 0.002, "depth %g: u %g, expected %g",
                d.depth[j], d.u_stream[j], b->omega * (b->z0 * cos(t) - d.depth[j]));
  cr_expect(isnan(d.liquid_surface), "no liquid, yet a liquid surface at %g", d.liquid_surface);
  diag_avg_drum_free(&d);
  diag_avg_free(&a);
}

Test(avg_drum, half_full_at_25_degrees) {
  const struct bed b = {25.0, 0.0, 0.010, 0.2, 2.0};
  check_bed(&b);
}

Test(avg_drum, half_full_at_35_degrees) {
  const struct bed b = {35.0, 0.0, 0.008, 0.3, 3.0};
  check_bed(&b);
}

Test(avg_drum, a_third_full_at_30_degrees) {
  const struct bed b = {30.0, -0.012, 0.006, 0.15, 2.0};
  check_bed(&b);
}

/* Every grain's cube lies inside the grid: the deposits add up to the
 * grains' volume exactly (to rounding), and every centre is counted once. */
Test(avg_deposit, conserves_volume_and_count) {
  const struct bed b = {30.0, 0.0, 0.01, 0.2, 2.0};
  struct diag_avg a;
  struct diag_avg_drum d;
  analyse_bed(&b, &a, &d);
  struct part_solid s;
  part_solid_init(&s);
  double vol = 0.0, count = 0.0;
  for (int j = 0; j < SAMPLES; j++) {
    fill_bed(&s, &b, (j + 0.5) / SAMPLES * SPACING, ((3 * j) % SAMPLES + 0.5) / SAMPLES * SPACING);
    vol += (double)s.n_local * PI / 6.0 * DIAM * DIAM * DIAM;
    count += (double)s.n_local;
  }
  double dep = 0.0, cnt = 0.0;
  for (size_t c = 0; c < a.n_bins; c++) dep += a.solid_vol[c], cnt += a.grains[c];
  cr_expect(fabs(dep - vol) < 1e-12 * vol, "deposited %.17g, grains %.17g", dep, vol);
  cr_expect_eq(cnt, count);
  part_solid_free(&s);
  diag_avg_drum_free(&d);
  diag_avg_free(&a);
}

/* Liquid on a cubic lattice of 1 mm filled to height `level` inside the
 * drum, with voidage eps (mixture density eps ρ, mass eps ρ dx³, as the
 * coupled liquid carries them). */
#define LDX 0.001
static void fill_liquid(struct part_fluid *f, double level, double eps) {
  part_fluid_init(f);
  const int n = (int)(R_DRUM / LDX) + 2, ny = (int)(DEPTH_Y / LDX + 0.5);
  f->grain_fields = 1; /* it carries a voidage */
  part_fluid_reserve(f, (size_t)(2 * n + 1) * (size_t)(2 * n + 1) * (size_t)ny);
  for (int k = 0; k < ny; k++)
    for (int j = 0; j <= 2 * n; j++)
      for (int i = -n; i <= n; i++) {
        /* the top layer's cubes end exactly at `level` */
        const double p[3] = {0.3 * LDX + i * LDX, (k + 0.5) * LDX, level - (j + 0.5) * LDX};
        if (hypot(p[0] - CENTRE[0], p[2] - CENTRE[2]) > R_DRUM - 0.5 * LDX) continue;
        const size_t a = f->n++;
        f->x[a] = p[0], f->y[a] = p[1], f->z[a] = p[2];
        f->mass[a] = eps * 1000.0 * LDX * LDX * LDX;
        f->dens[a] = eps * 1000.0;
        f->eps[a] = eps;
        f->vx[a] = 0.01;
      }
  f->n_local = f->n;
}

/* The free surface within one cell of the level the lattice was filled to
 * (the column crossing interpolates between cell centres 2 mm apart). The
 * cubes of a lattice tile space, so every cell wholly below the surface and
 * inside the drum is covered exactly once: wet fraction 1, liquid fraction
 * the voidage, to rounding. */
static void check_liquid(double level, double eps) {
  struct core_err err;
  struct part_fluid f;
  fill_liquid(&f, level, eps);
  struct diag_avg_params p = grid_params();
  struct diag_avg_drum_params dp = drum_params();
  struct diag_avg a;
  struct diag_avg_drum d;
  cr_assert_eq(diag_avg_init(&a, &p, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(diag_avg_drum_init(&d, &a, &dp, &err), CORE_OK, "%s", err.msg);
  for (int j = 0; j < 3; j++) diag_avg_sample(&a, NULL, &f, 0.1 * j);
  diag_avg_drum_analyse(&d, &a);
  cr_log_info("level %g: liquid surface %.5f m (%d columns)", level, d.liquid_surface, d.n_liquid);
  cr_expect(fabs(d.liquid_surface - level) <= CELL, "liquid surface %.5g m, filled to %.5g m", d.liquid_surface, level);
  cr_expect_gt(d.n_liquid, 10);
  int inside = 0;
  for (size_t c = 0; c < a.n_bins; c++) {
    double x[3];
    struct diag_avg_value v;
    diag_avg_bin_centre(&a, c, x);
    diag_avg_value(&a, c, &v);
    if (x[2] + 0.5 * CELL > level || hypot(x[0], x[2]) > R_DRUM - 3 * CELL) continue;
    inside++;
    cr_expect(fabs(v.wet_fraction - 1.0) < 1e-12, "cell (%g, %g): wet fraction %.17g", x[0], x[2], v.wet_fraction);
    cr_expect(fabs(v.liquid_fraction - eps) < 1e-12, "cell (%g, %g): liquid fraction %.17g", x[0], x[2],
              v.liquid_fraction);
    cr_expect(fabs(v.liquid_velocity[0] - 0.01) < 1e-15, "liquid velocity %.17g", v.liquid_velocity[0]);
  }
  cr_expect_gt(inside, 200);
  cr_expect(isnan(d.angle_deg), "no grains, yet an angle %g", d.angle_deg);
  diag_avg_drum_free(&d);
  diag_avg_free(&a);
  part_fluid_free(&f);
}

Test(avg_liquid, free_surface_of_clear_liquid) { check_liquid(0.0123, 1.0); }
Test(avg_liquid, free_surface_below_the_centre) { check_liquid(-0.0171, 1.0); }
Test(avg_liquid, liquid_among_grains_keeps_its_space_share) { check_liquid(0.0207, 0.4); }

/* A line's bins along z through the centre, a tube of 4 mm: across the
 * tube a particle counts whole when its centre is inside, so a bin below the
 * level holds (lattice columns inside the 4 mm disc) × dx² of liquid per
 * unit length — exactly, as the cubes tile the line; none above the level. */
Test(avg_line, tube_through_the_liquid) {
  struct core_err err;
  struct part_fluid f;
  const double level = 0.0123;
  fill_liquid(&f, level, 1.0);
  struct diag_avg_params p;
  memset(&p, 0, sizeof p);
  snprintf(p.name, sizeof p.name, "line");
  p.kind = DIAG_AVG_LINE;
  const double from[3] = {0.0, 0.5 * DEPTH_Y, 0.04}, to[3] = {0.0, 0.5 * DEPTH_Y, -0.04};
  memcpy(p.from, from, sizeof from);
  memcpy(p.to, to, sizeof to);
  p.points = 40, p.width = 0.004, p.end = 1.0;
  struct diag_avg a;
  cr_assert_eq(diag_avg_init(&a, &p, &err), CORE_OK, "%s", err.msg);
  diag_avg_sample(&a, NULL, &f, 0.0);
  int columns = 0;
  for (int k = 0; k < 6; k++)
    for (int i = -5; i <= 5; i++)
      columns += hypot(0.3 * LDX + i * LDX, (k + 0.5) * LDX - 0.5 * DEPTH_Y) <= 0.5 * p.width;
  const double expected = columns * LDX * LDX / (PI * 0.25 * p.width * p.width);
  for (size_t c = 0; c < a.n_bins; c++) {
    double x[3];
    struct diag_avg_value v;
    diag_avg_bin_centre(&a, c, x);
    diag_avg_value(&a, c, &v);
    if (x[2] - 0.001 > level) cr_expect_eq(v.wet_fraction, 0.0, "bin at z = %g above the level", x[2]);
    if (x[2] + 0.001 < level)
      cr_expect(fabs(v.wet_fraction - expected) < 1e-12, "bin at z = %g: %.17g, expected %.17g", x[2], v.wet_fraction,
                expected);
  }
  /* the slab: 4 mm wide in x, the drum's whole slice along y */
  p.across[1] = 1.0, p.thickness = DEPTH_Y;
  struct diag_avg b;
  cr_assert_eq(diag_avg_init(&b, &p, &err), CORE_OK, "%s", err.msg);
  diag_avg_sample(&b, NULL, &f, 0.0);
  for (size_t c = 0; c < b.n_bins; c++) {
    double x[3];
    struct diag_avg_value v;
    diag_avg_bin_centre(&b, c, x);
    diag_avg_value(&b, c, &v);
    /* 4 mm of a 1 mm lattice: exactly 4 columns of centres, whole slice: 1 */
    if (x[2] + 0.001 < level) cr_expect(fabs(v.wet_fraction - 1.0) < 1e-12, "slab bin at z = %g: %.17g", x[2],
                                        v.wet_fraction);
  }
  diag_avg_free(&a);
  diag_avg_free(&b);
  part_fluid_free(&f);
}

/* architecture.md: the sums, and so every average, are bit-identical for
 * any number of threads (each bin adds its particles in store order). */
static void sums_with_threads(int threads, double **out, size_t *n_out, double *analysis) {
  omp_set_num_threads(threads);
  const struct bed b = {32.0, -0.003, 0.01, 0.2, 2.0};
  struct part_fluid f;
  fill_liquid(&f, 0.008, 0.45);
  struct core_err err;
  struct diag_avg_params p = grid_params();
  struct diag_avg_drum_params dp = drum_params();
  struct diag_avg a, l;
  struct diag_avg_drum d;
  cr_assert_eq(diag_avg_init(&a, &p, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(diag_avg_drum_init(&d, &a, &dp, &err), CORE_OK, "%s", err.msg);
  p.kind = DIAG_AVG_LINE;
  const double from[3] = {-0.04, 0.003, -0.03}, to[3] = {0.04, 0.003, 0.02};
  memcpy(p.from, from, sizeof from);
  memcpy(p.to, to, sizeof to);
  p.points = 37, p.width = 0.005;
  cr_assert_eq(diag_avg_init(&l, &p, &err), CORE_OK, "%s", err.msg);
  sample_bed(&a, &b, &f);
  sample_bed(&l, &b, &f);
  diag_avg_drum_analyse(&d, &a);
  const double *arrays[] = {a.solid_vol,  a.solid_mass,  a.solid_mom[0],  a.solid_mom[1], a.solid_mom[2],
                            a.grains,     a.liquid_vol,  a.wet_vol,       a.liquid_mass,  a.liquid_mom[0],
                            a.liquid_mom[1], a.liquid_mom[2]};
  const size_t na = sizeof arrays / sizeof arrays[0], n = na * (a.n_bins + l.n_bins);
  double *o = malloc(n * sizeof *o);
  const double *larrays[] = {l.solid_vol,  l.solid_mass,  l.solid_mom[0],  l.solid_mom[1], l.solid_mom[2],
                             l.grains,     l.liquid_vol,  l.wet_vol,       l.liquid_mass,  l.liquid_mom[0],
                             l.liquid_mom[1], l.liquid_mom[2]};
  for (size_t k = 0; k < na; k++) {
    memcpy(o + k * a.n_bins, arrays[k], a.n_bins * sizeof *o);
    memcpy(o + na * a.n_bins + k * l.n_bins, larrays[k], l.n_bins * sizeof *o);
  }
  const double res[] = {d.angle_deg, d.residual, d.active_layer, d.surface_velocity, d.liquid_surface,
                        d.bed_fraction};
  memcpy(analysis, res, sizeof res);
  *out = o;
  *n_out = n;
  diag_avg_drum_free(&d);
  diag_avg_free(&a);
  diag_avg_free(&l);
  part_fluid_free(&f);
}

Test(avg_threads, one_two_and_three_threads_give_identical_sums) {
  double *x[3], res[3][6];
  size_t n[3];
  for (int t = 0; t < 3; t++) sums_with_threads(t + 1, &x[t], &n[t], res[t]);
  for (int t = 1; t < 3; t++) {
    cr_assert_eq(n[t], n[0]);
    cr_expect_eq(memcmp(x[0], x[t], n[0] * sizeof(double)), 0, "1 and %d threads differ", t + 1);
    cr_expect_eq(memcmp(res[0], res[t], sizeof res[0]), 0, "the analysis differs with %d threads", t + 1);
  }
  cr_expect(isfinite(res[0][0]) && isfinite(res[0][4]), "angle %g, liquid surface %g", res[0][0], res[0][4]);
  for (int t = 0; t < 3; t++) free(x[t]);
}

/* Sample times: each window opens at start, takes the first step at or after
 * start + k·every, and closes at end. */
Test(avg_window, samples_on_schedule) {
  struct core_err err;
  struct diag_avg_params p = grid_params();
  p.start = 1.0, p.end = 2.0, p.every = 0.25;
  struct diag_avg a;
  cr_assert_eq(diag_avg_init(&a, &p, &err), CORE_OK, "%s", err.msg);
  int taken = 0;
  for (int i = 0; i <= 300; i++) { /* steps of 0.01 s, as rounding leaves them */
    const double t = i * 0.01;
    if (diag_avg_due(&a, t)) diag_avg_sample(&a, NULL, NULL, t), taken++;
  }
  cr_expect_eq(taken, 5, "samples at 1, 1.25, ..., 2: took %d", taken);
  cr_expect(fabs(a.t_first - 1.0) < 1e-12 && fabs(a.t_last - 2.0) < 1e-12, "from %g to %g", a.t_first, a.t_last);
  cr_expect(!diag_avg_ended(&a, 1.99) && diag_avg_ended(&a, 2.0));
  /* a step longer than `every` skips the sample times it jumps */
  diag_avg_reset(&a);
  const double steps[] = {1.0, 1.6, 1.7, 1.76, 2.0};
  taken = 0;
  for (int i = 0; i < 5; i++)
    if (diag_avg_due(&a, steps[i])) diag_avg_sample(&a, NULL, NULL, steps[i]), taken++;
  cr_expect_eq(taken, 4, "1, 1.6 (for 1.25 and 1.5), 1.76 (for 1.75), 2: took %d", taken);
  diag_avg_free(&a);
}

/* --- the case file --- */

#define GOOD(name) DEMSPH_SOURCE_DIR "/tests/data/good/" name
#define BAD(name) DEMSPH_SOURCE_DIR "/tests/data/bad/" name

Test(avg_config, keys_and_defaults) {
  struct config_case c;
  struct core_err err;
  cr_assert_eq(config_load(GOOD("drum.yaml"), NULL, 0, &c, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(c.n_probes, 4);
  cr_expect_eq(c.probes[0].kind, PROBE_POINT);
  cr_expect_eq(c.probes[0].quantity, PROBE_PRESSURE);
  const struct config_probe *g = &c.probes[1], *l = &c.probes[2], *s = &c.probes[3];
  cr_expect_eq(g->kind, PROBE_GRID);
  cr_expect_eq(g->grid.cells[0], 50);
  cr_expect_eq(g->grid.cells[1], 1);
  cr_expect_eq(g->grid.lo[2], -0.05);
  cr_expect_eq(g->grid.hi[1], 0.03);
  cr_expect_eq(g->average.start, 4.0);
  cr_expect_eq(g->average.end, 8.0);
  cr_expect_eq(g->average.every, 0.01);
  cr_expect_eq(g->analysis.present, 1);
  cr_expect_eq(g->analysis.axis[1], 1.0);
  cr_expect_eq(g->analysis.radius, 0.05);
  cr_expect_eq(g->analysis.band, 0.6); /* default */
  cr_expect_eq(l->kind, PROBE_LINE);
  cr_expect_eq(l->line.points, 50);
  cr_expect_eq(l->line.width, 0.004);
  cr_expect_eq(l->line.thickness, 0.0);
  cr_expect_eq(l->average.start, 0.0); /* default */
  cr_expect_eq(l->average.every, 0.0); /* default */
  cr_expect_eq(l->analysis.present, 0);
  cr_expect_eq(s->line.across[1], 1.0);
  cr_expect_eq(s->line.thickness, 0.03);
  config_free(&c);
}

static void expect_error(const char *path, const char *set, const char *expected) {
  struct config_case c;
  struct core_err err = {{0}};
  const char *sets[] = {set};
  cr_assert_eq(config_load(path, sets, set ? 1 : 0, &c, &err), CORE_ERR_INPUT, "%s", set);
  cr_expect_str_eq(err.msg, expected);
  config_free(&c);
}

Test(avg_config, errors) {
  expect_error(BAD("bad_average.yaml"), NULL,
               BAD("bad_average.yaml") ":12:30: probes.0.average.end: must be > start (4), got 3");
  const char *d = GOOD("drum.yaml");
  expect_error(d, "probes.1.average.end=3.5", "--set probes.1.average.end=3.5: must be > start (4), got 3.5");
  expect_error(d, "probes.1.grid.cells.2=0", "--set probes.1.grid.cells.2=0: must be in [1, 1e+08], got 0");
  expect_error(d, "probes.2.line.points=0", "--set probes.2.line.points=0: must be in [1, 1e+08], got 0");
  expect_error(d, "probes.1.average.stop=9",
               "--set probes.1.average.stop=9: unknown key (expected one of: start, end, every)");
  expect_error(d, "probes.1.grids=1",
               "--set probes.1.grids=1: unknown key (expected one of: name, point, quantity, grid, line, average, "
               "analysis)");
  expect_error(d, "probes.1.point=[0, 0, 0]", GOOD("drum.yaml") ":23:5: probes.1: expected exactly one of: point, grid, line");
  expect_error(d, "probes.1.quantity=velocity",
               "--set probes.1.quantity=velocity: only for point probes (averaging probes record every quantity)");
  expect_error(d, "probes.0.average={end: 1}", "--set probes.0.average={end: 1}: only for grid and line probes");
  expect_error(d, "probes.1.average={start: 1}", "--set probes.1.average={start: 1}: missing required key 'end'");
  expect_error(d, "probes.1.analysis.axis=[1, 0, 0]",
               "--set probes.1.analysis.axis=[1, 0, 0]: the grid must have 1 cell along the drum axis (it has 50)");
  expect_error(d, "probes.1.analysis.axis=[0, 1, 1]", "--set probes.1.analysis.axis=[0, 1, 1]: must lie along x, y or z");
  expect_error(d, "gravity=[0, -9.81, 0]",
               GOOD("drum.yaml") ":26:15: probes.1.analysis: needs gravity along x, y or z and across the drum axis; "
                                 "gravity is [0, -9.81, 0]");
  expect_error(d, "probes.3.line.across=[1, 0, 0]",
               "--set probes.3.line.across=[1, 0, 0]: must not be parallel to the line");
  expect_error(d, "probes.2.line.thickness=0.01",
               "--set probes.2.line.thickness=0.01: needs `across` (the direction the slab spans)");
  expect_error(d, "probes.2.analysis={centre: [0, 0, 0], axis: [0, 1, 0], radius: 1}",
               "--set probes.2.analysis={centre: [0, 0, 0], axis: [0, 1, 0], radius: 1}: only for grid probes");
}

/* --- in a run: the hooks of sim_run --- */

#define DROP DEMSPH_SOURCE_DIR "/tests/cases/avg_drop.yaml"

static int contains(const char *path, const char *what) {
  if (access(path, R_OK) != 0) return 0;
  char *text = slurp(path, NULL);
  int found = strstr(text, what) != NULL;
  free(text);
  return found;
}

/* Windows that close inside the run are written complete, with the samples
 * the schedule gives; one that the run's end cuts short is written then and
 * says so (in the file and the log); one that never opened writes nothing. */
Test(avg_run, windows_written_complete_cut_short_or_not_at_all, .timeout = 300) {
  char dir[64], path[256];
  snprintf(dir, sizeof dir, "/tmp/demsph-avg-XXXXXX");
  cr_assert_not_null(mkdtemp(dir));
  struct config_case c;
  struct core_err err;
  cr_assert_eq(config_load(DROP, NULL, 0, &c, &err), CORE_OK, "%s", err.msg);
  struct sim s;
  cr_assert_eq(sim_setup(&s, &c, &err), CORE_OK, "%s", err.msg);
  struct sim_failure fail;
  cr_assert_eq(sim_run(&s, dir, NULL, &fail, &err), CORE_OK, "%s", err.msg);
  snprintf(path, sizeof path, "%s/avg_box.csv", dir);
  cr_expect(contains(path, ": 5 samples from t = 0.01 to "), "avg_box.csv: 5 samples expected");
  cr_expect(!contains(path, "CUT SHORT"));
  snprintf(path, sizeof path, "%s/avg_box_summary.csv", dir);
  cr_expect(contains(path, "\nsamples,t_first,"), "the summary of the analysed grid");
  snprintf(path, sizeof path, "%s/avg_box_profile.csv", dir);
  cr_expect(contains(path, "\ndepth,x,y,z,u_stream,"));
  snprintf(path, sizeof path, "%s/avg_box_surface.csv", dir);
  cr_expect(contains(path, "\ncolumn,horizontal,bed_height,"));
  snprintf(path, sizeof path, "%s/avg_late.csv", dir);
  cr_expect(contains(path, "# CUT SHORT: the run stopped at t = 0.04 s, before the window's end (0.5 s)"));
  cr_expect(contains(path, "\ni,s,x,y,z,solid_fraction,"));
  snprintf(path, sizeof path, "%s/avg_never.csv", dir);
  cr_expect(access(path, F_OK) != 0, "a window the run never reached writes nothing");
  snprintf(path, sizeof path, "%s/run.log", dir);
  cr_expect(contains(path, "probe late: window [0.02, 0.5] s cut short at t = 0.04 s"), "run.log");
  cr_expect(contains(path, "probe never: window [1, 2] s not reached"), "run.log");
  sim_free(&s);
  config_free(&c);
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  cr_assert_eq(system(cmd), 0);
}

/* The files of a run, not only the sums, are the same bytes for 1 and 2 threads. */
Test(avg_run, one_and_two_threads_write_the_same_files, .timeout = 300) {
  char dir[64], path[2][256];
  snprintf(dir, sizeof dir, "/tmp/demsph-avg-XXXXXX");
  cr_assert_not_null(mkdtemp(dir));
  const char *files[] = {"avg_box.csv", "avg_box_summary.csv", "avg_box_profile.csv", "avg_box_surface.csv",
                         "avg_late.csv"};
  for (int t = 1; t <= 2; t++) {
    omp_set_num_threads(t);
    snprintf(path[t - 1], sizeof path[0], "%s/t%d", dir, t);
    cr_assert_eq(mkdir(path[t - 1], 0755), 0);
    struct config_case c;
    struct core_err err;
    cr_assert_eq(config_load(DROP, NULL, 0, &c, &err), CORE_OK, "%s", err.msg);
    struct sim s;
    cr_assert_eq(sim_setup(&s, &c, &err), CORE_OK, "%s", err.msg);
    struct sim_failure fail;
    cr_assert_eq(sim_run(&s, path[t - 1], NULL, &fail, &err), CORE_OK, "%s", err.msg);
    sim_free(&s);
    config_free(&c);
  }
  for (size_t k = 0; k < sizeof files / sizeof files[0]; k++) {
    char a[320], b[320];
    snprintf(a, sizeof a, "%s/%s", path[0], files[k]);
    snprintf(b, sizeof b, "%s/%s", path[1], files[k]);
    size_t la, lb;
    char *ta = slurp(a, &la), *tb = slurp(b, &lb);
    cr_expect(la == lb && memcmp(ta, tb, la) == 0, "%s differs between 1 and 2 threads", files[k]);
    free(ta);
    free(tb);
  }
  char cmd[128];
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  cr_assert_eq(system(cmd), 0);
}

/* Point probes are untouched by averaging probes beside them: probes.csv is
 * byte for byte the same below its provenance line. */
Test(avg_run, point_probes_unchanged_beside_averaging_probes, .timeout = 300) {
  char dir[64], cmd[2048], a[256], b[256];
  snprintf(dir, sizeof dir, "/tmp/demsph-avg-XXXXXX");
  cr_assert_not_null(mkdtemp(dir));
  const char *common = " run " DEMSPH_SOURCE_DIR "/cases/dambreak-water.yaml --set fluid.dx=0.006 --set time.end=0.02 "
                       "--set output.interval=0.01";
  snprintf(cmd, sizeof cmd, "%s%s -o %s/plain > /dev/null 2>&1", DEMSPH_BINARY, common, dir);
  cr_assert_eq(system(cmd), 0, "%s", cmd);
  snprintf(cmd, sizeof cmd,
           "%s%s -o %s/avg --set 'probes=[{name: p_corner, point: [0.005, 0.028575, 0.005]}, {name: box, grid: "
           "{min: [0, 0, 0], max: [0.1, 0.05715, 0.12], cells: [10, 1, 12]}, average: {start: 0.005, end: 0.015}}]' "
           "> /dev/null 2>&1",
           DEMSPH_BINARY, common, dir);
  cr_assert_eq(system(cmd), 0, "%s", cmd);
  snprintf(a, sizeof a, "%s/plain/probes.csv", dir);
  snprintf(b, sizeof b, "%s/avg/probes.csv", dir);
  size_t la, lb;
  char *ta = slurp(a, &la), *tb = slurp(b, &lb);
  /* the tables after their provenance line (whose case hash differs: the cases do) */
  const char *da = ta[0] == '#' ? strchr(ta, '\n') : ta, *db = tb[0] == '#' ? strchr(tb, '\n') : tb;
  cr_assert(da && db);
  cr_expect(strcmp(da, db) == 0, "probes.csv differs:\n%s\n---\n%s", ta, tb);
  free(ta);
  free(tb);
  snprintf(b, sizeof b, "%s/avg/avg_box.csv", dir);
  cr_expect(contains(b, "\nix,iy,iz,x,y,z,"), "avg_box.csv");
  snprintf(cmd, sizeof cmd, "rm -rf %s", dir);
  cr_assert_eq(system(cmd), 0);
}
