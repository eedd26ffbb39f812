/* sim_grains: the grains' part of the state — contact constants from the
 * materials, filling the regions, the settling stage with its gates, and the
 * velocity-Verlet step (method.md §6, §7). */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "sim.h"

static const double PI = 3.14159265358979323846;

/* Contact constants of a material against the walls (grain–wall). For
 * Hertz–Mindlin the walls are taken to be of the grain's own material. */
static struct dem_pair pair_of(const struct config_contact *c, const struct config_material *a,
                               const struct config_material *b) {
  struct dem_pair p;
  memset(&p, 0, sizeof p);
  p.kn = c->stiffness;
  p.kt = c->stiffness_ratio * c->stiffness;
  p.restitution = c->restitution;
  p.friction = c->friction;
  p.rolling = c->rolling_friction;
  if (a->young > 0.0 && b->young > 0.0) {
    const double na = a->poisson, nb = b->poisson;
    p.young = 1.0 / ((1.0 - na * na) / a->young + (1.0 - nb * nb) / b->young);
    p.shear = 1.0 / (2.0 * (2.0 - na) * (1.0 + na) / a->young + 2.0 * (2.0 - nb) * (1.0 + nb) / b->young);
  }
  dem_pair_finish(&p);
  return p;
}

/* Two different materials: springs in series (harmonic mean, so that equal
 * materials give their own k), arithmetic means of e, μ_f, μ_r and k_t/k_n. */
static struct config_contact mix(const struct config_contact *a, const struct config_contact *b) {
  struct config_contact m;
  m.stiffness = 2.0 * a->stiffness * b->stiffness / (a->stiffness + b->stiffness);
  m.stiffness_ratio = 0.5 * (a->stiffness_ratio + b->stiffness_ratio);
  m.restitution = 0.5 * (a->restitution + b->restitution);
  m.friction = 0.5 * (a->friction + b->friction);
  m.rolling_friction = 0.5 * (a->rolling_friction + b->rolling_friction);
  return m;
}

/* A material's constants against wall w: its `wall:` values, with the keys the
 * wall's own `contact:` gives put in their place. */
static struct config_contact wall_contact(const struct config_case *cfg, int w, const struct config_contact *mat) {
  struct config_contact c = *mat;
  const struct config_wall_contact *wc = cfg->wall_contact ? &cfg->wall_contact[w] : NULL;
  if (!wc || !wc->present) return c;
  /* in the order of the contact rows (config_schema.c) */
  const double *from[CONFIG_CONTACT_KEYS] = {&wc->v.restitution, &wc->v.friction, &wc->v.rolling_friction,
                                             &wc->v.stiffness, &wc->v.stiffness_ratio};
  double *to[CONFIG_CONTACT_KEYS] = {&c.restitution, &c.friction, &c.rolling_friction, &c.stiffness,
                                     &c.stiffness_ratio};
  for (int i = 0; i < CONFIG_CONTACT_KEYS; i++)
    if (wc->given[i]) *to[i] = *from[i];
  return c;
}

static void set_dem_params(struct sim *s) {
  const struct config_case *cfg = s->cfg;
  const struct config_grains *g = &cfg->grains;
  struct dem_params *par = &s->dem_par;
  memset(par, 0, sizeof *par);
  par->model = g->model == GRAIN_HERTZ_MINDLIN ? DEM_HERTZ_MINDLIN : DEM_LINEAR;
  par->n_mat = g->n_materials;
  par->n_wall = cfg->walls.n_obj;
  par->grain = core_calloc((size_t)(par->n_mat * par->n_mat), sizeof *par->grain);
  par->wall = core_calloc((size_t)(par->n_mat * (par->n_wall > 0 ? par->n_wall : 1)), sizeof *par->wall);
  for (int a = 0; a < par->n_mat; a++) {
    const struct config_material *ma = &g->materials[a];
    for (int b = 0; b < par->n_mat; b++) {
      const struct config_material *mb = &g->materials[b];
      struct config_contact c = a == b ? ma->grain : mix(&ma->grain, &mb->grain);
      par->grain[a * par->n_mat + b] = pair_of(&c, ma, mb);
    }
    for (int w = 0; w < par->n_wall; w++) {
      const struct config_contact c = wall_contact(cfg, w, &ma->wall);
      par->wall[a * par->n_wall + w] = pair_of(&c, ma, ma);
    }
  }
  memcpy(par->gravity, cfg->gravity, sizeof par->gravity);
  memcpy(par->periodic, cfg->periodic, sizeof par->periodic);
}

/* Region box clipped to the domain; -1 if empty. */
static int grain_region_box(const struct sim *s, int r, double lo[3], double hi[3]) {
  return geom_bounds_clipped(&s->cfg->grains.regions, r, s->domain_lo, s->domain_hi, lo, hi);
}

