/* geom_mesh: walls from closed triangle meshes (method.md §5).
 *
 * A mesh becomes a signed distance in four steps: the triangles are read
 * (STL, ASCII or binary) and welded into an indexed surface; the surface is
 * checked closed and consistently oriented (the sign of a distance needs an
 * inside); a bounding-volume hierarchy (BVH) finds the nearest triangle of
 * any point, and the angle-weighted pseudo-normal of the nearest feature
 * (face, edge or vertex) gives the sign (Bærentzen & Aanæs 2005: for a closed
 * 2-manifold, (p − q)·N > 0 exactly when p is outside); the distance is
 * sampled on a regular grid, which geom_phi interpolates trilinearly. The
 * grid is what runs; the triangles stay for the exact queries (γ's ball
 * classification), the check that the grid resolves the mesh, and the tests.
 *
 * Deterministic: welding keeps the lowest corner index of each group, the
 * hierarchy is built by sorts with index tie-breaks, nodes of the grid are
 * computed independently of each other, so grids are bit-identical for any
 * thread count and for the ASCII or binary file of the same triangles. */
#define _POSIX_C_SOURCE 200809L
#include "geom.h"

#include <errno.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <xxhash.h>

#define WELD_REL 1e-6        /* corners closer than this times the box diagonal are one vertex */
#define DEGENERATE_SIN 1e-12 /* a triangle with |e1 × e2| below this times its longest edge² has no normal */
#define FLAT_REL 1e-10       /* coplanarity tolerance of geom_mesh_ball, times the box diagonal */
#define BVH_LEAF 4           /* triangles per leaf at most */
#define STL_MAX_BYTES 1e9    /* 20 million binary triangles: far beyond what the grids here can resolve */
#define BVH_STACK 256        /* deeper than any median-split tree of < 2^31 triangles */
#define GRID_MAX_NODES 2e8   /* 1.6 GB of doubles: beyond it the grid spacing is surely a mistake */
#define CACHE_VERSION 1u     /* bump when the sampled values change for the same inputs */

/* ------------------------------------------------------------ small helpers */

static void copy3(double d[3], const double s[3]) { memcpy(d, s, 3 * sizeof *d); }

static void normalize3(double v[3]) {
  double l = vec3_norm(v);
  if (l > 0.0)
    for (int i = 0; i < 3; i++) v[i] /= l;
}

static const double *vertex(const struct geom_mesh *m, int t, int k) { return m->vert + 3 * (size_t)m->tri[3 * (size_t)t + k]; }

/* The last path component, for messages that would otherwise be a screen wide. */
static const char *base_name(const char *path) {
  const char *s = strrchr(path, '/');
  return s ? s + 1 : path;
}

/* ------------------------------------------------------------- STL reading */

/* A growing list of triangles, 9 coordinates each. */
struct soup {
  double *xyz;
  size_t n, cap;
};

static void soup_push(struct soup *s, const double c[9]) {
  if (s->n == s->cap) {
    s->cap = s->cap ? 2 * s->cap : 1024;
    s->xyz = core_realloc(s->xyz, s->cap * 9 * sizeof *s->xyz);
  }
  memcpy(s->xyz + 9 * s->n++, c, 9 * sizeof *c);
}

static uint32_t le32(const unsigned char *b) {
  return (uint32_t)b[0] | (uint32_t)b[1] << 8 | (uint32_t)b[2] << 16 | (uint32_t)b[3] << 24;
}

static double le_float(const unsigned char *b) {
  uint32_t u = le32(b);
  float f;
  memcpy(&f, &u, sizeof f);
  return (double)f;
}

/* Binary STL: 80 bytes of header, the count, then 50 bytes per triangle
 * (normal, three corners as float32, a 16-bit attribute). The stored normal
 * is ignored: the corner order defines the orientation. */
static void parse_binary(const unsigned char *buf, size_t n_tri, double scale, struct soup *s) {
  for (size_t t = 0; t < n_tri; t++) {
    const unsigned char *r = buf + 84 + 50 * t + 12;
    double c[9];
    for (int i = 0; i < 9; i++) c[i] = scale * le_float(r + 4 * i);
    soup_push(s, c);
  }
}

/* The next line of text (NUL-terminated in place), leading blanks skipped;
 * NULL at the end. */
static char *next_line(char **cursor, char *end) {
  char *p = *cursor;
  if (p >= end) return NULL;
  char *nl = memchr(p, '\n', (size_t)(end - p));
  char *stop = nl ? nl : end;
  *stop = '\0';
  *cursor = stop + 1;
  while (*p == ' ' || *p == '\t' || *p == '\r') p++;
  return p;
}

static int starts_word(const char *line, const char *word) {
  size_t n = strlen(word);
  return strncmp(line, word, n) == 0 && (line[n] == '\0' || strchr(" \t\r", line[n]));
}

/* "vertex x y z" into c (finite numbers only). */
static int parse_vertex(const char *line, double scale, double c[3]) {
  const char *p = line + 6;
  for (int i = 0; i < 3; i++) {
    char *e;
    c[i] = strtod(p, &e);
    if (e == p || !isfinite(c[i])) return -1;
    c[i] *= scale;
    p = e;
  }
  while (*p == ' ' || *p == '\t' || *p == '\r') p++;
  return *p ? -1 : 0;
}

/* ASCII STL, line by line: solid / facet / outer loop / 3 × vertex / endloop
 * / endfacet / endsolid (several solids may follow each other). */
static int parse_ascii(char *text, size_t len, double scale, const char *path, struct soup *s,
                       struct core_err *err) {
  char *cur = text, *end = text + len, *line;
  int lineno = 0, n_corner = -1; /* -1: outside a facet */
  double c[9];
  while ((line = next_line(&cur, end)) != NULL) {
    lineno++;
    if (!*line || starts_word(line, "solid") || starts_word(line, "endsolid") || starts_word(line, "outer") ||
        starts_word(line, "endloop"))
      continue;
    if (starts_word(line, "facet") && n_corner < 0) {
      n_corner = 0;
    } else if (starts_word(line, "vertex") && n_corner >= 0 && n_corner < 3) {
      if (parse_vertex(line, scale, c + 3 * n_corner++) != 0)
        return core_fail(err, CORE_ERR_INPUT, "%s:%d: expected 'vertex' and three finite numbers", path, lineno);
    } else if (starts_word(line, "endfacet") && n_corner == 3) {
      soup_push(s, c);
      n_corner = -1;
    } else {
      return core_fail(err, CORE_ERR_INPUT, "%s:%d: unexpected '%.32s' (a facet holds 'outer loop', three "
                       "'vertex' lines and 'endloop')", path, lineno, line);
    }
  }
  if (n_corner >= 0) return core_fail(err, CORE_ERR_INPUT, "%s: the file ends inside a facet", path);
  return CORE_OK;
}

