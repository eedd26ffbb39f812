/* geom: walls as signed distance functions (method.md §5).
 * Convention: φ > 0 inside the domain (where liquid and grains live), φ < 0 in
 * the wall; n = ∇φ points into the domain.
 *
 * A geometry is a set of objects (walls, or fill regions), each the root of a
 * small tree of nodes held in one flat array (no pointers: a GPU kernel or an
 * MPI rank can take it as it is). The domain of a set of walls is the
 * intersection of the objects' domains, so φ = min over objects. */
#ifndef DEMSPH_GEOM_H
#define DEMSPH_GEOM_H

#include <stddef.h>
#include <stdint.h>

#include "core.h"
#include "kernel.h"

enum geom_kind {
  GEOM_BOX = 0,      /* axis-aligned in its local frame: a = min corner, b = max corner */
  GEOM_SPHERE,       /* centre a, radius r */
  GEOM_CYLINDER,     /* capped cylinder, axis from a to b, radius r */
  GEOM_CAPSULE,      /* segment a-b swept by a sphere of radius r */
  GEOM_PLANE,        /* through point a, normal b (unit): domain is the side b points to */
  GEOM_MESH,         /* closed triangle mesh geom.mesh[mesh], sampled on its grid: domain = inside */
  GEOM_UNION,        /* domain = union of the children's domains (φ = max) */
  GEOM_INTERSECTION, /* domain = intersection of the children's domains (φ = min) */
  GEOM_DIFFERENCE,   /* domain = first child minus all the others (φ = min(φ0, -φi)) */
};

#define GEOM_NAME_LEN 64

struct geom_node {
  enum geom_kind kind;
  int outside;     /* 1: the domain is the outside of this shape (φ negated) */
  double rot[9];   /* local -> world rotation, row-major (identity by default) */
  double trans[3]; /* world = rot * local + trans */
  double a[3];     /* meaning per kind, see enum (local frame) */
  double b[3];
  double r;
  int first_child; /* index into geom.child of the first child (CSG kinds) */
  int n_children;
  int mesh;        /* GEOM_MESH: index into geom.mesh */
};

/* Prescribed rigid motion of one object (a wall) from its placement at t = 0
 * (method.md §5): rotation about an axis through `centre` and translation,
 * both with speeds s(t) × (omega, velocity), s rising linearly from 0 to 1
 * over [start, start + ramp] (spin-up) and 0 again from `end` on (the object
 * then stays where it got to). Before `start` (and in every settling stage,
 * whose time is negative for the walls) the object is where the case put it. */
struct geom_motion {
  int moving;          /* 0: static (the rest is ignored) */
  double centre[3];    /* a point of the rotation axis at t = 0; the torque's reference [m] */
  double axis[3];      /* unit rotation axis (zero: no rotation) */
  double omega;        /* angular speed about axis, right-handed [rad/s] */
  double velocity[3];  /* translation velocity [m/s] */
  double start, end;   /* the motion runs in [start, end) [s]; end = +inf: for ever */
  double ramp;         /* spin-up time [s]; 0 = full speed at once */
};

/* Where a moving object is at the time last set (geom_motion_time):
 * world = rot * body + trans, the body frame being the world at t = 0. */
struct geom_pose {
  double rot[9], trans[3];
  double centre[3];    /* the rotation centre now [m] */
  double omega[3];     /* angular velocity vector [rad/s] */
  double alpha[3];     /* angular acceleration vector [rad/s^2] */
  double vel[3];       /* translation velocity [m/s] */
  double accel[3];     /* translation acceleration [m/s^2] */
  double angle;        /* rotated so far [rad] */
  double shift[3];     /* translated so far [m] */
};
/* --- sampled field: φ on a regular grid, trilinear value and gradient --- */
struct geom_grid {
  double lo[3];   /* position of node (0,0,0) [m] */
  double dx;      /* node spacing [m] */
  int n[3];       /* nodes per axis */
  double *v;      /* n[0]*n[1]*n[2] values, x fastest */
};
void geom_grid_alloc(struct geom_grid *gr, const double lo[3], double dx, const int n[3]);
void geom_grid_free(struct geom_grid *gr);
/* Trilinear value at x and the exact gradient of the trilinear interpolant
 * (grad may be NULL). Points outside the grid are clamped to its box. */
