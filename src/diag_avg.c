/* diag_avg: accumulating time averages over grid cells or line bins (see
 * diag_avg.h for what is deposited and how). */
#include "diag_avg.h"

#include <math.h>
#include <omp.h>
#include <stdlib.h>
#include <string.h>

/* Quantities deposited per particle: grains fill the first 5 (volume, mass,
 * momentum), liquid particles all 6 of theirs (own volume, space share, mass,
 * momentum). */
#define AVG_MAX_Q 6

static const double PI = 3.14159265358979323846;

struct avg_target {
  int nq;
  double *dst[AVG_MAX_Q];
  double *count; /* centres, or NULL */
};

static void targets(struct diag_avg *a, struct avg_target *grains, struct avg_target *liquid) {
  *grains = (struct avg_target){5, {a->solid_vol, a->solid_mass, a->solid_mom[0], a->solid_mom[1], a->solid_mom[2]},
                                a->grains};
  *liquid = (struct avg_target){6,
                                {a->liquid_vol, a->wet_vol, a->liquid_mass, a->liquid_mom[0], a->liquid_mom[1],
                                 a->liquid_mom[2]},
                                NULL};
}

/* Every per-bin array, in one fixed order (allocation, reset, free). */
#define AVG_N_ARRAYS 12
static void arrays(struct diag_avg *a, double **out[AVG_N_ARRAYS]) {
  double **list[AVG_N_ARRAYS] = {&a->solid_vol,     &a->solid_mass,    &a->solid_mom[0],  &a->solid_mom[1],
                                 &a->solid_mom[2],  &a->grains,        &a->liquid_vol,    &a->wet_vol,
                                 &a->liquid_mass,   &a->liquid_mom[0], &a->liquid_mom[1], &a->liquid_mom[2]};
  memcpy(out, list, sizeof list);
}

static void unit(const double v[3], double out[3]) {
  const double n = vec3_norm(v);
  for (int k = 0; k < 3; k++) out[k] = v[k] / n;
}

/* Line: tangent u, and for a slab the across direction b (its part normal
 * to u) and the width direction w = u × b. */
static int line_frame(struct diag_avg *a, struct core_err *err) {
  const struct diag_avg_params *p = &a->par;
  double d[3];
  vec3_sub(p->to, p->from, d);
  a->length = vec3_norm(d);
  if (!(a->length > 0) || p->points < 1 || !(p->width > 0))
    return core_fail(err, CORE_ERR_INPUT, "probe %s: a line needs from != to, points >= 1 and width > 0", p->name);
  unit(d, a->u);
  const double an = vec3_norm(p->across);
  a->n[0] = p->points, a->n[1] = a->n[2] = 1;
  const double bin_len = a->length / p->points;
  if (an == 0) {
    a->bin_volume = bin_len * PI * 0.25 * p->width * p->width;
    return CORE_OK;
  }
  const double along = vec3_dot(p->across, a->u);
  double b[3] = {p->across[0] - along * a->u[0], p->across[1] - along * a->u[1], p->across[2] - along * a->u[2]};
  if (!(vec3_norm(b) > 1e-9 * an) || !(p->thickness > 0))
    return core_fail(err, CORE_ERR_INPUT, "probe %s: a slab needs `across` not parallel to the line and thickness > 0",
                     p->name);
  unit(b, a->b);
  vec3_cross(a->u, a->b, a->w);
  a->bin_volume = bin_len * p->width * p->thickness;
  return CORE_OK;
}

static int grid_frame(struct diag_avg *a, struct core_err *err) {
  const struct diag_avg_params *p = &a->par;
  a->bin_volume = 1.0;
  for (int k = 0; k < 3; k++) {
    if (!(p->lo[k] < p->hi[k]) || p->cells[k] < 1)
      return core_fail(err, CORE_ERR_INPUT, "probe %s: a grid needs min < max and cells >= 1 on every axis", p->name);
    a->n[k] = p->cells[k];
    a->bin_volume *= (p->hi[k] - p->lo[k]) / p->cells[k];
  }
  return CORE_OK;
}