static int read_file(const char *path, unsigned char **buf, size_t *len, struct core_err *err) {
  FILE *f = fopen(path, "rb");
  if (!f) return core_fail(err, CORE_ERR_INPUT, "cannot open '%s': %s", path, strerror(errno));
  /* a device such as /dev/zero never ends, and a huge file is surely not the
   * mesh meant: refuse both before reading */
  struct stat st;
  const char *why = fstat(fileno(f), &st) != 0 ? strerror(errno)
                    : !S_ISREG(st.st_mode)      ? "not a regular file"
                    : st.st_size > STL_MAX_BYTES ? "larger than 1 GB"
                                                 : NULL;
  if (why) {
    fclose(f);
    return core_fail(err, CORE_ERR_INPUT, "cannot read '%s': %s", path, why);
  }
  size_t cap = 1 << 16, n = 0, got;
  unsigned char *b = core_alloc(cap + 1);
  while ((got = fread(b + n, 1, cap - n, f)) > 0) {
    n += got;
    if (n == cap) b = core_realloc(b, (cap *= 2) + 1);
  }
  int bad = ferror(f);
  fclose(f);
  if (bad) {
    free(b);
    return core_fail(err, CORE_ERR_INPUT, "cannot read '%s'", path);
  }
  b[n] = '\0'; /* the ASCII parser's sentinel */
  *buf = b;
  *len = n;
  return CORE_OK;
}

int geom_mesh_read_stl(struct geom_mesh *m, const char *path, double scale, struct core_err *err) {
  unsigned char *buf = NULL;
  size_t len = 0;
  memset(m, 0, sizeof *m);
  int rc = read_file(path, &buf, &len, err);
  if (rc) return rc;
  const uint64_t file_hash = XXH64(buf, len, 0); /* before the ASCII parser writes into buf */
  struct soup s = {NULL, 0, 0};
  /* The size decides: exporters write "solid" at the head of binary files too. */
  const size_t n_bin = len >= 84 ? le32(buf + 80) : 0;
  const char *head = (const char *)buf;
  while (len && (*head == ' ' || *head == '\t' || *head == '\n' || *head == '\r')) head++;
  if (len >= 84 && len == 84 + 50 * n_bin)
    parse_binary(buf, n_bin, scale, &s);
  else if (starts_word(head, "solid"))
    rc = parse_ascii((char *)buf, len, scale, path, &s, err);
  else
    rc = core_fail(err, CORE_ERR_INPUT,
                   "%s: not an STL file: neither binary (%zu bytes is not 84 + 50 x the %zu triangles its header "
                   "announces) nor ASCII (it does not start with 'solid')", path, len, n_bin);
  if (!rc) rc = geom_mesh_from_triangles(m, s.xyz, s.n, path, err);
  if (!rc) {
    m->file_hash = file_hash;
    m->scale = scale;
  }
  free(s.xyz);
  free(buf);
  return rc;
}

/* ---------------------------------------------------------------- welding */

struct weld_key {
  int64_t cell[3]; /* cell of side tol holding the corner */
  size_t idx;      /* corner index */
};

static int cmp_cell(const int64_t a[3], const int64_t b[3]) {
  for (int i = 0; i < 3; i++)
    if (a[i] != b[i]) return a[i] < b[i] ? -1 : 1;
  return 0;
}

static int cmp_weld(const void *pa, const void *pb) {
  const struct weld_key *a = pa, *b = pb;
  int c = cmp_cell(a->cell, b->cell);
  return c ? c : (a->idx > b->idx) - (a->idx < b->idx);
}

static size_t uf_find(size_t *parent, size_t i) {
  while (parent[i] != i) {
    parent[i] = parent[parent[i]];
    i = parent[i];
  }
  return i;
}

/* The root of a group is its lowest corner index, whatever the order of the
 * unions: the welded vertices do not depend on how the corners were visited. */
static void uf_union(size_t *parent, size_t a, size_t b) {
  a = uf_find(parent, a);
  b = uf_find(parent, b);
  if (a < b) parent[b] = a;
  else if (b < a) parent[a] = b;
}

/* The first key of cell c in the sorted keys (n if none is >= c). */
static size_t first_in_cell(const struct weld_key *key, size_t n, const int64_t c[3]) {
  size_t lo = 0, hi = n;
  while (lo < hi) {
    size_t mid = lo + (hi - lo) / 2;
    if (cmp_cell(key[mid].cell, c) < 0) lo = mid + 1;
    else hi = mid;
  }
  return lo;
}

static int within(const double *a, const double *b, double tol) {
  return fabs(a[0] - b[0]) <= tol && fabs(a[1] - b[1]) <= tol && fabs(a[2] - b[2]) <= tol;
}

/* Groups the n corners that lie within tol of each other (max norm, closed
 * under chains): with cells of side tol, partners lie in the 27 cells around
 * a corner's own. Returns the union-find parents; the caller frees them. */
static size_t *weld_groups(const double *xyz, size_t n, double tol) {
  struct weld_key *key = core_alloc(n * sizeof *key);
  size_t *parent = core_alloc(n * sizeof *parent);
  for (size_t i = 0; i < n; i++) {
    parent[i] = i;
    for (int a = 0; a < 3; a++) key[i].cell[a] = (int64_t)floor(xyz[3 * i + a] / tol);
    key[i].idx = i;
  }
  qsort(key, n, sizeof *key, cmp_weld);
  for (size_t s = 0; s < n; s++) {
    const size_t i = key[s].idx;
    for (int q = 0; q < 27; q++) {
      int64_t c[3] = {key[s].cell[0] + q % 3 - 1, key[s].cell[1] + (q / 3) % 3 - 1, key[s].cell[2] + q / 9 - 1};
      for (size_t r = first_in_cell(key, n, c); r < n && cmp_cell(key[r].cell, c) == 0; r++)
        if (key[r].idx != i && within(xyz + 3 * i, xyz + 3 * key[r].idx, tol)) uf_union(parent, i, key[r].idx);
    }
  }
  free(key);
  return parent;
}