double geom_grid_eval(const struct geom_grid *gr, const double x[3], double grad[3]);

/* --- closed triangle meshes (geom_mesh.c) ---
 * A mesh is welded, checked closed (every edge shared by exactly two
 * triangles, run once each way) and oriented outwards; its exact signed
 * distance (nearest triangle through a bounding-volume hierarchy, sign from
 * the angle-weighted pseudo-normal of the nearest face, edge or vertex:
 * Bærentzen & Aanæs 2005) is sampled on a grid that geom_phi interpolates.
 * The triangles stay for geom_ball_class, which decides from them exactly
 * whether a ball sees one plane. All arrays are flat; triangles are in the
 * hierarchy's leaf order. Coordinates are the mesh's own frame, scaled. */
#define GEOM_PATH_LEN 4096
struct geom_mesh {
  int n_vert, n_tri;
  double *vert;        /* 3 per vertex [m] */
  int32_t *tri;        /* 3 vertex indices per triangle, counter-clockwise seen from outside */
  double *tri_n;       /* 3 per triangle: unit outward normal */
  double *edge_n;      /* 9 per triangle: pseudo-normal of its edge k (corner k to corner k+1 mod 3) */
  double *vert_n;      /* 3 per vertex: angle-weighted pseudo-normal */
  int n_bvh;           /* hierarchy nodes; node 0 is the root */
  double *bvh_box;     /* 6 per node: lo xyz, hi xyz */
  int32_t *bvh_first;  /* leaf: first triangle; inner node: left child (the right child is first + 1) */
  int32_t *bvh_count;  /* leaf: its triangles (> 0); inner node: 0 */
  double lo[3], hi[3]; /* bounding box of the vertices [m] */
  double size;         /* its diagonal [m] */
  struct geom_grid sdf;/* φ (> 0 inside) at the grid nodes; no nodes before geom_mesh_sample */
  /* provenance, for messages, the cache and demsph check */
  char source[GEOM_PATH_LEN]; /* the file read, or a label */
  double scale;        /* the file's coordinates were multiplied by this */
  uint64_t file_hash;  /* XXH64 of the file's bytes (0 for a mesh not read from a file) */
  uint64_t mesh_hash;  /* XXH64 of vert and tri: what the grid depends on */
  int flipped;         /* 1: the triangles faced inwards (negative volume) and were all flipped */
  int dropped;         /* triangles that welding collapsed (two corners merged), left out */
  int from_cache;      /* 1: the grid was read from the cache file */
  double build_seconds;/* time to sample (or read) the grid [s] */
  char cache_note[GEOM_PATH_LEN + 128]; /* what happened with the cache, for demsph check */
};

/* Builds a mesh from n_tri triangles given as 9 coordinates each (corners
 * counter-clockwise seen from outside, or all the other way: then flipped).
 * Corners closer than 1e-6 of the box diagonal are welded; triangles that
 * welding collapses are dropped (counted in `dropped`); a triangle of zero
 * area, an open, non-manifold or inconsistently oriented edge, or no enclosed
 * volume is refused with a message naming `what` and the coordinates. */
int geom_mesh_from_triangles(struct geom_mesh *m, const double *xyz, size_t n_tri, const char *what,
                             struct core_err *err);
/* Reads an STL file, ASCII or binary (binary when the size is 84 + 50 n for
 * the n its header announces, whatever its first bytes), coordinates times
 * `scale`, then as geom_mesh_from_triangles. */
int geom_mesh_read_stl(struct geom_mesh *m, const char *path, double scale, struct core_err *err);
/* Samples the exact signed distance on a grid of spacing dx over the box
 * padded by at least `pad` (whole cells; node 0 on the box's low corner),
 * OpenMP-parallel over nodes and bit-identical for any thread count. With
 * a cache_prefix (and a mesh read from a file), the grid is first looked for
 * in "<cache_prefix>.<key>.sdf" (key: XXH64 of the mesh, the grid's layout
 * and the format version; header, size and checksum verified) and written
 * there after a build; NULL: no cache. Then refuses a grid too coarse for
 * the mesh: |φ| > dx/2 at a vertex or triangle centre, or a gradient
 * pointing out of the mesh at a centre (a part thinner than dx). */
