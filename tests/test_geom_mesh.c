/* Unit tests of walls from triangle meshes (src/geom_mesh.c and the
 * GEOM_MESH node of src/geom.c): reading STL, welding and the topology
 * checks, the exact signed distance against the analytic shapes the meshes
 * approximate, the sampled grid, its cache, and the mesh as a node in a
 * geometry (CSG, placement, outside, bounds, ball classes, contacts, γ).
 *
 * References and tolerances. The meshes are inscribed in their analytic
 * shapes (vertices on the surface), so for a convex shape S and its mesh P,
 * P ⊂ S ⊂ P grown by the faceting gap ε (for the icosphere: max over faces
 * of R minus the distance of the centre to the face's plane; for an n-sided
 * prism in a cylinder: R (1 − cos π/n)), hence
 *     φ_S − ε <= φ_P <= φ_S            (φ_P the exact distance of the mesh).
 * The grid interpolates φ_P trilinearly; φ_P is 1-Lipschitz, so at x the
 * interpolant differs from φ_P(x) by at most B(x) = Σ_corners w_c |x − c|
 * (w_c the trilinear weights; B <= √3/2 dx), and by nothing where φ_P is
 * linear over the cell (flat faces away from edges). */
#define _POSIX_C_SOURCE 200809L
#include <criterion/criterion.h>
#include <math.h>
#include <omp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>

#include "geom.h"
#include "kernel.h"
#include "meshes.h"
#include "quadrature.h"

#define DEG (180.0 / MESH_PI)

/* ------------------------------------------------------------- helpers */

static void from_soup(struct geom_mesh *m, const struct test_soup *s) {
  struct core_err err;
  cr_assert_eq(geom_mesh_from_triangles(m, s->xyz, s->n, "test mesh", &err), CORE_OK, "%s", err.msg);
}

static void sample(struct geom_mesh *m, double dx, double pad) {
  struct core_err err;
  cr_assert_eq(geom_mesh_sample(m, dx, pad, NULL, &err), CORE_OK, "%s", err.msg);
}

/* A deterministic uniform number in [lo, hi) (no global state). */
static double urand(unsigned *state, double lo, double hi) {
  *state = *state * 1664525u + 1013904223u;
  return lo + (hi - lo) * ((*state >> 8) / 16777216.0);
}

static void random_point(unsigned *st, const double lo[3], const double hi[3], double x[3]) {
  for (int a = 0; a < 3; a++) x[a] = urand(st, lo[a], hi[a]);
}

/* B(x): the bound on the trilinear interpolation error of a 1-Lipschitz
 * function (see the top of the file). */
static double lipschitz_bound(const struct geom_grid *gr, const double x[3]) {
  double f[3];
  int i[3];
  for (int a = 0; a < 3; a++) {
    double s = (x[a] - gr->lo[a]) / gr->dx;
    i[a] = (int)floor(s);
    f[a] = s - i[a];
  }
  double b = 0.0;
  for (int c = 0; c < 8; c++) {
    double w = 1.0, d2 = 0.0;
    for (int a = 0; a < 3; a++) {
      int hi = (c >> a) & 1;
      w *= hi ? f[a] : 1.0 - f[a];
      double d = (hi ? 1.0 - f[a] : f[a]) * gr->dx;
      d2 += d * d;
    }
    b += w * sqrt(d2);
  }
  return b;
}

/* The inner part of the grid box (points whose cell lies inside the grid). */
static void grid_box(const struct geom_grid *gr, double lo[3], double hi[3]) {
  for (int a = 0; a < 3; a++) {
    lo[a] = gr->lo[a] + 1e-9;
    hi[a] = gr->lo[a] + (gr->n[a] - 1) * gr->dx - 1e-9;
  }
}

static void analytic(struct geom *g, enum geom_kind kind, const double a[3], const double b[3], double r) {
  geom_init(g);
  struct geom_node n = geom_node_make(kind);
  if (a) memcpy(n.a, a, sizeof n.a);
  if (b) memcpy(n.b, b, sizeof n.b);
  n.r = r;
  geom_add_object(g, geom_add_node(g, &n), "analytic");
}

static double angle_deg(const double u[3], const double v[3]) {
  double c = vec3_dot(u, v) / (vec3_norm(u) * vec3_norm(v));
  return acos(fmax(-1.0, fmin(1.0, c))) * DEG;
}

/* Errors of the exact distance and of the grid against the analytic φ at
 * n random points of the grid box. */
struct errors {
  double exact_lo, exact_hi; /* min and max of φ_P − φ_S */
  double grid_excess;        /* max of |φ_grid − φ_S| − (ε + B) (must be <= 0) */
  double grid_max;           /* max |φ_grid − φ_S| */
  double near_max;           /* the same within 3 dx of the surface */
};

static struct errors compare(const struct geom_mesh *m, const struct geom *ref, double gap, int n) {
  struct errors e = {HUGE_VAL, -HUGE_VAL, -HUGE_VAL, 0.0, 0.0};
  double lo[3], hi[3];
  grid_box(&m->sdf, lo, hi);
  unsigned st = 2024u;
  for (int t = 0; t < n; t++) {
    double x[3];
    random_point(&st, lo, hi, x);
    double exact = geom_phi(ref, x, NULL, NULL);
    double d = geom_mesh_distance(m, x, NULL) - exact;
    e.exact_lo = fmin(e.exact_lo, d);
    e.exact_hi = fmax(e.exact_hi, d);
    double g = fabs(geom_mesh_eval(m, x, NULL) - exact);
    e.grid_max = fmax(e.grid_max, g);
    if (fabs(exact) < 3.0 * m->sdf.dx) e.near_max = fmax(e.near_max, g);
    e.grid_excess = fmax(e.grid_excess, g - gap - lipschitz_bound(&m->sdf, x));
  }
  return e;
}