int diag_avg_init(struct diag_avg *a, const struct diag_avg_params *par, struct core_err *err) {
  memset(a, 0, sizeof *a);
  a->par = *par;
  int rc = par->kind == DIAG_AVG_LINE ? line_frame(a, err) : grid_frame(a, err);
  if (rc) return rc;
  if (!(par->end > par->start) || !(par->every >= 0))
    return core_fail(err, CORE_ERR_INPUT, "probe %s: the window needs end > start and every >= 0", par->name);
  a->n_bins = (size_t)a->n[0] * (size_t)a->n[1] * (size_t)a->n[2];
  /* threads share the bins in slabs along the axis with the most of them */
  a->split_axis = 0;
  for (int k = 1; k < 3; k++)
    if (a->n[k] > a->n[a->split_axis]) a->split_axis = k;
  double **list[AVG_N_ARRAYS];
  arrays(a, list);
  for (int i = 0; i < AVG_N_ARRAYS; i++) *list[i] = core_calloc(a->n_bins, sizeof(double));
  diag_avg_reset(a);
  return CORE_OK;
}

void diag_avg_reset(struct diag_avg *a) {
  double **list[AVG_N_ARRAYS];
  arrays(a, list);
  for (int i = 0; i < AVG_N_ARRAYS; i++)
    if (*list[i]) memset(*list[i], 0, a->n_bins * sizeof(double));
  a->n_samples = 0;
  a->t_first = a->t_last = NAN;
  a->next_k = 0;
}

void diag_avg_free(struct diag_avg *a) {
  double **list[AVG_N_ARRAYS];
  arrays(a, list);
  for (int i = 0; i < AVG_N_ARRAYS; i++) free(*list[i]);
  memset(a, 0, sizeof *a);
}

/* Relative tolerances as in the run loop: a step meant to land on a time may
 * land a rounding error short of it. */
int diag_avg_due(const struct diag_avg *a, double t) {
  const struct diag_avg_params *p = &a->par;
  if (t < p->start * (1.0 - 1e-12) || t > p->end * (1.0 + 1e-12)) return 0;
  return p->every == 0 || t >= (p->start + (double)a->next_k * p->every) * (1.0 - 1e-12);
}

int diag_avg_ended(const struct diag_avg *a, double t) { return t >= a->par.end * (1.0 - 1e-12); }

/* --- deposits --- */

/* One axis of the bins: n cells of [lo, hi]. */
struct avg_axis {
  double lo, hi, dx, inv;
  int n;
};

static struct avg_axis axis_of(double lo, double hi, int n) {
  const double dx = (hi - lo) / n;
  return (struct avg_axis){lo, hi, dx, 1.0 / dx, n};
}

/* The grid's three axes, or the line's one (along it) and two of one cell. */
static void axes(const struct diag_avg *a, struct avg_axis ax[3]) {
  for (int k = 0; k < 3; k++)
    ax[k] = a->par.kind == DIAG_AVG_GRID ? axis_of(a->par.lo[k], a->par.hi[k], a->n[k])
            : k == 0                    ? axis_of(0.0, a->length, a->n[0])
                                        : axis_of(0.0, 1.0, 1);
}

/* Edge i; the last is hi itself, so that no particle falls between the
 * cells by rounding. */
static inline double edge(const struct avg_axis *ax, int i) { return i == ax->n ? ax->hi : ax->lo + i * ax->dx; }

/* Cells [*i0, *i1] that [c − r, c + r] overlaps, clipped to [k0, k1); 0 if
 * none. The clipping only drops cells: which cells a particle reaches does
 * not depend on the slab. */
