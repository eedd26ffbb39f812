/* kernel: SPH smoothing kernels with compact support 2h, their derivatives and
 * the 1-D integrals that the wall kernel fraction γ needs.
 * The pair functions are static inline so that the pair loops inline them; the
 * kernel is chosen once per loop (callers switch on kind outside the loop). */
#ifndef DEMSPH_KERNEL_H
#define DEMSPH_KERNEL_H

#include <math.h>

enum kernel_kind {
  KERNEL_WENDLAND_C2 = 0, /* Wendland C2, 3-D (method.md §2, default) */
  KERNEL_CUBIC_SPLINE = 1 /* M4 cubic B-spline, 3-D */
};

struct kernel {
  enum kernel_kind kind;
  double h;       /* smoothing length [m]; support radius is 2h */
  double inv_h;   /* 1/h [1/m] */
  double support; /* 2h [m] */
  double sigma;   /* normalisation of W: W = sigma * w(q) [1/m^3] */
  double sigma_f; /* normalisation of F(r) = W'(r)/r: F = sigma_f * f(q) [1/m^5] */
};

/* Fills k for the given kind and h. */
void kernel_init(struct kernel *k, enum kernel_kind kind, double h);

/* Name used in case files ("wendland-c2", "cubic-spline"). */
const char *kernel_name(enum kernel_kind kind);

/* W(r) for r >= 0 (zero for r >= 2h). */
static inline double kernel_w(const struct kernel *k, double r) {
  double q = r * k->inv_h;
  if (q >= 2.0) return 0.0;
  if (k->kind == KERNEL_WENDLAND_C2) {
    double t = 1.0 - 0.5 * q;
    double t2 = t * t;
    return k->sigma * t2 * t2 * (2.0 * q + 1.0);
  }
  if (q < 1.0) return k->sigma * (1.0 - 1.5 * q * q + 0.75 * q * q * q);
  double t = 2.0 - q;
  return k->sigma * 0.25 * t * t * t;
}

/* F(r) = W'(r) / r, so that grad_a W_ab = F(r_ab) * (x_a - x_b). Finite at r = 0
 * for Wendland; for the cubic spline it tends to -3 sigma/h^2 as r -> 0. */
static inline double kernel_f(const struct kernel *k, double r) {
  double q = r * k->inv_h;
  if (q >= 2.0) return 0.0;
  if (k->kind == KERNEL_WENDLAND_C2) {
    double t = 1.0 - 0.5 * q;
    return k->sigma_f * t * t * t; /* sigma_f = -105/(16 pi h^5) */
  }
  /* cubic spline: dW/dq / (q h^2) */
  if (q < 1.0) return k->sigma_f * (-3.0 + 2.25 * q);
  double t = 2.0 - q;
  return k->sigma_f * (-0.75 * t * t / (q > 1e-12 ? q : 1e-12));
}

/* dW/dr (<= 0). */
static inline double kernel_dw(const struct kernel *k, double r) { return kernel_f(k, r) * r; }

/* ∫_{|y|<t} W(|y|) dy = ∫_0^t 4π r² W(r) dr: the kernel mass inside radius t
 * (0 at t = 0, 1 at t >= 2h). Exact to round-off (closed form or Gauss quadrature). */
double kernel_ball_mass(const struct kernel *k, double t);

/* Half-space fraction: ∫ W over the half space whose boundary plane lies at
 * signed distance d from the kernel centre (d > 0: centre inside the half space).
 * 0.5 at d = 0, 1 for d >= 2h, 0 for d <= -2h; derivative is kernel_halfspace_deriv. */
double kernel_halfspace(const struct kernel *k, double d);

/* d/dd of kernel_halfspace: 2π ∫_{|d|}^{2h} W(r) r dr (the kernel's integral
 * over the plane at distance d). */
double kernel_halfspace_deriv(const struct kernel *k, double d);
/* The artificial viscosity's share of the half space beyond a flat wall at
 * distance d >= 0 from the kernel centre:
 *   A(d) = −∫_{s > d} F(r) s² / (r² + η²) dV = −(2π/3) ∫_d^{2h} F(r) r (r³ − d³) / (r² + η²) dr,
 * s the distance from the centre normal to the wall (A >= 0, [1/m^2]). A
 * particle approaching the wall at the normal speed u_n < 0 feels the wall's
 * mirror of Monaghan's pair viscosity as −α c h A(d) u_n n (sph.c). By
 * Gauss–Legendre quadrature (set-up only: sph.c tabulates it). */
double kernel_wall_viscosity(const struct kernel *k, double d, double eta2);

#endif
