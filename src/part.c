/* part: structure-of-arrays particle stores and lattice filling. */
#include "part.h"

#include <stdlib.h>
#include <string.h>

void part_fluid_init(struct part_fluid *p) { memset(p, 0, sizeof *p); }

/* Every double array of the store, in one fixed order, and every float
 * array: reserve, free, permute and the checkpoint all go through these
 * lists so that a new field cannot be forgotten. */
static void f64_slots(struct part_fluid *p, double **slot[PART_FLUID_N_F64]) {
  double **list[PART_FLUID_N_F64] = {
      &p->x,    &p->y,    &p->z,    &p->vx,   &p->vy,        &p->vz,        &p->wx,   &p->wy,
      &p->wz,   &p->ax,   &p->ay,   &p->az,   &p->mass,      &p->dens,      &p->dens_eval, &p->dens_rate,
      &p->pres, &p->eps,  &p->cax,  &p->cay,  &p->caz,       &p->uwx,       &p->uwy,  &p->uwz};
  memcpy(slot, list, sizeof list);
}

static void f32_slots(struct part_fluid *p, float **slot[PART_FLUID_N_F32]) {
  float **list[PART_FLUID_N_F32] = {&p->wsx, &p->wsy, &p->wsz, &p->gamma, &p->ggx, &p->ggy,
                                    &p->ggz, &p->phi, &p->nx,  &p->ny,    &p->nz,  &p->wshear};
  memcpy(slot, list, sizeof list);
}

/* Whether the store holds the array of slot q: the voidage and the grains'
 * acceleration only with grain_fields (a liquid-only run saves their 32 bytes
 * per particle), the wall's velocity only with wall_motion_fields (24 bytes
 * where every wall stands still). */
static int f64_held(const struct part_fluid *p, double **q) {
  if (q == &p->eps || q == &p->cax || q == &p->cay || q == &p->caz) return p->grain_fields;
  if (q == &p->uwx || q == &p->uwy || q == &p->uwz) return p->wall_motion_fields;
  return 1;
}

void part_fluid_f64_arrays(struct part_fluid *p, double **a) {
  double **slot[PART_FLUID_N_F64];
  f64_slots(p, slot);
  for (int k = 0; k < PART_FLUID_N_F64; k++) a[k] = f64_held(p, slot[k]) ? *slot[k] : NULL;
}

void part_fluid_f32_arrays(struct part_fluid *p, float **a) {
  float **slot[PART_FLUID_N_F32];
  f32_slots(p, slot);
  for (int k = 0; k < PART_FLUID_N_F32; k++) a[k] = *slot[k];
}

/* *q grown from `had` to `cap` elements of `size` bytes, the new ones zero. */
static void *grow_zeroed(void *q, size_t had, size_t cap, size_t size) {
  char *r = core_realloc(q, cap * size);
  memset(r + had * size, 0, (cap - had) * size);
  return r;
}

void part_fluid_reserve(struct part_fluid *p, size_t cap) {
  if (cap <= p->cap) return;
  double **slot[PART_FLUID_N_F64];
  f64_slots(p, slot);
  for (int k = 0; k < PART_FLUID_N_F64; k++)
    if (f64_held(p, slot[k])) *slot[k] = grow_zeroed(*slot[k], p->cap, cap, sizeof(double));
  float **slot32[PART_FLUID_N_F32];
  f32_slots(p, slot32);
  for (int k = 0; k < PART_FLUID_N_F32; k++) *slot32[k] = grow_zeroed(*slot32[k], p->cap, cap, sizeof(float));
  p->n_nbr = grow_zeroed(p->n_nbr, p->cap, cap, sizeof(int32_t));
  p->id = grow_zeroed(p->id, p->cap, cap, sizeof(int64_t));
  p->cap = cap;
}

void part_fluid_fit(struct part_fluid *p) {
  if (p->cap == p->n || p->n == 0) return;
  double **slot[PART_FLUID_N_F64];
  f64_slots(p, slot);
  for (int k = 0; k < PART_FLUID_N_F64; k++)
    if (f64_held(p, slot[k])) *slot[k] = core_realloc(*slot[k], p->n * sizeof(double));
  float **slot32[PART_FLUID_N_F32];
  f32_slots(p, slot32);
  for (int k = 0; k < PART_FLUID_N_F32; k++) *slot32[k] = core_realloc(*slot32[k], p->n * sizeof(float));
  p->n_nbr = core_realloc(p->n_nbr, p->n * sizeof(int32_t));
  p->id = core_realloc(p->id, p->n * sizeof(int64_t));
  p->cap = p->n;
}

void part_fluid_free(struct part_fluid *p) {
  double *a[PART_FLUID_N_F64];
  part_fluid_f64_arrays(p, a);
  for (int k = 0; k < PART_FLUID_N_F64; k++) free(a[k]);
  float *b[PART_FLUID_N_F32];
  part_fluid_f32_arrays(p, b);
  for (int k = 0; k < PART_FLUID_N_F32; k++) free(b[k]);
  free(p->n_nbr);
  free(p->id);
  part_fluid_init(p);
}