/* Box and diagonal of the corners; refuses non-finite coordinates and
 * coordinates so far from the origin that the welding cells overflow. */
static int soup_box(struct geom_mesh *m, const double *xyz, size_t n_corner, const char *what, struct core_err *err) {
  double big = 0.0;
  for (int a = 0; a < 3; a++) m->lo[a] = HUGE_VAL, m->hi[a] = -HUGE_VAL;
  for (size_t i = 0; i < n_corner; i++)
    for (int a = 0; a < 3; a++) {
      double v = xyz[3 * i + a];
      if (!isfinite(v)) return core_fail(err, CORE_ERR_INPUT, "%s: corner %zu has a non-finite coordinate", what, i);
      m->lo[a] = fmin(m->lo[a], v);
      m->hi[a] = fmax(m->hi[a], v);
      big = fmax(big, fabs(v));
    }
  double d[3];
  vec3_sub(m->hi, m->lo, d);
  m->size = vec3_norm(d);
  if (!(m->size > 0.0) || big / (WELD_REL * m->size) > 1e15)
    return core_fail(err, CORE_ERR_INPUT, "%s: the mesh has no extent (or lies %g m from the origin for a size of %g m)",
                     what, big, m->size);
  return CORE_OK;
}

/* Vertices numbered in order of first appearance, at the position of their
 * group's lowest corner; triangles that welding collapsed are dropped. */
static void index_mesh(struct geom_mesh *m, const double *xyz, size_t n_tri, size_t *parent) {
  const size_t n_corner = 3 * n_tri;
  int32_t *number = core_alloc(n_corner * sizeof *number);
  m->vert = core_alloc(n_corner * 3 * sizeof *m->vert);
  m->tri = core_alloc(n_corner * sizeof *m->tri);
  size_t nv = 0, nt = 0;
  for (size_t i = 0; i < n_corner; i++) {
    size_t r = uf_find(parent, i);
    if (r == i) {
      number[i] = (int32_t)nv;
      copy3(m->vert + 3 * nv++, xyz + 3 * i);
    }
  }
  for (size_t t = 0; t < n_tri; t++) {
    int32_t v[3];
    for (int k = 0; k < 3; k++) v[k] = number[uf_find(parent, 3 * t + k)];
    if (v[0] == v[1] || v[1] == v[2] || v[2] == v[0]) {
      m->dropped++;
      continue;
    }
    memcpy(m->tri + 3 * nt++, v, sizeof v);
  }
  m->n_vert = (int)nv;
  m->n_tri = (int)nt;
  m->vert = core_realloc(m->vert, (nv ? nv : 1) * 3 * sizeof *m->vert); /* a closed mesh has ~1/6 as many vertices as corners */
  m->tri = core_realloc(m->tri, (nt ? nt : 1) * 3 * sizeof *m->tri);
  free(number);
}

/* ------------------------------------------------- normals and topology */

/* Unit normal of triangle t; 0 if it has one, -1 if its area is zero. */
static int face_normal(const struct geom_mesh *m, int t, double n[3]) {
  const double *a = vertex(m, t, 0), *b = vertex(m, t, 1), *c = vertex(m, t, 2);
  double e1[3], e2[3], e3[3];
  vec3_sub(b, a, e1);
  vec3_sub(c, a, e2);
  vec3_sub(c, b, e3);
  vec3_cross(e1, e2, n);
  double l2 = fmax(vec3_dot(e1, e1), fmax(vec3_dot(e2, e2), vec3_dot(e3, e3)));
  if (!(vec3_norm(n) > DEGENERATE_SIN * l2)) return -1;
  normalize3(n);
  return 0;
}

static int fail_degenerate(const struct geom_mesh *m, int t, const char *what, struct core_err *err) {
  const double *a = vertex(m, t, 0), *b = vertex(m, t, 1), *c = vertex(m, t, 2);
  return core_fail(err, CORE_ERR_INPUT,
                   "%s: a triangle has zero area: its corners (%g, %g, %g), (%g, %g, %g), (%g, %g, %g) are "
                   "collinear; such a triangle hides a crack in the surface: repair the mesh",
                   what, a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]);
}

/* Volume enclosed (positive for outward triangles), about the box centre to
 * keep the products small. */
static double signed_volume(const struct geom_mesh *m) {
  double c[3] = {0.5 * (m->lo[0] + m->hi[0]), 0.5 * (m->lo[1] + m->hi[1]), 0.5 * (m->lo[2] + m->hi[2])};
  double vol = 0.0;
  for (int t = 0; t < m->n_tri; t++) {
    double a[3], b[3], d[3], x[3];
    vec3_sub(vertex(m, t, 0), c, a);
    vec3_sub(vertex(m, t, 1), c, b);
    vec3_sub(vertex(m, t, 2), c, d);
    vec3_cross(b, d, x);
    vol += vec3_dot(a, x);
  }
  return vol / 6.0;
}

static void flip_all(struct geom_mesh *m) {
  for (int t = 0; t < m->n_tri; t++) {
    int32_t s = m->tri[3 * t + 1];
    m->tri[3 * t + 1] = m->tri[3 * t + 2];
    m->tri[3 * t + 2] = s;
  }
  m->flipped = 1;
}

/* One directed edge: edge k of triangle tri runs corner k to corner k+1. */
struct edge_rec {
  int32_t lo, hi; /* its vertices, sorted */
  int32_t tri, k;
};

static int cmp_edge(const void *pa, const void *pb) {
  const struct edge_rec *a = pa, *b = pb;
  if (a->lo != b->lo) return a->lo < b->lo ? -1 : 1;
  if (a->hi != b->hi) return a->hi < b->hi ? -1 : 1;
  if (a->tri != b->tri) return a->tri < b->tri ? -1 : 1;
  return (a->k > b->k) - (a->k < b->k);
}

static struct edge_rec *sorted_edges(const struct geom_mesh *m) {
  struct edge_rec *e = core_alloc(3 * (size_t)m->n_tri * sizeof *e);
  for (int t = 0; t < m->n_tri; t++)
    for (int k = 0; k < 3; k++) {
      int32_t a = m->tri[3 * t + k], b = m->tri[3 * t + (k + 1) % 3];
      struct edge_rec r = {a < b ? a : b, a < b ? b : a, t, k};
      e[3 * t + k] = r;
    }
  qsort(e, 3 * (size_t)m->n_tri, sizeof *e, cmp_edge);
  return e;
}

