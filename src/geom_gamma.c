/* geom_gamma: the wall kernel fraction γ(x) = ∫_domain W(|x − y|, h) dy and
 * its gradient (method.md §2, §5).
 *
 * Flat walls: γ = G(φ) with G the kernel's half-space integral, tabulated
 * once over [0, 2h] and interpolated by cubic Hermite (value and slope).
 *
 * Edges, corners, curved walls: the grid holds ψ = G⁻¹(γ), the "equivalent
 * flat-wall distance" of the integrated γ, with its gradient, and
 * γ = G(ψ_interpolated). Why ψ and not a residual R = γ − G(φ): φ has a
 * gradient kink on the medial surface of every edge (φ = min of two face
 * distances), so R has kinks of slope ~0.5/h there, and interpolating R at
 * spacing h/2 is wrong by up to ~0.07 in γ between nodes. ψ is as smooth as
 * γ and equals φ (exactly linear) wherever the kernel sees one flat wall.
 * Why Hermite and not trilinear: near an edge γ ≈ G(a) G(b) is curved along
 * the second wall's distance b too, and trilinear interpolation at h/2
 * misses by ~2e-2; cubic Hermite from node values and gradients by ~1e-3.
 * Why tricubic, with the cross derivatives ψ_xy, ψ_xz, ψ_yz, ψ_xyz at the
 * nodes (cross_node): without them the component of ∇ψ across an edge of a
 * cell is interpolated linearly along it, and ∇γ between the nodes of a box
 * edge was off by up to 1.2e-2/h at h/2 (6 % of it; 6e-3/h with them, 2.6e-3/h
 * at the default 0.4 h, GEOM_GAMMA_DX_PER_H).
 *
 * Nodes are integrated only where the kernel ball is not provably a half
 * space (geom_ball_class); elsewhere ψ = φ. Only the corners of the cells
 * that touch such a node (and are not deep outside) are stored: ψ, ∇ψ and
 * the wall moment and ψ's cross derivatives in one slot each, found through 4³-node bricks with a bit
 * mask (see struct geom_gamma). A cell with all eight corners stored is
 * interpolated; any other cell sees one flat wall or none (or lies outside)
 * and gets the flat formulas at the point, exact there. ∇ψ, M and the
 * cross derivatives are stored as float (relative error 6e-8), ψ as double.
 * The integral at a node: rays in
 * N spherical-Fibonacci directions (16 N where the walls seen make a kink:
 * GAMMA_N_DIR); along each, the inside segments [a, b]
 * within 2h contribute M(b) − M(a) to γ (M the kernel's ball mass) and
 * −s (K(b) − K(a)) to ∇γ (K(t) = 4π ∫_0^t W'(r) r² dr). The same directions
 * against the tangent plane (φ(x), ∇φ(x)) give the flat part's quadrature,
 * which is subtracted and replaced by the exact G(φ), G'(φ)∇φ: the angular
 * quadrature error of the flat part cancels. */
#include "geom.h"
#include "geom_gamma_cache.h"

#include <stdlib.h>
#include <string.h>

#define GAMMA_TABLE_N 2001 /* flat-wall table entries over [0, 2h] */
/* Ray directions per integrated node: GAMMA_N_DIR spherical-Fibonacci
 * points, each standing for its cell of GAMMA_N_FINE finer ones (the fine
 * points nearest to it). The flat part is cancelled exactly (below), so what
 * the rays integrate is the other walls' share — smooth over the sphere of
 * directions except where the ray's first crossing switches from one wall
 * to another (a box edge, a floor meeting a cylinder), and a uniform set
 * resolves such a kink only as 1/N. So a node whose coarse rays straddle a
 * kink (neighbouring directions whose first crossings have normals more
 * than GAMMA_KINK_COS apart, or cross a different number of times) is
 * integrated over the fine points of every cell where the excess is not
 * zero, and of their neighbours; nodes without a kink (one curved wall, a
 * smooth mesh) keep the coarse points. Against brute force on the turned
 * box of test_geom.c (the template's nodes: all edges and corners), γ
 * within 3.7e-5 and ∇γ within 4.0e-4/h, against 1.2e-4 and 2.3e-3/h with
 * the 256 points alone (4096 uniform points: 2.5e-5 and 2.1e-4/h, at 16
 * times the build); the general grids build 3.2-4.6 times longer than with
 * 256 (2 threads: the meshed channel at Δx = 2.5 mm 18.6 s instead of 4.1,
 * the wet drum 5.1 s instead of 1.6). The box template integrates only a
 * sixth of its corner's nodes (GEOM_GAMMA_SYMMETRIC) and builds faster than
 * before (1 thread: 0.30 s against 0.41 s; γ within 2.5e-5, ∇γ 2.9e-4/h).
 * Refining only the kink's own cells was tried first: the coarse rule's
 * errors over the other cells then no longer cancel, and the template's γ
 * came out 7 times worse than with 256 uniform points; so was replacing the
 * kink's coarse points by local averages over a cap of 19 directions around
 * each (no better). 1024 fine points behave as 1024 uniform ones (γ 3.4e-4:
 * Fibonacci sets converge irregularly); 2048 come within a factor 2 of
 * 4096 for half the cost. (Tried before, 2026-12-23: 512 and 1024 uniform
 * points; a product rule in μ = s·n and azimuth: no better at equal cost.) */
#define GAMMA_N_DIR 256
#define GAMMA_N_FINE 2048
#define GAMMA_N_NEIGH 6       /* neighbours of a coarse direction compared for kinks */
#define GAMMA_KINK_COS 0.9    /* first-crossing normals further apart than ~26°: a kink */
#define GAMMA_EXCESS_ZERO 1e-9 /* |excess| of a ray that sees the tangent plane only (crossings to 1e-10 h) */
/* The box template's corner grid spacing, in units of the kernel's support
 * (0.2 h for a support of 2h) unless the case asks for a finer grid: the
 * template is one corner's grid whatever the box's size, so it can afford a
 * spacing the whole-box grid could not. Against brute force on a turned box
 * (test_geom.c, box_template_on_a_turned_box): γ within 2.5e-5, ∇γ within
 * 2.9e-4/h and the wall moment M within 6e-3 (1.2e-4 and 2.3e-3/h before
 * the kinks' refined directions, GAMMA_N_DIR; the general grid at 0.4 h,
 * then: 5.4e-4, 2.6e-3/h and 2.6e-2, M being interpolated trilinearly). */
#define GAMMA_TEMPLATE_DX_PER_SUPPORT 0.1
#define SLOT_F GEOM_GAMMA_SLOT_F /* floats per slot (geom_gamma_cache.h) */

/* Everything the node integration needs, shared read-only by the threads. */
struct gamma_ctx {
  const struct geom *walls;
  const struct kernel *k;
  const double *dir;        /* n_dir coarse unit vectors */
  int n_dir;
  const double *fine;       /* the fine unit vectors, ordered by their coarse cell */
  const uint32_t *cell;     /* n_dir + 1 offsets: coarse direction j's fine points */
  const int *neigh;         /* n_dir × GAMMA_N_NEIGH nearest other coarse directions */
  int n_fine;
  double step_min; /* march step where |φ| is smaller than this */
  double tol_t;    /* crossing tolerance along the ray */
  double a0;       /* G'(0) = A(0), the half-space derivative at the wall */
  double dt;       /* spacing of the radial tables over [0, 2h] */
  double *m, *dm;  /* M(t) = ball mass and M'(t) = 4π t² W */
  double *kk, *dk; /* K(t) = 4π ∫_0^t W' r² dr and K'(t) = 4π t² W' */
  double *ll, *dl; /* L(t) = 4π ∫_0^t W' r³ dr = 4π t³ W(t) − 3 M(t), and L'(t) = 4π t³ W' */
  double offset;   /* the domain is φ > offset (struct geom_gamma) */
};

/* ------------------------------------------------------------ flat table */

static void build_table(struct geom_gamma *gg) {
  gg->n_table = GAMMA_TABLE_N;
  gg->table_dphi = gg->kern.support / (GAMMA_TABLE_N - 1);
  gg->table = core_alloc(GAMMA_TABLE_N * sizeof *gg->table);
  gg->table_deriv = core_alloc(GAMMA_TABLE_N * sizeof *gg->table_deriv);
  for (int i = 0; i < GAMMA_TABLE_N; i++) {
    double phi = i * gg->table_dphi;
    gg->table[i] = kernel_halfspace(&gg->kern, phi);
    gg->table_deriv[i] = kernel_halfspace_deriv(&gg->kern, phi);
  }
}

/* Cubic Hermite interpolation of a table of values y and slopes dy at
 * spacing dp from 0, at 0 <= a < (n - 1) dp; *deriv receives the slope. */
static double hermite_table(const double *y, const double *dy, int n, double dp, double a, double *deriv) {
  double s = a / dp;
  int i = (int)s;
  if (i > n - 2) i = n - 2;
  double u = s - i;
  double y0 = y[i], y1 = y[i + 1], m0 = dy[i] * dp, m1 = dy[i + 1] * dp;
  double u2 = u * u, w = 1.0 - u;
  *deriv = (6.0 * u * (u - 1.0) * (y0 - y1) + (3.0 * u2 - 4.0 * u + 1.0) * m0 + (3.0 * u2 - 2.0 * u) * m1) / dp;
  return (1.0 + 2.0 * u) * w * w * y0 + u * w * w * m0 + u2 * (3.0 - 2.0 * u) * y1 - u2 * w * m1;
}

/* G(φ) and G'(φ) from the table; G(−φ) = 1 − G(φ) covers φ < 0. */
static double gamma_flat(const struct geom_gamma *gg, double phi, double *deriv) {
  double a = fabs(phi);
  if (a >= gg->kern.support) {
    *deriv = 0.0;
    return phi > 0.0 ? 1.0 : 0.0;
  }
  double v = hermite_table(gg->table, gg->table_deriv, gg->n_table, gg->table_dphi, a, deriv);
  return phi >= 0.0 ? v : 1.0 - v;
}

