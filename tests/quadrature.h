/* Shared by the tests: Gauss–Legendre quadrature for the reference integrals. */
#ifndef DEMSPH_TESTS_QUADRATURE_H
#define DEMSPH_TESTS_QUADRATURE_H

#include <math.h>

#define QUAD_PI 3.14159265358979323846

/* Gauss–Legendre nodes and weights on [-1, 1] (Newton on P_n). */
static inline void gauss_legendre(int n, double *x, double *w) {
  for (int i = 0; i < n; i++) {
    double z = cos(QUAD_PI * (i + 0.75) / (n + 0.5)), dp = 1.0;
    for (int it = 0; it < 100; it++) {
      double p0 = 1.0, p1 = z;
      for (int k = 2; k <= n; k++) {
        double p2 = ((2 * k - 1) * z * p1 - (k - 1) * p0) / k;
        p0 = p1;
        p1 = p2;
      }
      dp = n * (z * p1 - p0) / (z * z - 1.0);
      double dz = p1 / dp;
      z -= dz;
      if (fabs(dz) < 1e-16) break;
    }
    x[i] = z;
    w[i] = 2.0 / ((1.0 - z * z) * dp * dp);
  }
}

#endif
