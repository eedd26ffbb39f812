/* config: case file (YAML) -> typed parameter structs, with file:line:col errors.
 * Only cli and sim include this. Every key, its default and its range are
 * documented in docs/case-format.md; this header is the typed mirror of it.
 * Units are SI throughout. */
#ifndef DEMSPH_CONFIG_H
#define DEMSPH_CONFIG_H

#include <stdint.h>

#include "core.h"
#include "geom.h"
#include "kernel.h"

#define CONFIG_PATH_LEN 4096
#define CONFIG_NAME_LEN 64

enum config_density_method {
  DENSITY_CONTINUITY = 0, /* dn/dt with wall term + δ-SPH (default) */
  DENSITY_SUMMATION = 1   /* n = (1/γ) Σ m W */
};

enum config_wall_shear {
  WALL_NO_SLIP = 0,
  WALL_FREE_SLIP = 1
};

enum config_probe_quantity {
  PROBE_PRESSURE = 0, /* Shepard-interpolated pressure [Pa] */
  PROBE_VELOCITY = 1, /* Shepard-interpolated velocity [m/s], 3 columns */
  PROBE_DENSITY = 2   /* Shepard-interpolated intrinsic density [kg/m^3] */
};

/* How one shape node was placed in the case file: `rotate:` then `translate:`.
 * geom keeps only the composed matrix; config_dump needs the inputs as written
 * so that re-loading its text rebuilds bit-identical nodes. */
struct config_placement {
  int has_rotate;
  double axis[3];      /* as written (not normalised) */
  double degrees;
  int has_translate;
  double translate[3];
};

/* A wall's prescribed motion as written (`motion:` of a wall; docs/case-format.md). */
struct config_motion {
  int present;             /* 1 if the wall has a `motion:` */
  double centre[3];        /* a point of the rotation axis at t = 0 [m]; default origin */
  double axis[3];          /* rotation axis (any length; required with angular_velocity) */
  double angular_velocity; /* [rad/s], right-handed about axis; default 0 */
  double velocity[3];      /* translation [m/s]; default 0 */
  double start;            /* the motion starts [s]; default 0, >= 0 */
  double end;              /* and stops [s]; 0 = never (default), else > start */
  double spin_up;          /* speeds ramp linearly from 0 over this time [s]; default 0 */
};

struct config_fluid {
  int present;             /* 1 if the case has a `fluid:` section */
  double density;          /* rest density ρ0 [kg/m^3]; required, > 0 */
  double viscosity;        /* dynamic viscosity μ [Pa s]; default 1e-3, >= 0 */
  double dx;               /* lattice spacing Δx [m]; required, > 0 */
  double h_factor;         /* h = h_factor Δx; default 1.5, in [1, 3] */
  enum kernel_kind kernel; /* default wendland-c2 */
  double sound_speed;      /* c0 [m/s]; 0 = derived: c0_factor * sqrt(2 g H) (default 0) */
  double sound_speed_factor; /* default 10, >= 1 */
  double eos_gamma;        /* Tait exponent; default 7 */
  enum config_density_method density_method; /* default continuity */
  double delta;            /* δ-SPH coefficient; default 0.1, in [0, 1] */
  double alpha;            /* Monaghan artificial viscosity α; default 0.02, >= 0 */
  enum config_wall_shear wall_shear; /* default no-slip */
  int pressure_floor;      /* 1: clamp p >= 0 (default 0) */
  double wall_guard;       /* last-line guard distance as a fraction of Δx; default 0.25 */
  double wall_barrier;     /* reach of the wall barrier as a fraction of Δx; default 0.45, in [0, 0.5]; 0 = off */
  double wall_barrier_strength; /* κ: the barrier's push at the wall is κ c0²/Δx; default 0.01, >= 0 */
  int hydrostatic_init;    /* 1: start with hydrostatic density (default 1) */
  double gamma_grid_dx;    /* γ residual grid spacing [m]; 0 = 0.4 h (default); < 0 = table only */
  int gamma_box_template;  /* 1: walls that are one box get the box template (geom_gamma.c; default 1) */
  struct geom regions;     /* one object per liquid region (clipped by the walls) */
  struct config_placement *region_place; /* one per node of `regions` */
  double (*region_velocity)[3]; /* initial velocity of each region [m/s]; default 0 */
  double density_ratio_min; /* the run stops when a particle's intrinsic density n/ε falls below
                               this × ρ0; default 0.5, in [0, 1) */
  double density_ratio_max; /* ... or rises above this × ρ0; default 2, > 1 */
};


