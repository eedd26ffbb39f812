/* geom_surface: the walls' surface φ = 0 as triangles, for ParaView only.
 *
 * Marching tetrahedra: every grid cube is cut into the 6 Kuhn tetrahedra
 * along its main diagonal (the same cut in every cube, so faces match and
 * there are no ambiguous cases). A vertex sits on every grid edge whose ends
 * have opposite signs, refined on the true φ; vertices are shared through a
 * cache of the edges starting in the two node layers a cube layer touches.
 * Triangles are oriented with their normal pointing into the domain. */
#include "geom.h"

#include <stdlib.h>
#include <string.h>

struct surf_grid {
  double lo[3], dx;
  int n[3];
};

/* Where the surface goes: the sink, and the counts so far (a vertex's index
 * is its place in the order of discovery, whether or not the sink keeps it). */
struct surf_out {
  const struct geom_surface_sink *sink;
  size_t n_vert, n_tri;
};

static void node_pos(const struct surf_grid *g, int i, int j, int k, double p[3]) {
  p[0] = g->lo[0] + i * g->dx;
  p[1] = g->lo[1] + j * g->dx;
  p[2] = g->lo[2] + k * g->dx;
}

static void sample_layer(const struct geom *walls, const struct surf_grid *g, int k, double *phi) {
  int n0 = g->n[0], rows = g->n[1];
#pragma omp parallel for schedule(static)
  for (int j = 0; j < rows; j++)
    for (int i = 0; i < n0; i++) {
      double p[3];
      node_pos(g, i, j, k, p);
      phi[(size_t)j * n0 + i] = geom_phi(walls, p, NULL, NULL);
    }
}

/* The point of φ = 0 between a (φ = va > 0 or not) and b (opposite side):
 * linear interpolation, then a few Illinois steps on the true φ. */
static void edge_point(const struct geom *walls, const double a[3], double va, const double b[3], double vb,
                       double out[3]) {
  double ta = 0.0, tb = 1.0, t = 0.0;
  int side = 0;
  for (int it = 0; it < 6; it++) {
    t = (ta * vb - tb * va) / (vb - va);
    if (!(t >= ta && t <= tb)) t = 0.5 * (ta + tb);
    for (int i = 0; i < 3; i++) out[i] = a[i] + t * (b[i] - a[i]);
    if (it == 5) break;
    double v = geom_phi(walls, out, NULL, NULL);
    if (v == 0.0) break;
    if ((v > 0.0) == (vb > 0.0)) {
      tb = t;
      vb = v;
      if (side == -1) va *= 0.5;
      side = -1;
    } else {
      ta = t;
      va = v;
      if (side == 1) vb *= 0.5;
      side = 1;
    }
  }
}

static int32_t add_vertex(struct surf_out *o, const double p[3]) {
  CORE_ASSERT(o->n_vert < INT32_MAX);
  if (o->sink->vertex) o->sink->vertex(o->sink->ctx, p);
  return (int32_t)o->n_vert++;
}

/* Adds a triangle. Its orientation is decided on the midpoints of its three
 * grid edges (never degenerate, unlike the vertices when φ = 0 at a node):
 * the normal should point along `up`, from the wall side to the domain. */
static void add_triangle(struct surf_out *o, int32_t a, int32_t b, int32_t c, const double ma[3],
                         const double mb[3], const double mc[3], const double up[3]) {
  double e1[3], e2[3], nrm[3];
  vec3_sub(mb, ma, e1);
  vec3_sub(mc, ma, e2);
  vec3_cross(e1, e2, nrm);
  const int flip = vec3_dot(nrm, up) < 0.0;
  const int32_t v[3] = {a, flip ? c : b, flip ? b : c};
  if (o->sink->triangle) o->sink->triangle(o->sink->ctx, v);
  o->n_tri++;
}

/* One cube layer between node layers k and k + 1. */
struct surf_layer {
  const struct geom *walls;
  const struct surf_grid *g;
  int k;
  const double *phi[2];  /* φ of node layers k, k + 1 */
  int32_t *cache[2];     /* vertex of the edge (node, direction 1..7), or -1 */
};

/* Vertex on the edge from cube corner ca to cb (cb's bits a superset of ca's)
 * of the cube at (i, j): cached by its start node and direction. */