static inline int cell_range(const struct avg_axis *ax, double c, double r, int k0, int k1, int *i0, int *i1) {
  if (!(c + r > ax->lo) || !(c - r < ax->hi)) return 0;
  int a = (int)floor((c - r - ax->lo) * ax->inv), b = (int)floor((c + r - ax->lo) * ax->inv);
  a = a < k0 ? k0 : a;
  b = b > k1 - 1 ? k1 - 1 : b;
  *i0 = a, *i1 = b;
  return a <= b;
}

/* Fraction of [c − r, c + r] inside cell i (positions are finite: a run
 * stops at the first non-finite one). */
static inline double fraction(const struct avg_axis *ax, double c, double r, int i) {
  const double e0 = edge(ax, i), e1 = edge(ax, i + 1);
  const double top = c + r < e1 ? c + r : e1, bot = c - r > e0 ? c - r : e0;
  return top > bot ? (top - bot) / (2.0 * r) : 0.0;
}

/* The cell holding c, or -1. */
static inline int cell_of(const struct avg_axis *ax, double c) {
  if (!(c >= ax->lo) || !(c < ax->hi)) return -1;
  const int i = (int)floor((c - ax->lo) * ax->inv);
  return i < ax->n ? i : ax->n - 1;
}

/* Whether a cube of volume `vol` about coordinate c along the split axis may
 * reach the slab [e0, e1): rejects most particles of other slabs without a
 * cube root. It must never reject one whose exact overlap with a cell of the
 * slab rounds to > 0 (the sums would then depend on how the slabs fall), so
 * it rejects only with margins far above rounding: the half side is then at
 * least 3e-7 of the gap short of it, and the gap at least 1e-6 of the
 * coordinates. */
static inline int may_reach(double c, double vol, double e0, double e1) {
  const double gap = fmax(e0 - c, c - e1);
  if (!(gap > 1e-6 * (fabs(c) + fabs(e0) + fabs(e1)))) return 1;
  return vol >= 8.0 * gap * gap * gap * (1.0 - 1e-6);
}

static inline void add(const struct avg_target *t, size_t bin, double f, const double *q) {
  for (int k = 0; k < t->nq; k++) t->dst[k][bin] += f * q[k];
}

/* A thread's view: the axes, and its slab [k0, k1) along the split axis. */
struct avg_slab {
  struct avg_axis ax[3];
  int split, k0, k1;
  double e0, e1;
};

/* Cells a particle spans along one axis, beyond which the fractions are
 * computed in the loop instead of once (a grid much finer than the grains). */
#define AVG_SPAN 16

static inline size_t bin_of(const struct avg_slab *sl, int ix, int iy, int iz) {
  return (size_t)ix + (size_t)sl->ax[0].n * ((size_t)iy + (size_t)sl->ax[1].n * (size_t)iz);
}

/* One particle (centre x, cube half side r) into the grid cells of the slab.
 * Both paths multiply the same fractions in the same order. */
static void deposit_grid(const struct avg_slab *sl, const struct avg_target *t, const double x[3], double r,
                         const double *q) {
  int i0[3], i1[3], wide = 0;
  for (int k = 0; k < 3; k++) {
    const int lo = k == sl->split ? sl->k0 : 0, hi = k == sl->split ? sl->k1 : sl->ax[k].n;
    if (!cell_range(&sl->ax[k], x[k], r, lo, hi, &i0[k], &i1[k])) return;
    wide |= i1[k] - i0[k] >= AVG_SPAN;
  }
  double f[3][AVG_SPAN];
  for (int k = 0; k < 3 && !wide; k++)
    for (int i = i0[k]; i <= i1[k]; i++) f[k][i - i0[k]] = fraction(&sl->ax[k], x[k], r, i);
  for (int iz = i0[2]; iz <= i1[2]; iz++) {
    const double fz = wide ? fraction(&sl->ax[2], x[2], r, iz) : f[2][iz - i0[2]];
    for (int iy = i0[1]; iy <= i1[1]; iy++) {
      const double fyz = (wide ? fraction(&sl->ax[1], x[1], r, iy) : f[1][iy - i0[1]]) * fz;
      for (int ix = i0[0]; ix <= i1[0]; ix++)
        add(t, bin_of(sl, ix, iy, iz), (wide ? fraction(&sl->ax[0], x[0], r, ix) : f[0][ix - i0[0]]) * fyz, q);
    }
  }
  if (!t->count) return;
  int c[3];
  for (int k = 0; k < 3; k++)
    if ((c[k] = cell_of(&sl->ax[k], x[k])) < 0) return;
  if (c[sl->split] >= sl->k0 && c[sl->split] < sl->k1) t->count[bin_of(sl, c[0], c[1], c[2])] += 1.0;
}

