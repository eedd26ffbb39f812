/* Unit tests of the SPH kernels and their radial integrals (src/kernel.c).
 *
 * References for the constants checked here:
 *  - Wendland C2: H. Wendland, Adv. Comput. Math. 4 (1995) 389–396; its 3-D
 *    normalisation 21/(16π h³) for support 2h as tabulated by W. Dehnen &
 *    H. Aly, MNRAS 425 (2012) 1068–1082.
 *  - M4 cubic B-spline: J. J. Monaghan, Rep. Prog. Phys. 68 (2005) 1703–1759,
 *    normalisation 1/(π h³) in 3-D. */
#include <criterion/criterion.h>
#include <math.h>

#include "kernel.h"
#include "quadrature.h"

#define TEST_PI 3.14159265358979323846 /* M_PI is not ISO C */

static const enum kernel_kind kinds[2] = {KERNEL_WENDLAND_C2, KERNEL_CUBIC_SPLINE};

/* ∫W dV and ∫∇W dV by a composite 6-point Gauss–Legendre tensor rule on a
 * cube of 32³ panels around a kernel centred off the panel grid, so that the
 * support sphere and the kernel's internal breaks cut panels at random. The
 * rule converges like h^4–h^5 across those kinks; at 32 panels it is good to
 * ~1e-8 (checked against 16 and 64 panels), so 1e-6 is an honest bound. */
static void cartesian_moments(const struct kernel *k, double *mass, double grad[3]) {
  enum { NG = 6, NP = 32 };
  double gx[NG], gw[NG];
  gauss_legendre(NG, gx, gw);
  const double c[3] = {0.123 * k->h, -0.0456 * k->h, 0.0789 * k->h};
  double lo = -2.2 * k->h, pw = 4.4 * k->h / NP;
  double node[NG * NP], wt[NG * NP];
  for (int a = 0; a < NG * NP; a++) {
    node[a] = lo + pw * (a / NG + 0.5 + 0.5 * gx[a % NG]);
    wt[a] = 0.5 * pw * gw[a % NG];
  }
  *mass = grad[0] = grad[1] = grad[2] = 0.0;
  for (int a = 0; a < NG * NP; a++)
    for (int b = 0; b < NG * NP; b++)
      for (int d = 0; d < NG * NP; d++) {
        double dx = node[a] - c[0], dy = node[b] - c[1], dz = node[d] - c[2];
        double r = sqrt(dx * dx + dy * dy + dz * dz), w = wt[a] * wt[b] * wt[d];
        double f = kernel_f(k, r);
        *mass += w * kernel_w(k, r);
        grad[0] += w * f * dx;
        grad[1] += w * f * dy;
        grad[2] += w * f * dz;
      }
}

Test(kernel, normalised_and_gradient_integrates_to_zero) {
  for (int i = 0; i < 2; i++) {
    struct kernel k;
    kernel_init(&k, kinds[i], 0.01);
    double m, g[3];
    cartesian_moments(&k, &m, g);
    cr_expect(fabs(m - 1.0) < 1e-6, "%s: ∫W dV = %.12f", kernel_name(kinds[i]), m);
    /* ∫|∇W| dV ~ 1/h: scale the gradient moment by h */
    for (int a = 0; a < 3; a++)
      cr_expect(fabs(g[a]) * k.h < 1e-6, "%s: h ∫∇W dV[%d] = %.3e", kernel_name(kinds[i]), a, g[a] * k.h);
  }
}

Test(kernel, names) {
  cr_expect_str_eq(kernel_name(KERNEL_WENDLAND_C2), "wendland-c2");
  cr_expect_str_eq(kernel_name(KERNEL_CUBIC_SPLINE), "cubic-spline");
}

Test(kernel, wendland_constants) {
  struct kernel k;
  double h = 0.002;
  kernel_init(&k, KERNEL_WENDLAND_C2, h);
  cr_expect(fabs(k.sigma - 21.0 / (16.0 * TEST_PI * h * h * h)) < 1e-12 * k.sigma);
  cr_expect(fabs(k.sigma_f + 105.0 / (16.0 * TEST_PI * pow(h, 5))) < 1e-12 * fabs(k.sigma_f));
  cr_expect(fabs(k.support - 2.0 * h) < 1e-18);
  cr_expect(fabs(kernel_w(&k, 0.0) - k.sigma) < 1e-12 * k.sigma);
  cr_expect(kernel_w(&k, 2.0 * h) == 0.0 && kernel_f(&k, 2.0 * h) == 0.0);
}

/* F = W'(r)/r against a central difference of W (away from r = 0 and the
 * cubic spline's break at q = 1, where W'' jumps). */
