/* sim_budget: the memory a case will need, from the case alone, and the
 * refusal of one that cannot fit (exit status 5) before sim_setup allocates
 * anything of its size. Each part is an upper bound built the way sim_setup
 * sizes its arrays: lattice points of the region boxes clipped to the domain,
 * grains of those boxes, grid nodes and cells of the domain box. */
#define _POSIX_C_SOURCE 200809L
#include "sim_budget.h"

#include <stdio.h>
#include <string.h>

#include "dem.h"
#include "sph.h"
#include "part.h"

static const double PI = 3.14159265358979323846;

/* Share of physical memory a run may use without run.max_memory: the rest is
 * the system's, and the estimate is not exact. */
#define BUDGET_SHARE 0.8

static struct sim_budget_term *add_term(struct sim_budget *b, double count, double bytes_each, const char *what,
                                        const char *key, const char *remedy) {
  CORE_ASSERT(b->n_term < SIM_BUDGET_MAX_TERMS);
  struct sim_budget_term *t = &b->term[b->n_term++];
  t->count = count;
  t->bytes = count * bytes_each;
  t->what = what;
  snprintf(t->key, sizeof t->key, "%s", key);
  t->remedy = remedy;
  return t;
}

/* Points of a lattice of spacing a in [lo, hi] along one axis (0 if empty). */
static double lattice_points(double lo, double hi, double a) {
  const double n = floor((hi - lo) / a + 1e-9) + 1.0;
  return n > 0.0 ? n : 0.0;
}

static double box_volume(const double lo[3], const double hi[3]) {
  double v = 1.0;
  for (int k = 0; k < 3; k++) v *= fmax(0.0, hi[k] - lo[k]);
  return v;
}

/* Cells of size `cell` over the box, with the one-cell border of nbr_grid_init. */
static double grid_cells(const double lo[3], const double hi[3], double cell) {
  double n = 1.0;
  for (int k = 0; k < 3; k++) n *= ceil(fmax(0.0, hi[k] - lo[k]) / cell) + 2.0;
  return n;
}

/* The liquid's lattice: sim.c places every region's particles on the lattice
 * of its box clipped to the domain; per particle the store, the neighbour
 * grid's key, permutation and scratch, the sweep's records, and with grains
 * the coupling's arrays. */
static void liquid_terms(const struct config_case *c, const double lo[3], const double hi[3], struct sim_budget *b) {
  const struct config_fluid *fl = &c->fluid;
  double n = 0.0;
  for (int r = 0; r < fl->regions.n_obj; r++) {
    double rlo[3], rhi[3];
    if (geom_bounds_clipped(&fl->regions, r, lo, hi, rlo, rhi) != 0) continue;
    n += lattice_points(rlo[0], rhi[0], fl->dx) * lattice_points(rlo[1], rhi[1], fl->dx) *
         lattice_points(rlo[2], rhi[2], fl->dx);
  }
  const double each = PART_FLUID_BYTES_HELD(c->grains.present, geom_motion_any(&c->walls)) + 16.0 +
                      8.0 * SPH_WORK_PER_PARTICLE(c->grains.present) + (c->grains.present ? 11 * 8 : 0.0);
  add_term(b, n, each, "liquid particles", "fluid.dx", "give a larger fluid.dx");
}

/* γ grid of the walls for a kernel of smoothing length h at node spacing gdx
 * (geom_gamma.c): every node of each body's grid is flagged while it is
 * built (2 B per node; a body in motion has its grid over the domain swept
 * back over its travel: geom_gamma_grid_nodes), then a brick mask stays
 * (~0.2 B per node) and 60 B per stored node, at most those within 4h of
 * the domain's faces. Walls that are one box get the box template instead:
 * one corner's grid, at most 62 B per node of it. */