/* ψ = G⁻¹(γ) by safeguarded Newton on the closed form. */
static double gamma_invert(const struct kernel *k, double gamma) {
  double lo = -k->support, hi = k->support, x = 0.0;
  if (gamma <= 0.0) return lo;
  if (gamma >= 1.0) return hi;
  for (int it = 0; it < 100; it++) {
    double f = kernel_halfspace(k, x) - gamma;
    if (f > 0.0) hi = x;
    else lo = x;
    double d = kernel_halfspace_deriv(k, x);
    double xn = d > 0.0 ? x - f / d : 0.5 * (lo + hi);
    if (!(xn > lo && xn < hi)) xn = 0.5 * (lo + hi);
    if (fabs(xn - x) <= 1e-15 * k->support || hi - lo <= 1e-15 * k->support) return xn;
    x = xn;
  }
  return x;
}

/* ------------------------------------------------------- ray integration */

/* The two radial antiderivatives a ray segment needs. */
struct ray_sum {
  double m; /* Σ M(b) − M(a): the kernel mass on the segments */
  double k; /* Σ K(b) − K(a), K(t) = 4π ∫_0^t W'(r) r² dr */
  double l; /* Σ L(b) − L(a), L(t) = 4π ∫_0^t W'(r) r³ dr (wall moment) */
};

/* K(t) = 4π [W(t) t² − 2 ∫_0^t W r dr] by parts, with ∫_0^t W r dr =
 * (A(0) − A(t)) / 2π from the half-space derivative A. */
static double kernel_k(const struct kernel *k, double a0, double t) {
  return 4.0 * 3.14159265358979323846 * kernel_w(k, t) * t * t - 4.0 * (a0 - kernel_halfspace_deriv(k, t));
}

/* M and K are evaluated at every ray crossing: tabulate them (cubic Hermite
 * with exact slopes, error ~1e-13) instead of the closed forms. */
static void radial_tables(struct gamma_ctx *c) {
  const double four_pi = 4.0 * 3.14159265358979323846;
  int n = GAMMA_TABLE_N;
  c->dt = c->k->support / (n - 1);
  c->m = core_alloc(6 * (size_t)n * sizeof *c->m);
  c->dm = c->m + n;
  c->kk = c->m + 2 * n;
  c->dk = c->m + 3 * n;
  c->ll = c->m + 4 * n;
  c->dl = c->m + 5 * n;
  for (int i = 0; i < n; i++) {
    double t = i * c->dt;
    c->m[i] = kernel_ball_mass(c->k, t);
    c->dm[i] = four_pi * t * t * kernel_w(c->k, t);
    c->kk[i] = kernel_k(c->k, c->a0, t);
    c->dk[i] = four_pi * t * t * kernel_dw(c->k, t);
    c->ll[i] = four_pi * t * t * t * kernel_w(c->k, t) - 3.0 * c->m[i];
    c->dl[i] = four_pi * t * t * t * kernel_dw(c->k, t);
  }
}

static void add_segment(const struct gamma_ctx *c, double a, double b, struct ray_sum *r) {
  int n = GAMMA_TABLE_N;
  double T = c->k->support, d;
  /* the ends 0 and 2h are the common case: M(0) = K(0) = 0 */
  if (b >= T) {
    r->m += 1.0;
    r->k += c->kk[n - 1];
    r->l += c->ll[n - 1];
  } else if (b > 0.0) {
    r->m += hermite_table(c->m, c->dm, n, c->dt, b, &d);
    r->k += hermite_table(c->kk, c->dk, n, c->dt, b, &d);
    r->l += hermite_table(c->ll, c->dl, n, c->dt, b, &d);
  }
  if (a >= T) {
    r->m -= 1.0;
    r->k -= c->kk[n - 1];
    r->l -= c->ll[n - 1];
  } else if (a > 0.0) {
    r->m -= hermite_table(c->m, c->dm, n, c->dt, a, &d);
    r->k -= hermite_table(c->kk, c->dk, n, c->dt, a, &d);
    r->l -= hermite_table(c->ll, c->dl, n, c->dt, a, &d);
  }
}

static double phi_on_ray(const struct gamma_ctx *c, const double x[3], const double s[3], double t) {
  double p[3] = {x[0] + t * s[0], x[1] + t * s[1], x[2] + t * s[2]};
  return geom_phi(c->walls, p, NULL, NULL) - c->offset;
}

/* The crossing of φ = 0 in (a, b), where a and b lie on different sides
 * (inside means φ > 0), by the Illinois variant of regula falsi: exact in one
 * step for planar walls, superlinear for curved ones. */
static double refine_crossing(const struct gamma_ctx *c, const double x[3], const double s[3], double a, double va,
                              double b, double vb) {
  int side = 0;
  double t = 0.5 * (a + b);
  for (int it = 0; it < 60 && b - a > c->tol_t; it++) {
    t = (a * vb - b * va) / (vb - va);
    if (!(t > a && t < b)) t = 0.5 * (a + b);
    double v = phi_on_ray(c, x, s, t);
    if (v == 0.0 || fabs(v) < c->tol_t) return t;
    if ((v > 0.0) == (vb > 0.0)) {
      b = t;
      vb = v;
      if (side == -1) va *= 0.5;
      side = -1;
    } else {
      a = t;
      va = v;
      if (side == 1) vb *= 0.5;
      side = 1;
    }
  }
  return t;
}

/* What the kink test needs of a ray: how often it crosses the walls within
 * 2h, and the walls' normal (∇φ) where it first does (NULL: not wanted, the
 * fine rays). */
struct ray_hit {
  int n_cross;
  double n[3];
};

/* Integrals over the inside parts of the ray x + t s, 0 < t <= 2h.
 * Steps are |φ| (φ is 1-Lipschitz, so no crossing is skipped) but at least
 * step_min, the resolution for slivers thinner than that. */
static void ray_integrals(const struct gamma_ctx *c, const double x[3], const double s[3], double phi0,
                          struct ray_sum *r, struct ray_hit *hit) {
  double T = c->k->support, t = 0.0, v = phi0, t_in = 0.0;
  int inside = phi0 > 0.0;
  if (hit) {
    hit->n_cross = 0;
    hit->n[0] = hit->n[1] = hit->n[2] = 0.0;
  }
  while (t < T) {
    double t1 = t + core_max(fabs(v), c->step_min);
    if (t1 > T) t1 = T;
    double v1 = phi_on_ray(c, x, s, t1);
    if ((v1 > 0.0) != inside) {
      double tc = refine_crossing(c, x, s, t, v, t1, v1);
      if (hit && hit->n_cross++ == 0) {
        const double p[3] = {x[0] + tc * s[0], x[1] + tc * s[1], x[2] + tc * s[2]};
        geom_phi(c->walls, p, hit->n, NULL);
      }
      if (inside) add_segment(c, t_in, tc, r);
      else t_in = tc;
      inside = !inside;
    }
    t = t1;
    v = v1;
  }
  if (inside) add_segment(c, t_in, T, r);
}

/* The same for the half space whose plane is at signed distance d from x
 * with unit normal n; cn = s·n. */
static void plane_integrals(const struct gamma_ctx *c, double d, double cn, struct ray_sum *r) {
  double T = c->k->support;
  if (d >= 0.0) add_segment(c, 0.0, cn >= 0.0 ? T : fmin(-d / cn, T), r);
  else if (cn > 0.0) add_segment(c, fmin(-d / cn, T), T, r);
}

/* Wall moment of a single flat wall at signed distance φ with normal n:
 * M = −φ G'(|φ|) n nᵀ (the wall points lie at −φ n plus tangential offsets,
 * which cancel). */
static void moment_flat(const struct kernel *k, double phi, const double n[3], double m[6]) {
  double s = -phi * kernel_halfspace_deriv(k, fabs(phi));
  m[0] = s * n[0] * n[0];
  m[1] = s * n[1] * n[1];
  m[2] = s * n[2] * n[2];
  m[3] = s * n[0] * n[1];
  m[4] = s * n[0] * n[2];
  m[5] = s * n[1] * n[2];
}

/* The ray integrals along s less those of the tangent plane (φ, n): what
 * the quadrature integrates (0 where the ray sees that plane only). */
static void ray_excess(const struct gamma_ctx *c, const double x[3], const double s[3], double phi, const double n[3],
                       struct ray_sum *d, struct ray_hit *hit) {
  struct ray_sum dom = {0.0, 0.0, 0.0}, pl = {0.0, 0.0, 0.0};
  ray_integrals(c, x, s, phi, &dom, hit);
  plane_integrals(c, phi, vec3_dot(s, n), &pl);
  d->m = dom.m - pl.m;
  d->k = dom.k - pl.k;
  d->l = dom.l - pl.l;
}

/* Adds direction s's excess d with weight w to the sums of γ, ∇γ and M. */
static void add_ray(const double s[3], const struct ray_sum *d, double w, double *sum, double g[3], double mo[6]) {
  static const int pair_i[6] = {0, 1, 2, 0, 0, 1}, pair_j[6] = {0, 1, 2, 1, 2, 2};
  *sum += w * d->m;
  for (int i = 0; i < 3; i++) g[i] -= w * s[i] * d->k;
  for (int q = 0; q < 6; q++) {
    mo[q] -= w * s[pair_i[q]] * s[pair_j[q]] * d->l;
    if (q < 3) mo[q] -= w * d->m;
  }
}

/* γ, ∇γ and M from the rays' weighted sums and the exact flat part. */
static double finish_integral(const struct gamma_ctx *c, double phi, const double n[3], double sum, const double g[3],
                              const double mo[6], double grad[3], double moment[6]) {
  double a = kernel_halfspace_deriv(c->k, phi);
  for (int i = 0; i < 3; i++) grad[i] = a * n[i] + g[i];
  moment_flat(c->k, phi, n, moment);
  for (int q = 0; q < 6; q++) moment[q] += mo[q];
  return kernel_halfspace(c->k, phi) + sum;
}

/* Whether the rays of two neighbouring coarse directions straddle a kink. */
static int kink_between(const struct ray_hit *a, const struct ray_hit *b) {
  if (a->n_cross == 0 || b->n_cross == 0) return 0; /* a cap's rim: the excess fades smoothly */
  return a->n_cross != b->n_cross || vec3_dot(a->n, b->n) < GAMMA_KINK_COS;
}