enum config_grain_fill {
  GRAIN_FILL_LATTICE = 0, /* simple cubic lattice of spacing `spacing`, jittered */
  GRAIN_FILL_RANDOM = 1   /* random sequential addition without overlaps */
};

/* Contact constants of one material against another body (a grain of the
 * same material, or the walls). */
struct config_contact {
  double restitution;      /* e; default 0.9, in (0, 1] */
  double friction;         /* μ_f; default 0.5, >= 0 */
  double rolling_friction; /* μ_r; default 0 (off), >= 0 */
  double stiffness;        /* linear k_n [N/m]; default 1e4, > 0 */
  double stiffness_ratio;  /* k_t / k_n; default 2/7, > 0 */
};

/* A wall's own contact constants (`contact:` on a walls item): each key given
 * replaces, for this wall, that value of every material's `wall:` (a smooth
 * end cap beside a rough drum). */
#define CONFIG_CONTACT_KEYS 5
struct config_wall_contact {
  int present;
  int given[CONFIG_CONTACT_KEYS]; /* per row of the contact section, in its order */
  struct config_contact v;
};

struct config_material {
  char name[CONFIG_NAME_LEN];
  double density;          /* [kg/m^3]; required, > 0 */
  double young;            /* Hertz–Mindlin: Young's modulus [Pa]; default 0 (required for that model) */
  double poisson;          /* Hertz–Mindlin: Poisson ratio; default 0.25, in [0, 0.5) */
  struct config_contact grain; /* against grains (of any material: pairs mix, see docs) */
  struct config_contact wall;  /* against the walls; each key defaults to the grain value */
};

struct config_grain_region {
  int material;            /* index into materials */
  double diameter;         /* [m]; required, > 0 */
  double diameter_max;     /* polydisperse: uniform in [diameter, diameter_max]; 0 = monodisperse */
  enum config_grain_fill fill; /* default lattice */
  double spacing;          /* lattice spacing [m]; 0 = 1.05 × the largest diameter */
  double jitter;           /* lattice: random offset per axis as a fraction of the free gap; default 0.5 */
  double solid_fraction;   /* random: target solid fraction of the region; default 0.3 */
  int64_t count;           /* random: number of grains instead (0 = from solid_fraction) */
  int64_t seed;            /* random generator seed; default 1 */
  double velocity[3];      /* initial velocity [m/s] */
};

enum config_grain_model { GRAIN_LINEAR = 0, GRAIN_HERTZ_MINDLIN = 1 };

struct config_grains {
  int present;             /* 1 if the case has a `grains:` section */
  enum config_grain_model model; /* default linear */
  double skin;             /* Verlet skin [m]; 0 = 0.1 × the smallest diameter */
  double dt_factor;        /* dt = dt_factor × t_c; default 0.05 (t_c/20), in (0, 0.2] */
  double impact_speed;     /* Hertz: speed for t_c [m/s]; default 1 */
  struct config_material *materials;
  int n_materials;
  struct geom regions;     /* one object per grain region (clipped by the walls) */
  struct config_placement *region_place;
  struct config_grain_region *region; /* one per region object */
  double max_overlap;      /* the run stops when a contact overlaps more than this fraction of the
                              smaller radius; default 0.5, in (0, 2] */
};

enum config_drag { DRAG_GIDASPOW = 0, DRAG_DI_FELICE = 1, DRAG_SCHILLER_NAUMANN = 2 };

/* How liquid and grains feel each other (method.md §2-§4); used when the
 * case has both. */
struct config_coupling {
  int present;             /* 1 if the case has a `coupling:` section (defaults apply otherwise) */
  enum config_drag drag;   /* default gidaspow */
  double length;           /* coupling smoothing length h_c [m]; 0 = max(2h, 1.5 d_max) (default) */
  double voidage_min;      /* floor of the liquid voidage ε; default 0.2, in (0, 1) */
  double wall_gap;         /* how far the grains' centres stay off a wall, in mean grain radii (the voidage's
                            * normalisation, sim_couple.c); default 0.35, in [0, 1] */
};