static void gamma_term(struct sim_budget *b, const struct config_case *c, const double lo[3], const double hi[3],
                       double h, double gdx, const char *key, const char *remedy) {
  const double l[3] = {hi[0] - lo[0] + 4 * h, hi[1] - lo[1] + 4 * h, hi[2] - lo[2] + 4 * h};
  const double vol = l[0] * l[1] * l[2];
  const double shell = fmin(vol, 2.0 * (l[0] * l[1] + l[1] * l[2] + l[0] * l[2]) * 4.0 * h);
  const double nodes = geom_gamma_grid_nodes(&c->walls, 2.0 * h, gdx, lo, hi);
  struct sim_budget_term *t = add_term(b, nodes, 0.0, "γ grid nodes", key, remedy);
  t->bytes = geom_gamma_template_pays(&c->walls, 2.0 * h, gdx, 0.0, lo, hi, NULL) ? 62.0 * nodes
                                                                       : 2.0 * nodes + 60.0 * shell / (gdx * gdx * gdx);
}

static double largest_diameter(const struct config_grains *g) {
  double d = 0.0;
  for (int r = 0; r < g->regions.n_obj; r++) d = fmax(d, fmax(g->region[r].diameter, g->region[r].diameter_max));
  return d;
}

static double smallest_diameter(const struct config_grains *g) {
  double d = HUGE_VAL;
  for (int r = 0; r < g->regions.n_obj; r++) d = fmin(d, g->region[r].diameter);
  return d;
}

/* γ grids (the liquid's, and the coupling kernel's with grains), and the
 * liquid's neighbour grid of cells of the kernel's support. */
static void liquid_grid_terms(const struct config_case *c, const double lo[3], const double hi[3],
                              struct sim_budget *b) {
  const struct config_fluid *fl = &c->fluid;
  struct kernel k;
  kernel_init(&k, fl->kernel, fl->h_factor * fl->dx);
  add_term(b, grid_cells(lo, hi, k.support), 4.0 * (c->grains.present ? 2 : 1), "neighbour cells", "fluid.dx",
           "give a larger fluid.dx or a smaller domain");
  if (fl->gamma_grid_dx < 0.0) return; /* the table only */
  if (fl->gamma_grid_dx > 0.0)
    gamma_term(b, c, lo, hi, k.h, fl->gamma_grid_dx, "fluid.gamma_grid_dx",
               "give a larger fluid.gamma_grid_dx (or -1: no grid)");
  else
    gamma_term(b, c, lo, hi, k.h, GEOM_GAMMA_DX_PER_H * k.h, "fluid.dx", "give a larger fluid.dx");
  if (!c->grains.present) return;
  const double hc = c->coupling.length > 0.0 ? c->coupling.length : fmax(2.0 * k.h, 1.5 * largest_diameter(&c->grains));
  if (c->coupling.length > 0.0) gamma_term(b, c, lo, hi, hc, 0.5 * hc, "coupling.length", "give a larger coupling.length");
  else gamma_term(b, c, lo, hi, hc, 0.5 * hc, "fluid.dx", "give a larger fluid.dx");
}

/* Mean volume of a sphere whose diameter is uniform on [d1, d2]. */
static double mean_grain_volume(double d1, double d2) {
  if (!(d2 > d1)) return PI / 6.0 * d1 * d1 * d1;
  return PI / 6.0 * (pow(d2, 4) - pow(d1, 4)) / (4.0 * (d2 - d1));
}

/* Grains region r asks for, as sim_grains.c counts them but over the box:
 * the lattice's points, the requested count, or the solid fraction. */
static double region_grains(const struct config_grain_region *gr, const double lo[3], const double hi[3]) {
  if (gr->fill == GRAIN_FILL_LATTICE) {
    const double a = gr->spacing > 0.0 ? gr->spacing : 1.05 * fmax(gr->diameter, gr->diameter_max);
    return lattice_points(lo[0], hi[0], a) * lattice_points(lo[1], hi[1], a) * lattice_points(lo[2], hi[2], a);
  }
  if (gr->count > 0) return (double)gr->count;
  return floor(gr->solid_fraction * box_volume(lo, hi) / mean_grain_volume(gr->diameter, gr->diameter_max));
}

/* Per grain the store, the DEM's lists, pairs, wall faces and periodic ghosts
 * (dem_bytes: about 1 kB per grain in the settled, periodic bench bed, 2.2 kB
 * in all; rounded up here), and with liquid the coupling's arrays; the contact
 * grid's cells are a little over the largest diameter plus the skin. The key
 * named is the region asking for the most grains. */