static size_t group_end(const struct edge_rec *e, size_t n, size_t i) {
  size_t j = i + 1;
  while (j < n && e[j].lo == e[i].lo && e[j].hi == e[i].hi) j++;
  return j;
}

static int fail_edge(const struct geom_mesh *m, const struct edge_rec *r, const char *what, const char *problem,
                     struct core_err *err) {
  const double *a = m->vert + 3 * (size_t)r->lo, *b = m->vert + 3 * (size_t)r->hi;
  return core_fail(err, CORE_ERR_INPUT, "%s: %s: the edge from (%g, %g, %g) to (%g, %g, %g) %s", what,
                   strncmp(problem, "belongs", 7) == 0 ? "the mesh is not closed" : "the mesh is not a closed, "
                   "consistently oriented surface", a[0], a[1], a[2], b[0], b[1], b[2], problem);
}

/* Every edge must join exactly two triangles that run it in opposite
 * directions; fills the edges' pseudo-normals n_a + n_b (angle weights π
 * each, normalised) on both sides. */
static int check_edges(struct geom_mesh *m, const char *what, struct core_err *err) {
  const size_t n = 3 * (size_t)m->n_tri;
  struct edge_rec *e = sorted_edges(m);
  size_t n_open = 0, first_open = 0;
  for (size_t i = 0, j; i < n; i = j) {
    j = group_end(e, n, i);
    if (j - i == 1 && n_open++ == 0) first_open = i;
  }
  int rc = CORE_OK;
  char msg[160];
  if (n_open) {
    snprintf(msg, sizeof msg, "belongs to one triangle only (%zu open edges in all; every edge must be shared "
             "by exactly two triangles)", n_open);
    rc = fail_edge(m, &e[first_open], what, msg, err);
  }
  for (size_t i = 0, j; i < n && rc == CORE_OK; i = j) {
    j = group_end(e, n, i);
    const struct edge_rec *a = &e[i], *b = &e[i + 1];
    if (j - i > 2) {
      snprintf(msg, sizeof msg, "is shared by %zu triangles (a non-manifold surface)", j - i);
      rc = fail_edge(m, a, what, msg, err);
    } else if ((m->tri[3 * a->tri + a->k] == a->lo) == (m->tri[3 * b->tri + b->k] == b->lo)) {
      rc = fail_edge(m, a, what, "is run the same way by both its triangles: one of them is flipped", err);
    } else {
      double s[3];
      for (int q = 0; q < 3; q++) s[q] = m->tri_n[3 * a->tri + q] + m->tri_n[3 * b->tri + q];
      if (!(vec3_norm(s) > 1e-12)) copy3(s, m->tri_n + 3 * a->tri); /* folded flat: either face */
      normalize3(s);
      copy3(m->edge_n + 9 * a->tri + 3 * a->k, s);
      copy3(m->edge_n + 9 * b->tri + 3 * b->k, s);
    }
  }
  free(e);
  return rc;
}

/* Σ over the incident triangles of the angle at the vertex times the normal. */
static void vertex_normals(struct geom_mesh *m) {
  m->vert_n = core_calloc(3 * (size_t)m->n_vert, sizeof *m->vert_n);
  for (int t = 0; t < m->n_tri; t++)
    for (int k = 0; k < 3; k++) {
      const double *p = vertex(m, t, k), *q = vertex(m, t, (k + 1) % 3), *r = vertex(m, t, (k + 2) % 3);
      double e1[3], e2[3], x[3];
      vec3_sub(q, p, e1);
      vec3_sub(r, p, e2);
      vec3_cross(e1, e2, x);
      double angle = atan2(vec3_norm(x), vec3_dot(e1, e2));
      double *n = m->vert_n + 3 * (size_t)m->tri[3 * t + k];
      for (int a = 0; a < 3; a++) n[a] += angle * m->tri_n[3 * t + a];
    }
  for (int v = 0; v < m->n_vert; v++) normalize3(m->vert_n + 3 * (size_t)v);
}

/* Face normals (refusing zero areas), orientation, edges, vertex normals. */
static int build_topology(struct geom_mesh *m, const char *what, struct core_err *err) {
  m->tri_n = core_alloc(3 * (size_t)m->n_tri * sizeof *m->tri_n);
  m->edge_n = core_alloc(9 * (size_t)m->n_tri * sizeof *m->edge_n);
  double vol = signed_volume(m);
  if (vol < 0.0) flip_all(m);
  for (int t = 0; t < m->n_tri; t++)
    if (face_normal(m, t, m->tri_n + 3 * t) != 0) return fail_degenerate(m, t, what, err);
  int rc = check_edges(m, what, err);
  if (rc) return rc;
  if (!(fabs(vol) > 1e-12 * m->size * m->size * m->size))
    return core_fail(err, CORE_ERR_INPUT, "%s: the closed mesh encloses no volume", what);
  vertex_normals(m);
  return CORE_OK;
}

/* ------------------------------------------------------ bounding volumes */

struct bvh_item {
  double key;
  int32_t tri;
};

static int cmp_item(const void *pa, const void *pb) {
  const struct bvh_item *a = pa, *b = pb;
  if (a->key != b->key) return a->key < b->key ? -1 : 1;
  return (a->tri > b->tri) - (a->tri < b->tri);
}

struct bvh_build {
  struct geom_mesh *m;
  double *cen;             /* 3 per triangle: centroid */
  int32_t *order;          /* triangle of each leaf slot, permuted as the tree splits */
  struct bvh_item *scratch;
};

static void range_box(const struct bvh_build *b, int start, int count, double box[6]) {
  for (int a = 0; a < 3; a++) box[a] = HUGE_VAL, box[3 + a] = -HUGE_VAL;
  for (int s = start; s < start + count; s++)
    for (int k = 0; k < 3; k++) {
      const double *v = vertex(b->m, b->order[s], k);
      for (int a = 0; a < 3; a++) box[a] = fmin(box[a], v[a]), box[3 + a] = fmax(box[3 + a], v[a]);
    }
}

/* Sorts the slots [start, start + count) by centroid along the axis where
 * the centroids spread most (ties by triangle index). */