/* ------------------------------------------------- distance and the grid */

Test(mesh_sdf, icosphere_against_the_sphere) {
  const double c[3] = {0.011, -0.007, 0.003}, R = 0.05, dx = 0.002;
  struct test_soup s = {0};
  mesh_icosphere(&s, c, R, 4);
  struct geom_mesh m;
  from_soup(&m, &s);
  cr_expect_eq(m.n_tri, 5120);
  cr_expect_eq(m.n_vert, 2562);
  cr_expect_eq(m.flipped, 0, "the icosphere's triangles face outwards");
  double t0 = omp_get_wtime();
  sample(&m, dx, 0.01);
  double seconds = omp_get_wtime() - t0;
  struct geom ref;
  analytic(&ref, GEOM_SPHERE, c, NULL, R);
  const double gap = icosphere_gap(&s, c, R);
  struct errors e = compare(&m, &ref, gap, 20000);
  /* gradient within a few degrees of the radial direction within 3 dx of the
   * surface (the facets' normals are within ~1.1° of it at level 4) */
  unsigned st = 7u;
  double worst_angle = 0.0;
  for (int t = 0; t < 5000; t++) {
    double x[3], d[3], g[3];
    double r = urand(&st, R - 3 * dx, R + 3 * dx), th = acos(urand(&st, -1, 1)), ph = urand(&st, 0, 2 * MESH_PI);
    d[0] = sin(th) * cos(ph), d[1] = sin(th) * sin(ph), d[2] = cos(th);
    for (int a = 0; a < 3; a++) x[a] = c[a] + r * d[a];
    geom_mesh_eval(&m, x, g);
    for (int a = 0; a < 3; a++) d[a] = -d[a]; /* ∇φ of the sphere points to its centre */
    worst_angle = fmax(worst_angle, angle_deg(g, d));
  }
  cr_log_info("icosphere 5120: gap %.3g m (%.3f dx); exact - analytic in [%.3g, %.3g]; grid max error %.3g m "
              "(%.3f dx), %.3g m within 3 dx of the surface, excess over gap + B %.3g; gradient within %.2f deg; %d nodes in %.3f s",
              gap, gap / dx, e.exact_lo, e.exact_hi, e.grid_max, e.grid_max / dx, e.near_max, e.grid_excess, worst_angle,
              m.sdf.n[0] * m.sdf.n[1] * m.sdf.n[2], seconds);
  cr_expect_geq(e.exact_lo, -gap - 1e-12, "exact distance below the sphere's by %g > gap %g", -e.exact_lo, gap);
  cr_expect_leq(e.exact_hi, 1e-12, "exact distance above the sphere's by %g", e.exact_hi);
  cr_expect_leq(e.grid_excess, 1e-12, "grid error beyond gap + B by %g", e.grid_excess);
  /* near the surface the mesh's φ is smooth but for the shallow kinks
   * between facets: trilinear error <= dx²/8 Σ|∂²φ| = dx²/(4 r) for a
   * sphere's distance at radius r; twice that, for the kinks */
  cr_expect_leq(e.near_max, gap + dx * dx / (2.0 * (R - 3 * dx)), "grid error %g near the surface", e.near_max);
  /* the facets' normals tilt up to 2.5° from the radius at their corners
   * (circumradius 0.0435 R at level 4), and the grid blends them */
  cr_expect_leq(worst_angle, 4.0, "gradient off by %.2f deg", worst_angle);
  geom_free(&ref);
  geom_mesh_free(&m);
  soup_free(&s);
}

/* Is φ of the box linear over the whole cell of x? With q_i = |x_i − c_i| −
 * e_i (> 0 beyond face pair i), φ = −max q inside and −q_a outside when only
 * q_a > 0. If one q_a exceeds the others by more than 2 dx and they are
 * below −dx, then at every corner of the cell (each q_i changes by at most
 * dx across it) q_a is the largest and the only one that may be positive:
 * φ is the affine −q_a there, which the grid reproduces exactly. */
static int box_linear_near(const double lo[3], const double hi[3], const double x[3], double dx) {
  double q[3];
  for (int i = 0; i < 3; i++) q[i] = fabs(x[i] - 0.5 * (lo[i] + hi[i])) - 0.5 * (hi[i] - lo[i]);
  int a = q[0] >= q[1] ? (q[0] >= q[2] ? 0 : 2) : (q[1] >= q[2] ? 1 : 2);
  for (int i = 0; i < 3; i++)
    if (i != a && (q[a] - q[i] <= 2.0 * dx || q[i] >= -dx)) return 0;
  return 1;
}