/* Volume of region r inside the walls, by the midpoint rule on a 64³ grid
 * over its box (well within the few-% accuracy a target fraction needs). */
static double region_volume(const struct sim *s, int r, const double lo[3], const double hi[3]) {
  const int n = 64;
  size_t inside = 0;
  for (int k = 0; k < n; k++)
    for (int j = 0; j < n; j++)
      for (int i = 0; i < n; i++) {
        double x[3] = {lo[0] + (i + 0.5) * (hi[0] - lo[0]) / n, lo[1] + (j + 0.5) * (hi[1] - lo[1]) / n,
                       lo[2] + (k + 0.5) * (hi[2] - lo[2]) / n};
        if (geom_phi_object(&s->cfg->grains.regions, r, x, NULL) > 0.0 && geom_phi(&s->cfg->walls, x, NULL, NULL) > 0.0)
          inside++;
      }
  return (double)inside / ((double)n * n * n) * (hi[0] - lo[0]) * (hi[1] - lo[1]) * (hi[2] - lo[2]);
}

/* Mean grain volume of a uniform diameter distribution on [d1, d2]. */
static double mean_grain_volume(double d1, double d2) {
  if (!(d2 > d1)) return PI / 6.0 * d1 * d1 * d1;
  return PI / 6.0 * (pow(d2, 4) - pow(d1, 4)) / (4.0 * (d2 - d1));
}

/* Grains a region asks for: the lattice's points, or the random fill's target. */
static double region_grain_bound(const struct sim *s, int r, const double lo[3], const double hi[3]) {
  const struct config_grain_region *gr = &s->cfg->grains.region[r];
  const double dmax = fmax(gr->diameter, gr->diameter_max);
  if (gr->fill == GRAIN_FILL_LATTICE) {
    const double a = gr->spacing > 0.0 ? gr->spacing : 1.05 * dmax;
    return floor((hi[0] - lo[0]) / a + 1e-9) * floor((hi[1] - lo[1]) / a + 1e-9) * floor((hi[2] - lo[2]) / a + 1e-9);
  }
  if (gr->count > 0) return (double)gr->count;
  return floor(gr->solid_fraction * region_volume(s, r, lo, hi) / mean_grain_volume(gr->diameter, gr->diameter_max));
}

static int fill_region(struct sim *s, int r, const double lo[3], const double hi[3], struct core_err *err) {
  const struct config_grains *g = &s->cfg->grains;
  const struct config_grain_region *gr = &g->region[r];
  struct part_solid_fill f = {.regions = &g->regions, .region = r, .walls = &s->cfg->walls,
                              .diameter = gr->diameter, .diameter_max = gr->diameter_max,
                              .density = g->materials[gr->material].density, .material = gr->material,
                              .spacing = gr->spacing, .jitter = gr->jitter, .seed = gr->seed};
  memcpy(f.lo, lo, sizeof f.lo);
  memcpy(f.hi, hi, sizeof f.hi);
  memcpy(f.velocity, gr->velocity, sizeof f.velocity);
  size_t added = 0;
  if (gr->fill == GRAIN_FILL_LATTICE) {
    added = part_solid_fill_lattice(&s->solid, &f);
  } else {
    struct core_err fe;
    size_t target = (size_t)region_grain_bound(s, r, lo, hi);
    if (part_solid_fill_random(&s->solid, &f, target, &added, &fe))
      return core_fail(err, CORE_ERR_INPUT, "%s: grains.regions.%d: %s", s->cfg->path, r, fe.msg);
  }
  if (added == 0)
    return core_fail(err, CORE_ERR_INPUT, "%s: grains.regions.%d: no grain fits inside this region and the walls",
                     s->cfg->path, r);
  return CORE_OK;
}

/* Grains of every region; regions that overlap would place overlapping
 * grains, which the first contact evaluation reports. */
static int fill_grains(struct sim *s, struct core_err *err) {
  const struct config_grains *g = &s->cfg->grains;
  double bound = 0.0;
  for (int r = 0; r < g->regions.n_obj; r++) {
    double lo[3], hi[3];
    if (grain_region_box(s, r, lo, hi) == 0) bound += region_grain_bound(s, r, lo, hi);
  }
  /* the memory was checked against the case's budget, run.max_memory
   * included, by sim_setup (sim_budget_check) */
  int rc = CORE_OK;
  part_solid_reserve(&s->solid, (size_t)bound + 1);
  for (int r = 0; r < g->regions.n_obj && !rc; r++) {
    double lo[3], hi[3];
    if (grain_region_box(s, r, lo, hi) != 0)
      return core_fail(err, CORE_ERR_INPUT, "%s: grains.regions.%d: the region lies outside the domain",
                       s->cfg->path, r);
    rc = fill_region(s, r, lo, hi, err);
  }
  if (!rc) part_solid_fit(&s->solid);
  return rc;
}