static void sort_range(struct bvh_build *b, int start, int count) {
  double lo[3] = {HUGE_VAL, HUGE_VAL, HUGE_VAL}, hi[3] = {-HUGE_VAL, -HUGE_VAL, -HUGE_VAL};
  for (int s = start; s < start + count; s++)
    for (int a = 0; a < 3; a++) {
      lo[a] = fmin(lo[a], b->cen[3 * b->order[s] + a]);
      hi[a] = fmax(hi[a], b->cen[3 * b->order[s] + a]);
    }
  int axis = hi[0] - lo[0] >= hi[1] - lo[1] ? (hi[0] - lo[0] >= hi[2] - lo[2] ? 0 : 2) : (hi[1] - lo[1] >= hi[2] - lo[2] ? 1 : 2);
  for (int s = 0; s < count; s++) {
    b->scratch[s].tri = b->order[start + s];
    b->scratch[s].key = b->cen[3 * b->order[start + s] + axis];
  }
  qsort(b->scratch, (size_t)count, sizeof *b->scratch, cmp_item);
  for (int s = 0; s < count; s++) b->order[start + s] = b->scratch[s].tri;
}

/* Median split down to leaves of at most BVH_LEAF triangles; the children of
 * a node are allocated as a pair. */
static void bvh_split(struct bvh_build *b, int node, int start, int count) {
  struct geom_mesh *m = b->m;
  range_box(b, start, count, m->bvh_box + 6 * node);
  if (count <= BVH_LEAF) {
    m->bvh_first[node] = start;
    m->bvh_count[node] = count;
    return;
  }
  sort_range(b, start, count);
  const int child = m->n_bvh, half = count / 2;
  m->n_bvh += 2;
  m->bvh_first[node] = child;
  m->bvh_count[node] = 0;
  bvh_split(b, child, start, half);
  bvh_split(b, child + 1, start + half, count - half);
}

static void permute(void *data, size_t elem, const int32_t *order, int n) {
  char *tmp = core_alloc(elem * (size_t)n);
  for (int i = 0; i < n; i++) memcpy(tmp + elem * i, (char *)data + elem * (size_t)order[i], elem);
  memcpy(data, tmp, elem * (size_t)n);
  free(tmp);
}

/* Builds the hierarchy and stores the triangles in its leaf order. */
static void build_bvh(struct geom_mesh *m) {
  const int n = m->n_tri;
  struct bvh_build b = {m, core_alloc(3 * (size_t)n * sizeof(double)), core_alloc((size_t)n * sizeof(int32_t)),
                        core_alloc((size_t)n * sizeof(struct bvh_item))};
  for (int t = 0; t < n; t++) {
    b.order[t] = t;
    for (int a = 0; a < 3; a++)
      b.cen[3 * t + a] = (vertex(m, t, 0)[a] + vertex(m, t, 1)[a] + vertex(m, t, 2)[a]) / 3.0;
  }
  const size_t cap = 2 * (size_t)n + 1;
  m->bvh_box = core_alloc(6 * cap * sizeof *m->bvh_box);
  m->bvh_first = core_alloc(cap * sizeof *m->bvh_first);
  m->bvh_count = core_alloc(cap * sizeof *m->bvh_count);
  m->n_bvh = 1;
  bvh_split(&b, 0, 0, n);
  permute(m->tri, 3 * sizeof *m->tri, b.order, n);
  permute(m->tri_n, 3 * sizeof *m->tri_n, b.order, n);
  permute(m->edge_n, 9 * sizeof *m->edge_n, b.order, n);
  free(b.cen);
  free(b.order);
  free(b.scratch);
}

int geom_mesh_from_triangles(struct geom_mesh *m, const double *xyz, size_t n_tri, const char *what,
                             struct core_err *err) {
  memset(m, 0, sizeof *m);
  snprintf(m->source, sizeof m->source, "%s", what);
  m->scale = 1.0;
  if (n_tri == 0) return core_fail(err, CORE_ERR_INPUT, "%s: the mesh has no triangles", what);
  if (n_tri > (size_t)INT32_MAX / 3) return core_fail(err, CORE_ERR_INPUT, "%s: too many triangles (%zu)", what, n_tri);
  int rc = soup_box(m, xyz, 3 * n_tri, what, err);
  if (!rc) {
    size_t *parent = weld_groups(xyz, 3 * n_tri, WELD_REL * m->size);
    index_mesh(m, xyz, n_tri, parent);
    free(parent);
    if (m->n_tri == 0) rc = core_fail(err, CORE_ERR_INPUT, "%s: every triangle collapsed when welded", what);
  }
  if (!rc) rc = build_topology(m, what, err);
  if (rc) {
    geom_mesh_free(m);
    return rc;
  }
  build_bvh(m);
  m->mesh_hash = XXH64(m->tri, 3 * (size_t)m->n_tri * sizeof *m->tri,
                       XXH64(m->vert, 3 * (size_t)m->n_vert * sizeof *m->vert, 0));
  return CORE_OK;
}

/* ------------------------------------------------------------- queries */

/* Where on a triangle the nearest point lies. */
enum tri_region { REGION_FACE = 0, REGION_VERTEX = 1, REGION_EDGE = 4 }; /* + corner or edge index */

/* Nearest point q of triangle abc to p (Ericson, Real-Time Collision
 * Detection, §5.1.5: Voronoi regions by barycentric sign tests); returns
 * |p − q|² and the region (REGION_VERTEX + k, REGION_EDGE + k for the edge
 * from corner k to k+1, or REGION_FACE). */
static double closest_on_triangle(const double p[3], const double a[3], const double b[3], const double c[3],
                                  double q[3], int *region) {
  double ab[3], ac[3], ap[3], bp[3], cp[3], d[3];
  vec3_sub(b, a, ab);
  vec3_sub(c, a, ac);
  vec3_sub(p, a, ap);
  vec3_sub(p, b, bp);
  vec3_sub(p, c, cp);
  const double d1 = vec3_dot(ab, ap), d2 = vec3_dot(ac, ap), d3 = vec3_dot(ab, bp), d4 = vec3_dot(ac, bp);
  const double d5 = vec3_dot(ab, cp), d6 = vec3_dot(ac, cp);
  const double vc = d1 * d4 - d3 * d2, vb = d5 * d2 - d1 * d6, va = d3 * d6 - d5 * d4;
  double s = 0.0, t = 0.0; /* q = a + s ab + t ac */
  if (d1 <= 0.0 && d2 <= 0.0) *region = REGION_VERTEX + 0;
  else if (d3 >= 0.0 && d4 <= d3) *region = REGION_VERTEX + 1, s = 1.0;
  else if (d6 >= 0.0 && d5 <= d6) *region = REGION_VERTEX + 2, t = 1.0;
  else if (vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0) *region = REGION_EDGE + 0, s = d1 / (d1 - d3);
  else if (vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0) *region = REGION_EDGE + 2, t = d2 / (d2 - d6);
  else if (va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0) {
    *region = REGION_EDGE + 1;
    t = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    s = 1.0 - t;
  } else {
    const double inv = 1.0 / (va + vb + vc);
    *region = REGION_FACE;
    s = vb * inv;
    t = vc * inv;
  }
  for (int i = 0; i < 3; i++) q[i] = a[i] + s * ab[i] + t * ac[i];
  vec3_sub(p, q, d);
  return vec3_dot(d, d);
}