Test(mesh_sdf, box_is_exact_where_linear) {
  const double lo[3] = {0.0013, -0.0021, 0.0007}, hi[3] = {0.0513, 0.0279, 0.0407}, dx = 0.0025;
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  struct geom_mesh m;
  from_soup(&m, &s);
  sample(&m, dx, 0.01);
  struct geom ref;
  analytic(&ref, GEOM_BOX, lo, hi, 0);
  struct errors e = compare(&m, &ref, 0.0, 20000);
  /* near one face only (and the others beyond √3 dx): linear, so exact */
  unsigned st = 99u;
  double glo[3], ghi[3], worst_lin = 0.0, worst_grad = 0.0;
  grid_box(&m.sdf, glo, ghi);
  int n_lin = 0;
  for (int t = 0; t < 20000; t++) {
    double x[3], g[3], ga[3];
    random_point(&st, glo, ghi, x);
    if (!box_linear_near(lo, hi, x, dx)) continue;
    n_lin++;
    double d = fabs(geom_mesh_eval(&m, x, g) - geom_phi(&ref, x, ga, NULL));
    worst_lin = fmax(worst_lin, d);
    worst_grad = fmax(worst_grad, fabs(g[0] - ga[0]) + fabs(g[1] - ga[1]) + fabs(g[2] - ga[2]));
  }
  cr_log_info("box: exact - analytic in [%.3g, %.3g]; grid max error %.3g m (%.3f dx); %d points near one face: "
              "error %.3g, gradient %.3g", e.exact_lo, e.exact_hi, e.grid_max, e.grid_max / dx, n_lin, worst_lin,
              worst_grad);
  /* the mesh is the box itself: its exact distance is the box's, edges and
   * corners included (the pseudo-normals give the sign) */
  cr_expect_leq(fmax(-e.exact_lo, e.exact_hi), 1e-15, "exact distance off by %g", fmax(-e.exact_lo, e.exact_hi));
  cr_expect_leq(e.grid_excess, 1e-12, "grid error beyond B by %g", e.grid_excess);
  cr_expect_gt(n_lin, 1000);
  cr_expect_leq(worst_lin, 1e-15, "grid not exact where φ is linear: %g", worst_lin);
  cr_expect_leq(worst_grad, 1e-12, "gradient not the face normal where φ is linear: %g", worst_grad);
  geom_free(&ref);
  geom_mesh_free(&m);
  soup_free(&s);
}

Test(mesh_sdf, prism_against_the_cylinder) {
  const double R = 0.03, z1 = 0.06, dx = 0.002;
  const int n_seg = 48;
  struct test_soup s = {0};
  mesh_cylinder(&s, R, 0.0, z1, n_seg);
  struct geom_mesh m;
  from_soup(&m, &s);
  cr_expect_eq(m.flipped, 0);
  sample(&m, dx, 0.01);
  const double p0[3] = {0, 0, 0}, p1[3] = {0, 0, z1};
  struct geom ref;
  analytic(&ref, GEOM_CYLINDER, p0, p1, R);
  const double gap = R * (1.0 - cos(MESH_PI / n_seg));
  struct errors e = compare(&m, &ref, gap, 20000);
  /* gradient within 3 dx of the mantle and 8 dx from the caps (so away from
   * the rims and the medial surfaces between mantle and caps), within the
   * facets' own tilt (π/n = 3.75°) plus a few degrees */
  unsigned st = 5u;
  double worst_angle = 0.0;
  for (int t = 0; t < 5000; t++) {
    double r = urand(&st, R - 3 * dx, R + 3 * dx), ph = urand(&st, 0, 2 * MESH_PI), z = urand(&st, 8 * dx, z1 - 8 * dx);
    double x[3] = {r * cos(ph), r * sin(ph), z}, g[3], ga[3];
    geom_mesh_eval(&m, x, g);
    geom_phi(&ref, x, ga, NULL);
    worst_angle = fmax(worst_angle, angle_deg(g, ga));
  }
  cr_log_info("prism of %d sides: gap %.3g m; exact - analytic in [%.3g, %.3g]; grid max error %.3g m (%.3f dx), "
              "%.3g within 3 dx of the surface, excess %.3g; mantle gradient within %.2f deg", n_seg, gap, e.exact_lo, e.exact_hi, e.grid_max,
              e.grid_max / dx, e.near_max, e.grid_excess, worst_angle);
  cr_expect_geq(e.exact_lo, -gap - 1e-12);
  cr_expect_leq(e.exact_hi, 1e-12);
  cr_expect_leq(e.grid_excess, 1e-12);
  cr_expect_leq(worst_angle, 180.0 / n_seg + 3.0, "gradient off by %.2f deg", worst_angle);
  geom_free(&ref);
  geom_mesh_free(&m);
  soup_free(&s);
}

/* ------------------------------------------------------ reading files */

static void temp_dir(char *buf, size_t len) {
  snprintf(buf, len, "/tmp/demsph-mesh-XXXXXX");
  cr_assert_not_null(mkdtemp(buf));
}

static void remove_dir(const char *dir) {
  char cmd[512];
  snprintf(cmd, sizeof cmd, "rm -rf '%s'", dir);
  cr_assert_eq(system(cmd), 0);
}

static int read_stl(struct geom_mesh *m, const char *path, double scale, struct core_err *err) {
  return geom_mesh_read_stl(m, path, scale, err);
}

/* Writes s as ASCII and as binary STL, reads both and expects the same
 * welded mesh and bit-identical grids. */