static double smallest_diameter(const struct part_solid *p) {
  double d = INFINITY;
  for (size_t i = 0; i < p->n_local; i++) d = fmin(d, p->diam[i]);
  return d;
}

/* A periodic axis must hold 3 cells of the contact search (largest diameter
 * + skin: dem_setup), or a grain would meet its own image's partners twice. */
static int check_periods(const struct sim *s, struct core_err *err) {
  double dmax = 0.0;
  for (size_t i = 0; i < s->solid.n_local; i++) dmax = fmax(dmax, s->solid.diam[i]);
  const double cell = (dmax + s->dem_par.skin) * (1.0 + 1e-9);
  static const char axis[3] = {'x', 'y', 'z'};
  for (int k = 0; k < 3; k++) {
    const double len = s->domain_hi[k] - s->domain_lo[k];
    if (s->dem_par.periodic[k] && len < 3.0 * cell)
      return core_fail(err, CORE_ERR_INPUT,
                       "%s: domain.periodic: axis %c is %g m long, less than 3 x (largest grain diameter + "
                       "grains.skin) = %g m; give a longer domain or a smaller grains.skin",
                       s->cfg->path, axis[k], len, 3.0 * cell);
  }
  return CORE_OK;
}

int sim_grains_setup(struct sim *s, struct core_err *err) {
  const struct config_case *cfg = s->cfg;
  set_dem_params(s);
  /* the domain is that of the walls after release: removing a gate only
   * enlarges it, and the grains must be free to go there */
  if (!cfg->has_domain && geom_bounds(&s->walls_run, s->domain_lo, s->domain_hi) != 0)
    return core_fail(err, CORE_ERR_INPUT,
                     "%s: walls: without the settle-only walls the domain is unbounded; add `domain: {min: [..], "
                     "max: [..]}`",
                     cfg->path);
  /* with settling, the gates stand until release */
  s->walls_now = cfg->time.settle > 0.0 ? &cfg->walls : &s->walls_run;
  int rc = fill_grains(s, err);
  if (rc) return rc;
  s->dem_par.skin = cfg->grains.skin > 0.0 ? cfg->grains.skin : 0.1 * smallest_diameter(&s->solid);
  if ((rc = check_periods(s, err))) return rc;
  if ((rc = dem_setup(&s->dem, &s->dem_par, &s->solid, s->walls_now, s->domain_lo, s->domain_hi, err))) {
    char why[sizeof err->msg];
    snprintf(why, sizeof why, "%s", err->msg); /* dem does not know the case: name it */
    return core_fail(err, rc, "%s: grains: %s", cfg->path, why);
  }
  s->dem_tc = dem_contact_time(&s->dem, &s->solid, cfg->grains.impact_speed);
  s->dem_dt = cfg->grains.dt_factor * s->dem_tc;
  s->dt = s->dem_dt;
  s->dt_limit = SIM_DT_CONTACT;
  if (cfg->time.dt_max > 0.0 && cfg->time.dt_max < s->dt) {
    s->dt = cfg->time.dt_max;
    s->dt_limit = SIM_DT_MAX;
  }
  if (!(s->dt >= cfg->time.dt_min))
    return core_fail(err, CORE_ERR_INPUT,
                     "%s: grains: the contact time step %.3g s (t_c = %.3g s) is below time.dt_min = %.3g s; "
                     "soften the grains (stiffness) or lower time.dt_min",
                     cfg->path, s->dt, s->dem_tc, cfg->time.dt_min);
  return CORE_OK;
}

void sim_grains_free(struct sim *s) {
  if (s->has_grains) dem_free(&s->dem);
  part_solid_free(&s->solid);
  free(s->dem_par.grain);
  free(s->dem_par.wall);
  s->dem_par.grain = s->dem_par.wall = NULL;
}

/* Index of the owned grain with this id, or -1: a scan, only when a run fails
 * (the store is re-sorted at every list rebuild). */
static long grain_index(const struct part_solid *p, int64_t id) {
  for (size_t i = 0; i < p->n_local; i++)
    if (p->id[i] == id) return (long)i;
  return -1;
}

int sim_grain_fail(struct sim *s, struct sim_failure *fail, int64_t id, const char *field, const char *cause) {
  const struct part_solid *p = &s->solid;
  const long i = id >= 0 ? grain_index(p, id) : -1;
  const double pos[3] = {i >= 0 ? p->x[i] : NAN, i >= 0 ? p->y[i] : NAN, i >= 0 ? p->z[i] : NAN};
  return sim_fail(s, fail, SIM_PHASE_GRAIN, id, field, i >= 0 ? pos : NULL, cause);
}