/* γ, ∇γ and the wall moment at x (φ, ∇φ given) by rays, the flat part's
 * angular error cancelled, the kinks' cells refined (GAMMA_N_FINE). The
 * moment follows from the divergence theorem, M_ij = −δ_ij γ −
 * ∫_domain (y − x)_i (y − x)_j F(|y − x|) dy, whose radial part along a ray
 * is L. The sums run over the coarse directions in their order (a refined
 * one: its fine points in theirs), whatever refines: the same node gives
 * the same bits on any thread. */
static double gamma_integrate(const struct gamma_ctx *c, const double x[3], double phi, const double n[3],
                              double grad[3], double moment[6]) {
  double sum = 0.0, g[3] = {0.0, 0.0, 0.0}, mo[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  struct ray_sum ex[GAMMA_N_DIR];
  struct ray_hit hit[GAMMA_N_DIR];
  unsigned char refine[GAMMA_N_DIR];
  for (int j = 0; j < c->n_dir; j++) ray_excess(c, x, c->dir + 3 * j, phi, n, &ex[j], &hit[j]);
  int kinked = 0;
  for (int j = 0; j < c->n_dir && !kinked; j++)
    for (int q = 0; q < GAMMA_N_NEIGH && !kinked; q++)
      kinked = kink_between(&hit[j], &hit[c->neigh[GAMMA_N_NEIGH * j + q]]);
  if (!kinked) { /* smooth: the coarse points alone, equally weighted */
    for (int j = 0; j < c->n_dir; j++) add_ray(c->dir + 3 * j, &ex[j], 1.0 / c->n_dir, &sum, g, mo);
    return finish_integral(c, phi, n, sum, g, mo, grad, moment);
  }
  /* a kink: every cell where the excess is not zero, and its neighbours, by
   * their fine points (GAMMA_N_DIR's comment says why not the kink's cells
   * alone); the excess vanishes on the cells left */
  memset(refine, 0, sizeof refine);
  const double h = c->k->h;
  for (int j = 0; j < c->n_dir; j++) {
    if (!(fabs(ex[j].m) + fabs(ex[j].k) * h + fabs(ex[j].l) > GAMMA_EXCESS_ZERO)) continue;
    refine[j] = 1;
    for (int q = 0; q < GAMMA_N_NEIGH; q++) refine[c->neigh[GAMMA_N_NEIGH * j + q]] = 1;
  }
  const double wf = 1.0 / c->n_fine;
  for (int j = 0; j < c->n_dir; j++) {
    if (!refine[j]) {
      add_ray(c->dir + 3 * j, &ex[j], 1.0 / c->n_dir, &sum, g, mo); /* (nil but for round-off) */
      continue;
    }
    for (uint32_t f = c->cell[j]; f < c->cell[j + 1]; f++) {
      struct ray_sum d;
      ray_excess(c, x, c->fine + 3 * f, phi, n, &d, NULL);
      add_ray(c->fine + 3 * f, &d, wf, &sum, g, mo);
    }
  }
  return finish_integral(c, phi, n, sum, g, mo, grad, moment);
}

/* Spherical Fibonacci points: equal-area, nearly uniform, deterministic. */
static double *fibonacci_directions(int n) {
  double *d = core_alloc((size_t)n * 3 * sizeof *d);
  const double golden = 3.14159265358979323846 * (3.0 - sqrt(5.0));
  for (int j = 0; j < n; j++) {
    double z = 1.0 - (2.0 * j + 1.0) / n, r = sqrt(fmax(0.0, 1.0 - z * z));
    d[3 * j] = r * cos(golden * j);
    d[3 * j + 1] = r * sin(golden * j);
    d[3 * j + 2] = z;
  }
  return d;
}

/* The quadrature's two direction sets (struct gamma_ctx): the coarse and
 * fine Fibonacci points, each fine point in the cell of its nearest coarse
 * one (ties to the lower index), and each coarse point's nearest
 * neighbours. Deterministic, built once per grid. */
struct gamma_dirs {
  double *coarse, *fine;
  uint32_t *cell;
  int *neigh;
};

static int nearest_coarse(const double *coarse, int n_c, const double s[3]) {
  int best = 0;
  double bd = -2.0;
  for (int j = 0; j < n_c; j++) {
    const double d = vec3_dot(coarse + 3 * j, s);
    if (d > bd) bd = d, best = j;
  }
  return best;
}

static void gamma_dirs_make(struct gamma_dirs *d, int n_c, int n_f) {
  d->coarse = fibonacci_directions(n_c);
  double *fine = fibonacci_directions(n_f);
  int *of = core_alloc((size_t)n_f * sizeof *of);
  d->cell = core_calloc((size_t)n_c + 1, sizeof *d->cell);
  for (int f = 0; f < n_f; f++) {
    of[f] = nearest_coarse(d->coarse, n_c, fine + 3 * f);
    d->cell[of[f] + 1]++;
  }
  for (int j = 0; j < n_c; j++) d->cell[j + 1] += d->cell[j];
  d->fine = core_alloc((size_t)n_f * 3 * sizeof *d->fine);
  uint32_t *at = core_alloc((size_t)n_c * sizeof *at);
  memcpy(at, d->cell, (size_t)n_c * sizeof *at);
  for (int f = 0; f < n_f; f++) memcpy(d->fine + 3 * (size_t)at[of[f]]++, fine + 3 * f, 3 * sizeof(double));
  d->neigh = core_alloc((size_t)n_c * GAMMA_N_NEIGH * sizeof *d->neigh);
  for (int j = 0; j < n_c; j++) { /* the GAMMA_N_NEIGH largest dot products, by insertion */
    double best[GAMMA_N_NEIGH];
    int *nb = d->neigh + GAMMA_N_NEIGH * j;
    for (int q = 0; q < GAMMA_N_NEIGH; q++) best[q] = -3.0, nb[q] = j;
    for (int o = 0; o < n_c; o++) {
      if (o == j) continue;
      double dd = vec3_dot(d->coarse + 3 * j, d->coarse + 3 * o);
      int q = GAMMA_N_NEIGH - 1;
      if (!(dd > best[q])) continue;
      for (; q > 0 && dd > best[q - 1]; q--) best[q] = best[q - 1], nb[q] = nb[q - 1];
      best[q] = dd, nb[q] = o;
    }
  }
  free(at);
  free(of);
  free(fine);
}

static void gamma_dirs_free(struct gamma_dirs *d) {
  free(d->coarse);
  free(d->fine);
  free(d->cell);
  free(d->neigh);
}

/* ---------------------------------------------------------------- build */

/* ψ, ∇ψ and M at one node (cplx: bit 0 of node_flags); returns 1 if the kernel
 * was integrated. */
static int node_psi(const struct gamma_ctx *c, const double x[3], int cplx, double clamp, double *psi,
                    double gpsi[3], double moment[6]) {
  double n[3], T = c->k->support;
  double phi = geom_phi(c->walls, x, n, NULL) - c->offset;
  memcpy(gpsi, n, sizeof n);
  moment_flat(c->k, fmax(-T, fmin(T, phi)), n, moment);
  if (cplx) {
    double gg[3], gamma = gamma_integrate(c, x, phi, n, gg, moment);
    double p = gamma_invert(c->k, gamma), a = kernel_halfspace_deriv(c->k, p);
    /* where G' is tiny ψ is ill-conditioned, but G(ψ) does not care: keep ∇φ */
    if (a > 1e-3 * c->a0)
      for (int i = 0; i < 3; i++) gpsi[i] = gg[i] / a;
    /* γ of exactly 0 or 1 says only "beyond 2h": keep φ's side of it */
    *psi = p >= T ? fmax(phi, T) : (p <= -T ? fmin(phi, -T) : p);
    return 1;
  }
  /* one flat wall or none within 2h: ψ = φ; clamped far away so that an
   * empty geometry's infinite φ cannot reach the interpolation */
  *psi = fmax(-clamp, fmin(clamp, phi));
  if (fabs(phi) > clamp) gpsi[0] = gpsi[1] = gpsi[2] = 0.0;
  return 0;
}

static int grid_shape(const double lo[3], const double hi[3], double pad, double dx, double glo[3], int n[3],
                      struct core_err *err) {
  double total = 1.0;
  for (int i = 0; i < 3; i++) {
    if (!(hi[i] >= lo[i]) || !isfinite(lo[i]) || !isfinite(hi[i]))
      return core_fail(err, CORE_ERR_INPUT, "gamma grid: bad box [%g, %g] on axis %d", lo[i], hi[i], i);
    /* Half a cell off: axis-aligned walls at lo/hi then fall midway between
     * nodes, not on them; nodes on an edge line are where the angular
     * quadrature is worst (the integrand jumps there). */
    double cells = ceil((hi[i] - lo[i] + 2.0 * pad) / dx - 1e-9) + 1.0;
    if (!(cells <= 1e6))
      return core_fail(err, CORE_ERR_MEMORY, "gamma grid: %g cells along axis %d (dx = %g m)", cells, i, dx);
    glo[i] = lo[i] - pad - 0.5 * dx;
    n[i] = (int)cells + 1;
    total *= n[i];
  }
  if (total > 1e9)
    return core_fail(err, CORE_ERR_MEMORY, "gamma grid: %.3g nodes is too many (dx = %g m)", total, dx);
  return CORE_OK;
}

/* Per node: bit 0 the kernel must be integrated (the ball within 2h is not
 * provably a half space), bit 1 the node lies deep outside (φ <= −2 dx). */
static uint8_t node_flags(const struct gamma_ctx *c, const double x[3], double dx) {
  double T = c->k->support, phi = geom_phi(c->walls, x, NULL, NULL) - c->offset;
  /* the offset surface within T is one plane where the walls within T + offset are */
  int cplx = fabs(phi) < T && geom_ball_class(c->walls, x, T + c->offset, NULL, NULL) == GEOM_BALL_COMPLEX;
  return (uint8_t)(cplx | (phi <= -2.0 * dx ? 2 : 0));
}

#define BRICK GEOM_GAMMA_BRICK /* nodes per brick and axis (geom_gamma_cache.h) */

static int popcount64(uint64_t v) {
  v = v - ((v >> 1) & 0x5555555555555555ull);
  v = (v & 0x3333333333333333ull) + ((v >> 2) & 0x3333333333333333ull);
  v = (v + (v >> 4)) & 0x0f0f0f0f0f0f0f0full;
  return (int)((v * 0x0101010101010101ull) >> 56);
}

/* Slot of node (i, j, k), or -1 if it is not stored. */
static int32_t node_slot(const struct geom_gamma *gg, int i, int j, int k) {
  size_t b = (size_t)(i / BRICK) + (size_t)gg->brick_n[0] * ((size_t)(j / BRICK) + (size_t)gg->brick_n[1] * (size_t)(k / BRICK));
  int bit = i % BRICK + BRICK * (j % BRICK) + BRICK * BRICK * (k % BRICK);
  uint64_t m = gg->brick_mask[b];
  if (!((m >> bit) & 1u)) return -1;
  return gg->brick_slot[b] + popcount64(m & ((UINT64_C(1) << bit) - 1u));
}

/* Marks the stored nodes, brick by brick, and numbers the slots. A cell is
 * "needed" if a corner is integrated and no corner lies deep outside: φ is
 * 1-Lipschitz, so a cell with a corner at φ <= −2 dx holds no point with
 * φ > −(2 − √3) dx, and particles live at φ > 0 (the wall guard); such cells
 * take the flat formulas. The corners of every needed cell are stored.
 * Returns the node flags (for fill_grid). The numbering does not depend on
 * the threads. */
static uint8_t *assign_slots(struct geom_gamma *gg, const struct gamma_ctx *c) {
  const int n0 = gg->grid_n[0], n1 = gg->grid_n[1], n2 = gg->grid_n[2];
  const size_t total = (size_t)n0 * n1 * n2, s1 = (size_t)n0, s2 = (size_t)n0 * n1;
  uint8_t *flag = core_calloc(total, 1), *need = core_calloc(total, 1); /* need: per cell, by its lowest corner */
#pragma omp parallel for schedule(dynamic)
  for (size_t id = 0; id < total; id++) {
    size_t i = id % s1, j = (id / s1) % (size_t)n1, k = id / s2;
    double x[3] = {gg->grid_lo[0] + (double)i * gg->grid_dx, gg->grid_lo[1] + (double)j * gg->grid_dx,
                   gg->grid_lo[2] + (double)k * gg->grid_dx};
    flag[id] = node_flags(c, x, gg->grid_dx);
  }
#pragma omp parallel for schedule(static)
  for (size_t id = 0; id < total; id++) {
    size_t i = id % s1, j = (id / s1) % (size_t)n1, k = id / s2;
    if (i + 1 >= (size_t)n0 || j + 1 >= (size_t)n1 || k + 1 >= (size_t)n2) continue;
    int any = 0, out = 0;
    for (int q = 0; q < 8; q++) {
      uint8_t f = flag[id + (size_t)(q & 1) + ((q >> 1) & 1) * s1 + ((q >> 2) & 1) * s2];
      any |= f & 1;
      out |= f & 2;
    }
    need[id] = (uint8_t)(any && !out);
  }
  for (int a = 0; a < 3; a++) gg->brick_n[a] = geom_gamma_bricks_along(gg->grid_n[a]);
  const size_t nb = (size_t)gg->brick_n[0] * gg->brick_n[1] * gg->brick_n[2];
  gg->brick_mask = core_calloc(nb, sizeof *gg->brick_mask);
  gg->brick_slot = core_calloc(nb, sizeof *gg->brick_slot);
#pragma omp parallel for schedule(dynamic)
  for (size_t b = 0; b < nb; b++) {
    int bi = (int)(b % (size_t)gg->brick_n[0]), bj = (int)((b / (size_t)gg->brick_n[0]) % (size_t)gg->brick_n[1]);
    int bk = (int)(b / ((size_t)gg->brick_n[0] * gg->brick_n[1]));
    uint64_t mask = 0;
    for (int bit = 0; bit < BRICK * BRICK * BRICK; bit++) {
      int i = bi * BRICK + bit % BRICK, j = bj * BRICK + (bit / BRICK) % BRICK, k = bk * BRICK + bit / (BRICK * BRICK);
      if (i >= n0 || j >= n1 || k >= n2) continue;
      int near = 0; /* a corner of a needed cell: cells (i−1..i, j−1..j, k−1..k) */
      for (int q = 0; q < 8 && !near; q++) {
        int p = i - (q & 1), r = j - ((q >> 1) & 1), t = k - ((q >> 2) & 1);
        if (p < 0 || r < 0 || t < 0) continue;
        near = need[(size_t)p + s1 * (size_t)r + s2 * (size_t)t];
      }
      if (near) mask |= UINT64_C(1) << bit;
    }
    gg->brick_mask[b] = mask;
  }
  size_t count = 0;
  for (size_t b = 0; b < nb; b++) {
    CORE_ASSERT(count < (size_t)INT32_MAX - 64);
    gg->brick_slot[b] = (int32_t)count;
    count += (size_t)popcount64(gg->brick_mask[b]);
  }
  free(need);
  gg->n_slot = count;
  gg->slot_psi = core_alloc((count ? count : 1) * sizeof *gg->slot_psi);
  gg->slot_data = core_alloc((count ? count : 1) * SLOT_F * sizeof *gg->slot_data);
  return flag;
}

/* ∇ψ at node (i, j, k): the slot's where it is stored, else the flat value
 * there (ψ = φ, node_psi); indices clamped to the grid. */
static void node_grad(const struct geom_gamma *gg, const struct gamma_ctx *c, double clamp, int i, int j, int k,
                      double g[3]) {
  i = i < 0 ? 0 : (i >= gg->grid_n[0] ? gg->grid_n[0] - 1 : i);
  j = j < 0 ? 0 : (j >= gg->grid_n[1] ? gg->grid_n[1] - 1 : j);
  k = k < 0 ? 0 : (k >= gg->grid_n[2] ? gg->grid_n[2] - 1 : k);
  const int32_t slot = node_slot(gg, i, j, k);
  if (slot >= 0) {
    const float *d = gg->slot_data + SLOT_F * (size_t)slot;
    for (int a = 0; a < 3; a++) g[a] = (double)d[a];
    return;
  }
  const double x[3] = {gg->grid_lo[0] + i * gg->grid_dx, gg->grid_lo[1] + j * gg->grid_dx,
                       gg->grid_lo[2] + k * gg->grid_dx};
  double psi, m[6];
  node_psi(c, x, 0, clamp, &psi, g, m);
}

/* Calls visit(ctx, ijk, slot) for every stored node, the bricks shared out
 * among the threads (each slot once, by one thread); returns the sum of
 * what visit returned. */
typedef size_t (*slot_visit)(void *ctx, const int ijk[3], size_t slot);
static size_t each_slot_in(const struct geom_gamma *gg, slot_visit visit, void *ctx, size_t b0, size_t b1) {
  size_t sum = 0;
#pragma omp parallel for schedule(dynamic) reduction(+ : sum)
  for (size_t b = b0; b < b1; b++) {
    uint64_t mask = gg->brick_mask[b];
    if (!mask) continue;
    int bi = (int)(b % (size_t)gg->brick_n[0]), bj = (int)((b / (size_t)gg->brick_n[0]) % (size_t)gg->brick_n[1]);
    int bk = (int)(b / ((size_t)gg->brick_n[0] * gg->brick_n[1]));
    size_t slot = (size_t)gg->brick_slot[b];
    for (int bit = 0; bit < BRICK * BRICK * BRICK; bit++) {
      if (!((mask >> bit) & 1u)) continue;
      const int ijk[3] = {bi * BRICK + bit % BRICK, bj * BRICK + (bit / BRICK) % BRICK,
                          bk * BRICK + bit / (BRICK * BRICK)};
      sum += visit(ctx, ijk, slot++);
    }
  }
  return sum;
}
static size_t bricks_of(const struct geom_gamma *gg) {
  return (size_t)gg->brick_n[0] * gg->brick_n[1] * gg->brick_n[2];
}
static size_t each_slot(const struct geom_gamma *gg, slot_visit visit, void *ctx) {
  return each_slot_in(gg, visit, ctx, 0, bricks_of(gg));
}

/* A build's progress report (struct geom_gamma_opts): the fraction of all
 * the build's grids done is (part + done) / n_part. */
struct gamma_progress {
  void (*fn)(void *ctx, double done);
  void *ctx;
  int part, n_part;
};
static void progress_report(const struct gamma_progress *pg, double done) {
  if (pg && pg->fn) pg->fn(pg->ctx, (pg->part + done) / pg->n_part);
}

/* each_slot in chunks of about equal slot counts, each parallel, reporting
 * the fraction done after each (the slots' results and the sum do not
 * depend on the chunks). */
static size_t each_slot_reporting(const struct geom_gamma *gg, slot_visit visit, void *ctx,
                                  const struct gamma_progress *pg) {
  if (!pg || !pg->fn || gg->n_slot == 0) return each_slot(gg, visit, ctx);
  const size_t nb = bricks_of(gg);
  size_t sum = 0, b0 = 0;
  for (int q = 1; q <= GEOM_GAMMA_PROGRESS_CHUNKS; q++) {
    const size_t upto = gg->n_slot * (size_t)q / GEOM_GAMMA_PROGRESS_CHUNKS; /* slots before brick b1 */
    size_t b1 = b0;
    while (b1 < nb && (size_t)gg->brick_slot[b1] < upto) b1++;
    if (q == GEOM_GAMMA_PROGRESS_CHUNKS) b1 = nb;
    sum += each_slot_in(gg, visit, ctx, b0, b1);
    b0 = b1;
    progress_report(pg, b1 < nb ? (double)gg->brick_slot[b1] / (double)gg->n_slot : 1.0);
  }
  return sum;
}

struct fill_ctx {
  struct geom_gamma *gg;
  const struct gamma_ctx *c;
  const uint8_t *cplx; /* node flags of assign_slots (fill_node only) */
  double clamp;
  int symmetric;       /* GEOM_GAMMA_SYMMETRIC, and the grid is the same on every axis */
};

/* ψ's cross derivatives at one slot, by fourth-order central differences
 * of the neighbours' ∇ψ (each the mean of the two or three estimates it
 * has): what the tricubic Hermite interpolation needs besides ψ and ∇ψ.
 * Without them (ψ_y interpolated linearly along x, and so on) ∇γ between
 * the nodes of a box edge was off by up to 1.2e-2/h at h/2, 6 % of it (a
 * deep tank then rang up from its vertical edges, docs/physics-notes.md). */
static size_t cross_node(void *ctx, const int ijk[3], size_t slot) {
  const struct fill_ctx *f = ctx;
  struct geom_gamma *gg = f->gg;
  const double dx = gg->grid_dx;
  /* g[a][s]: ∇ψ at the neighbours along axis a, s = 0..3 at −2, −1, +1, +2 nodes */
  double g[3][4][3];
  static const int step[4] = {-2, -1, 1, 2};
  for (int a = 0; a < 3; a++)
    for (int sd = 0; sd < 4; sd++) {
      int q[3] = {ijk[0], ijk[1], ijk[2]};
      q[a] += step[sd];
      node_grad(gg, f->c, f->clamp, q[0], q[1], q[2], g[a][sd]);
    }
  /* fourth-order central differences, ∂_e f ≈ (f₋₂ − 8 f₋₁ + 8 f₊₁ − f₊₂)/(12 dx) */
  double cross[4];
  static const int pa[3] = {0, 0, 1}, pb[3] = {1, 2, 2}; /* xy, xz, yz */
  for (int p = 0; p < 3; p++) {
    const int a = pa[p], e = pb[p];
    const double de = g[e][0][a] - 8.0 * g[e][1][a] + 8.0 * g[e][2][a] - g[e][3][a];
    const double da = g[a][0][e] - 8.0 * g[a][1][e] + 8.0 * g[a][2][e] - g[a][3][e];
    cross[p] = (de + da) / (24.0 * dx);
  }
  /* ψ_xyz: ∂²ψ_a/∂e∂f over the four diagonal neighbours in the (e, f) plane, for a = x, y, z */
  double xyz = 0.0;
  for (int a = 0; a < 3; a++) {
    const int e = (a + 1) % 3, ff = (a + 2) % 3;
    double sum = 0.0;
    for (int q = 0; q < 4; q++) {
      const int se = q & 1 ? 1 : -1, sf = q & 2 ? 1 : -1;
      int r[3] = {ijk[0], ijk[1], ijk[2]};
      r[e] += se;
      r[ff] += sf;
      double gr[3];
      node_grad(gg, f->c, f->clamp, r[0], r[1], r[2], gr);
      sum += se * sf * gr[a];
    }
    xyz += sum / (4.0 * dx * dx);
  }
  cross[3] = xyz / 3.0;
  float *d = gg->slot_data + SLOT_F * slot;
  for (int q = 0; q < 4; q++) d[9 + q] = (float)cross[q];
  return 0;
}

/* The flat index of node ijk in the grid (that of assign_slots' flags). */
static size_t node_id(const struct geom_gamma *gg, const int ijk[3]) {
  return (size_t)ijk[0] + (size_t)gg->grid_n[0] * ((size_t)ijk[1] + (size_t)gg->grid_n[1] * (size_t)ijk[2]);
}

/* ψ, ∇ψ and M of one stored node; 1 if its kernel was integrated. The box
 * template's corner is symmetric under permutations of the axes (its box is
 * a cube seen from one corner, its grid the same on every axis): there only
 * the nodes i <= j <= k are integrated and the others copied (copy_node),
 * a sixth of the rays, and the grid exactly as symmetric as its walls. */
static size_t integrate_node(const struct fill_ctx *f, const int ijk[3], size_t slot) {
  struct geom_gamma *gg = f->gg;
  const size_t id = node_id(gg, ijk);
  double x[3], g[3], m[6];
  for (int a = 0; a < 3; a++) x[a] = gg->grid_lo[a] + ijk[a] * gg->grid_dx;
  const size_t integrated = (size_t)node_psi(f->c, x, f->cplx[id] & 1, f->clamp, &gg->slot_psi[slot], g, m);
  float *d = gg->slot_data + SLOT_F * slot;
  for (int a = 0; a < 3; a++) d[a] = (float)g[a];
  for (int q = 0; q < 6; q++) d[3 + q] = (float)m[q];
  return integrated;
}

static int canonical(const int ijk[3]) { return ijk[0] <= ijk[1] && ijk[1] <= ijk[2]; }

/* A stored node: integrated, or in a symmetric grid left to copy_node
 * unless its indices are in canonical order. */
static size_t fill_node(void *ctx, const int ijk[3], size_t slot) {
  const struct fill_ctx *f = ctx;
  if (f->symmetric && !canonical(ijk)) return 0;
  return integrate_node(f, ijk, slot);
}

/* Index of M_ab in the slot's 6 moments (xx, yy, zz, xy, xz, yz). */
static int moment_index(int a, int b) {
  if (a == b) return a;
  return a + b + 2; /* {0,1} → 3, {0,2} → 4, {1,2} → 5 */
}

/* A node of a symmetric grid off the canonical order: its image with the
 * indices sorted holds the same ψ, and ∇ψ and M with the axes permuted (an
 * image that is not stored, where rounding made the stored set asymmetric:
 * integrated itself). */
static size_t copy_node(void *ctx, const int ijk[3], size_t slot) {
  const struct fill_ctx *f = ctx;
  if (canonical(ijk)) return 0;
  int axis[3] = {0, 1, 2}; /* canonical axis q is this node's axis axis[q] */
  for (int q = 1; q < 3; q++)
    for (int r = q; r > 0 && ijk[axis[r - 1]] > ijk[axis[r]]; r--) {
      const int t = axis[r];
      axis[r] = axis[r - 1];
      axis[r - 1] = t;
    }
  struct geom_gamma *gg = f->gg;
  const int32_t from = node_slot(gg, ijk[axis[0]], ijk[axis[1]], ijk[axis[2]]);
  if (from < 0) return integrate_node(f, ijk, slot);
  gg->slot_psi[slot] = gg->slot_psi[from];
  const float *src = gg->slot_data + SLOT_F * (size_t)from;
  float *d = gg->slot_data + SLOT_F * slot;
  for (int q = 0; q < 3; q++) d[axis[q]] = src[q];
  for (int q = 0; q < 3; q++)
    for (int r = q; r < 3; r++) d[3 + moment_index(axis[q], axis[r])] = src[3 + moment_index(q, r)];
  const size_t id = node_id(gg, ijk);
  return (size_t)(f->cplx[id] & 1);
}

/* Every stored node's ψ, ∇ψ and M (symmetric: the canonical ones, then the
 * copies), then (from those) their cross derivatives. */
static void fill_grid(struct geom_gamma *gg, const struct gamma_ctx *c, int symmetric,
                      const struct gamma_progress *pg) {
  uint8_t *cplx = assign_slots(gg, c);
  symmetric = symmetric && gg->grid_n[0] == gg->grid_n[1] && gg->grid_n[1] == gg->grid_n[2] &&
              gg->grid_lo[0] == gg->grid_lo[1] && gg->grid_lo[1] == gg->grid_lo[2];
  struct fill_ctx f = {gg, c, cplx, c->k->support + 2.0 * sqrt(3.0) * gg->grid_dx, symmetric};
  gg->n_residual_nodes = each_slot_reporting(gg, fill_node, &f, pg); /* the integration: nearly all the time */
  if (symmetric) gg->n_residual_nodes += each_slot(gg, copy_node, &f);
  free(cplx);
  each_slot(gg, cross_node, &f);
}

static int build_parts(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                       const double lo[3], const double hi[3], double offset, int flags, const char *cache,
                       const struct gamma_progress *pg, struct core_err *err);

/* ------------------------------------------------------- box template */

/* The template's sizes for kernel support T, spacing dx and offset: the
 * reach R = T + offset of a face into the domain's kernel, the clamp
 * C = R + 3 dx (a face at distance >= C is out of reach of every node of
 * the cell the point lies in), and the shortest side a box may have,
 * C + R + 2 dx (a point within C of one face is then beyond R + 2 dx of
 * the opposite one). */
struct box_dims {
  double reach, clamp, side_min;
};
/* The template's spacing: the finer of the grid's and GAMMA_TEMPLATE_DX_PER_SUPPORT. */
static double template_dx(double support, double grid_dx) {
  return fmin(grid_dx, GAMMA_TEMPLATE_DX_PER_SUPPORT * support);
}
static struct box_dims box_dims(double support, double grid_dx, double offset) {
  struct box_dims d;
  const double dx = template_dx(support, grid_dx);
  d.reach = support + offset;
  d.clamp = d.reach + 3.0 * dx;
  d.side_min = d.clamp + d.reach + 2.0 * dx;
  return d;
}

static double box_nodes(const double lo[3], const double hi[3], double pad, double dx);

/* The one object of walls that is not empty (an intersection of nothing:
 * a gate the run has removed, sim.c), or -1 if there are several or none. */
static int only_object(const struct geom *walls) {
  int found = -1;
  for (int o = 0; o < walls->n_obj; o++) {
    const struct geom_node *n = &walls->node[walls->root[o]];
    if (n->kind == GEOM_INTERSECTION && n->n_children == 0) continue;
    if (found >= 0) return -1;
    found = o;
  }
  return found;
}

int geom_gamma_box_template(const struct geom *walls, double support, double grid_dx, double offset,
                            double *nodes) {
  const int o = only_object(walls);
  if (!(grid_dx > 0.0) || o < 0 || !geom_motion_one_body(walls)) return 0;
  const struct geom_node *n = &walls->node[walls->root[o]];
  if (n->kind != GEOM_BOX || n->outside) return 0;
  const struct box_dims d = box_dims(support, grid_dx, offset);
  for (int i = 0; i < 3; i++)
    if (!(fabs(n->b[i] - n->a[i]) >= d.side_min)) return 0;
  if (nodes) {
    const double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {d.clamp, d.clamp, d.clamp};
    *nodes = box_nodes(lo, hi, support, template_dx(support, grid_dx));
  }
  return 1;
}

int geom_gamma_template_pays(const struct geom *walls, double support, double grid_dx, double offset,
                             const double lo[3], const double hi[3], double *nodes) {
  double n;
  if (!geom_gamma_box_template(walls, support, grid_dx, offset, &n) || !(n < box_nodes(lo, hi, support, grid_dx)))
    return 0;
  if (nodes) *nodes = n;
  return 1;
}

/* The template of the box that is walls' one object: the grid of the
 * corner at the origin of the box [0, L]^3 (L so large that its far faces
 * stay out of reach of every node), over [0, C]^3 padded as any grid. */
static int build_box_template(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k,
                              double grid_dx, double offset, struct core_err *err) {
  const struct geom_node *n = &walls->node[walls->root[only_object(walls)]];
  const struct box_dims d = box_dims(k->support, grid_dx, offset);
  const double tdx = template_dx(k->support, grid_dx);
  memcpy(gg->box_rot, n->rot, sizeof gg->box_rot);
  memcpy(gg->box_trans, n->trans, sizeof gg->box_trans);
  for (int i = 0; i < 3; i++) {
    gg->box_lo[i] = fmin(n->a[i], n->b[i]);
    gg->box_hi[i] = fmax(n->a[i], n->b[i]);
  }
  gg->box_clamp = d.clamp;
  gg->corner_walls = core_alloc(sizeof *gg->corner_walls);
  geom_init(gg->corner_walls);
  struct geom_node c = geom_node_make(GEOM_BOX);
  const double L = d.clamp + k->support + d.reach + 4.0 * tdx;
  c.a[0] = c.a[1] = c.a[2] = 0.0;
  c.b[0] = c.b[1] = c.b[2] = L;
  geom_add_object(gg->corner_walls, geom_add_node(gg->corner_walls, &c), "box corner");
  gg->corner = core_alloc(sizeof *gg->corner);
  const double lo[3] = {0.0, 0.0, 0.0}, hi[3] = {d.clamp, d.clamp, d.clamp};
  int rc = geom_gamma_build_flags(gg->corner, gg->corner_walls, k, tdx, lo, hi, offset,
                                  GEOM_GAMMA_NO_TEMPLATE | GEOM_GAMMA_SYMMETRIC, err);
  gg->n_residual_nodes = gg->corner->n_residual_nodes;
  return rc;
}

int geom_gamma_build(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                     const double lo[3], const double hi[3], struct core_err *err) {
  return geom_gamma_build_offset(gg, walls, k, grid_dx, lo, hi, 0.0, err);
}

int geom_gamma_build_offset(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                            const double lo[3], const double hi[3], double offset, struct core_err *err) {
  return geom_gamma_build_flags(gg, walls, k, grid_dx, lo, hi, offset, 0, err);
}

int geom_gamma_build_flags(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                           const double lo[3], const double hi[3], double offset, int flags, struct core_err *err) {
  const struct geom_gamma_opts o = {flags, NULL, NULL, NULL};
  return geom_gamma_build_opts(gg, walls, k, grid_dx, lo, hi, offset, &o, err);
}

/* The general grid's ψ, ∇ψ, M and cross derivatives at its slots (its
 * layout and kernel already set): integrated node by node. */
static void integrate_grid(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double offset,
                           int flags, const struct gamma_progress *pg) {
  struct gamma_ctx c;
  memset(&c, 0, sizeof c);
  c.walls = walls;
  c.k = k;
  c.offset = offset;
  c.step_min = 0.125 * k->h;
  c.tol_t = 1e-10 * k->h;
  c.a0 = kernel_halfspace_deriv(k, 0.0);
  struct gamma_dirs dirs;
  gamma_dirs_make(&dirs, GAMMA_N_DIR, GAMMA_N_FINE);
  c.dir = dirs.coarse;
  c.n_dir = GAMMA_N_DIR;
  c.fine = dirs.fine;
  c.cell = dirs.cell;
  c.neigh = dirs.neigh;
  c.n_fine = GAMMA_N_FINE;
  radial_tables(&c);
  fill_grid(gg, &c, (flags & GEOM_GAMMA_SYMMETRIC) != 0, pg);
  gamma_dirs_free(&dirs);
  free(c.m);
}

/* The general grid, read from "<cache>.<key>.gamma" where that holds it,
 * else integrated (and written there); cache NULL: integrated. */
static void general_grid(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double offset,
                         int flags, const char *cache, const struct gamma_progress *pg) {
  if (!cache) {
    integrate_grid(gg, walls, k, offset, flags, pg);
    return;
  }
  const struct geom_gamma_quadrature q = {GAMMA_N_DIR, GAMMA_N_FINE, GAMMA_N_NEIGH, GAMMA_TABLE_N, SLOT_F, BRICK,
                                          GAMMA_KINK_COS, GAMMA_EXCESS_ZERO};
  const uint64_t key = geom_gamma_cache_key(gg, walls, flags, &q);
  char path[GEOM_PATH_LEN + 32], why[200] = "";
  snprintf(path, sizeof path, "%s.%016llx.gamma", cache, (unsigned long long)key);
  const int got = geom_gamma_cache_read(path, key, gg, why, sizeof why);
  if (got == 0) {
    gg->cache_read = 1;
    snprintf(gg->cache_note, sizeof gg->cache_note, "read from %s", path);
    progress_report(pg, 1.0);
    return;
  }
  integrate_grid(gg, walls, k, offset, flags, pg);
  char old[240] = "", werr[200] = "";
  if (got < 0) snprintf(old, sizeof old, "the cache was %s: rebuilt; ", why);
  if (geom_gamma_cache_write(path, key, gg, werr, sizeof werr) == 0) {
    gg->cache_written = 1;
    snprintf(gg->cache_note, sizeof gg->cache_note, "%scache written to %s", old, path);
  } else {
    gg->cache_failed = 1;
    snprintf(gg->cache_note, sizeof gg->cache_note, "%scache not written to %s: %s", old, path, werr);
  }
}

/* The build of one body's walls (pg: its share of the progress). */
static int build_body(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                      const double lo[3], const double hi[3], double offset, int flags, const char *cache,
                      const struct gamma_progress *pg, struct core_err *err) {
  double t0 = core_time();
  memset(gg, 0, sizeof *gg);
  gg->offset = offset;
  if (!geom_motion_one_body(walls)) return build_parts(gg, walls, k, grid_dx, lo, hi, offset, flags, cache, pg, err);
  gg->moving = geom_motion_any(walls);
  gg->body = geom_motion_body(walls);
  /* the body frame is the world at t = 0: build there */
  struct geom at_rest = *walls;
  at_rest.motion = NULL;
  at_rest.pose = NULL;
  walls = &at_rest;
  gg->kern = *k;
  build_table(gg);
  if (grid_dx > 0.0 && !(flags & GEOM_GAMMA_NO_TEMPLATE) &&
      ((flags & GEOM_GAMMA_TEMPLATE) ? geom_gamma_box_template(walls, k->support, grid_dx, offset, NULL)
                                     : geom_gamma_template_pays(walls, k->support, grid_dx, offset, lo, hi, NULL))) {
    double glo[3];
    int n[3];
    int rc = grid_shape(lo, hi, k->support, grid_dx, glo, n, err); /* the box asked for is checked all the same */
    if (rc != CORE_OK && rc != CORE_ERR_MEMORY) {
      geom_gamma_free(gg);
      return rc;
    }
    rc = build_box_template(gg, walls, k, grid_dx, offset, err);
    if (rc != CORE_OK) geom_gamma_free(gg);
    gg->build_seconds = core_time() - t0;
    return rc;
  }
  if (grid_dx > 0.0) {
    double glo[3];
    int n[3];
    int rc = grid_shape(lo, hi, k->support, grid_dx, glo, n, err);
    if (rc != CORE_OK) {
      geom_gamma_free(gg);
      return rc;
    }
    memcpy(gg->grid_lo, glo, sizeof glo);
    memcpy(gg->grid_n, n, sizeof n);
    gg->grid_dx = grid_dx;
    gg->has_residual = 1;
    general_grid(gg, walls, k, offset, flags, cache, pg);
  }
  gg->build_seconds = core_time() - t0;
  return CORE_OK;
}

const char *geom_gamma_origin(const struct geom_gamma *gg) {
  const int built = gg->cache_written + gg->cache_failed;
  return !gg->cache_read ? "built" : built ? "built and read from the cache" : "read from the cache";
}

int geom_gamma_build_opts(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                          const double lo[3], const double hi[3], double offset, const struct geom_gamma_opts *o,
                          struct core_err *err) {
  const struct geom_gamma_opts none = {0, NULL, NULL, NULL};
  if (!o) o = &none;
  const struct gamma_progress pg = {o->progress, o->progress_ctx, 0, 1};
  return build_body(gg, walls, k, grid_dx, lo, hi, offset, o->flags, o->cache_prefix, &pg, err);
}

/* The objects grouped by body (the same motion; the static ones together):
 * body i holds part_obj[start[i] .. start[i+1]) (arrays of n_obj and
 * n_obj + 2 ints); returns the number of bodies. */
static int group_bodies(const struct geom *walls, int *part_obj, int *start) {
  const int nw = walls->n_obj;
  int *body_of = core_alloc((size_t)nw * sizeof(int) + 1);
  for (int o = 0; o < nw; o++) { /* the first object with the same motion names the body */
    body_of[o] = o;
    for (int q = 0; q < o; q++)
      if (geom_motion_same(walls, o, q)) {
        body_of[o] = body_of[q];
        break;
      }
  }
  int n = 0, filled = 0;
  for (int o = 0; o < nw; o++) {
    if (body_of[o] != o) continue;
    start[n++] = filled;
    for (int q = o; q < nw; q++)
      if (body_of[q] == o) part_obj[filled++] = q;
  }
  start[n] = filled;
  free(body_of);
  return n;
}

/* One body alone: its m objects only (the node arrays are shared, read only). */
struct body_walls {
  struct geom g;
  int *roots;
  struct geom_motion *motion;
  struct geom_pose *pose;
};
static void body_walls_make(const struct geom *walls, const int *objs, int m, struct body_walls *b) {
  b->g = *walls;
  b->roots = core_alloc((size_t)m * sizeof(int));
  b->motion = core_alloc((size_t)m * sizeof *b->motion);
  b->pose = core_alloc((size_t)m * sizeof *b->pose);
  for (int j = 0; j < m; j++) {
    b->roots[j] = walls->root[objs[j]];
    b->motion[j] = walls->motion[objs[j]];
    b->pose[j] = walls->pose[objs[j]];
  }
  b->g.root = b->roots;
  b->g.n_obj = m;
  b->g.motion = b->motion;
  b->g.pose = b->pose;
}
static void body_walls_free(struct body_walls *b) {
  free(b->roots);
  free(b->motion);
  free(b->pose);
}

/* A body's cache outcome, added to the whole structure's (the note: the
 * bodies' notes one after the other). */
static void note_part(struct geom_gamma *gg, const struct geom_gamma *part) {
  gg->cache_read += part->cache_read;
  gg->cache_written += part->cache_written;
  gg->cache_failed += part->cache_failed;
  if (!part->cache_note[0]) return;
  const size_t used = strlen(gg->cache_note);
  snprintf(gg->cache_note + used, sizeof gg->cache_note - used, "%s%s", used ? "; " : "", part->cache_note);
}

/* Walls with different motions: one γ structure per body, each built alone
 * at t = 0. The body's grid covers [lo, hi] swept back over its motion's
 * travel (a body leaving the domain box still has its walls sampled where
 * particles are). */
static int build_parts(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                       const double lo[3], const double hi[3], double offset, int flags, const char *cache,
                       const struct gamma_progress *pg, struct core_err *err) {
  const double t0 = core_time();
  gg->part_obj = core_alloc((size_t)walls->n_obj * sizeof(int));
  gg->part_obj_start = core_calloc((size_t)walls->n_obj + 2, sizeof(int));
  const int n = group_bodies(walls, gg->part_obj, gg->part_obj_start);
  gg->n_part = n;
  gg->part = core_calloc((size_t)n, sizeof *gg->part);
  gg->kern = *k;
  build_table(gg);
  int rc = CORE_OK;
  for (int i = 0; i < n && rc == CORE_OK; i++) {
    const int *objs = gg->part_obj + gg->part_obj_start[i];
    struct body_walls b;
    body_walls_make(walls, objs, gg->part_obj_start[i + 1] - gg->part_obj_start[i], &b);
    double blo[3], bhi[3];
    geom_motion_reach(&b.g, lo, hi, blo, bhi);
    const struct gamma_progress part = {pg->fn, pg->ctx, i, n};
    rc = build_body(&gg->part[i], &b.g, k, grid_dx, blo, bhi, offset, flags, cache, &part, err);
    if (rc == CORE_OK && gg->part[i].moving) gg->part[i].body = objs[gg->part[i].body];
    gg->n_residual_nodes += gg->part[i].n_residual_nodes;
    note_part(gg, &gg->part[i]);
    body_walls_free(&b);
  }
  gg->build_seconds = core_time() - t0;
  return rc;
}

/* Nodes of a grid over [lo, hi] padded by `pad` (grid_shape's count). */
static double box_nodes(const double lo[3], const double hi[3], double pad, double dx) {
  double total = 1.0;
  for (int i = 0; i < 3; i++) total *= ceil((hi[i] - lo[i] + 2.0 * pad) / dx - 1e-9) + 2.0;
  return total;
}

double geom_gamma_grid_nodes(const struct geom *walls, double support, double grid_dx, const double lo[3],
                             const double hi[3]) {
  if (!(grid_dx > 0.0)) return 0.0;
  double template_nodes;
  if (geom_gamma_template_pays(walls, support, grid_dx, 0.0, lo, hi, &template_nodes)) return template_nodes;
  if (geom_motion_one_body(walls)) return box_nodes(lo, hi, support, grid_dx);
  int *part_obj = core_alloc((size_t)walls->n_obj * sizeof(int));
  int *start = core_calloc((size_t)walls->n_obj + 2, sizeof(int));
  const int n = group_bodies(walls, part_obj, start);
  double nodes = 0.0;
  for (int i = 0; i < n; i++) {
    struct body_walls b;
    body_walls_make(walls, part_obj + start[i], start[i + 1] - start[i], &b);
    double blo[3], bhi[3];
    geom_motion_reach(&b.g, lo, hi, blo, bhi);
    double part_template;
    nodes += geom_gamma_template_pays(&b.g, support, grid_dx, 0.0, blo, bhi, &part_template)
                 ? part_template
                 : box_nodes(blo, bhi, support, grid_dx);
    body_walls_free(&b);
  }
  free(part_obj);
  free(start);
  return nodes;
}

void geom_gamma_free(struct geom_gamma *gg) {
  for (int i = 0; i < gg->n_part; i++) geom_gamma_free(&gg->part[i]);
  if (gg->corner) geom_gamma_free(gg->corner);
  free(gg->corner);
  if (gg->corner_walls) geom_free(gg->corner_walls);
  free(gg->corner_walls);
  gg->corner = NULL;
  gg->corner_walls = NULL;
  free(gg->part);
  free(gg->part_obj);
  free(gg->part_obj_start);
  free(gg->table);
  free(gg->table_deriv);
  free(gg->brick_mask);
  free(gg->brick_slot);
  free(gg->slot_psi);
  free(gg->slot_data);
  gg->brick_mask = NULL;
  gg->brick_slot = NULL;
  gg->slot_psi = NULL;
  gg->slot_data = NULL;
  gg->n_slot = 0;
  gg->table = gg->table_deriv = NULL;
  gg->has_residual = 0;
}

/* --------------------------------------------------------------- sample */

/* Cell of x (its lowest corner) and the fractions in it; 0 if x is outside
 * the grid. */
static int grid_cell(const struct geom_gamma *gg, const double x[3], int cell[3], double f[3]) {
  for (int a = 0; a < 3; a++) {
    double s = (x[a] - gg->grid_lo[a]) / gg->grid_dx;
    if (!(s >= 0.0 && s <= gg->grid_n[a] - 1)) return 0;
    int i = (int)s;
    if (i > gg->grid_n[a] - 2) i = gg->grid_n[a] - 2;
    f[a] = s - i;
    cell[a] = i;
  }
  return 1;
}

/* The slots of the cell's eight corners (corner c at offset (c & 1, c >> 1 &
 * 1, c >> 2 & 1)); 0 if any corner is not stored. */
static int cell_slots(const struct geom_gamma *gg, const int cell[3], int32_t slot[8]) {
  for (int c = 0; c < 8; c++) {
    slot[c] = node_slot(gg, cell[0] + (c & 1), cell[1] + ((c >> 1) & 1), cell[2] + ((c >> 2) & 1));
    if (slot[c] < 0) return 0;
  }
  return 1;
}

/* 1-D cubic Hermite basis on [0, 1]: the weights of the value at either
 * end (b[0], b[1]) and of the slope times the cell (b[2], b[3]), and their
 * derivatives in u. */
static void hermite_basis(double u, double b[4], double db[4]) {
  const double u2 = u * u, u3 = u2 * u;
  b[0] = 2.0 * u3 - 3.0 * u2 + 1.0;
  b[1] = -2.0 * u3 + 3.0 * u2;
  b[2] = u3 - 2.0 * u2 + u;
  b[3] = u3 - u2;
  db[0] = 6.0 * u2 - 6.0 * u;
  db[1] = -6.0 * u2 + 6.0 * u;
  db[2] = 3.0 * u2 - 4.0 * u + 1.0;
  db[3] = 3.0 * u2 - 2.0 * u;
}

/* ψ and ∇ψ by tricubic Hermite interpolation from the corners' ψ, ∇ψ and
 * cross derivatives (struct geom_gamma, cross_node): the tensor product of
 * the 1-D cubic Hermite, exact for every polynomial of degree <= 3 in each
 * coordinate, C1 across cells. */
static double psi_eval(const struct geom_gamma *gg, const int32_t slot[8], const double f[3], double grad[3]) {
  const double dx = gg->grid_dx, dx2 = dx * dx;
  double bas[3][4], dbas[3][4];
  for (int a = 0; a < 3; a++) hermite_basis(f[a], bas[a], dbas[a]);
  double val = 0.0, dt[3] = {0.0, 0.0, 0.0};
  for (int c = 0; c < 8; c++) {
    const float *d = gg->slot_data + SLOT_F * (size_t)slot[c];
    /* the corner's data by derivative mask m (bit a: ∂/∂x_a), scaled to the cell */
    const double D[8] = {gg->slot_psi[slot[c]], d[0] * dx, d[1] * dx, d[9] * dx2,
                         d[2] * dx,             d[10] * dx2, d[11] * dx2, d[12] * dx2 * dx};
    const int s[3] = {c & 1, (c >> 1) & 1, (c >> 2) & 1};
    for (int m = 0; m < 8; m++) {
      double w = 1.0, wd[3] = {1.0, 1.0, 1.0};
      for (int a = 0; a < 3; a++) {
        const int k = ((m >> a) & 1) ? 2 + s[a] : s[a];
        w *= bas[a][k];
        for (int e = 0; e < 3; e++) wd[e] *= e == a ? dbas[a][k] : bas[a][k];
      }
      val += w * D[m];
      for (int e = 0; e < 3; e++) dt[e] += wd[e] * D[m];
    }
  }
  for (int a = 0; a < 3; a++) grad[a] = dt[a] / dx;
  return val;
}

/* Trilinear wall moment from the eight corners' slots. */
static void moment_eval(const struct geom_gamma *gg, const int32_t slot[8], const double f[3], double m[6]) {
  for (int q = 0; q < 6; q++) m[q] = 0.0;
  for (int c = 0; c < 8; c++) {
    const float *d = gg->slot_data + SLOT_F * (size_t)slot[c] + 3;
    double w = ((c & 1) ? f[0] : 1.0 - f[0]) * ((c & 2) ? f[1] : 1.0 - f[1]) * ((c & 4) ? f[2] : 1.0 - f[2]);
    for (int q = 0; q < 6; q++) m[q] += w * (double)d[q];
  }
}

/* Body-frame symmetric tensor (xx yy zz xy xz yz) turned into the world: R M Rᵀ. */
static void moment_to_world(const double r[9], double m[6]) {
  const double a[9] = {m[0], m[3], m[4], m[3], m[1], m[5], m[4], m[5], m[2]};
  double ra[9], w[9];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) ra[3 * i + j] = r[3 * i] * a[j] + r[3 * i + 1] * a[3 + j] + r[3 * i + 2] * a[6 + j];
  for (int i = 0; i < 3; i++)
    for (int j = 0; j < 3; j++) w[3 * i + j] = ra[3 * i] * r[3 * j] + ra[3 * i + 1] * r[3 * j + 1] + ra[3 * i + 2] * r[3 * j + 2];
  m[0] = w[0], m[1] = w[4], m[2] = w[8], m[3] = w[1], m[4] = w[2], m[5] = w[5];
}