/* Coordinate along the line, or NaN if the centre lies outside the tube or slab. */
static double line_coordinate(const struct diag_avg *a, const double x[3]) {
  const struct diag_avg_params *p = &a->par;
  double d[3];
  vec3_sub(x, p->from, d);
  const double s = vec3_dot(d, a->u);
  if (vec3_norm(p->across) == 0) {
    const double r2 = vec3_dot(d, d) - s * s;
    return r2 <= 0.25 * p->width * p->width ? s : NAN;
  }
  const int inside = fabs(vec3_dot(d, a->b)) <= 0.5 * p->thickness && fabs(vec3_dot(d, a->w)) <= 0.5 * p->width;
  return inside ? s : NAN;
}

static void deposit_line(const struct avg_slab *sl, const struct avg_target *t, double s, double r, const double *q) {
  int i0, i1;
  if (isnan(s) || !cell_range(&sl->ax[0], s, r, sl->k0, sl->k1, &i0, &i1)) return;
  for (int i = i0; i <= i1; i++) add(t, (size_t)i, fraction(&sl->ax[0], s, r, i), q);
  const int c = t->count ? cell_of(&sl->ax[0], s) : -1;
  if (c >= sl->k0 && c < sl->k1) t->count[c] += 1.0;
}

/* Coordinate along the split axis, for the cheap test of may_reach. */
static double split_coordinate(const struct diag_avg *a, const double x[3]) {
  if (a->par.kind == DIAG_AVG_GRID) return x[a->split_axis];
  double d[3];
  vec3_sub(x, a->par.from, d);
  return vec3_dot(d, a->u);
}

static void deposit(const struct diag_avg *a, const struct avg_slab *sl, const struct avg_target *t,
                    const double x[3], double vol, const double *q) {
  if (!(vol > 0) || !may_reach(split_coordinate(a, x), vol, sl->e0, sl->e1)) return;
  const double r = 0.5 * cbrt(vol);
  if (a->par.kind == DIAG_AVG_GRID) deposit_grid(sl, t, x, r, q);
  else deposit_line(sl, t, line_coordinate(a, x), r, q);
}

static void deposit_grains(const struct diag_avg *a, const struct avg_slab *sl, const struct avg_target *t,
                           const struct part_solid *s) {
  for (size_t i = 0; i < s->n_local; i++) {
    const double x[3] = {s->x[i], s->y[i], s->z[i]}, m = s->mass[i], d = s->diam[i];
    const double q[5] = {PI / 6.0 * d * d * d, m, m * s->vx[i], m * s->vy[i], m * s->vz[i]};
    deposit(a, sl, t, x, q[0], q);
  }
}

static void deposit_liquid(const struct diag_avg *a, const struct avg_slab *sl, const struct avg_target *t,
                           const struct part_fluid *f) {
  for (size_t i = 0; i < f->n_local; i++) {
    const double x[3] = {f->x[i], f->y[i], f->z[i]}, m = f->mass[i];
    /* dens is the mixture density n = ε ρ: m/n is the space the particle
     * stands for (grains included), ε m/n the liquid's own volume in it */
    const double share = m / f->dens[i];
    const double eps = f->eps ? f->eps[i] : 1.0; /* no voidage held: no grains */
    const double q[6] = {eps * share, share, m, m * f->vx[i], m * f->vy[i], m * f->vz[i]};
    deposit(a, sl, t, x, share, q);
  }
}