static void grain_terms(const struct config_case *c, const double lo[3], const double hi[3], struct sim_budget *b) {
  const struct config_grains *g = &c->grains;
  double n = 0.0, most = -1.0;
  int worst = 0;
  for (int r = 0; r < g->regions.n_obj; r++) {
    double rlo[3], rhi[3];
    if (geom_bounds_clipped(&g->regions, r, lo, hi, rlo, rhi) != 0) continue;
    const double nr = region_grains(&g->region[r], rlo, rhi);
    n += nr;
    if (nr > most) most = nr, worst = r;
  }
  char key[64];
  snprintf(key, sizeof key, "grains.regions.%d", worst);
  const double each = PART_SOLID_BYTES + 1200.0 + (c->fluid.present ? 96.0 : 0.0);
  add_term(b, n, each, "grains", key, "ask for fewer or larger grains");
  /* contact constants of every pair of materials and of every material against
   * every wall: the case's dem_pair and the solver's coefficients (~56 B) */
  const double n_mat = g->n_materials, pairs = n_mat * n_mat + n_mat * (c->walls.n_obj > 0 ? c->walls.n_obj : 1);
  add_term(b, pairs, 2.0 * sizeof(struct dem_pair), "material pairs", "grains.materials", "use fewer materials");
  const double skin = g->skin > 0.0 ? g->skin : 0.1 * smallest_diameter(g);
  const double reach = largest_diameter(g) + skin;
  if (reach > 0.0)
    add_term(b, grid_cells(lo, hi, reach), 12.0, "contact grid cells", "domain",
             "give a smaller domain or larger grains");
}

/* Averaging probes: 12 sums per cell or bin (diag_avg.c). */
static void probe_terms(const struct config_case *c, struct sim_budget *b) {
  double n = 0.0, most = -1.0;
  int worst = 0;
  for (int i = 0; i < c->n_probes; i++) {
    const struct config_probe *p = &c->probes[i];
    double np = 0.0;
    if (p->kind == PROBE_GRID) np = (double)p->grid.cells[0] * p->grid.cells[1] * p->grid.cells[2];
    if (p->kind == PROBE_LINE) np = p->line.points;
    n += np;
    if (np > most) most = np, worst = i;
  }
  char key[64];
  snprintf(key, sizeof key, "probes.%d", worst);
  if (n > 0.0) add_term(b, n, 12 * 8.0, "probe cells", key, "give the averaging probes fewer cells");
}

/* Meshes are sampled when the case loads (config_decode.c refuses a grid of
 * more than 2e8 nodes there): count what they hold, the walls twice (the run
 * keeps its own copy of them). */
static void mesh_terms(const struct config_case *c, struct sim_budget *b) {
  const struct geom *gs[3] = {&c->walls, &c->fluid.regions, &c->grains.regions};
  double bytes = 0.0, nodes = 0.0;
  for (int k = 0; k < 3; k++)
    for (int i = 0; i < gs[k]->n_mesh; i++) {
      const struct geom_mesh *m = &gs[k]->mesh[i];
      const double copies = k == 0 ? 2.0 : 1.0;
      bytes += copies * (double)geom_mesh_bytes(m);
      nodes += copies * (double)m->sdf.n[0] * m->sdf.n[1] * m->sdf.n[2];
    }
  if (bytes > 0.0) {
    struct sim_budget_term *t =
        add_term(b, nodes, 0.0, "mesh grid nodes", "grid_dx", "give the meshes a larger grid_dx");
    t->bytes = bytes;
  }
}

double sim_walls_surface_dx(const struct config_case *c, double d_min, const double lo[3], const double hi[3]) {
  /* 2Δx by default: flat walls come out exact at any spacing, and a finer
   * surface of a large container would dominate the run's peak memory;
   * grains alone: at most 200 cells along the domain's longest side (a
   * plane floor under a tall box needs no more) */
  if (c->output.walls_dx > 0.0) return c->output.walls_dx;
  if (c->fluid.present) return 2.0 * c->fluid.dx;
  double len = 0.0;
  for (int a = 0; a < 3; a++) len = fmax(len, hi[a] - lo[a]);
  return fmax(d_min, len / 200.0);
}