/* φ, n and the nearest object of the objects objs[0..n) of walls at x (all
 * of them when objs is NULL); the wall index is the original one. */
static double subset_phi(const struct geom *walls, const int *objs, int n_objs, const double x[3], double n[3],
                         int *which) {
  if (!objs) return geom_phi(walls, x, n, which);
  double best = HUGE_VAL, g[3];
  *which = -1;
  n[0] = n[1] = 0.0, n[2] = 1.0;
  for (int i = 0; i < n_objs; i++) {
    const double v = geom_phi_object(walls, objs[i], x, g);
    if (v < best || *which < 0) {
      best = v;
      *which = objs[i];
      memcpy(n, g, 3 * sizeof(double));
    }
  }
  return best;
}

static void sample_static(const struct geom_gamma *gg, const struct geom *walls, const int *objs, int n_objs,
                          const double x[3], struct geom_wall_sample *out);
static void sample_grid(const struct geom_gamma *gg, const double x[3], struct geom_wall_sample *out);

/* One body's sample (all walls, or the objects of one part): a moving body is
 * sampled at the body-frame point and its vectors and M turned back. */
static void sample_body(const struct geom_gamma *gg, const struct geom *walls, const int *objs, int n_objs,
                        const double x[3], struct geom_wall_sample *out) {
  if (!gg->moving || !geom_motion_any(walls)) {
    sample_static(gg, walls, objs, n_objs, x, out);
    for (int k = 0; k < 3; k++) out->wall_vel[k] = out->wall_acc[k] = 0.0;
    return;
  }
  double xb[3];
  const int b = gg->body;
  geom_motion_to_body(walls, b, x, xb);
  struct geom at_rest = *walls;
  at_rest.motion = NULL;
  at_rest.pose = NULL;
  sample_static(gg, &at_rest, objs, n_objs, xb, out);
  geom_motion_to_world(walls, b, out->n);
  geom_motion_to_world(walls, b, out->grad_gamma);
  moment_to_world(walls->pose[b].rot, out->moment);
  /* at the nearest wall point (at the particle where no wall is in reach) */
  const double d = out->phi < gg->kern.support ? out->phi : 0.0;
  const double y[3] = {x[0] - d * out->n[0], x[1] - d * out->n[1], x[2] - d * out->n[2]};
  geom_motion_velocity(walls, out->wall, y, out->wall_vel);
  geom_motion_acceleration(walls, out->wall, y, out->wall_acc);
}