struct mesh_hit {
  double d2;     /* squared distance to the nearest point */
  double q[3];   /* the nearest point */
  int tri, region;
};

static double box_dist2(const double box[6], const double p[3]) {
  double s = 0.0;
  for (int a = 0; a < 3; a++) {
    double e = p[a] < box[a] ? box[a] - p[a] : (p[a] > box[3 + a] ? p[a] - box[3 + a] : 0.0);
    s += e * e;
  }
  return s;
}

static void leaf_nearest(const struct geom_mesh *m, int node, const double p[3], struct mesh_hit *h) {
  for (int t = m->bvh_first[node]; t < m->bvh_first[node] + m->bvh_count[node]; t++) {
    double q[3];
    int region;
    double d2 = closest_on_triangle(p, vertex(m, t, 0), vertex(m, t, 1), vertex(m, t, 2), q, &region);
    if (d2 < h->d2) { /* strict: of equally near triangles the first in leaf order wins */
      h->d2 = d2;
      copy3(h->q, q);
      h->tri = t;
      h->region = region;
    }
  }
}

/* Depth first, the nearer child first; boxes no nearer than the best so far
 * are skipped. */
static void nearest(const struct geom_mesh *m, const double p[3], struct mesh_hit *h) {
  int stack[BVH_STACK], top = 0;
  h->d2 = HUGE_VAL;
  h->tri = -1;
  stack[top++] = 0;
  while (top > 0) {
    const int node = stack[--top];
    if (box_dist2(m->bvh_box + 6 * node, p) >= h->d2) continue;
    if (m->bvh_count[node] > 0) {
      leaf_nearest(m, node, p, h);
      continue;
    }
    const int l = m->bvh_first[node], r = l + 1;
    const int near_l = box_dist2(m->bvh_box + 6 * l, p) <= box_dist2(m->bvh_box + 6 * r, p);
    CORE_ASSERT(top + 2 <= BVH_STACK);
    stack[top++] = near_l ? r : l;
    stack[top++] = near_l ? l : r;
  }
}

/* The pseudo-normal of the feature the nearest point lies on. */
static const double *hit_normal(const struct geom_mesh *m, const struct mesh_hit *h) {
  if (h->region == REGION_FACE) return m->tri_n + 3 * h->tri;
  if (h->region >= REGION_EDGE) return m->edge_n + 9 * h->tri + 3 * (h->region - REGION_EDGE);
  return m->vert_n + 3 * (size_t)m->tri[3 * h->tri + h->region - REGION_VERTEX];
}

double geom_mesh_distance(const struct geom_mesh *m, const double p[3], double grad[3]) {
  struct mesh_hit h;
  nearest(m, p, &h);
  const double *n = hit_normal(m, &h), d = sqrt(h.d2);
  double v[3];
  vec3_sub(p, h.q, v);
  const double sign = vec3_dot(v, n) > 0.0 ? -1.0 : 1.0; /* outside: φ < 0 */
  if (grad) {
    if (d > 0.0)
      for (int a = 0; a < 3; a++) grad[a] = sign * v[a] / d;
    else
      for (int a = 0; a < 3; a++) grad[a] = -n[a];
  }
  return sign * d;
}

/* 1 if every triangle within radius of p lies in the plane of triangle
 * `ref` and faces its way. */
static int ball_is_flat(const struct geom_mesh *m, const double p[3], double radius, int ref) {
  const double *nr = m->tri_n + 3 * ref, *vr = vertex(m, ref, 0), tol = FLAT_REL * m->size, r2 = radius * radius;
  int stack[BVH_STACK], top = 0;
  stack[top++] = 0;
  while (top > 0) {
    const int node = stack[--top];
    if (box_dist2(m->bvh_box + 6 * node, p) > r2) continue;
    if (m->bvh_count[node] == 0) {
      CORE_ASSERT(top + 2 <= BVH_STACK);
      stack[top++] = m->bvh_first[node];
      stack[top++] = m->bvh_first[node] + 1;
      continue;
    }
    for (int t = m->bvh_first[node]; t < m->bvh_first[node] + m->bvh_count[node]; t++) {
      double q[3], d[3];
      int region;
      if (closest_on_triangle(p, vertex(m, t, 0), vertex(m, t, 1), vertex(m, t, 2), q, &region) > r2) continue;
      if (vec3_dot(m->tri_n + 3 * t, nr) < 1.0 - 1e-12) return 0;
      for (int k = 0; k < 3; k++) {
        vec3_sub(vertex(m, t, k), vr, d);
        if (fabs(vec3_dot(d, nr)) > tol) return 0;
      }
    }
  }
  return 1;
}

enum geom_ball geom_mesh_ball(const struct geom_mesh *m, const double x[3], double radius, double n[3], double *d) {
  struct mesh_hit h;
  nearest(m, x, &h);
  double v[3];
  vec3_sub(x, h.q, v);
  const int outside = vec3_dot(v, hit_normal(m, &h)) > 0.0;
  if (h.d2 >= radius * radius) return outside ? GEOM_BALL_OUT : GEOM_BALL_IN;
  if (!ball_is_flat(m, x, radius, h.tri)) return GEOM_BALL_COMPLEX;
  /* the surface in the ball is one plane, so the domain there is the half
   * ball behind the outward normal */
  const double *nt = m->tri_n + 3 * h.tri;
  double w[3];
  vec3_sub(x, vertex(m, h.tri, 0), w);
  for (int a = 0; a < 3 && n; a++) n[a] = -nt[a];
  if (d) *d = -vec3_dot(w, nt);
  return GEOM_BALL_FLAT;
}

/* ------------------------------------------------------------ the grid */