void part_fluid_permute(struct part_fluid *p, const uint32_t *perm, double *scratch) {
  const size_t n = p->n;
  double *a[PART_FLUID_N_F64];
  part_fluid_f64_arrays(p, a);
  for (int k = 0; k < PART_FLUID_N_F64; k++) {
    double *src = a[k];
    if (!src) continue;
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) scratch[i] = src[perm[i]];
    memcpy(src, scratch, n * sizeof(double));
  }
  /* the floats, ids and neighbour counts through the same scratch */
  float *b[PART_FLUID_N_F32];
  part_fluid_f32_arrays(p, b);
  float *f32 = (float *)(void *)scratch;
  for (int k = 0; k < PART_FLUID_N_F32; k++) {
    float *src = b[k];
#pragma omp parallel for schedule(static)
    for (size_t i = 0; i < n; i++) f32[i] = src[perm[i]];
    memcpy(src, f32, n * sizeof(float));
  }
  int64_t *ids = (int64_t *)(void *)scratch;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) ids[i] = p->id[perm[i]];
  memcpy(p->id, ids, n * sizeof(int64_t));
  int32_t *cnt = (int32_t *)(void *)scratch;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) cnt[i] = p->n_nbr[perm[i]];
  memcpy(p->n_nbr, cnt, n * sizeof(int32_t));
}

static int inside_earlier_region(const struct geom *regions, int obj, const double x[3]) {
  for (int k = 0; k < obj; k++)
    if (geom_phi_object(regions, k, x, NULL) > 0.0) return 1;
  return 0;
}

size_t part_fluid_fill_lattice(struct part_fluid *p, const struct geom *regions, int obj,
                               const struct geom *walls, const double lo[3], const double hi[3],
                               double dx, double wall_clearance, const double velocity[3]) {
  long nx = (long)floor((hi[0] - lo[0]) / dx + 1e-9);
  long ny = (long)floor((hi[1] - lo[1]) / dx + 1e-9);
  long nz = (long)floor((hi[2] - lo[2]) / dx + 1e-9);
  size_t added = 0;
  for (long k = 0; k < nz; k++)
    for (long j = 0; j < ny; j++)
      for (long i = 0; i < nx; i++) {
        double x[3] = {lo[0] + (i + 0.5) * dx, lo[1] + (j + 0.5) * dx, lo[2] + (k + 0.5) * dx};
        if (geom_phi_object(regions, obj, x, NULL) <= 0.0) continue;
        if (geom_phi(walls, x, NULL, NULL) < wall_clearance) continue;
        if (inside_earlier_region(regions, obj, x)) continue;
        if (p->n == p->cap) part_fluid_reserve(p, p->cap ? 2 * p->cap : 1024);
        size_t a = p->n++;
        p->x[a] = x[0];
        p->y[a] = x[1];
        p->z[a] = x[2];
        p->vx[a] = p->wx[a] = velocity[0];
        p->vy[a] = p->wy[a] = velocity[1];
        p->vz[a] = p->wz[a] = velocity[2];
        p->id[a] = (int64_t)a;
        added++;
      }
  p->n_local = p->n;
  return added;
}

/* ------------------------------------------------------------ grains */

void part_solid_init(struct part_solid *s) { memset(s, 0, sizeof *s); }

static void solid_f64_slots(struct part_solid *s, double **slot[PART_SOLID_N_F64]) {
  double **list[PART_SOLID_N_F64] = {&s->x,  &s->y,  &s->z,  &s->vx, &s->vy,   &s->vz,   &s->ox,     &s->oy,
                                     &s->oz, &s->fx, &s->fy, &s->fz, &s->tx,   &s->ty,   &s->tz,     &s->hx,
                                     &s->hy, &s->hz, &s->diam, &s->mass, &s->inertia, &s->fpx, &s->fpy,
                                     &s->fpz, &s->fdx, &s->fdy, &s->fdz, &s->eps, &s->ulx,
                                     &s->uly, &s->ulz};
  memcpy(slot, list, sizeof list);
}

void part_solid_f64_arrays(struct part_solid *s, double **a) {
  double **slot[PART_SOLID_N_F64];
  solid_f64_slots(s, slot);
  for (int k = 0; k < PART_SOLID_N_F64; k++) a[k] = *slot[k];
}

static void *grow(void *p, size_t old_n, size_t new_n, size_t size) {
  char *q = core_realloc(p, new_n * size);
  if (new_n > old_n) memset(q + old_n * size, 0, (new_n - old_n) * size);
  return q;
}

