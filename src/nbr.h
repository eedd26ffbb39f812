/* nbr: cell-linked lists with particles sorted by cell (counting sort).
 * Cells are at least one kernel support wide, so the neighbours of a particle
 * lie in the 27 cells around its own. Cell index = cx + nc0*(cy + nc1*cz): the
 * three cells of a row along x are contiguous in memory, so the neighbour
 * search walks 9 contiguous strips. The grid carries one empty layer of cells
 * on every side, so cx±1 never leaves the grid. */
#ifndef DEMSPH_NBR_H
#define DEMSPH_NBR_H

#include <stddef.h>
#include <stdint.h>

#include "core.h"
#include "part.h"

struct nbr_grid {
  double lo[3];      /* corner of cell (0,0,0), padding included [m] */
  double cell;       /* cell edge [m] (>= kernel support) */
  double inv_cell;
  int nc[3];         /* cells per axis, padding included */
  size_t n_cell;
  uint32_t *start;   /* n_cell + 1 offsets: cell c holds [start[c], start[c+1]) */
  uint32_t *key;     /* cell of each particle, in sorted order after nbr_sort */
  uint32_t *perm;    /* scratch permutation, one per particle */
  double *scratch;   /* scratch, one double per particle (field permutation) */
  size_t cap;        /* particles the scratch arrays hold */
};

/* Grid covering [lo, hi] with cells of edge >= cell_min; one empty layer added. */
int nbr_grid_init(struct nbr_grid *g, const double lo[3], const double hi[3], double cell_min,
                  struct core_err *err);
void nbr_grid_reserve(struct nbr_grid *g, size_t n);
void nbr_grid_free(struct nbr_grid *g);
size_t nbr_grid_bytes(const struct nbr_grid *g);

/* Cell coordinates of a point; returns 0 if the point is inside the unpadded
 * part of the grid, -1 otherwise (or if it is not finite). */
static inline int nbr_cell_coords(const struct nbr_grid *g, double x, double y, double z, int c[3]) {
  double f0 = (x - g->lo[0]) * g->inv_cell, f1 = (y - g->lo[1]) * g->inv_cell,
         f2 = (z - g->lo[2]) * g->inv_cell;
  if (!(f0 >= 1.0 && f1 >= 1.0 && f2 >= 1.0)) return -1; /* also catches NaN */
  c[0] = (int)f0;
  c[1] = (int)f1;
  c[2] = (int)f2;
  if (c[0] >= g->nc[0] - 1 || c[1] >= g->nc[1] - 1 || c[2] >= g->nc[2] - 1) return -1;
  return 0;
}

static inline size_t nbr_cell_index(const struct nbr_grid *g, const int c[3]) {
  return (size_t)c[0] + (size_t)g->nc[0] * ((size_t)c[1] + (size_t)g->nc[1] * (size_t)c[2]);
}

/* The 9 strips [begin[s], end[s]) of particles that may neighbour a point in cell c. */
static inline void nbr_strips(const struct nbr_grid *g, size_t c, uint32_t begin[9], uint32_t end[9]) {
  const size_t row = (size_t)g->nc[0], plane = row * (size_t)g->nc[1];
  int s = 0;
  for (int dz = -1; dz <= 1; dz++)
    for (int dy = -1; dy <= 1; dy++) {
      size_t mid = c + (size_t)((ptrdiff_t)dy * (ptrdiff_t)row + (ptrdiff_t)dz * (ptrdiff_t)plane);
      begin[s] = g->start[mid - 1];
      end[s] = g->start[mid + 2];
      s++;
    }
}

/* Bins the owned and ghost particles of p by cell and reorders p so that each
 * cell's particles are contiguous, keeping the previous relative order within a
 * cell (stable: the result does not depend on the thread count).
 * Returns -1 on success, or the index (before reordering) of the first
 * particle that lies outside the grid or has a non-finite position. */
long nbr_sort_fluid(struct nbr_grid *g, struct part_fluid *p);

#endif
