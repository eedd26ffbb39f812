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

/* The distance along one axis from coordinate x to the cell [c0, c0 + cell]
 * (0 inside), less margin (not below 0; selects, not fmax: that is a call
 * where NaN counts). Shared by the liquid's strips and the coupling's. */
static inline double nbr_axis_gap(double c0, double cell, double x, double margin) {
  const double below = c0 - x, above = x - (c0 + cell);
  const double d = (below > above ? below : above) - margin;
  return d > 0.0 ? d : 0.0;
}

/* nbr_strips cut to the cells within `radius` of the point x of cell c: a
 * cell is kept where its box comes nearer to x than radius (each axis' gap
 * less a margin of 1e-6 cells, far beyond round-off), and each row's strip
 * runs from its first kept cell to its last (empty where none is). Only
 * candidates that no filter r < radius could keep are dropped, the others
 * keep their order, so the hits and their order are those of nbr_strips.
 * For a support of one cell about a fifth of the 27 cells' candidates go:
 * the corner rows beyond reach (a fifth of them) and the end cells of rows
 * whose distance leaves too little of the support along x. */
static inline void nbr_strips_near(const struct nbr_grid *g, size_t c, const double x[3], double radius,
                                   uint32_t begin[9], uint32_t end[9]) {
  const size_t row = (size_t)g->nc[0], plane = row * (size_t)g->nc[1];
  const int cx = (int)(c % row), cy = (int)((c / row) % (size_t)g->nc[1]), cz = (int)(c / plane);
  const double margin = 1e-6 * g->cell, r2 = radius * radius;
  double gx[3], gy[3], gz[3];
  for (int k = 0; k < 3; k++) {
    gx[k] = nbr_axis_gap(g->lo[0] + (cx + k - 1) * g->cell, g->cell, x[0], margin);
    gy[k] = nbr_axis_gap(g->lo[1] + (cy + k - 1) * g->cell, g->cell, x[1], margin);
    gz[k] = nbr_axis_gap(g->lo[2] + (cz + k - 1) * g->cell, g->cell, x[2], margin);
  }
  int s = 0;
  for (int dz = -1; dz <= 1; dz++)
    for (int dy = -1; dy <= 1; dy++) {
      const size_t mid = c + (size_t)((ptrdiff_t)dy * (ptrdiff_t)row + (ptrdiff_t)dz * (ptrdiff_t)plane);
      const double left = r2 - (gy[dy + 1] * gy[dy + 1] + gz[dz + 1] * gz[dz + 1]);
      int first = 2, last = -2; /* the kept cells of the row, relative to mid */
      for (int k = -1; k <= 1; k++)
        if (gx[k + 1] * gx[k + 1] < left) {
          if (first > 1) first = k;
          last = k;
        }
      if (last < first) {
        begin[s] = end[s] = g->start[mid];
      } else {
        begin[s] = g->start[(size_t)((ptrdiff_t)mid + first)];
        end[s] = g->start[(size_t)((ptrdiff_t)mid + last + 1)];
      }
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