Test(kernel, f_matches_finite_difference_of_w) {
  for (int i = 0; i < 2; i++) {
    struct kernel k;
    kernel_init(&k, kinds[i], 0.01);
    for (int j = 1; j < 200; j++) {
      double r = j * 0.01 * k.h;
      if (fabs(r - k.h) < 1e-3 * k.h) continue;
      double e = 1e-6 * k.h;
      double fd = (kernel_w(&k, r + e) - kernel_w(&k, r - e)) / (2.0 * e) / r;
      double f = kernel_f(&k, r), scale = fabs(k.sigma_f) * 3.0;
      cr_expect(fabs(f - fd) < 1e-6 * scale, "%s q=%.2f: F=%.9e fd=%.9e", kernel_name(kinds[i]), r / k.h, f, fd);
      cr_expect(fabs(kernel_dw(&k, r) - f * r) < 1e-12 * scale * k.h);
    }
  }
}

/* Ball mass against 1-D Gauss–Legendre of 4π r² W (split at q = 1). */
Test(kernel, ball_mass) {
  double gx[20], gw[20];
  gauss_legendre(20, gx, gw);
  for (int i = 0; i < 2; i++) {
    struct kernel k;
    kernel_init(&k, kinds[i], 0.01);
    cr_expect(kernel_ball_mass(&k, 0.0) == 0.0);
    cr_expect(fabs(kernel_ball_mass(&k, 2.0 * k.h) - 1.0) < 1e-14);
    cr_expect(kernel_ball_mass(&k, 3.0 * k.h) == 1.0);
    for (int j = 1; j <= 40; j++) {
      double t = j * 0.05 * k.h, s = 0.0;
      double brk[3] = {0.0, fmin(t, k.h), t};
      for (int p = 0; p < 2; p++) {
        double a = brk[p], b = brk[p + 1];
        for (int g = 0; g < 20 && b > a; g++) {
          double r = 0.5 * (a + b) + 0.5 * (b - a) * gx[g];
          s += 0.5 * (b - a) * gw[g] * 4.0 * TEST_PI * r * r * kernel_w(&k, r);
        }
      }
      cr_expect(fabs(kernel_ball_mass(&k, t) - s) < 1e-13, "%s t=%.2fh", kernel_name(kinds[i]), t / k.h);
    }
  }
}

/* Half-space fraction: symmetry, limits, its derivative against a central
 * difference and against the plane integral 2π ∫_{|d|}^{2h} W r dr by
 * Gauss–Legendre, and the value against ∫_d^{2h} A by Gauss–Legendre. */
Test(kernel, halfspace) {
  double gx[20], gw[20];
  gauss_legendre(20, gx, gw);
  for (int i = 0; i < 2; i++) {
    struct kernel k;
    kernel_init(&k, kinds[i], 0.01);
    const char *nm = kernel_name(kinds[i]);
    cr_expect(fabs(kernel_halfspace(&k, 0.0) - 0.5) < 1e-15);
    cr_expect(kernel_halfspace(&k, 2.0 * k.h) == 1.0 && kernel_halfspace(&k, 5.0 * k.h) == 1.0);
    cr_expect(kernel_halfspace(&k, -2.0 * k.h) == 0.0);
    cr_expect(fabs(kernel_halfspace(&k, (2.0 - 1e-12) * k.h) - 1.0) < 1e-12);
    for (int j = 0; j <= 44; j++) {
      double d = (j * 0.05 - 0.1) * k.h;
      double v = kernel_halfspace(&k, d);
      cr_expect(fabs(kernel_halfspace(&k, -d) - (1.0 - v)) < 1e-14, "%s: symmetry at d=%.2fh", nm, d / k.h);
      double e = 1e-5 * k.h;
      double fd = (kernel_halfspace(&k, d + e) - kernel_halfspace(&k, d - e)) / (2.0 * e);
      double a = kernel_halfspace_deriv(&k, d);
      cr_expect(fabs(a - fd) < 1e-7 / k.h, "%s d=%.2fh: A=%.10f fd=%.10f", nm, d / k.h, a * k.h, fd * k.h);
      /* A(d) by quadrature of the plane integral */
      double lo = fabs(d), s = 0.0;
      double brk[3] = {lo, fmax(lo, fmin(2.0 * k.h, k.h)), 2.0 * k.h};
      for (int p = 0; p < 2; p++)
        for (int g = 0; g < 20 && brk[p + 1] > brk[p]; g++) {
          double aa = brk[p], bb = brk[p + 1], r = 0.5 * (aa + bb) + 0.5 * (bb - aa) * gx[g];
          s += 0.5 * (bb - aa) * gw[g] * 2.0 * TEST_PI * r * kernel_w(&k, r);
        }
      if (lo < 2.0 * k.h) cr_expect(fabs(a - s) < 1e-12 / k.h, "%s: A(%.2fh) vs quadrature", nm, d / k.h);
    }
    /* the value: 1 - G(d) = ∫_d^{2h} A(s) ds for d >= 0, by quadrature of A */
    for (int j = 0; j <= 20; j++) {
      double d = j * 0.1 * k.h, s = 0.0;
      double brk[3] = {d, fmax(d, k.h), 2.0 * k.h};
      for (int p = 0; p < 2; p++)
        for (int g = 0; g < 20 && brk[p + 1] > brk[p]; g++) {
          double aa = brk[p], bb = brk[p + 1], r = 0.5 * (aa + bb) + 0.5 * (bb - aa) * gx[g];
          s += 0.5 * (bb - aa) * gw[g] * kernel_halfspace_deriv(&k, r);
        }
      cr_expect(fabs(1.0 - kernel_halfspace(&k, d) - s) < 1e-12, "%s: G(%.1fh)", nm, d / k.h);
    }
  }
}