static void ascii_binary_same(const char *dir, struct test_soup *s, int n_tri, int n_vert) {
  char pa[128], pb[128];
  snprintf(pa, sizeof pa, "%s/shape.stl", dir);
  snprintf(pb, sizeof pb, "%s/shape-bin.stl", dir);
  soup_to_float(s);
  write_stl_ascii(pa, s);
  /* a binary file whose header starts like an ASCII one: the size decides */
  write_stl_binary(pb, s, "solid shape, but binary");
  struct geom_mesh a, b;
  struct core_err err;
  cr_assert_eq(read_stl(&a, pa, 1.0, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(read_stl(&b, pb, 1.0, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(a.n_tri, n_tri);
  cr_assert_eq(a.n_vert, n_vert);
  cr_expect_eq(a.flipped, 0);
  cr_assert_eq(b.n_tri, a.n_tri);
  cr_assert_eq(b.n_vert, a.n_vert);
  cr_expect_eq(memcmp(a.vert, b.vert, 3 * (size_t)a.n_vert * sizeof *a.vert), 0);
  cr_expect_eq(memcmp(a.tri, b.tri, 3 * (size_t)a.n_tri * sizeof *a.tri), 0);
  cr_expect_eq(a.mesh_hash, b.mesh_hash);
  cr_expect_neq(a.file_hash, b.file_hash);
  sample(&a, 0.004, 0.008);
  sample(&b, 0.004, 0.008);
  const size_t n = (size_t)a.sdf.n[0] * a.sdf.n[1] * a.sdf.n[2];
  cr_expect_eq(memcmp(a.sdf.v, b.sdf.v, n * sizeof *a.sdf.v), 0, "the grids differ");
  geom_mesh_free(&a);
  geom_mesh_free(&b);
}

Test(mesh_stl, ascii_and_binary_give_identical_grids) {
  char dir[64], pa[128];
  temp_dir(dir, sizeof dir);
  const double c[3] = {0.1, 0.2, 0.3}, lo[3] = {0.01, 0.02, 0.03}, hi[3] = {0.07, 0.05, 0.04};
  struct test_soup sphere = {0}, box = {0}, cyl = {0};
  mesh_icosphere(&sphere, c, 0.04, 2);
  mesh_box(&box, lo, hi);
  mesh_cylinder(&cyl, 0.03, 0.0, 0.05, 24);
  ascii_binary_same(dir, &sphere, 320, 162);
  ascii_binary_same(dir, &box, 12, 8);
  ascii_binary_same(dir, &cyl, 4 * 24, 2 * 24 + 2);
  /* scale: the same sphere in millimetres */
  struct test_soup mm = {0};
  mesh_icosphere(&mm, c, 0.04, 2);
  for (size_t i = 0; i < 9 * mm.n; i++) mm.xyz[i] *= 1000.0;
  snprintf(pa, sizeof pa, "%s/mm.stl", dir);
  write_stl_ascii(pa, &mm);
  struct geom_mesh d;
  struct core_err err;
  cr_assert_eq(read_stl(&d, pa, 1e-3, &err), CORE_OK, "%s", err.msg);
  cr_expect(fabs(d.hi[2] - (0.3 + 0.04)) < 1e-12, "scaled box top %g", d.hi[2]);
  geom_mesh_free(&d);
  soup_free(&sphere);
  soup_free(&box);
  soup_free(&cyl);
  soup_free(&mm);
  remove_dir(dir);
}

Test(mesh_stl, bad_files) {
  char dir[64], p[128];
  temp_dir(dir, sizeof dir);
  snprintf(p, sizeof p, "%s/bad.stl", dir);
  struct geom_mesh m;
  struct core_err err;
  FILE *f = fopen(p, "w");
  fputs("hello world, this is not a mesh\n", f);
  fclose(f);
  cr_expect_eq(read_stl(&m, p, 1.0, &err), CORE_ERR_INPUT);
  cr_expect(strstr(err.msg, "not an STL file") != NULL, "%s", err.msg);
  f = fopen(p, "w");
  fputs("solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 0\n   vertex 1 0 zero\n", f);
  fclose(f);
  cr_expect_eq(read_stl(&m, p, 1.0, &err), CORE_ERR_INPUT);
  cr_expect(strstr(err.msg, "bad.stl:5: expected 'vertex' and three finite numbers") != NULL, "%s", err.msg);
  char missing[160];
  snprintf(missing, sizeof missing, "%s/none.stl", dir);
  cr_expect_eq(read_stl(&m, missing, 1.0, &err), CORE_ERR_INPUT);
  cr_expect(strstr(err.msg, "cannot open") && strstr(err.msg, "No such file or directory"), "%s", err.msg);
  remove_dir(dir);
}

/* ----------------------------------------------------------- topology */

static int build_err(const struct test_soup *s, struct geom_mesh *m, struct core_err *err) {
  return geom_mesh_from_triangles(m, s->xyz, s->n, "box.stl", err);
}

Test(mesh_topology, open_mesh_is_refused_with_the_edge) {
  const double lo[3] = {0, 0, 0}, hi[3] = {1, 2, 3};
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  s.n--; /* the last triangle of the top face: z = 3 */
  struct geom_mesh m;
  struct core_err err;
  cr_assert_eq(build_err(&s, &m, &err), CORE_ERR_INPUT);
  cr_log_info("%s", err.msg);
  cr_expect(strstr(err.msg, "box.stl: the mesh is not closed: the edge from (") == err.msg, "%s", err.msg);
  cr_expect(strstr(err.msg, ", 3) to (") != NULL, "the open edge lies on the top: %s", err.msg);
  cr_expect(strstr(err.msg, "(3 open edges in all") != NULL, "%s", err.msg);
  soup_free(&s);
}

Test(mesh_topology, orientation) {
  const double lo[3] = {0, 0, 0}, hi[3] = {1, 2, 3};
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  struct geom_mesh good, inv, m;
  struct core_err err;
  cr_assert_eq(build_err(&s, &good, &err), CORE_OK, "%s", err.msg);
  cr_expect_eq(good.flipped, 0);
  /* all triangles inwards: accepted, flipped, the same distances */
  struct test_soup r = {0};
  for (size_t t = 0; t < s.n; t++) soup_add(&r, s.xyz + 9 * t, s.xyz + 9 * t + 6, s.xyz + 9 * t + 3);
  cr_assert_eq(build_err(&r, &inv, &err), CORE_OK, "%s", err.msg);
  cr_expect_eq(inv.flipped, 1);
  sample(&good, 0.25, 0.5);
  sample(&inv, 0.25, 0.5);
  const size_t n = (size_t)good.sdf.n[0] * good.sdf.n[1] * good.sdf.n[2];
  double worst = 0.0;
  for (size_t i = 0; i < n; i++) worst = fmax(worst, fabs(good.sdf.v[i] - inv.sdf.v[i]));
  cr_expect_leq(worst, 1e-15, "flipped mesh differs by %g", worst);
  /* one triangle flipped: refused */
  double *t = r.xyz + 9 * 4;
  memcpy(t, s.xyz + 9 * 4, 9 * sizeof *t);
  cr_assert_eq(build_err(&r, &m, &err), CORE_ERR_INPUT);
  cr_log_info("%s", err.msg);
  cr_expect(strstr(err.msg, "is run the same way by both its triangles: one of them is flipped") != NULL, "%s",
            err.msg);
  geom_mesh_free(&good);
  geom_mesh_free(&inv);
  soup_free(&s);
  soup_free(&r);
}

Test(mesh_topology, degenerate_triangles) {
  const double lo[3] = {0, 0, 0}, hi[3] = {1, 1, 1};
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  /* collapsed by welding (two corners 1e-9 apart): dropped, harmless */
  const double a[3] = {1, 1, 1}, a2[3] = {1, 1, 1 - 1e-9}, b[3] = {0, 1, 1}, mid[3] = {0.5, 1, 1};
  soup_add(&s, a, a2, b);
  struct geom_mesh m;
  struct core_err err;
  cr_assert_eq(build_err(&s, &m, &err), CORE_OK, "%s", err.msg);
  cr_expect_eq(m.dropped, 1);
  cr_expect_eq(m.n_tri, 12);
  cr_expect_eq(m.n_vert, 8, "welding merged the corner 1e-9 away");
  geom_mesh_free(&m);
  /* three distinct collinear corners: refused (it would hide a crack) */
  s.n--;
  soup_add(&s, a, b, mid);
  cr_assert_eq(build_err(&s, &m, &err), CORE_ERR_INPUT);
  cr_log_info("%s", err.msg);
  cr_expect(strstr(err.msg, "box.stl: a triangle has zero area: its corners (1, 1, 1), (0, 1, 1), (0.5, 1, 1)") ==
                err.msg, "%s", err.msg);
  soup_free(&s);
}

/* -------------------------------------------------- threads and cache */

Test(mesh_grid, one_and_two_threads_give_the_same_bits) {
  const double c[3] = {0, 0, 0};
  struct test_soup s = {0};
  mesh_icosphere(&s, c, 0.05, 3);
  struct geom_mesh a, b;
  from_soup(&a, &s);
  from_soup(&b, &s);
  const int threads = omp_get_max_threads();
  omp_set_num_threads(1);
  sample(&a, 0.003, 0.01);
  omp_set_num_threads(2);
  sample(&b, 0.003, 0.01);
  omp_set_num_threads(threads);
  const size_t n = (size_t)a.sdf.n[0] * a.sdf.n[1] * a.sdf.n[2];
  cr_expect_eq(memcmp(a.sdf.v, b.sdf.v, n * sizeof *a.sdf.v), 0);
  geom_mesh_free(&a);
  geom_mesh_free(&b);
  soup_free(&s);
}

/* The cache file named in the note ("... cache written to PATH"). */
static void cache_path(const struct geom_mesh *m, char *out, size_t cap) {
  const char *p = strstr(m->cache_note, "written to ");
  cr_assert_not_null(p, "note: %s", m->cache_note);
  snprintf(out, cap, "%s", p + strlen("written to "));
}

static void read_and_sample(const char *stl, struct geom_mesh *m) {
  struct core_err err;
  cr_assert_eq(geom_mesh_read_stl(m, stl, 1.0, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(geom_mesh_sample(m, 0.004, 0.01, m->source, &err), CORE_OK, "%s", err.msg);
}

static void expect_same_grid(const struct geom_mesh *a, const struct geom_mesh *b) {
  cr_assert(a->sdf.n[0] == b->sdf.n[0] && a->sdf.n[1] == b->sdf.n[1] && a->sdf.n[2] == b->sdf.n[2]);
  const size_t n = (size_t)a->sdf.n[0] * a->sdf.n[1] * a->sdf.n[2];
  cr_expect_eq(memcmp(a->sdf.v, b->sdf.v, n * sizeof *a->sdf.v), 0, "grids differ");
}

/* Overwrites `len` bytes of the file at `offset` with `byte`, or cuts the
 * file to `offset` bytes if len is 0. */
static void damage(const char *path, long offset, size_t len, unsigned char byte) {
  if (len == 0) {
    cr_assert_eq(truncate(path, offset), 0);
    return;
  }
  FILE *f = fopen(path, "r+b");
  cr_assert_not_null(f);
  fseek(f, offset, SEEK_SET);
  for (size_t i = 0; i < len; i++) fputc(byte, f);
  fclose(f);
}

Test(mesh_grid, cache_hit_and_rebuild) {
  char dir[64], stl[128], cache[512];
  temp_dir(dir, sizeof dir);
  snprintf(stl, sizeof stl, "%s/sphere.stl", dir);
  const double c[3] = {0, 0, 0};
  struct test_soup s = {0};
  mesh_icosphere(&s, c, 0.05, 3);
  write_stl_ascii(stl, &s);
  struct geom_mesh first, again;
  read_and_sample(stl, &first);
  cr_expect_eq(first.from_cache, 0);
  cr_log_info("first: %s", first.cache_note);
  cache_path(&first, cache, sizeof cache);
  read_and_sample(stl, &again);
  cr_expect_eq(again.from_cache, 1, "note: %s", again.cache_note);
  expect_same_grid(&first, &again);
  geom_mesh_free(&again);
  /* each kind of damage is noticed, the grid rebuilt (the same) and the
   * cache rewritten */
  static const struct {
    long offset;
    size_t len;
    const char *why;
  } harm[] = {{5000, 4, "corrupt (checksum)"}, {100000, 0, "of the wrong size"}, {8, 8, "made for other inputs"},
              {20, 0, "truncated"}};
  for (size_t k = 0; k < sizeof harm / sizeof harm[0]; k++) {
    damage(cache, harm[k].offset, harm[k].len, 0x5a);
    read_and_sample(stl, &again);
    cr_log_info("after damage %zu: %s", k, again.cache_note);
    cr_expect_eq(again.from_cache, 0, "damage %zu went unnoticed", k);
    cr_expect(strstr(again.cache_note, harm[k].why) != NULL, "damage %zu: %s", k, again.cache_note);
    expect_same_grid(&first, &again);
    geom_mesh_free(&again);
    read_and_sample(stl, &again);
    cr_expect_eq(again.from_cache, 1, "the rebuilt cache is read again");
    geom_mesh_free(&again);
  }
  /* other grid parameters: another file, the first one kept */
  struct core_err err;
  cr_assert_eq(geom_mesh_read_stl(&again, stl, 1.0, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(geom_mesh_sample(&again, 0.005, 0.01, again.source, &err), CORE_OK, "%s", err.msg);
  cr_expect_eq(again.from_cache, 0);
  cr_expect(strstr(again.cache_note, cache) == NULL, "a different grid shares the cache name");
  geom_mesh_free(&again);
  geom_mesh_free(&first);
  soup_free(&s);
  remove_dir(dir);
}

Test(mesh_grid, too_coarse_is_refused) {
  /* a plate 2 mm thick: invisible to a 5 mm grid, resolved by a 0.5 mm one */
  const double lo[3] = {0, 0, 0}, hi[3] = {0.02, 0.02, 0.002};
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  struct geom_mesh m;
  from_soup(&m, &s);
  struct core_err err;
  cr_assert_eq(geom_mesh_sample(&m, 0.005, 0.01, NULL, &err), CORE_ERR_INPUT);
  cr_log_info("%s", err.msg);
  cr_expect(strstr(err.msg, "test mesh: grid_dx = 0.005 m is too coarse at the ") == err.msg, "%s", err.msg);
  cr_expect(strstr(err.msg, "give a smaller grid_dx") != NULL, "%s", err.msg);
  cr_expect_eq(geom_mesh_sample(&m, 0.0005, 0.002, NULL, &err), CORE_OK, "%s", err.msg);
  geom_mesh_free(&m);
  soup_free(&s);
}

/* --------------------------------------------- a mesh node in a geometry */

/* Adds a mesh node (the mesh moved into g) and returns its index. */
static int add_mesh_node(struct geom *g, struct geom_mesh *m) {
  struct geom_node n = geom_node_make(GEOM_MESH);
  n.mesh = geom_add_mesh(g, m);
  return geom_add_node(g, &n);
}

Test(mesh_node, ball_class_matches_the_box) {
  /* inside a box, the analytic classification is exact (one face plane
   * within reach is one face); the mesh's, from its triangles, must agree */
  const double lo[3] = {0, 0, 0}, hi[3] = {0.05, 0.04, 0.03}, T = 0.008;
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  struct geom_mesh m;
  from_soup(&m, &s);
  sample(&m, 0.002, 0.01);
  struct geom gm, ga;
  geom_init(&gm);
  geom_add_object(&gm, add_mesh_node(&gm, &m), "mesh");
  analytic(&ga, GEOM_BOX, lo, hi, 0);
  unsigned st = 3u;
  int counts[4] = {0, 0, 0, 0};
  for (int t = 0; t < 20000; t++) {
    double x[3], na[3], nm[3], da = 0, dm = 0;
    random_point(&st, lo, hi, x);
    enum geom_ball ka = geom_ball_class(&ga, x, T, na, &da), km = geom_ball_class(&gm, x, T, nm, &dm);
    cr_assert_eq(km, ka, "at (%g %g %g): mesh %d, box %d", x[0], x[1], x[2], km, ka);
    counts[ka]++;
    if (ka == GEOM_BALL_FLAT) {
      cr_assert(fabs(da - dm) < 1e-15 && fabs(na[0] - nm[0]) + fabs(na[1] - nm[1]) + fabs(na[2] - nm[2]) < 1e-15,
                "FLAT plane differs at (%g %g %g)", x[0], x[1], x[2]);
    }
  }
  /* outside: OUT beyond reach, never IN */
  double far[3] = {0.1, 0.02, 0.015}, near_out[3] = {0.052, 0.02, 0.015};
  cr_expect_eq(geom_ball_class(&gm, far, T, NULL, NULL), GEOM_BALL_OUT);
  cr_expect_eq(geom_ball_class(&gm, near_out, T, NULL, NULL), GEOM_BALL_FLAT);
  cr_log_info("ball classes inside the box: %d in, %d flat, %d complex", counts[0], counts[2], counts[3]);
  cr_expect(counts[0] > 0 && counts[2] > 0 && counts[3] > 0);
  geom_free(&gm);
  geom_free(&ga);
  soup_free(&s);
}

Test(mesh_node, csg_placement_outside_bounds_contacts_copy) {
  /* a tank (box mesh) minus a sphere obstacle (icosphere mesh at the
   * origin, rotated and moved to c), against the same from primitives */
  const double lo[3] = {0, 0, 0}, hi[3] = {0.1, 0.08, 0.06}, R = 0.02, dx = 0.002;
  const double axis[3] = {1, 2, 3}, c[3] = {0.05, 0.04, 0.03}, origin[3] = {0, 0, 0};
  struct test_soup sb = {0}, ss = {0};
  mesh_box(&sb, lo, hi);
  mesh_icosphere(&ss, origin, R, 4);
  const double gap = icosphere_gap(&ss, origin, R);
  struct geom_mesh mb, ms;
  from_soup(&mb, &sb);
  from_soup(&ms, &ss);
  sample(&mb, dx, 0.01);
  sample(&ms, dx, 0.01);
  struct geom gm, ga;
  geom_init(&gm);
  geom_init(&ga);
  int tank = add_mesh_node(&gm, &mb), ball = add_mesh_node(&gm, &ms);
  geom_node_rotate(&gm.node[ball], axis, 0.7);
  geom_node_translate(&gm.node[ball], c);
  struct geom_node df = geom_node_make(GEOM_DIFFERENCE);
  int idf = geom_add_node(&gm, &df), ch[2] = {tank, ball};
  geom_set_children(&gm, idf, ch, 2);
  geom_add_object(&gm, idf, "tank");
  struct geom_node pb = geom_node_make(GEOM_BOX), ps = geom_node_make(GEOM_SPHERE);
  memcpy(pb.a, lo, sizeof lo);
  memcpy(pb.b, hi, sizeof hi);
  memcpy(ps.a, c, sizeof c);
  ps.r = R;
  int atank = geom_add_node(&ga, &pb), aball = geom_add_node(&ga, &ps), aidf = geom_add_node(&ga, &df);
  int ach[2] = {atank, aball};
  geom_set_children(&ga, aidf, ach, 2);
  geom_add_object(&ga, aidf, "tank");
  /* φ within the faceting gap and the interpolation bound (√3/2 dx) */
  unsigned st = 11u;
  double worst = 0.0;
  for (int t = 0; t < 20000; t++) {
    double x[3];
    random_point(&st, lo, hi, x);
    worst = fmax(worst, fabs(geom_phi(&gm, x, NULL, NULL) - geom_phi(&ga, x, NULL, NULL)));
  }
  cr_log_info("tank minus a rotated sphere: max |phi_mesh - phi| = %.3g m (%.3f dx)", worst, worst / dx);
  cr_expect_leq(worst, gap + 0.5 * sqrt(3.0) * dx, "%g", worst);
  /* bounds: the tank's box; the obstacle alone, inside, is bounded too */
  double blo[3], bhi[3];
  cr_assert_eq(geom_bounds(&gm, blo, bhi), 0);
  for (int a = 0; a < 3; a++) cr_expect(fabs(blo[a] - lo[a]) < 1e-15 && fabs(bhi[a] - hi[a]) < 1e-15);
  /* contacts: one face for the obstacle, unit normal pointing away from it */
  double x[3] = {c[0] + R + 0.003, c[1], c[2]};
  struct geom_contact f[8];
  int n = geom_contacts(&gm, x, 0.005, f, 8);
  cr_assert_eq(n, 1);
  cr_expect(fabs(f[0].dist - 0.003) < gap + 0.1 * dx, "dist %g", f[0].dist);
  cr_expect(fabs(vec3_norm(f[0].n) - 1.0) < 1e-12 && f[0].n[0] > 0.99, "n %g %g %g", f[0].n[0], f[0].n[1], f[0].n[2]);
  cr_expect_eq(f[0].face, ball * 8);
  /* outside: the domain is the other side */
  struct geom go;
  geom_copy(&go, &gm);
  geom_free(&gm);
  go.node[tank].outside = 1;
  double mid[3] = {0.03, 0.04, 0.03}, away[3] = {-0.01, 0.04, 0.03};
  cr_expect(fabs(geom_phi_object(&go, 0, away, NULL) - 0.01) < 1e-12, "%g", geom_phi_object(&go, 0, away, NULL));
  cr_expect(fabs(geom_phi_object(&go, 0, mid, NULL) + 0.03) < 1e-12, "%g", geom_phi_object(&go, 0, mid, NULL));
  cr_expect_eq(geom_bounds_object(&go, 0, blo, bhi), -1, "the outside of a mesh is unbounded");
  geom_free(&go);
  geom_free(&ga);
  soup_free(&sb);
  soup_free(&ss);
}

Test(mesh_node, gamma_like_the_analytic_box) {
  /* γ of a meshed box: where the kernel sees one wall or none the table
   * (exactly the analytic box's γ); near edges and corners, integrated
   * through the sampled φ, against brute force with the analytic box's own
   * tolerance (tests/test_geom.c, gamma.box_vs_brute_force: 4e-3, mean 1e-3) */
  const double lo[3] = {0, 0, 0}, hi[3] = {0.09, 0.08, 0.07};
  struct kernel k;
  kernel_init(&k, KERNEL_WENDLAND_C2, 0.01);
  const double dxp = k.h / 1.5; /* the liquid's Δx of this h; the mesh grid at Δx/2 as by default */
  struct test_soup s = {0};
  mesh_box(&s, lo, hi);
  struct geom_mesh m;
  from_soup(&m, &s);
  sample(&m, 0.5 * dxp, 2.0 * dxp + k.support);
  struct geom gm, ga;
  geom_init(&gm);
  geom_add_object(&gm, add_mesh_node(&gm, &m), "mesh");
  analytic(&ga, GEOM_BOX, lo, hi, 0);
  struct geom_gamma gg_m, gg_a;
  struct core_err err;
  cr_assert_eq(geom_gamma_build(&gg_m, &gm, &k, 0.5 * k.h, lo, hi, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(geom_gamma_build(&gg_a, &ga, &k, 0.5 * k.h, lo, hi, &err), CORE_OK, "%s", err.msg);
  /* one wall or none within reach of every corner of x's cell: no node
   * around is integrated, both take the table */
  const double reach = k.support + 2.0 * sqrt(3.0) * 0.5 * k.h;
  unsigned st = 17u;
  double worst_flat = 0.0;
  int n_flat = 0;
  for (int t = 0; t < 20000; t++) {
    double x[3];
    random_point(&st, lo, hi, x);
    if (geom_ball_class(&ga, x, reach, NULL, NULL) == GEOM_BALL_COMPLEX) continue;
    struct geom_wall_sample wm, wa;
    geom_gamma_sample(&gg_m, &gm, x, &wm);
    geom_gamma_sample(&gg_a, &ga, x, &wa);
    worst_flat = fmax(worst_flat, fabs(wm.gamma - wa.gamma));
    n_flat++;
  }
  const double h = k.h;
  double emax = 0.0, esum = 0.0, amax = 0.0;
  const int n = 40;
  for (int i = 0; i < n; i++) {
    double x[3] = {urand(&st, 0.0, 2.2 * h), urand(&st, 0.0, 2.2 * h), urand(&st, 0.0, 2.2 * h)};
    if (i < n / 2) x[1] = urand(&st, 0.035, 0.045); /* edge along y */
    struct geom_wall_sample wm, wa;
    geom_gamma_sample(&gg_m, &gm, x, &wm);
    geom_gamma_sample(&gg_a, &ga, x, &wa);
    double bf = quad_box_gamma(&k, lo, hi, x), e = fabs(wm.gamma - bf);
    cr_expect(e < 4e-3, "(%.3f %.3f %.3f)h: γ %.6f brute %.6f", x[0] / h, x[1] / h, x[2] / h, wm.gamma, bf);
    emax = fmax(emax, e);
    amax = fmax(amax, fabs(wa.gamma - bf));
    esum += e;
  }
  cr_log_info("gamma, meshed box: %zu integrated nodes (analytic box %zu); table exact at %d points (%.3g); near "
              "edges and corners vs brute force: max %.3g (analytic box %.3g), mean %.3g; grid %.2f s, gamma %.2f s "
              "(analytic %.2f s)", gg_m.n_residual_nodes, gg_a.n_residual_nodes, n_flat, worst_flat, emax, amax,
              esum / n, m.build_seconds, gg_m.build_seconds, gg_a.build_seconds);
  cr_expect_leq(worst_flat, 1e-12, "flat walls must be the table's: %g", worst_flat);
  cr_expect(esum / n < 1e-3, "mean error %.2e (max %.2e)", esum / n, emax);
  geom_gamma_free(&gg_m);
  geom_gamma_free(&gg_a);
  geom_free(&gm);
  geom_free(&ga);
  soup_free(&s);
}