/* Node 0 on the box's low corner less whole cells of padding: faces of an
 * axis-aligned box whose sides are multiples of dx then lie on nodes, where
 * trilinear interpolation reproduces them exactly. */
static int grid_layout(const struct geom_mesh *m, double dx, double pad, double lo[3], int n[3], struct core_err *err) {
  const double pad_cells = ceil(pad / dx - 1e-9);
  double total = 1.0;
  for (int a = 0; a < 3; a++) {
    double cells = ceil((m->hi[a] - m->lo[a]) / dx - 1e-9) + 2.0 * pad_cells;
    lo[a] = m->lo[a] - pad_cells * dx;
    total *= cells + 1.0;
    n[a] = cells < 1e9 ? (int)cells + 1 : 0;
  }
  if (!(total <= GRID_MAX_NODES))
    return core_fail(err, CORE_ERR_MEMORY,
                     "%s: a grid of %.3g nodes (%.3g GB) at grid_dx = %g m is too many for a mesh of %g m; give "
                     "a larger grid_dx", base_name(m->source), total, 8e-9 * total, dx, m->size);
  return CORE_OK;
}

/* Exact distances at every node: nodes are independent, so any thread count
 * gives the same bits. Rows of x are the unit of work. */
static void fill_grid(const struct geom_mesh *m, struct geom_grid *gr) {
  const long rows = (long)gr->n[1] * gr->n[2];
#pragma omp parallel for schedule(dynamic, 4)
  for (long r = 0; r < rows; r++) {
    const int j = (int)(r % gr->n[1]), k = (int)(r / gr->n[1]);
    double *row = gr->v + (size_t)r * (size_t)gr->n[0];
    for (int i = 0; i < gr->n[0]; i++) {
      double p[3] = {gr->lo[0] + i * gr->dx, gr->lo[1] + j * gr->dx, gr->lo[2] + k * gr->dx};
      row[i] = geom_mesh_distance(m, p, NULL);
    }
  }
}

/* Everything the values depend on, hashed for the cache's name and header. */
struct cache_key_data {
  uint32_t version, endian;
  uint64_t mesh_hash;
  double dx, lo[3];
  int32_t n[3], unused;
};

static struct cache_key_data key_data(const struct geom_mesh *m, const struct geom_grid *gr) {
  struct cache_key_data k;
  memset(&k, 0, sizeof k); /* padding bytes too: they are hashed and compared */
  k.version = CACHE_VERSION;
  k.endian = 0x01020304u;
  k.mesh_hash = m->mesh_hash;
  k.dx = gr->dx;
  copy3(k.lo, gr->lo);
  for (int a = 0; a < 3; a++) k.n[a] = gr->n[a];
  return k;
}

static uint64_t cache_key(const struct geom_mesh *m, const struct geom_grid *gr) {
  const struct cache_key_data k = key_data(m, gr);
  return XXH64(&k, sizeof k, 0);
}

struct cache_header {
  char magic[8];       /* "DEMSPHSD" */
  struct cache_key_data key;
  uint64_t key_hash;   /* cache_key(): also in the file name */
  uint64_t checksum;   /* XXH64 of the values */
};

static size_t grid_nodes(const struct geom_grid *gr) { return (size_t)gr->n[0] * (size_t)gr->n[1] * (size_t)gr->n[2]; }

static struct cache_header make_header(const struct geom_mesh *m, const struct geom_grid *gr) {
  struct cache_header h;
  memset(&h, 0, sizeof h);
  memcpy(h.magic, "DEMSPHSD", 8);
  h.key = key_data(m, gr);
  h.key_hash = cache_key(m, gr);
  return h;
}

/* Reads the values into gr if the file is exactly what this grid would be:
 * same header, the right size, the right checksum. Returns 0 on a hit, 1 if
 * there is no such file, -1 with the reason in `why` if it is not usable. */
static int cache_read(const char *path, const struct geom_mesh *m, struct geom_grid *gr, char *why, size_t cap) {
  FILE *f = fopen(path, "rb");
  if (!f && errno == ENOENT) return 1;
  if (!f) return snprintf(why, cap, "unreadable (%s)", strerror(errno)), -1;
  const struct cache_header want = make_header(m, gr);
  struct cache_header got;
  const size_t bytes = grid_nodes(gr) * sizeof *gr->v;
  int rc = -1;
  if (fread(&got, sizeof got, 1, f) != 1) snprintf(why, cap, "truncated");
  else if (memcmp(&got, &want, offsetof(struct cache_header, checksum)) != 0) snprintf(why, cap, "made for other inputs");
  else if (fread(gr->v, 1, bytes, f) != bytes || fgetc(f) != EOF) snprintf(why, cap, "of the wrong size");
  else if (XXH64(gr->v, bytes, 0) != got.checksum) snprintf(why, cap, "corrupt (checksum)");
  else rc = 0;
  fclose(f);
  return rc;
}

/* Written whole (core_write_whole), so that a reader (another run on the
 * same mesh) sees the old file or the whole new one. */
static int cache_write(const char *path, const struct geom_mesh *m, const struct geom_grid *gr, char *why, size_t cap) {
  struct cache_header h = make_header(m, gr);
  const size_t bytes = grid_nodes(gr) * sizeof *gr->v;
  h.checksum = XXH64(gr->v, bytes, 0);
  const void *const p[2] = {&h, gr->v};
  const size_t n[2] = {sizeof h, bytes};
  return core_write_whole(path, 2, p, n, why, cap);
}

/* The sampled grid must resolve the mesh: at every vertex and triangle
 * centre (where the exact φ is 0) |φ| <= dx/2 — a box corner that falls
 * mid-cell reaches 0.498 dx, a part thinner than the grid or a detail
 * smaller than it more — and at a centre the gradient must point into the
 * mesh: a sheet thinner than about dx is invisible to the grid. */