void geom_gamma_sample(const struct geom_gamma *gg, const struct geom *walls, const double x[3],
                       struct geom_wall_sample *out) {
  if (gg->n_part == 0) {
    sample_body(gg, walls, NULL, 0, x, out);
    return;
  }
  /* bodies with different motions: the walls' shares of the kernel add up,
   * 1 − γ = Σ (1 − γ_b), ∇γ = Σ ∇γ_b, M = Σ M_b; φ, n and the wall's motion
   * are the nearest body's. Exact while the bodies' walls are not both
   * within one kernel of a point (where a gate meets the floor, the corner
   * between them is counted twice until the gate has lifted by 2h). */
  struct geom_wall_sample nearest;
  double share = 0.0, grad[3] = {0.0, 0.0, 0.0}, moment[6] = {0.0, 0.0, 0.0, 0.0, 0.0, 0.0};
  for (int i = 0; i < gg->n_part; i++) {
    struct geom_wall_sample s;
    const int *objs = gg->part_obj + gg->part_obj_start[i];
    sample_body(&gg->part[i], walls, objs, gg->part_obj_start[i + 1] - gg->part_obj_start[i], x, &s);
    if (i == 0 || s.phi < nearest.phi) nearest = s;
    for (int k = 0; k < 3; k++) grad[k] += s.grad_gamma[k];
    for (int q = 0; q < 6; q++) moment[q] += s.moment[q];
    share += 1.0 - s.gamma;
  }
  *out = nearest;
  memcpy(out->grad_gamma, grad, sizeof grad);
  memcpy(out->moment, moment, sizeof moment);
  out->gamma = fmax(1.0 - share, 0.0);
}