int geom_mesh_sample(struct geom_mesh *m, double dx, double pad, const char *cache_prefix, struct core_err *err);
/* The exact signed distance (> 0 inside) from the triangles; grad (may be
 * NULL) receives its gradient. For tests and the grid; slow. */
double geom_mesh_distance(const struct geom_mesh *m, const double p[3], double grad[3]);
/* The sampled φ at p: trilinear on the grid, continued beyond it as the
 * value at the nearest grid point minus the distance to it (beyond the grid
 * is outside the mesh); grad (may be NULL) is made unit length. */
double geom_mesh_eval(const struct geom_mesh *m, const double p[3], double grad[3]);
/* Bytes held by the mesh and its grid. */
size_t geom_mesh_bytes(const struct geom_mesh *m);
void geom_mesh_copy(struct geom_mesh *dst, const struct geom_mesh *src);
void geom_mesh_free(struct geom_mesh *m);

struct geom {
  struct geom_node *node;  /* all nodes of all objects */
  int n_node;
  int *child;              /* child node indices, referenced by first_child/n_children */
  int n_child;
  int *root;               /* root node of each object */
  char (*name)[GEOM_NAME_LEN]; /* name of each object (walls: for diagnostics) */
  int n_obj;
  /* NULL when nothing moves (every evaluation then skips the frames); else
   * one of each per object (geom_motion.c) */
  struct geom_motion *motion;
  struct geom_pose *pose;
  double time;             /* the time the poses are for [s] */
  struct geom_mesh *mesh;  /* meshes referenced by GEOM_MESH nodes (owned) */
  int n_mesh;
};

/* Builder: the config module assembles geometries with these. */
void geom_init(struct geom *g);
void geom_free(struct geom *g);
/* Appends a node (copied) and returns its index. */
int geom_add_node(struct geom *g, const struct geom_node *node);
/* Sets the children of CSG node `parent` to the given node indices. */
void geom_set_children(struct geom *g, int parent, const int *children, int n);
/* Moves *m into the geometry (m is left empty) and returns its index, for
 * the `mesh` of a GEOM_MESH node. */
int geom_add_mesh(struct geom *g, struct geom_mesh *m);
/* Declares node `root` an object with the given name; returns the object index. */
int geom_add_object(struct geom *g, int root, const char *name);
/* A node of the given kind with identity placement and zeroed parameters. */
struct geom_node geom_node_make(enum geom_kind kind);
/* Pre-multiplies a node's placement by a rotation about `axis` (any length > 0)
 * by `angle` radians about the world origin, then a translation. */
void geom_node_rotate(struct geom_node *node, const double axis[3], double angle);
void geom_node_translate(struct geom_node *node, const double t[3]);
/* Deep copy. */
void geom_copy(struct geom *dst, const struct geom *src);

/* --- moving objects (geom_motion.c) --- */
/* Gives object obj a motion (copied; axis normalised). The poses start at t = 0. */
void geom_motion_set(struct geom *g, int obj, const struct geom_motion *m);
/* Moves every moving object to where it is at time t (t < 0: at rest, t = 0 pose). */
void geom_motion_time(struct geom *g, double t);
/* 1 if object obj moves at some time. */
int geom_motion_moving(const struct geom *g, int obj);
/* 1 if any object moves. */
int geom_motion_any(const struct geom *g);
/* Velocity / acceleration of object obj's material point now at world x. */
void geom_motion_velocity(const struct geom *g, int obj, const double x[3], double v[3]);
void geom_motion_acceleration(const struct geom *g, int obj, const double x[3], double a[3]);
/* World point x in object obj's body frame (x itself, returned, for a static object). */
const double *geom_motion_to_body(const struct geom *g, int obj, const double x[3], double xb[3]);
/* Body-frame vector v of object obj turned into the world frame, in place. */
void geom_motion_to_world(const struct geom *g, int obj, double v[3]);
/* 1 if object obj's motion leaves its φ unchanged (a drum turning about its
 * own axis: its walls slide along themselves), checked on sample points of
 * the box [lo, hi]; such an object never moves a wall towards a grain. */
