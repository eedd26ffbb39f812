/* part: particle stores as structures of arrays, with stable ids.
 * Particles [0, n_local) are owned by this process; [n_local, n) are ghosts
 * (periodic images now, halo copies from other ranks later). Loops that
 * update state run over owned particles only; neighbour sums see all. */
#ifndef DEMSPH_PART_H
#define DEMSPH_PART_H

#include <stddef.h>
#include <stdint.h>

#include "core.h"
#include "geom.h"

/* Liquid (SPH) particles. Hot fields first. */
struct part_fluid {
  size_t n;       /* particles held (owned + ghosts) */
  size_t n_local; /* owned particles */
  size_t cap;     /* allocated length of every array */
  double *x, *y, *z;       /* position [m] */
  double *vx, *vy, *vz;    /* velocity carried by the integrator [m/s] */
  double *wx, *wy, *wz;    /* velocity at which forces are evaluated (predicted) [m/s] */
  double *ax, *ay, *az;    /* acceleration [m/s^2] */
  double *mass;            /* [kg] */
  double *dens;            /* mixture density n = ε ρ carried by the integrator [kg/m^3] */
  double *dens_eval;       /* mixture density at which forces are evaluated [kg/m^3] */
  double *dens_rate;       /* dn/dt [kg/m^3/s] */
  double *pres;            /* pressure [Pa] */
  double *wsx, *wsy, *wsz; /* hydrostatic wall support Mᵀg: ∫_wall p W n dS = p ∇γ + ρ Mᵀg [1/s^2] */
  double *gamma;           /* wall kernel fraction γ [-] */
  double *ggx, *ggy, *ggz; /* ∇γ [1/m] */
  double *phi;             /* distance to the nearest wall [m] */
  double *nx, *ny, *nz;    /* wall normal ∇φ at the particle (into the domain) */
  int32_t *n_nbr;          /* liquid neighbours within the support (diagnostics) */
  int64_t *id;             /* stable id, 0-based in creation order */
};

/* Number of per-particle arrays of each type (for the memory estimate and for
 * permuting every array in one place). */
#define PART_FLUID_N_F64 28
#define PART_FLUID_BYTES (PART_FLUID_N_F64 * 8 + 4 + 8)

void part_fluid_init(struct part_fluid *p);
void part_fluid_reserve(struct part_fluid *p, size_t cap);
void part_fluid_free(struct part_fluid *p);
/* Releases the capacity beyond n (after filling: the store then holds exactly
 * what the run needs). */
void part_fluid_fit(struct part_fluid *p);
/* Pointers to every double array in a fixed order (PART_FLUID_N_F64 of them). */
void part_fluid_f64_arrays(struct part_fluid *p, double **arrays);

/* Reorders particles [0, n) so that new index i holds old index perm[i];
 * scratch must hold n doubles (reused for every field: no allocation). */
void part_fluid_permute(struct part_fluid *p, const uint32_t *perm, double *scratch);

/* Lattice fill: candidate points lo + (i + 1/2) dx inside `region` object
 * `obj` and at least `wall_clearance` inside the walls, skipping points that
 * lie in any region object < obj (regions never overlap twice). Appends the
 * particles with positions and the given velocity; other fields zero.
 * Returns the number added. */
size_t part_fluid_fill_lattice(struct part_fluid *p, const struct geom *regions, int obj,
                               const struct geom *walls, const double lo[3], const double hi[3],
                               double dx, double wall_clearance, const double velocity[3]);

#endif