/* γ, ∇γ and M of the box template (struct geom_gamma) at x (body frame):
 * the corner's sample at the distances to the nearer face along each of the
 * box's axes, turned back by the faces' orientations and the placement. An
 * axis whose faces are both beyond the clamp contributes nothing (its
 * components are zero: exactly what the corner's grid approximates there). */
static void sample_box_template(const struct geom_gamma *gg, const double x[3], struct geom_wall_sample *out) {
  double d[3], local[3], c[3], s[3];
  vec3_sub(x, gg->box_trans, d);
  mat3_tmul(gg->box_rot, d, local);
  for (int i = 0; i < 3; i++) {
    const double dlo = local[i] - gg->box_lo[i], dhi = gg->box_hi[i] - local[i];
    const double near = dlo <= dhi ? dlo : dhi;
    s[i] = near >= gg->box_clamp ? 0.0 : dlo <= dhi ? 1.0 : -1.0;
    c[i] = fmin(near, gg->box_clamp);
  }
  /* the corner's φ straight from its one box (in its own frame: the same
   * numbers as a walk through corner_walls, without the walk) */
  const struct geom_node *box = &gg->corner_walls->node[gg->corner_walls->root[0]];
  struct geom_wall_sample cs;
  cs.phi = geom_box_phi(box->a, box->b, c, cs.n);
  cs.wall = 0;
  sample_grid(gg->corner, c, &cs);
  out->gamma = cs.gamma;
  const double gl[3] = {s[0] * cs.grad_gamma[0], s[1] * cs.grad_gamma[1], s[2] * cs.grad_gamma[2]};
  mat3_mul(gg->box_rot, gl, out->grad_gamma);
  /* M_ij = s_i s_j M_ij in the box's frame (xx yy zz xy xz yz), then R M Rᵀ */
  const double *m = cs.moment;
  double ml[6] = {s[0] * s[0] * m[0], s[1] * s[1] * m[1], s[2] * s[2] * m[2],
                  s[0] * s[1] * m[3], s[0] * s[2] * m[4], s[1] * s[2] * m[5]};
  moment_to_world(gg->box_rot, ml);
  memcpy(out->moment, ml, sizeof ml);
}