int geom_motion_invariant(const struct geom *g, int obj, const double lo[3], const double hi[3]);
/* Largest displacement of any point of the box [lo, hi] fixed to a moving,
 * non-invariant object between times t0 and t1 (bound) [m]. */
double geom_motion_sweep(const struct geom *g, const int *invariant, const double lo[3], const double hi[3],
                         double t0, double t1);
/* 1 if every moving object has the same motion and none is static (then one
 * body frame serves all, e.g. for the γ grid); also 1 when nothing moves. */
int geom_motion_one_body(const struct geom *g);
/* The first moving object (whose pose is the body's), or -1. */
int geom_motion_body(const struct geom *g);
/* 1 if objects a and b have the same motion (both static included). */
int geom_motion_same(const struct geom *g, int a, int b);
/* The box, in the body frame of g's first object (all of g moving as one),
 * that holds every point of [lo, hi] at any time: the box swept back over
 * the translation's travel, or the ball about the axis for a rotation. */
void geom_motion_reach(const struct geom *g, const double lo[3], const double hi[3], double blo[3], double bhi[3]);

/* φ of the box [a, b] seen from inside (axis-aligned, in its own frame) at p;
 * g (may be NULL) receives ∇φ. What a GEOM_BOX node evaluates in its frame. */
double geom_box_phi(const double a[3], const double b[3], const double p[3], double g[3]);
/* φ of one object at world point x; grad (may be NULL) receives ∇φ (unit length
 * almost everywhere). */
double geom_phi_object(const struct geom *g, int obj, const double x[3], double grad[3]);
/* φ of the whole set (min over objects); *which (may be NULL) = object index
 * attaining the minimum. With no objects φ = +HUGE_VAL. */
double geom_phi(const struct geom *g, const double x[3], double grad[3], int *which);

/* --- contact faces for grains (method.md §5, §6) ---
 * A sphere in a concave corner touches several faces at once, but φ (a
 * minimum) sees only the nearest. The contact faces split the walls where
 * that matters: the inside of a box is its six faces, the inside of a
 * cylinder its mantle and two caps, an intersection (and the first child of
 * a difference) the faces of its children; anything else (a sphere, a plane,
 * a union, the outside of a box) is one face whose distance is its φ.
 * `face` is a stable key (node index * 8 + face of the node), so the
 * tangential spring of a contact can be found again next step. */
struct geom_contact {
  double dist;   /* signed distance of the point from the face (> 0 on the domain side) [m] */
  double n[3];   /* unit normal of the face into the domain, at the nearest point */
  int face;      /* key of the face */
  int object;    /* wall object the face belongs to */
};
/* The faces of all objects with dist < reach at x (at most max of them;
 * returns how many there are, which may exceed max: the caller checks). */
int geom_contacts(const struct geom *g, const double x[3], double reach, struct geom_contact *out, int max);

/* Bounding box of the domain of object obj / of the whole set (the region where
 * φ > 0). Returns 0 and fills lo/hi if bounded, -1 if unbounded. */
int geom_bounds_object(const struct geom *g, int obj, double lo[3], double hi[3]);
int geom_bounds(const struct geom *g, double lo[3], double hi[3]);
/* The bounding box of object obj clipped to [clip_lo, clip_hi] (the whole
 * clip box if obj is unbounded). Returns 0, or -1 if the result is empty. */
int geom_bounds_clipped(const struct geom *g, int obj, const double clip_lo[3], const double clip_hi[3],
                        double lo[3], double hi[3]);

/* What the domain looks like inside the ball |y - x| < radius, decided exactly
 * from the primitives (no sampling): entirely inside or outside, FLAT (one
 * half space: the plane at signed distance *d from x with unit normal n into
 * the domain; φ(x) = *d then), or COMPLEX (edges, corners, curved walls, or
 * anything not provably one of the others). n and d may be NULL. */
enum geom_ball { GEOM_BALL_IN = 0, GEOM_BALL_OUT, GEOM_BALL_FLAT, GEOM_BALL_COMPLEX };
enum geom_ball geom_ball_class(const struct geom *g, const double x[3], double radius, double n[3], double *d);
/* The same for one mesh in its own frame (domain = its inside), decided from
 * the triangles, not the grid: IN or OUT when none lies within radius, FLAT
 * when all that do lie in one plane facing one way (the closed surface then
 * bounds a half ball), COMPLEX otherwise. */