void diag_avg_sample(struct diag_avg *a, const struct part_solid *s, const struct part_fluid *f, double t) {
  struct avg_target tg, tl;
  targets(a, &tg, &tl);
  const int n_split = a->n[a->split_axis];
  /* Each thread owns a slab of bins and scans every particle in store
   * order, depositing only into its own bins: each bin adds its particles
   * in the same order for any number of threads, without atomics. */
#pragma omp parallel
  {
    const int nt = omp_get_num_threads(), id = omp_get_thread_num();
    struct avg_slab sl;
    axes(a, sl.ax);
    sl.split = a->split_axis;
    sl.k0 = (int)((int64_t)n_split * id / nt), sl.k1 = (int)((int64_t)n_split * (id + 1) / nt);
    sl.e0 = edge(&sl.ax[sl.split], sl.k0), sl.e1 = edge(&sl.ax[sl.split], sl.k1);
    if (sl.k0 < sl.k1) {
      if (s) deposit_grains(a, &sl, &tg, s);
      if (f) deposit_liquid(a, &sl, &tl, f);
    }
  }
  if (a->n_samples == 0) a->t_first = t;
  a->n_samples++;
  a->t_last = t;
  if (a->par.every > 0) {
    /* past every sample time this one covers (a step longer than `every`
     * skips some); the 1e-9 keeps a time a rounding error short of k·every at k */
    const int64_t k = (int64_t)floor((t - a->par.start) / a->par.every + 1e-9) + 1;
    a->next_k = k > a->next_k + 1 ? k : a->next_k + 1;
  }
}

/* --- averages --- */

static void bin_index(const struct diag_avg *a, size_t bin, int i[3]) {
  i[0] = (int)(bin % (size_t)a->n[0]);
  i[1] = (int)(bin / (size_t)a->n[0] % (size_t)a->n[1]);
  i[2] = (int)(bin / ((size_t)a->n[0] * (size_t)a->n[1]));
}

void diag_avg_bin_centre(const struct diag_avg *a, size_t bin, double x[3]) {
  int i[3];
  bin_index(a, bin, i);
  struct avg_axis ax[3];
  axes(a, ax);
  if (a->par.kind == DIAG_AVG_GRID) {
    for (int k = 0; k < 3; k++) x[k] = 0.5 * (edge(&ax[k], i[k]) + edge(&ax[k], i[k] + 1));
    return;
  }
  const double s = 0.5 * (edge(&ax[0], i[0]) + edge(&ax[0], i[0] + 1));
  for (int k = 0; k < 3; k++) x[k] = a->par.from[k] + s * a->u[k];
}

void diag_avg_value(const struct diag_avg *a, size_t bin, struct diag_avg_value *out) {
  const double ns = (double)a->n_samples, vs = ns * a->bin_volume;
  const double sm = a->solid_mass[bin], lm = a->liquid_mass[bin];
  out->solid_fraction = ns > 0 ? a->solid_vol[bin] / vs : NAN;
  out->grains = ns > 0 ? a->grains[bin] / ns : NAN;
  out->liquid_fraction = ns > 0 ? a->liquid_vol[bin] / vs : NAN;
  out->wet_fraction = ns > 0 ? a->wet_vol[bin] / vs : NAN;
  for (int k = 0; k < 3; k++) {
    out->solid_velocity[k] = sm > 0 ? a->solid_mom[k][bin] / sm : NAN;
    out->liquid_velocity[k] = lm > 0 ? a->liquid_mom[k][bin] / lm : NAN;
  }
}

/* --- files --- */