struct config_time {
  double end;         /* end time [s]; required, > 0 */
  double cfl;         /* acoustic CFL factor; default 0.25, in (0, 1] */
  double force_factor;/* force limiter factor; default 0.25 */
  double visc_factor; /* viscous limiter factor; default 0.125 */
  double dt_max;      /* upper bound on dt [s]; 0 = none (default) */
  double dt_min;      /* floor: a dt below it stops the run as unstable; default 1e-9 */
  int64_t max_steps;  /* stop after this many steps; 0 = no limit (default) */
  double settle;      /* settling stage before t = 0 [s]: damped, then restarted at rest; 0 = none */
  double settle_damping; /* liquid: velocity damping time of the settling stage [s]; 0 = settle/10 */
  double settle_speed;   /* grains: the stage ends early once the largest grain speed, having risen
                            above this, falls back below it [m/s]; default 1e-3 */
  double settle_liquid;  /* liquid and grains: after the grains settled, the liquid settles this long
                            [s] around the grains held at rest, damped with settle_damping
                            (0 = settle_liquid/10); 0 = none (default) */
  double settle_residual; /* liquid: its settling stage (settle, settle_liquid) ends early once the
                             rms residual acceleration of the liquid is below this fraction of |g|;
                             0 = run the whole stage (default) */
};

struct config_output {
  double interval;     /* simulated time between outputs [s]; required, > 0 */
  int vtk;             /* write .vtp/.pvd files (default 1) */
  int hdf5;            /* write .h5 frames and their .xmf time series (default 0) */
  int front_axis;      /* 0,1,2 = x,y,z (default x) */
  int front_sign;      /* +1 or -1 (default +1): "front: +x" */
  int front_min_neighbours; /* default 4 */
  double walls_dx;     /* surface resolution of walls.vtp [m]; 0 = 2 Δx (default) */
  double log_interval; /* wall seconds between log lines when not on a terminal; default 10 */
};

/* When the run writes checkpoints (checkpoint_STEP.ckpt in the output
 * directory; sim_run.c). Run control: may change when a run is resumed. */
struct config_checkpoint {
  int64_t every_steps;  /* every this many steps; 0 = never (default) */
  double every_seconds; /* every this many seconds of wall-clock time; 0 = never; default 3600 */
  int at_end;           /* one at the end of the run (default 1) */
  int keep;             /* checkpoints kept in the directory (the newest); default 2, >= 1 */
};

/* What a probe measures: a liquid quantity at a point at every output
 * (probes.csv), or time averages of both phases over the cells of a box or
 * the bins of a segment (avg_NAME.csv, see diag_avg.h). */
enum config_probe_kind {
  PROBE_POINT = 0, /* `point:` */
  PROBE_GRID = 1,  /* `grid:` */
  PROBE_LINE = 2   /* `line:` */
};

struct config_probe_grid {
  double lo[3], hi[3]; /* `min`, `max` [m]; min < max on every axis */
  int cells[3];        /* cells per axis, >= 1; 1 averages across that axis */
};

struct config_probe_line {
  double from[3], to[3]; /* ends of the segment [m]; distinct */
  int points;            /* bins of equal length along it, >= 1 */
  double width;          /* diameter of the tube around the segment, or the slab's width [m]; > 0 */
  double across[3];      /* 0 (default): a tube; else the slab spans `thickness` along this direction */
  double thickness;      /* the slab's extent along `across` [m]; > 0 with across, 0 without */
};

struct config_probe_average {
  double start, end;     /* the time window [s]; 0 <= start < end */
  double every;          /* sample interval [s]; 0 = after every step (default) */
};

/* The rotating drum's bed, from a grid with one cell along the drum axis. */
struct config_probe_analysis {
  int present;           /* 1 if the probe has `analysis:` */
  double centre[3];      /* a point of the drum axis [m]; inside the grid across the axis */
  double axis[3];        /* the drum axis as written: along x, y or z, the grid's 1-cell axis */
  double radius;         /* drum radius [m]; > 0 */
  double band;           /* fraction of the bed's chord, about its middle, that the surface fit uses; (0, 1], default 0.6 */
};

/* `run:` — what the run may use of the machine. */
struct config_run {
  double max_memory;   /* [bytes]; 0 = 80 % of physical memory (default); the memory estimate must fit */
};