static int32_t edge_vertex(struct surf_layer *L, struct surf_out *o, int i, int j, int ca, int cb) {
  int n0 = L->g->n[0];
  int ia = i + (ca & 1), ja = j + ((ca >> 1) & 1), la = (ca >> 2) & 1;
  int ib = i + (cb & 1), jb = j + ((cb >> 1) & 1), lb = (cb >> 2) & 1;
  size_t na = (size_t)ja * n0 + ia, nb = (size_t)jb * n0 + ib;
  int32_t *slot = &L->cache[la][na * 7 + (size_t)(cb - ca - 1)];
  if (*slot >= 0) return *slot;
  double pa[3], pb[3], p[3];
  node_pos(L->g, ia, ja, L->k + la, pa);
  node_pos(L->g, ib, jb, L->k + lb, pb);
  edge_point(L->walls, pa, L->phi[la][na], pb, L->phi[lb][nb], p);
  *slot = add_vertex(o, p);
  return *slot;
}

/* Kuhn tetrahedra: paths 0 -> e_a -> e_a + e_b -> 7 over the 6 axis orders. */
static const int kuhn[6][4] = {{0, 1, 3, 7}, {0, 1, 5, 7}, {0, 2, 3, 7}, {0, 2, 6, 7}, {0, 4, 5, 7}, {0, 4, 6, 7}};

static void polygonise_tet(struct surf_layer *L, struct surf_out *o, int i, int j, const int tv[4],
                           const double pos[8][3], const double val[8]) {
  int in[4], out[4], n_in = 0, n_out = 0;
  for (int v = 0; v < 4; v++) {
    if (val[tv[v]] > 0.0) in[n_in++] = tv[v];
    else out[n_out++] = tv[v];
  }
  if (n_in == 0 || n_out == 0) return;
  double up[3] = {0.0, 0.0, 0.0}; /* from the wall side towards the domain */
  for (int a = 0; a < 3; a++) {
    for (int v = 0; v < n_in; v++) up[a] += pos[in[v]][a] / n_in;
    for (int v = 0; v < n_out; v++) up[a] -= pos[out[v]][a] / n_out;
  }
#define EV(p, q) edge_vertex(L, o, i, j, (p) < (q) ? (p) : (q), (p) < (q) ? (q) : (p))
#define MID(p, q, m) \
  double m[3] = {0.5 * (pos[p][0] + pos[q][0]), 0.5 * (pos[p][1] + pos[q][1]), 0.5 * (pos[p][2] + pos[q][2])}
  if (n_in == 1 || n_out == 1) {
    int lone = n_in == 1 ? in[0] : out[0];
    const int *rest = n_in == 1 ? out : in;
    MID(lone, rest[0], m0);
    MID(lone, rest[1], m1);
    MID(lone, rest[2], m2);
    add_triangle(o, EV(lone, rest[0]), EV(lone, rest[1]), EV(lone, rest[2]), m0, m1, m2, up);
  } else { /* two and two: a quad, in cyclic order */
    MID(in[0], out[0], ma);
    MID(in[0], out[1], mb);
    MID(in[1], out[1], mc);
    MID(in[1], out[0], md);
    int32_t a = EV(in[0], out[0]), b = EV(in[0], out[1]), c = EV(in[1], out[1]), d = EV(in[1], out[0]);
    add_triangle(o, a, b, c, ma, mb, mc, up);
    add_triangle(o, a, c, d, ma, mc, md, up);
  }
#undef MID
#undef EV
}

static void polygonise_layer(struct surf_layer *L, struct surf_out *o) {
  const struct surf_grid *g = L->g;
  for (int j = 0; j + 1 < g->n[1]; j++)
    for (int i = 0; i + 1 < g->n[0]; i++) {
      double pos[8][3], val[8];
      int any_in = 0, any_out = 0;
      for (int c = 0; c < 8; c++) {
        int ci = i + (c & 1), cj = j + ((c >> 1) & 1), cl = (c >> 2) & 1;
        node_pos(g, ci, cj, L->k + cl, pos[c]);
        val[c] = L->phi[cl][(size_t)cj * g->n[0] + ci];
        if (val[c] > 0.0) any_in = 1;
        else any_out = 1;
      }
      if (!(any_in && any_out)) continue;
      for (int t = 0; t < 6; t++) polygonise_tet(L, o, i, j, kuhn[t], (const double(*)[3])pos, val);
    }
}