enum geom_ball geom_mesh_ball(const struct geom_mesh *m, const double x[3], double radius, double n[3], double *d);

/* --- wall kernel fraction γ (method.md §2, §5) ---
 * γ(x) = ∫_domain W(|x − y|, h) dy = G(ψ(x)), G the flat-wall (half-space)
 * value from a 1-D table, ψ the "equivalent flat-wall distance": ψ = φ where
 * the kernel sees one flat wall or none (so flat walls are exact to table
 * precision), ψ = G⁻¹(γ) integrated on a grid near edges, corners and curved
 * walls, interpolated from node values and gradients (cubic Hermite). A
 * residual R = γ − G(φ) would inherit the kink of φ on an edge's medial
 * surface and interpolate badly; ψ is as smooth as γ. */
/* The liquid's γ grid spacing unless fluid.gamma_grid_dx sets one, in units
 * of h. Between the nodes of a box edge the interpolated ∇γ is off by up to
 * 2.6e-3/h at 0.4 h (test_geom.c, gradient_between_the_nodes_of_an_edge;
 * 2.9e-3/h at h/3, where the nodes' own quadrature error takes over, and
 * 6.2e-3/h at h/2, where a deep tank released from its lattice rang up from
 * its vertical edges: docs/physics-notes.md). */
#define GEOM_GAMMA_DX_PER_H 0.4

struct geom_gamma {
  struct kernel kern;       /* the kernel γ belongs to (h included) */
  int n_table;              /* entries of the flat-wall table over φ in [0, 2h] */
  double table_dphi;        /* table spacing */
  double *table;            /* γ_flat at table nodes */
  double *table_deriv;      /* dγ_flat/dφ at table nodes */
  int has_residual;         /* 0: flat-wall table only */
  /* The grid: nodes at spacing grid_dx over the padded box. ψ, ∇ψ and the
   * wall moment M (below) are stored only at "slot" nodes: the corners of
   * every cell that touches a node where the ball within 2h is not a half
   * space (an edge, a corner or a curved wall: those nodes are integrated;
   * the other corners hold the flat values ψ = φ, ∇ψ = ∇φ) and has no corner
   * deep outside (φ <= −2 grid_dx: no point of such a cell has φ > −0.26
   * grid_dx). A cell with a corner not stored uses the flat formulas at the
   * point: ψ = φ, ∇ψ = ∇φ, M = M_flat(φ).
   * Slots are found through bricks of 4×4×4 nodes: a 64-bit mask of the
   * stored nodes per brick (bit = local x + 4 y + 16 z) and the slot of the
   * brick's first stored node; slots are numbered brick by brick (x fastest)
   * and in local bit order within a brick, independent of the threads. */
  double grid_lo[3];        /* position of node (0,0,0) [m] */
  double grid_dx;           /* node spacing [m] */
  int grid_n[3];            /* nodes per axis */
  int brick_n[3];           /* bricks per axis: ceil(grid_n / 4) */
  uint64_t *brick_mask;     /* per brick: stored nodes */
  int32_t *brick_slot;      /* per brick: slot of its first stored node */
  size_t n_slot;            /* stored nodes */
  double *slot_psi;         /* ψ = G⁻¹(γ) per slot (= φ, clamped, where not integrated) */
  float *slot_data;         /* 13 per slot: ∇ψ (3), M (6), ψ_xy ψ_xz ψ_yz ψ_xyz (4; tricubic Hermite) */
  size_t n_residual_nodes;  /* stored nodes where the kernel was integrated (for the log) */
  /* Wall moment M_ij = ∫_wall (y − x)_i n_j W dS (symmetric; xx yy zz xy xz yz),
   * which makes the hydrostatic wall pressure exact in edges, corners and
   * curved walls: ∫_wall p(y) W n dS = p(x) ∇γ + ρ Mᵀg for p(y) = p(x) +
   * ρ g·(y − x). Flat walls: M = −φ G'(φ) n nᵀ, evaluated at the point; the
   * slots store M, interpolated trilinearly. */
  double build_seconds;     /* time spent building (for demsph check) */
  /* The domain is φ > offset (0: the walls' own). The coupling's voidage
   * uses offset = coupling.wall_gap × the grains' mean radius: the region
   * their centres fill (sim_couple.c). φ in a sample stays the distance to
   * the walls. */
  double offset;
  int moving;               /* 1: the walls move as one body; the grid is in its frame */
  int body;                 /* the object whose pose is that frame (geom_motion_body) */
  /* walls with different motions: one γ structure per body, combined at each
   * sample (geom_gamma_sample); n_part = 0 when all walls move as one */
  int n_part;
  struct geom_gamma *part;
  int *part_obj;            /* the objects of each part, part after part */
  int *part_obj_start;      /* n_part + 1 offsets into part_obj */
  /* The box template: walls that are one box seen from inside (rigidly
   * placed, each side long enough: geom_gamma_box_template) get no grid of
   * their own. Within reach of a face the kernel sees at most one face per
   * axis of the box, the nearer one, so γ, ∇γ and M at a point are those of
   * one corner of a large box at the distances to the nearer face along
   * each axis, each clamped at box_clamp (from there on that face is out of
   * reach and the field does not depend on it). corner is that corner's
   * grid, built over its own walls corner_walls; box_rot, box_trans,
   * box_lo, box_hi are the box's placement (local -> world: rot, trans) and
   * corners in its frame. NULL: no template. */
  struct geom_gamma *corner;
  struct geom *corner_walls;
  double box_rot[9], box_trans[3], box_lo[3], box_hi[3];
  double box_clamp;
  /* The disk cache (geom_gamma_build_opts): how many general grids of this
   * structure and its parts were read from it, written to it, or not written
   * (an unwritable directory), and what happened, for the log. */
  int cache_read, cache_written, cache_failed;
  char cache_note[GEOM_PATH_LEN + 160];
};
/* geom_gamma_build_flags: build the general grid even for a box (for tests
 * and comparisons); the box template even where the general grid over the
 * box asked for would have fewer nodes (a small box: for tests). Default:
 * the template where it applies and has fewer nodes. */