struct config_probe {
  char name[CONFIG_NAME_LEN];
  enum config_probe_kind kind;
  double point[3];                      /* point probes */
  enum config_probe_quantity quantity;  /* point probes */
  struct config_probe_grid grid;        /* grid probes */
  struct config_probe_line line;        /* line probes */
  struct config_probe_average average;  /* grid and line probes */
  struct config_probe_analysis analysis;/* grid probes, optional */
};

/* Where the grids that the walls' set-up can rebuild are kept: a mesh's
 * distance grid, the liquid's and the voidage's γ grids. Not a key of the
 * case (where a machine keeps its files is not physics; it is not in
 * used_case.yaml or the case's hash); the command line and DEMSPH_CACHE
 * set it (docs/case-format.md, "The caches"). */
struct config_cache {
  int off;                    /* 1: neither read nor written (every grid built) */
  char dir[CONFIG_PATH_LEN];  /* "": next to the file each comes from (the STL, the case); else this
                               * directory, which must exist */
};

struct config_case {
  char path[CONFIG_PATH_LEN];  /* the case file as given */
  struct config_cache cache;   /* where the walls' grids are kept (config_load_cache) */
  char name[CONFIG_NAME_LEN];  /* `name:`; default: the file's base name without .yaml */
  double gravity[3];           /* [m/s^2]; default (0, 0, -9.81) */
  int has_domain;              /* 1 if `domain:` given (needed when walls are unbounded) */
  double domain_lo[3], domain_hi[3];
  int periodic[3];             /* domain.periodic: axes along which the domain repeats (grains only, for now) */
  struct geom walls;           /* one object per entry of `walls:` (named) */
  struct config_placement *wall_place; /* one per node of `walls` */
  int *wall_settle_only;       /* per wall: 1 = exists only during the settling stage (a gate) */
  struct config_motion *wall_motion; /* per wall (also set on `walls` as geom motions) */
  struct config_wall_contact *wall_contact; /* per wall */
  struct config_fluid fluid;
  struct config_grains grains;
  struct config_coupling coupling;
  struct config_time time;
  struct config_output output;
  struct config_checkpoint checkpoint;
  struct config_run run;
  struct config_probe *probes;
  int n_probes;
  uint64_t hash;               /* xxh64 of the resolved case (used_case.yaml text) */
};

/* Loads and validates a case. `sets` are "key.path=value" overrides applied
 * before validation. On error returns CORE_ERR_INPUT with err->msg of the form
 * "case.yaml:LINE:COL: key.path: reason" (or "--set key.path=value: reason"),
 * or CORE_ERR_MEMORY (same form) for a mesh grid of absurdly many nodes. */
int config_load(const char *path, const char *const *sets, int n_sets, struct config_case *out,
                struct core_err *err);
/* The same with the caches kept as `cache` says (NULL: next to their files,
 * as config_load does). */
int config_load_cache(const char *path, const char *const *sets, int n_sets, const struct config_cache *cache,
                      struct config_case *out, struct core_err *err);

/* The prefix of the cache files of the grids made from `source` (a mesh's
 * STL, the case file): NULL where the caches are off, `source` itself where
 * they are kept next to their files, else "DIR/<source's base name>" in buf.
 * The files are "<prefix>.<key>.sdf" / ".gamma", the key a hash of every
 * input of the grid, so one directory can serve any number of cases. */
const char *config_cache_prefix(const struct config_cache *cache, const char *source, char *buf, size_t cap);

/* The fully resolved case (every key, defaults included) as YAML text,
 * malloc'ed, NUL-terminated. config_load sets out->hash from this text. */
char *config_dump(const struct config_case *c);

/* The resolved case without its run-control keys (time.end, time.max_steps,
 * output.*, checkpoint.*, run.*): what a resumed run must keep. Malloc'ed text in
 * config_dump's form. */
char *config_dump_physics(const struct config_case *c);

/* The keys whose values differ between two dumps (config_dump's form), one
 * "  key.path: OLD -> NEW" line each (at most `max_lines`, then a count) into
 * a malloc'ed text; returns how many differ. */
int config_dump_diff(const char *old_text, const char *new_text, int max_lines, char **report);

void config_free(struct config_case *c);

#endif
