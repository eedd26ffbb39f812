/* sim_budget: what a case will need in memory, estimated from the case alone
 * (region boxes, Δx, grain sizes, grid spacings) before anything of its size
 * is allocated, so that an absurd case is refused with the estimate (exit 5)
 * instead of attempted. Upper bounds: a region's box, not its shape. */
#ifndef DEMSPH_SIM_BUDGET_H
#define DEMSPH_SIM_BUDGET_H

#include "config.h"
#include "core.h"

/* One part of the estimate, the key that sets it, and what to change. */
struct sim_budget_term {
  double count;       /* particles, grains, nodes or cells */
  double bytes;
  const char *what;   /* "liquid particles", "γ grid nodes", ... */
  char key[96];       /* the case key that sets it: fluid.dx, grains.regions.0, ... */
  const char *remedy; /* "give a larger fluid.dx", ... */
};

enum { SIM_BUDGET_MAX_TERMS = 12 }; /* 10 parts at most: see sim_budget_estimate */

struct sim_budget {
  struct sim_budget_term term[SIM_BUDGET_MAX_TERMS];
  int n_term;
  int largest;        /* index of the largest term (-1 if none) */
  double bytes;       /* all of it, +inf if a part is unbounded */
  double physical;    /* this machine's memory [bytes] (0 if unknown) */
  double limit;       /* what a run may use: run.max_memory, else 80 % of physical (0 = no limit) */
};

/* The estimate for a validated case whose domain box is [lo, hi]. Cheap: a
 * few arithmetic operations per region, wall and probe. */
void sim_budget_estimate(const struct config_case *c, const double lo[3], const double hi[3],
                         struct sim_budget *b);

/* The spacing walls.vtp is built at: output.walls_dx, else 2Δx with liquid,
 * else the smallest grain diameter d_min, but at most 200 cells along the
 * domain's longest side [m] (sim_run.c, and the estimate below). */
double sim_walls_surface_dx(const struct config_case *c, double d_min, const double lo[3], const double hi[3]);

/* What writing walls.vtp holds (its grid's nodes into *nodes if not NULL)
 * [bytes]: two node layers, the surface itself goes straight to the file;
 * part of the estimate, and freed once written. */
double sim_budget_surface_bytes(const struct config_case *c, const double lo[3], const double hi[3], double *nodes);

/* CORE_OK if the estimate fits the limit, else CORE_ERR_MEMORY with
 * "CASE: KEY: the case would need about ..." naming the largest part. */
int sim_budget_check(const struct config_case *c, const double lo[3], const double hi[3], struct core_err *err);

#endif