#define GEOM_GAMMA_NO_TEMPLATE 1
#define GEOM_GAMMA_TEMPLATE 2
/* The walls and [lo, hi] are the same under every permutation of the axes
 * (the box template's corner): only the nodes with indices i <= j <= k are
 * integrated, the others take their image's values with the axes permuted. */
#define GEOM_GAMMA_SYMMETRIC 4

/* Builds the table and, if grid_dx > 0, the residual grid over [lo, hi]
 * (padded by 2h) with node spacing grid_dx, integrating the kernel over the
 * domain at every node within reach of a wall. OpenMP-parallel, deterministic.
 * Moving walls: the grid is built at t = 0 in the body's frame and sampled
 * there, so it moves with the walls. Walls with different motions (bodies)
 * get one grid each, combined at every sample. */
int geom_gamma_build(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k,
                     double grid_dx, const double lo[3], const double hi[3], struct core_err *err);
/* The same for the domain shrunk by `offset` (>= 0), {φ > offset}. */
int geom_gamma_build_offset(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k,
                            double grid_dx, const double lo[3], const double hi[3], double offset,
                            struct core_err *err);
/* The same with flags (GEOM_GAMMA_NO_TEMPLATE). */
int geom_gamma_build_flags(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k,
                           double grid_dx, const double lo[3], const double hi[3], double offset, int flags,
                           struct core_err *err);
/* What geom_gamma_build_opts takes beyond the walls, kernel and box. */
struct geom_gamma_opts {
  int flags;                /* GEOM_GAMMA_* */
  /* Each general grid (not the box template's corner: it builds in a
   * fraction of a second) is first looked for in the file
   * "<cache_prefix>.<key>.gamma" (key: XXH64 of the walls, the kernel, the
   * grid's layout, the offset, the quadrature and the build: version, git
   * hash, flags) and written there after a build, by a temporary name and a
   * rename. A file that fails its checks (header, size, checksum) is rebuilt
   * and rewritten; one that cannot be written costs only the rebuild. The
   * values read are bit for bit those a build gives. NULL: no cache. */
  const char *cache_prefix;
  /* Called from the calling thread between chunks of the integration with
   * the fraction of the grid's nodes done (walls with several bodies: of
   * all their grids), at most GEOM_GAMMA_PROGRESS_CHUNKS times a grid; NULL:
   * never. Results do not depend on it. */
  void (*progress)(void *ctx, double done);
  void *progress_ctx;
};
#define GEOM_GAMMA_PROGRESS_CHUNKS 50
/* How gg's general grids were made, for messages: "built", "read from the
 * cache", or "built and read from the cache" (bodies of both kinds). */