/* The artificial viscosity's wall weight A(d) = −∫_{s > d} F(r) s²/(r² + η²) dV
 * (kernel.h) against the half space's volume integral itself, in cylindrical
 * coordinates about the wall normal (s along it, ρ across): composite
 * Gauss–Legendre, 16 panels of 20 points in s and in ρ, cut at the kernel's
 * break r = h where it meets a panel's range, converged to ~1e-10 relative
 * (32 panels agree; the two agree to 1.2e-10). kernel_wall_viscosity reduces it to one radial integral
 * by swapping the order of integration; 1e-8 relative is its bound. */
static double wall_viscosity_by_volume(const struct kernel *k, double d, double eta2) {
  enum { NG = 20, NP = 16 };
  double gx[NG], gw[NG];
  gauss_legendre(NG, gx, gw);
  const double R = k->support;
  double sum = 0.0;
  for (int ps = 0; ps < NP; ps++) {
    const double s_lo = d + (R - d) * ps / NP, s_hi = d + (R - d) * (ps + 1) / NP;
    for (int gs = 0; gs < NG; gs++) {
      const double s = 0.5 * (s_lo + s_hi) + 0.5 * (s_hi - s_lo) * gx[gs], ws = 0.5 * (s_hi - s_lo) * gw[gs];
      const double rho_max = sqrt(fmax(R * R - s * s, 0.0));
      /* the kernel's break r = h, at ρ = √(h² − s²) */
      const double brk = s < k->h ? sqrt(k->h * k->h - s * s) : 0.0;
      const double cuts[3] = {0.0, brk, rho_max};
      for (int part = 0; part < 2; part++)
        for (int pr = 0; pr < NP && cuts[part + 1] > cuts[part]; pr++) {
          const double lo = cuts[part] + (cuts[part + 1] - cuts[part]) * pr / NP;
          const double hi = cuts[part] + (cuts[part + 1] - cuts[part]) * (pr + 1) / NP;
          for (int gr = 0; gr < NG; gr++) {
            const double rho = 0.5 * (lo + hi) + 0.5 * (hi - lo) * gx[gr], wr = 0.5 * (hi - lo) * gw[gr];
            const double r2 = s * s + rho * rho;
            sum += ws * wr * 2.0 * TEST_PI * rho * kernel_f(k, sqrt(r2)) * s * s / (r2 + eta2);
          }
        }
    }
  }
  return -sum;
}

Test(kernel, wall_viscosity_is_the_half_space_integral) {
  for (int i = 0; i < 2; i++) {
    struct kernel k;
    kernel_init(&k, kinds[i], 0.01);
    const double eta2 = 0.01 * k.h * k.h;
    for (int j = 0; j <= 20; j++) {
      const double d = j * 0.1 * k.h;
      const double a = kernel_wall_viscosity(&k, d, eta2), ref = wall_viscosity_by_volume(&k, d, eta2);
      const double scale = wall_viscosity_by_volume(&k, 0.0, eta2);
      cr_expect(a >= 0.0, "%s: A(%.1fh) = %g < 0", kernel_name(kinds[i]), d / k.h, a);
      cr_expect(fabs(a - ref) <= 1e-8 * scale, "%s: A(%.1fh) = %.12g, volume integral %.12g", kernel_name(kinds[i]),
                d / k.h, a * k.h * k.h, ref * k.h * k.h);
    }
    cr_expect_eq(kernel_wall_viscosity(&k, 2.0 * k.h, eta2), 0.0);
    cr_expect_eq(kernel_wall_viscosity(&k, -k.h, eta2), kernel_wall_viscosity(&k, 0.0, eta2));
  }
}