int sim_grains_check(struct sim *s, struct sim_failure *fail) {
  const double bound = s->cfg->grains.max_overlap;
  /* dem_forces keeps the largest overlap of its evaluation: no extra pass */
  if (!(s->dem.max_overlap > bound)) return CORE_OK;
  char why[256];
  snprintf(why, sizeof why, "a contact overlaps %.4g of the smaller radius, more than grains.max_overlap = %g",
           s->dem.max_overlap, bound);
  return sim_grain_fail(s, fail, s->dem.max_overlap_id, "overlap", why);
}

int sim_grains_step(struct sim *s, double dt_cap, struct sim_failure *fail) {
  const double dt = fmin(s->dt, dt_cap);
  struct dem_fault f;
  sim_walls_at(s, s->t + dt);
  if (dem_step(&s->dem, &s->solid, s->walls_now, dt, &f) != CORE_OK)
    return sim_grain_fail(s, fail, f.id, f.field, f.cause);
  s->t += dt;
  s->step++;
  return sim_grains_check(s, fail);
}

/* Largest speed of the owned grains [m/s]: a bed is at rest when every grain
 * is, not when the mean is small (a few grains toppling on its surface hardly
 * change the mean). */
static double max_speed(const struct part_solid *p) {
  double v2 = 0.0;
  for (size_t i = 0; i < p->n_local; i++) v2 = fmax(v2, p->vx[i] * p->vx[i] + p->vy[i] * p->vy[i] + p->vz[i] * p->vz[i]);
  return sqrt(v2);
}

/* How long the largest speed must stay below time.settle_speed before the
 * bed counts as at rest: the time a grain takes to fall through its own
 * diameter, √(2 d_max/|g|). A grain at the top of a bounce, or balanced on a
 * single contact, is slow only for an instant: with the first reading below
 * the speed as the end, such a grain was stopped there and fell off its
 * perch after the release (tests/cases/bed.yaml: 4.6e-3 m/s 5 ms after it).
 * Without gravity there is nothing to fall: the first reading counts. */
double sim_grains_settle_hold(const struct sim *s) {
  const double *g = s->cfg->gravity;
  const double gn = sqrt(g[0] * g[0] + g[1] * g[1] + g[2] * g[2]);
  double d = 0.0;
  for (size_t i = 0; i < s->solid.n_local; i++) d = fmax(d, s->solid.diam[i]);
  return gn > 0.0 ? sqrt(2.0 * d / gn) : 0.0;
}

int sim_grains_settle(struct sim *s, struct core_err *err) {
  const struct config_time *tc = &s->cfg->time;
  struct sim_failure fail;
  struct sim_settle *st = &s->settle;
  const double hold = sim_grains_settle_hold(s);
  if (!st->resumed) {
    st->stage = SIM_SETTLE_GRAINS;
    st->moved = 0;
    st->slow_since = -1.0; /* when the largest speed last fell below settle_speed (< 0: it is above) */
  }
  st->resumed = 0;
  /* the speed is checked every few steps: its sum costs as much as a step */
  const int64_t check_every = 50;
  while (s->t < tc->settle * (1.0 - 1e-12)) {
    int rc = sim_settle_poll(s, "time.settle: the settling stage", s->t, tc->settle, err);
    if (rc) return rc;
    if (sim_grains_step(s, tc->settle - s->t, &fail) != CORE_OK) {
      char what[1024];
      sim_failure_describe(&fail, what, sizeof what);
      return core_fail(err, CORE_ERR_UNSTABLE,
                       "%s: time.settle: the settling stage went unstable at step %lld, t = %.6g s (%s)",
                       s->cfg->path, (long long)fail.step, fail.time, what);
    }
    if (s->step % check_every) continue;
    const double v = max_speed(&s->solid);
    if (v > tc->settle_speed) {
      st->moved = 1;
      st->slow_since = -1.0;
    } else if (st->moved) {
      if (st->slow_since < 0.0) st->slow_since = s->t;
      if (s->t - st->slow_since >= hold) break;
    }
  }
  s->settle_time = s->t;
  s->settle_steps = s->step;
  struct part_solid *p = &s->solid;
  const size_t n = p->n_local * sizeof(double);
  memset(p->vx, 0, n), memset(p->vy, 0, n), memset(p->vz, 0, n);
  memset(p->ox, 0, n), memset(p->oy, 0, n), memset(p->oz, 0, n);
  s->t = 0.0;
  s->step = 0;
  s->walls_now = &s->walls_run; /* release: the gates go */
  dem_rebuild(&s->dem, p, s->walls_now);
  struct dem_fault f;
  if (dem_forces(&s->dem, p, s->walls_now, 0.0, &f) != CORE_OK)
    return core_fail(err, CORE_ERR_UNSTABLE, "%s: time.settle: the settled state is broken (grain %lld: %s)",
                     s->cfg->path, (long long)f.id, f.cause);
  return CORE_OK;
}