static void put_vec(FILE *fp, const double v[3]) { fprintf(fp, "[%.9g, %.9g, %.9g]", v[0], v[1], v[2]); }

void diag_avg_write_header(const struct diag_avg *a, FILE *fp, const char *comment, int complete, double t_stop) {
  const struct diag_avg_params *p = &a->par;
  if (comment) fprintf(fp, "# %s\n", comment);
  if (p->kind == DIAG_AVG_GRID) {
    fprintf(fp, "# probe %s: grid min ", p->name);
    put_vec(fp, p->lo);
    fprintf(fp, " max ");
    put_vec(fp, p->hi);
    fprintf(fp, " cells [%d, %d, %d], cell %.6g x %.6g x %.6g m\n", a->n[0], a->n[1], a->n[2],
            (p->hi[0] - p->lo[0]) / a->n[0], (p->hi[1] - p->lo[1]) / a->n[1], (p->hi[2] - p->lo[2]) / a->n[2]);
  } else {
    fprintf(fp, "# probe %s: line from ", p->name);
    put_vec(fp, p->from);
    fprintf(fp, " to ");
    put_vec(fp, p->to);
    fprintf(fp, ", %d bins %.6g m long, ", a->n[0], a->length / a->n[0]);
    if (vec3_norm(p->across) == 0) {
      fprintf(fp, "a tube %.6g m across\n", p->width);
    } else {
      fprintf(fp, "a slab %.6g m wide and %.6g m thick along ", p->width, p->thickness);
      put_vec(fp, a->b);
      fprintf(fp, "\n");
    }
  }
  fprintf(fp, "# window [%.9g, %.9g] s, ", p->start, p->end);
  if (p->every > 0) fprintf(fp, "a sample every %.9g s", p->every);
  else fprintf(fp, "a sample after every step");
  fprintf(fp, ": %lld samples from t = %.9g to %.9g s\n", (long long)a->n_samples, a->t_first, a->t_last);
  if (!complete)
    fprintf(fp, "# CUT SHORT: the run stopped at t = %.9g s, before the window's end (%.9g s)\n", t_stop, p->end);
}

void diag_avg_write_bins(const struct diag_avg *a, FILE *fp, const char *comment, int complete, double t_stop) {
  diag_avg_write_header(a, fp, comment, complete, t_stop);
  fprintf(fp, "# each particle deposited as a cube of its own volume (grains pi d^3/6, liquid m/n) split over the "
              "bins by overlap; velocities mass-weighted; grains: centres per sample; liquid_fraction: the liquid's "
              "own volume (m eps/n), wet_fraction: the space its particles cover (m/n)\n");
  if (a->par.kind == DIAG_AVG_GRID) fprintf(fp, "ix,iy,iz,x,y,z,");
  else fprintf(fp, "i,s,x,y,z,");
  fprintf(fp, "solid_fraction,grains,vx_solid,vy_solid,vz_solid,liquid_fraction,wet_fraction,vx_liquid,vy_liquid,"
              "vz_liquid\n");
  for (size_t bin = 0; bin < a->n_bins; bin++) {
    int i[3];
    double x[3];
    struct diag_avg_value v;
    bin_index(a, bin, i);
    diag_avg_bin_centre(a, bin, x);
    diag_avg_value(a, bin, &v);
    if (a->par.kind == DIAG_AVG_GRID) fprintf(fp, "%d,%d,%d,", i[0], i[1], i[2]);
    else fprintf(fp, "%d,%.9g,", i[0], (i[0] + 0.5) * a->length / a->n[0]);
    fprintf(fp, "%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", x[0], x[1], x[2],
            v.solid_fraction, v.grains, v.solid_velocity[0], v.solid_velocity[1], v.solid_velocity[2],
            v.liquid_fraction, v.wet_fraction, v.liquid_velocity[0], v.liquid_velocity[1], v.liquid_velocity[2]);
  }
}
