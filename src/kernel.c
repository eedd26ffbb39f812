/* kernel: normalisation constants and the closed-form radial integrals of the
 * SPH kernels (method.md §2).
 *
 * Both kernels are piecewise polynomials in q = r/h, W = sigma * w(q). Every
 * integral γ needs is a moment ∫ q^m w(q) dq over an interval, which is
 * evaluated exactly from the polynomial coefficients: no quadrature, no
 * tables, accurate to round-off. The one exception is the artificial
 * viscosity's wall weight (kernel_wall_viscosity), whose 1/(r² + η²) is not
 * polynomial: Gauss–Legendre, at set-up only. */
#include "kernel.h"

#include "core.h"

/* M_PI is not ISO C. */
#define KERNEL_PI 3.14159265358979323846

/* One polynomial piece of w(q) on [q_lo, q_hi): w = Σ c[i] q^i. */
struct kernel_piece {
  double q_lo, q_hi;
  double c[6];
};

/* Wendland C2: (1 - q/2)^4 (2q + 1) expanded = 1 - 5/2 q^2 + 5/2 q^3 - 15/16 q^4 + 1/8 q^5. */
static const struct kernel_piece wendland_pieces[1] = {
    {0.0, 2.0, {1.0, 0.0, -2.5, 2.5, -15.0 / 16.0, 0.125}},
};

/* M4 cubic B-spline: 1 - 3/2 q^2 + 3/4 q^3 on [0,1); (2 - q)^3 / 4 on [1,2). */
static const struct kernel_piece cubic_pieces[2] = {
    {0.0, 1.0, {1.0, 0.0, -1.5, 0.75, 0.0, 0.0}},
    {1.0, 2.0, {2.0, -3.0, 1.5, -0.25, 0.0, 0.0}},
};

static const struct kernel_piece *kernel_pieces(enum kernel_kind kind, int *n) {
  if (kind == KERNEL_WENDLAND_C2) {
    *n = 1;
    return wendland_pieces;
  }
  *n = 2;
  return cubic_pieces;
}

/* sigma h^3, the dimensionless normalisation (Wendland 1995 / Dehnen & Aly 2012
 * for C2 in 3-D: 21/(16π); Monaghan 2005 for M4 in 3-D: 1/π). */
static double kernel_sigma_h3(enum kernel_kind kind) {
  return kind == KERNEL_WENDLAND_C2 ? 21.0 / (16.0 * KERNEL_PI) : 1.0 / KERNEL_PI;
}

void kernel_init(struct kernel *k, enum kernel_kind kind, double h) {
  CORE_ASSERT(h > 0.0);
  k->kind = kind;
  k->h = h;
  k->inv_h = 1.0 / h;
  k->support = 2.0 * h;
  k->sigma = kernel_sigma_h3(kind) / (h * h * h);
  if (kind == KERNEL_WENDLAND_C2) {
    /* dW/dr = -5 sigma q (1 - q/2)^3 / h, divided by r = q h */
    k->sigma_f = -5.0 * k->sigma / (h * h);
  } else {
    /* kernel_f codes dw/dq / q; the factor is sigma / h^2 */
    k->sigma_f = k->sigma / (h * h);
  }
}

const char *kernel_name(enum kernel_kind kind) {
  switch (kind) {
  case KERNEL_WENDLAND_C2: return "wendland-c2";
  case KERNEL_CUBIC_SPLINE: return "cubic-spline";
  }
  return "unknown";
}

/* Antiderivative of q^m p(q) at q, vanishing at 0, for one polynomial piece:
 * q^(m+1) Σ c[i] q^i / (i+m+1), by Horner (called once per ray in γ's build). */
static double piece_antideriv(const double c[6], int m, double q) {
  double s = 0.0;
  for (int i = 5; i >= 0; i--) s = s * q + c[i] / (double)(i + m + 1);
  double qm = q;
  for (int i = 0; i < m; i++) qm *= q;
  return s * qm;
}