double sim_budget_surface_bytes(const struct config_case *c, const double lo[3], const double hi[3], double *nodes) {
  /* the smallest diameter the case allows: the run's grains are not smaller */
  const double dx = sim_walls_surface_dx(c, smallest_diameter(&c->grains), lo, hi);
  double n[3];
  for (int a = 0; a < 3; a++) n[a] = ceil(fmax(0.0, hi[a] - lo[a]) / dx) + 7.0; /* 2 dx of margin, the padding */
  if (nodes) *nodes = n[0] * n[1] * n[2];
  /* the surface goes to the file as it is found (sim_run.c): what it holds
   * is two node layers of φ and their edge caches, geom_surface_work_bytes
   * (72 B per node of a layer) */
  return 72.0 * n[0] * n[1];
}

/* walls.vtp: written once, at the start of the run, beside everything else. */
static void surface_terms(const struct config_case *c, const double lo[3], const double hi[3], struct sim_budget *b) {
  double nodes;
  const double bytes = sim_budget_surface_bytes(c, lo, hi, &nodes);
  struct sim_budget_term *t = add_term(b, nodes, 0.0, "wall surface grid nodes", "output.walls_dx",
                                       "give a larger output.walls_dx");
  t->bytes = bytes;
}

void sim_budget_estimate(const struct config_case *c, const double lo[3], const double hi[3],
                         struct sim_budget *b) {
  memset(b, 0, sizeof *b);
  if (c->fluid.present) {
    liquid_terms(c, lo, hi, b);
    liquid_grid_terms(c, lo, hi, b);
  }
  if (c->grains.present) grain_terms(c, lo, hi, b);
  probe_terms(c, b);
  mesh_terms(c, b);
  surface_terms(c, lo, hi, b);
  b->largest = -1;
  for (int i = 0; i < b->n_term; i++) {
    /* NaN from an overflowing product (inf × 0) counts as unbounded */
    if (!(b->term[i].bytes >= 0.0)) b->term[i].bytes = HUGE_VAL;
    b->bytes += b->term[i].bytes;
    if (b->largest < 0 || b->term[i].bytes > b->term[b->largest].bytes) b->largest = i;
  }
  b->physical = core_physical_memory();
  b->limit = c->run.max_memory > 0.0 ? c->run.max_memory : BUDGET_SHARE * b->physical;
}

/* "1.23 GB": decimal units, as `demsph check` prints MB. */
static void format_bytes(char out[32], double bytes) {
  static const char *const unit[] = {"B", "kB", "MB", "GB", "TB", "PB", "EB"};
  int u = 0;
  while (u < 6 && bytes >= 1000.0) bytes /= 1000.0, u++;
  snprintf(out, 32, "%.3g %s", bytes, unit[u]);
}

int sim_budget_check(const struct config_case *c, const double lo[3], const double hi[3], struct core_err *err) {
  struct sim_budget b;
  sim_budget_estimate(c, lo, hi, &b);
  if (b.largest < 0 || !(b.limit > 0.0) || b.bytes <= b.limit) return CORE_OK;
  const struct sim_budget_term *t = &b.term[b.largest];
  char need[48] = "an unbounded amount", limit[32], phys[32], what[160];
  if (b.bytes < HUGE_VAL) {
    format_bytes(limit, b.bytes); /* borrowed for a moment */
    snprintf(need, sizeof need, "about %s", limit);
  }
  format_bytes(limit, b.limit);
  format_bytes(phys, b.physical);
  if (t->count < HUGE_VAL) snprintf(what, sizeof what, "%.3g %s", t->count, t->what);
  else snprintf(what, sizeof what, "unboundedly many %s", t->what);
  if (c->run.max_memory > 0.0)
    return core_fail(err, CORE_ERR_MEMORY,
                     "%s: %s: the case would need %s of memory (the largest part: %s), more than "
                     "run.max_memory = %s; %s, or raise run.max_memory",
                     c->path, t->key, need, what, limit, t->remedy);
  return core_fail(err, CORE_ERR_MEMORY,
                   "%s: %s: the case would need %s of memory (the largest part: %s); this machine has %s, "
                   "of which a run may use %.0f %% (%s); %s, or set run.max_memory [bytes] to allow more",
                   c->path, t->key, need, what, phys, 100.0 * BUDGET_SHARE, limit, t->remedy);
}