static int check_resolution(const struct geom_mesh *m, struct core_err *err) {
  const struct geom_grid *gr = &m->sdf;
  const double tol = 0.5 * gr->dx;
  const char *hint = "the mesh has detail finer than the grid: give a smaller grid_dx";
  for (int v = 0; v < m->n_vert; v++) {
    const double *p = m->vert + 3 * (size_t)v, phi = geom_grid_eval(gr, p, NULL);
    if (!(fabs(phi) <= tol))
      return core_fail(err, CORE_ERR_INPUT, "%s: grid_dx = %g m is too coarse at the vertex (%g, %g, %g): the "
                       "sampled distance there is %.3g m, more than grid_dx/2; %s", base_name(m->source), gr->dx,
                       p[0], p[1], p[2], phi, hint);
  }
  for (int t = 0; t < m->n_tri; t++) {
    double c[3], g[3];
    for (int a = 0; a < 3; a++) c[a] = (vertex(m, t, 0)[a] + vertex(m, t, 1)[a] + vertex(m, t, 2)[a]) / 3.0;
    const double phi = geom_grid_eval(gr, c, g);
    if (!(fabs(phi) <= tol) || !(vec3_dot(g, m->tri_n + 3 * t) < 0.0))
      return core_fail(err, CORE_ERR_INPUT, "%s: grid_dx = %g m is too coarse at the triangle centre (%g, %g, %g): "
                       "the sampled distance there is %.3g m%s; %s", base_name(m->source), gr->dx, c[0], c[1], c[2],
                       phi, fabs(phi) <= tol ? " and its gradient points out of the mesh (a part thinner than the grid?)"
                                            : ", more than grid_dx/2", hint);
  }
  return CORE_OK;
}

/* Builds the values, or reads them from the cache (and writes the cache
 * after a build); the note says which. */
static void sample_values(struct geom_mesh *m, const char *cache_prefix) {
  struct geom_grid *gr = &m->sdf;
  const int use_cache = cache_prefix && m->file_hash != 0; /* a mesh not read from a file has no place for one */
  char path[GEOM_PATH_LEN + 32], why[256] = "", werr[256] = "";
  snprintf(path, sizeof path, "%s.%016llx.sdf", use_cache ? cache_prefix : "", (unsigned long long)cache_key(m, gr));
  m->cache_note[0] = '\0';
  const int got = use_cache ? cache_read(path, m, gr, why, sizeof why) : 1;
  if (use_cache && got == 0) {
    m->from_cache = 1;
    snprintf(m->cache_note, sizeof m->cache_note, "read from %s", path);
    return;
  }
  fill_grid(m, gr);
  if (!use_cache) return;
  char old[300] = "";
  if (got < 0) snprintf(old, sizeof old, "the cache was %s: rebuilt; ", why);
  if (cache_write(path, m, gr, werr, sizeof werr) == 0)
    snprintf(m->cache_note, sizeof m->cache_note, "%scache written to %s", old, path);
  else
    snprintf(m->cache_note, sizeof m->cache_note, "%scache not written to %s: %s", old, path, werr);
}

int geom_mesh_sample(struct geom_mesh *m, double dx, double pad, const char *cache_prefix, struct core_err *err) {
  const double t0 = core_time();
  double lo[3];
  int n[3];
  CORE_ASSERT(dx > 0.0 && pad >= 0.0 && m->n_tri > 0);
  int rc = grid_layout(m, dx, pad, lo, n, err);
  if (rc) return rc;
  geom_grid_free(&m->sdf);
  geom_grid_alloc(&m->sdf, lo, dx, n);
  m->from_cache = 0;
  sample_values(m, cache_prefix);
  m->build_seconds = core_time() - t0;
  return check_resolution(m, err);
}

double geom_mesh_eval(const struct geom_mesh *m, const double p[3], double grad[3]) {
  const struct geom_grid *gr = &m->sdf;
  double y[3], e[3], g[3];
  for (int a = 0; a < 3; a++) {
    const double hi = gr->lo[a] + (gr->n[a] - 1) * gr->dx;
    y[a] = p[a] > hi ? hi : (p[a] >= gr->lo[a] ? p[a] : gr->lo[a]); /* NaN to lo */
    e[a] = p[a] - y[a];
  }
  double v = geom_grid_eval(gr, y, g), out = vec3_norm(e);
  if (out > 0.0) { /* beyond the grid, outside the mesh: φ falls at least as fast as the distance grows */
    v -= out;
    for (int a = 0; a < 3; a++) g[a] = -e[a] / out;
  }
  if (grad) {
    const double l = vec3_norm(g);
    for (int a = 0; a < 3; a++) grad[a] = l > 0.0 ? g[a] / l : (a == 2);
  }
  return v;
}

/* ------------------------------------------------------------ ownership */

size_t geom_mesh_bytes(const struct geom_mesh *m) {
  return (size_t)m->n_vert * 6 * sizeof(double) + (size_t)m->n_tri * (3 * sizeof(int32_t) + 12 * sizeof(double)) +
         (size_t)m->n_bvh * (6 * sizeof(double) + 2 * sizeof(int32_t)) + grid_nodes(&m->sdf) * sizeof(double);
}

static void *dup_bytes(const void *src, size_t bytes) {
  if (!src) return NULL;
  void *p = core_alloc(bytes ? bytes : 1);
  memcpy(p, src, bytes);
  return p;
}

void geom_mesh_copy(struct geom_mesh *dst, const struct geom_mesh *src) {
  *dst = *src;
  dst->vert = dup_bytes(src->vert, 3 * (size_t)src->n_vert * sizeof *src->vert);
  dst->vert_n = dup_bytes(src->vert_n, 3 * (size_t)src->n_vert * sizeof *src->vert_n);
  dst->tri = dup_bytes(src->tri, 3 * (size_t)src->n_tri * sizeof *src->tri);
  dst->tri_n = dup_bytes(src->tri_n, 3 * (size_t)src->n_tri * sizeof *src->tri_n);
  dst->edge_n = dup_bytes(src->edge_n, 9 * (size_t)src->n_tri * sizeof *src->edge_n);
  dst->bvh_box = dup_bytes(src->bvh_box, 6 * (size_t)src->n_bvh * sizeof *src->bvh_box);
  dst->bvh_first = dup_bytes(src->bvh_first, (size_t)src->n_bvh * sizeof *src->bvh_first);
  dst->bvh_count = dup_bytes(src->bvh_count, (size_t)src->n_bvh * sizeof *src->bvh_count);
  dst->sdf.v = dup_bytes(src->sdf.v, grid_nodes(&src->sdf) * sizeof *src->sdf.v);
}

void geom_mesh_free(struct geom_mesh *m) {
  free(m->vert);
  free(m->vert_n);
  free(m->tri);
  free(m->tri_n);
  free(m->edge_n);
  free(m->bvh_box);
  free(m->bvh_first);
  free(m->bvh_count);
  geom_grid_free(&m->sdf);
  memset(m, 0, sizeof *m);
}