/* ∫_a^b q^m w(q) dq over the kernel's pieces, for 0 <= a <= b <= 2. */
static double kernel_moment(enum kernel_kind kind, int m, double a, double b) {
  int n;
  const struct kernel_piece *p = kernel_pieces(kind, &n);
  double s = 0.0;
  for (int i = 0; i < n; i++) {
    double lo = a > p[i].q_lo ? a : p[i].q_lo;
    double hi = b < p[i].q_hi ? b : p[i].q_hi;
    if (hi > lo) s += piece_antideriv(p[i].c, m, hi) - piece_antideriv(p[i].c, m, lo);
  }
  return s;
}

double kernel_ball_mass(const struct kernel *k, double t) {
  if (t <= 0.0) return 0.0;
  double q = t * k->inv_h;
  if (q >= 2.0) return 1.0;
  return 4.0 * KERNEL_PI * kernel_sigma_h3(k->kind) * kernel_moment(k->kind, 2, 0.0, q);
}

double kernel_halfspace_deriv(const struct kernel *k, double d) {
  double u = fabs(d) * k->inv_h;
  if (u >= 2.0) return 0.0;
  /* 2π ∫_{|d|}^{2h} W r dr = 2π sigma h^2 ∫_u^2 q w dq */
  return 2.0 * KERNEL_PI * kernel_sigma_h3(k->kind) * k->inv_h * kernel_moment(k->kind, 1, u, 2.0);
}

/* ∫_0^D A(s) ds with A(s) = 2π ∫_s^{2h} W r dr. Swapping the order of
 * integration, ∫_0^U ∫_u^2 q w dq du = ∫_0^U q^2 w dq + U ∫_U^2 q w dq
 * (U = D/h), a closed form. */
double kernel_halfspace(const struct kernel *k, double d) {
  double u = fabs(d) * k->inv_h;
  if (u >= 2.0) return d > 0.0 ? 1.0 : 0.0;
  double inner = kernel_moment(k->kind, 2, 0.0, u) + u * kernel_moment(k->kind, 1, u, 2.0);
  double half = 2.0 * KERNEL_PI * kernel_sigma_h3(k->kind) * inner;
  return d >= 0.0 ? 0.5 + half : 0.5 - half;
}

/* 10-point Gauss–Legendre on [-1, 1] (Abramowitz & Stegun 25.4.30). */
static const double GL10_X[5] = {0.1488743389816312, 0.4333953941292472, 0.6794095682990244, 0.8650633666889845,
                                 0.9739065285171717};
static const double GL10_W[5] = {0.2955242247147529, 0.2692667193099963, 0.2190863625159820, 0.1494513491505806,
                                 0.0666713443086881};

/* ∫_lo^hi F(r) r (r³ − d³) / (r² + η²) dr, the integrand smooth on [lo, hi]:
 * 8 sub-intervals of 10 points (1/(r² + η²) varies fast near r = η). */
static double wall_viscosity_piece(const struct kernel *k, double d, double eta2, double lo, double hi) {
  const int n_sub = 8;
  const double d3 = d * d * d, len = (hi - lo) / n_sub;
  double s = 0.0;
  for (int j = 0; j < n_sub; j++) {
    const double mid = lo + (j + 0.5) * len, half = 0.5 * len;
    for (int i = 0; i < 5; i++)
      for (int sign = -1; sign <= 1; sign += 2) {
        const double r = mid + sign * half * GL10_X[i];
        s += half * GL10_W[i] * kernel_f(k, r) * r * (r * r * r - d3) / (r * r + eta2);
      }
  }
  return s;
}

double kernel_wall_viscosity(const struct kernel *k, double d, double eta2) {
  if (d < 0.0) d = 0.0;
  if (d >= k->support) return 0.0;
  /* the cubic spline's F has a kink at r = h: one rule per piece */
  double s;
  if (k->kind == KERNEL_CUBIC_SPLINE && d < k->h)
    s = wall_viscosity_piece(k, d, eta2, d, k->h) + wall_viscosity_piece(k, d, eta2, k->h, k->support);
  else
    s = wall_viscosity_piece(k, d, eta2, d, k->support);
  return -2.0 * KERNEL_PI / 3.0 * s;
}