const char *geom_gamma_origin(const struct geom_gamma *gg);
/* geom_gamma_build_flags with the options above (o may be NULL: none). */
int geom_gamma_build_opts(struct geom_gamma *gg, const struct geom *walls, const struct kernel *k, double grid_dx,
                          const double lo[3], const double hi[3], double offset, const struct geom_gamma_opts *o,
                          struct core_err *err);
/* 1 if walls (all moving as one body, or none moving) are one box seen from
 * inside whose every side is long enough for the box template (struct
 * geom_gamma) at this kernel support, grid spacing and offset; *nodes (may
 * be NULL) then receives the template grid's node count. Whether the
 * default build takes it: geom_gamma_template_pays. */
int geom_gamma_box_template(const struct geom *walls, double support, double grid_dx, double offset,
                            double *nodes);
/* 1 if the default build of walls over [lo, hi] takes the box template: it
 * applies and has fewer nodes than the general grid over that box; *nodes
 * (may be NULL) then receives the template's node count. */
int geom_gamma_template_pays(const struct geom *walls, double support, double grid_dx, double offset,
                             const double lo[3], const double hi[3], double *nodes);
void geom_gamma_free(struct geom_gamma *gg);

/* Everything a particle needs about the walls at x in one call:
 * φ, n = ∇φ, γ, ∇γ and the nearest wall object. */
struct geom_wall_sample {
  double phi;
  double n[3];
  double gamma;
  double grad_gamma[3];
  double moment[6];   /* wall moment M (see struct geom_gamma): xx yy zz xy xz yz [1/m] */
  double wall_vel[3]; /* velocity of the nearest wall at its nearest point (0: static walls) [m/s] */
  double wall_acc[3]; /* its acceleration there [m/s^2] */
  int wall;
};
void geom_gamma_sample(const struct geom_gamma *gg, const struct geom *walls, const double x[3],
                       struct geom_wall_sample *out);

/* Bytes held by the γ structure (for the memory estimate). */
size_t geom_gamma_bytes(const struct geom_gamma *gg);
/* Nodes of the dense grids that geom_gamma_build_offset over [lo, hi] with
 * kernel support `support` and spacing grid_dx evaluates (every body's grid
 * over its box swept back over its motion: a turn about a far centre makes
 * it large), before any is built: for the memory and time estimate. */
double geom_gamma_grid_nodes(const struct geom *walls, double support, double grid_dx, const double lo[3],
                             const double hi[3]);

/* --- the walls as a surface for ParaView: marching cubes (or tetrahedra) of
 * φ = 0 on a grid of spacing dx over [lo, hi]. Vertices as xyz triples. */
struct geom_surface {
  double *xyz;
  size_t n_vert;
  int32_t *tri; /* 3 vertex indices per triangle */
  size_t n_tri;
};
void geom_surface_extract(const struct geom *walls, const double lo[3], const double hi[3], double dx,
                          struct geom_surface *out);
void geom_surface_free(struct geom_surface *s);
/* The same surface handed over as it is found, so that a writer need not
 * hold it (a large container at a fine spacing has millions of triangles):
 * every vertex once, in the order of its index, and every triangle once
 * (either callback may be NULL). The order is fixed, so passes over the
 * same walls see the same surface; the totals come back in n_vert, n_tri
 * (each may be NULL). Memory: two node layers, geom_surface_work_bytes. */
struct geom_surface_sink {
  void *ctx;
  void (*vertex)(void *ctx, const double p[3]);
  void (*triangle)(void *ctx, const int32_t v[3]);
};
void geom_surface_stream(const struct geom *walls, const double lo[3], const double hi[3], double dx,
                         const struct geom_surface_sink *sink, size_t *n_vert, size_t *n_tri);
size_t geom_surface_work_bytes(const double lo[3], const double hi[3], double dx);

#endif