static void surface_grid(const double lo[3], const double hi[3], double dx, struct surf_grid *g) {
  CORE_ASSERT(dx > 0.0);
  g->dx = dx;
  for (int a = 0; a < 3; a++) { /* padded by a cell so that containers close */
    g->lo[a] = lo[a] - dx;
    g->n[a] = (int)ceil((hi[a] - lo[a]) / dx - 1e-9) + 3;
  }
}

size_t geom_surface_work_bytes(const double lo[3], const double hi[3], double dx) {
  struct surf_grid g;
  surface_grid(lo, hi, dx, &g);
  return (size_t)g.n[0] * g.n[1] * (2 * sizeof(double) + 2 * 7 * sizeof(int32_t));
}

void geom_surface_stream(const struct geom *walls, const double lo[3], const double hi[3], double dx,
                         const struct geom_surface_sink *sink, size_t *n_vert, size_t *n_tri) {
  struct surf_grid g;
  surface_grid(lo, hi, dx, &g);
  size_t layer = (size_t)g.n[0] * g.n[1];
  double *phi[2] = {core_alloc(layer * sizeof(double)), core_alloc(layer * sizeof(double))};
  int32_t *cache[2] = {core_alloc(7 * layer * sizeof(int32_t)), core_alloc(7 * layer * sizeof(int32_t))};
  memset(cache[0], 0xff, 7 * layer * sizeof(int32_t)); /* -1: no vertex yet */
  sample_layer(walls, &g, 0, phi[0]);
  struct surf_out o = {sink, 0, 0};
  for (int k = 0; k + 1 < g.n[2]; k++) {
    sample_layer(walls, &g, k + 1, phi[1]);
    memset(cache[1], 0xff, 7 * layer * sizeof(int32_t));
    struct surf_layer L = {walls, &g, k, {phi[0], phi[1]}, {cache[0], cache[1]}};
    polygonise_layer(&L, &o);
    /* layer k + 1 becomes the bottom of the next cube layer, its cache kept */
    double *tp = phi[0];
    phi[0] = phi[1];
    phi[1] = tp;
    int32_t *tc = cache[0];
    cache[0] = cache[1];
    cache[1] = tc;
  }
  free(phi[0]);
  free(phi[1]);
  free(cache[0]);
  free(cache[1]);
  if (n_vert) *n_vert = o.n_vert;
  if (n_tri) *n_tri = o.n_tri;
}

/* The in-memory sink: growable arrays. */
struct surf_arrays {
  struct geom_surface *s;
  size_t cap_vert, cap_tri;
};

static void keep_vertex(void *ctx, const double p[3]) {
  struct surf_arrays *a = ctx;
  struct geom_surface *s = a->s;
  if (s->n_vert == a->cap_vert) {
    a->cap_vert = a->cap_vert ? 2 * a->cap_vert : 1024;
    s->xyz = core_realloc(s->xyz, a->cap_vert * 3 * sizeof *s->xyz);
  }
  memcpy(s->xyz + 3 * s->n_vert++, p, 3 * sizeof *p);
}

static void keep_triangle(void *ctx, const int32_t v[3]) {
  struct surf_arrays *a = ctx;
  struct geom_surface *s = a->s;
  if (s->n_tri == a->cap_tri) {
    a->cap_tri = a->cap_tri ? 2 * a->cap_tri : 1024;
    s->tri = core_realloc(s->tri, a->cap_tri * 3 * sizeof *s->tri);
  }
  memcpy(s->tri + 3 * s->n_tri++, v, 3 * sizeof *v);
}

void geom_surface_extract(const struct geom *walls, const double lo[3], const double hi[3], double dx,
                          struct geom_surface *out) {
  memset(out, 0, sizeof *out);
  struct surf_arrays a = {out, 0, 0};
  const struct geom_surface_sink sink = {&a, keep_vertex, keep_triangle};
  geom_surface_stream(walls, lo, hi, dx, &sink, NULL, NULL);
}

void geom_surface_free(struct geom_surface *s) {
  free(s->xyz);
  free(s->tri);
  memset(s, 0, sizeof *s);
}