static void sample_static(const struct geom_gamma *gg, const struct geom *walls, const int *objs, int n_objs,
                          const double x[3], struct geom_wall_sample *out) {
  out->phi = subset_phi(walls, objs, n_objs, x, out->n, &out->wall);
  sample_grid(gg, x, out);
}

/* γ, ∇γ and M at x from gg, with the walls' φ, normal and nearest wall at x
 * already in out. */
static void sample_grid(const struct geom_gamma *gg, const double x[3], struct geom_wall_sample *out) {
  const double phi = out->phi - gg->offset; /* to the domain's own boundary */
  const double grid_dx = gg->corner ? gg->corner->grid_dx : gg->has_residual ? gg->grid_dx : 0.0;
  const double margin = 1.7320508075688772 * grid_dx;
  if (phi >= gg->kern.support + margin) { /* the bulk: no wall within reach */
    out->gamma = 1.0;
    out->grad_gamma[0] = out->grad_gamma[1] = out->grad_gamma[2] = 0.0;
    for (int q = 0; q < 6; q++) out->moment[q] = 0.0;
    return;
  }
  if (gg->corner) {
    sample_box_template(gg, x, out);
    return;
  }
  double psi = phi, gpsi[3] = {out->n[0], out->n[1], out->n[2]}, f[3], dg;
  int cell[3];
  int32_t slot[8];
  /* the grid only where the cell touches an integrated node; elsewhere the
   * flat formulas at the point are exact */
  int stored = gg->has_residual && grid_cell(gg, x, cell, f) && cell_slots(gg, cell, slot);
  if (stored) psi = psi_eval(gg, slot, f, gpsi);
  out->gamma = gamma_flat(gg, psi, &dg);
  for (int i = 0; i < 3; i++) out->grad_gamma[i] = dg * gpsi[i];
  if (stored) {
    moment_eval(gg, slot, f, out->moment);
  } else {
    const double T = gg->kern.support;
    moment_flat(&gg->kern, fmax(-T, fmin(T, phi)), out->n, out->moment);
  }
}

size_t geom_gamma_bytes(const struct geom_gamma *gg) {
  size_t b = sizeof *gg + 2 * (size_t)gg->n_table * sizeof(double);
  for (int i = 0; i < gg->n_part; i++) b += geom_gamma_bytes(&gg->part[i]);
  if (gg->corner) b += geom_gamma_bytes(gg->corner) + sizeof *gg->corner_walls + sizeof(struct geom_node);
  if (gg->has_residual)
    b += (size_t)gg->brick_n[0] * (size_t)gg->brick_n[1] * (size_t)gg->brick_n[2] *
             (sizeof *gg->brick_mask + sizeof *gg->brick_slot) +
         gg->n_slot * (sizeof *gg->slot_psi + SLOT_F * sizeof *gg->slot_data);
  return b;
}