static void solid_resize(struct part_solid *s, size_t cap) {
  double **slot[PART_SOLID_N_F64];
  solid_f64_slots(s, slot);
  for (int k = 0; k < PART_SOLID_N_F64; k++) *slot[k] = grow(*slot[k], s->cap, cap, sizeof(double));
  s->mat = grow(s->mat, s->cap, cap, sizeof(int32_t));
  s->n_contact = grow(s->n_contact, s->cap, cap, sizeof(int32_t));
  s->id = grow(s->id, s->cap, cap, sizeof(int64_t));
  const size_t K = PART_SOLID_SLOTS;
  s->slot_with = grow(s->slot_with, s->cap * K, cap * K, sizeof(int64_t));
  for (size_t i = s->cap * K; i < cap * K; i++) s->slot_with[i] = PART_SOLID_NO_PARTNER;
  s->slot_sx = grow(s->slot_sx, s->cap * K, cap * K, sizeof(double));
  s->slot_sy = grow(s->slot_sy, s->cap * K, cap * K, sizeof(double));
  s->slot_sz = grow(s->slot_sz, s->cap * K, cap * K, sizeof(double));
  s->slot_rx = grow(s->slot_rx, s->cap * K, cap * K, sizeof(double));
  s->slot_ry = grow(s->slot_ry, s->cap * K, cap * K, sizeof(double));
  s->slot_rz = grow(s->slot_rz, s->cap * K, cap * K, sizeof(double));
  s->cap = cap;
}

void part_solid_reserve(struct part_solid *s, size_t cap) {
  if (cap > s->cap) solid_resize(s, cap);
}

void part_solid_fit(struct part_solid *s) {
  if (s->cap != s->n && s->n > 0) solid_resize(s, s->n);
}

void part_solid_free(struct part_solid *s) {
  double **slot[PART_SOLID_N_F64];
  solid_f64_slots(s, slot);
  for (int k = 0; k < PART_SOLID_N_F64; k++) free(*slot[k]);
  free(s->mat);
  free(s->n_contact);
  free(s->id);
  free(s->slot_with);
  free(s->slot_sx);
  free(s->slot_sy);
  free(s->slot_sz);
  free(s->slot_rx);
  free(s->slot_ry);
  free(s->slot_rz);
  part_solid_init(s);
}

size_t part_solid_add(struct part_solid *s, const double x[3], double diam, double density, int32_t mat) {
  if (s->n == s->cap) part_solid_reserve(s, s->cap ? 2 * s->cap : 256);
  size_t i = s->n++;
  s->x[i] = x[0];
  s->y[i] = x[1];
  s->z[i] = x[2];
  s->diam[i] = diam;
  const double r = 0.5 * diam;
  s->mass[i] = density * (4.0 / 3.0) * 3.14159265358979323846 * r * r * r;
  s->inertia[i] = 0.4 * s->mass[i] * r * r;
  s->mat[i] = mat;
  s->eps[i] = 1.0;
  s->id[i] = (int64_t)i;
  s->n_local = s->n;
  return i;
}

static void permute_f64(double *a, const uint32_t *perm, size_t n, size_t stride, double *scratch) {
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++)
    for (size_t k = 0; k < stride; k++) scratch[i * stride + k] = a[(size_t)perm[i] * stride + k];
  memcpy(a, scratch, n * stride * sizeof(double));
}

static void permute_i64(int64_t *a, const uint32_t *perm, size_t n, size_t stride, double *scratch) {
  int64_t *t = (int64_t *)(void *)scratch;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++)
    for (size_t k = 0; k < stride; k++) t[i * stride + k] = a[(size_t)perm[i] * stride + k];
  memcpy(a, t, n * stride * sizeof(int64_t));
}

static void permute_i32(int32_t *a, const uint32_t *perm, size_t n, double *scratch) {
  int32_t *t = (int32_t *)(void *)scratch;
#pragma omp parallel for schedule(static)
  for (size_t i = 0; i < n; i++) t[i] = a[perm[i]];
  memcpy(a, t, n * sizeof(int32_t));
}

void part_solid_permute(struct part_solid *s, const uint32_t *perm, double *scratch) {
  const size_t n = s->n, K = PART_SOLID_SLOTS;
  double **slot[PART_SOLID_N_F64];
  solid_f64_slots(s, slot);
  for (int k = 0; k < PART_SOLID_N_F64; k++) permute_f64(*slot[k], perm, n, 1, scratch);
  permute_i32(s->mat, perm, n, scratch);
  permute_i32(s->n_contact, perm, n, scratch);
  permute_i64(s->id, perm, n, 1, scratch);
  permute_i64(s->slot_with, perm, n, K, scratch);
  permute_f64(s->slot_sx, perm, n, K, scratch);
  permute_f64(s->slot_sy, perm, n, K, scratch);
  permute_f64(s->slot_sz, perm, n, K, scratch);
  permute_f64(s->slot_rx, perm, n, K, scratch);
  permute_f64(s->slot_ry, perm, n, K, scratch);
  permute_f64(s->slot_rz, perm, n, K, scratch);
}
