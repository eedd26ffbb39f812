/* config internals shared by config.c (loading, errors), config_set.c (--set),
 * config_decode.c (schema -> structs) and config_dump.c (structs -> YAML).
 * Not part of the public API: only config*.c include this. */
#ifndef DEMSPH_CONFIG_PRIV_H
#define DEMSPH_CONFIG_PRIV_H

#include <stddef.h>
#include <yaml.h>

#include "config.h"

/* The nodes that one --set added to the document: ids in [first, end). Errors
 * on these nodes are reported against the --set text, not the file. */
struct config_origin {
  int first, end;
  const char *spec; /* "key.path=value" as given */
  size_t key_len;   /* length of "key.path" */
};

/* A mesh shape read but not yet sampled: the default grid spacing follows
 * the liquid's Δx and the grains' sizes, known only once the whole case is
 * decoded. */
struct config_mesh_todo {
  struct geom *g;   /* the geometry holding the mesh */
  int mesh;         /* index into g->mesh */
  int id;           /* YAML node errors point at: grid_dx if given, else the mapping */
  double grid_dx;   /* as given; 0 = the default */
  char path[1040];  /* key path of that node */
};

/* State of one validation pass. `path` is the dotted key path of the node
 * being decoded; push/pop keep it in step with the recursion. */
struct config_ctx {
  yaml_document_t *doc;
  const char *file;
  const struct config_origin *origin;
  int n_origin;
  char path[1024];
  size_t path_len;
  struct core_err *err;
  struct config_mesh_todo *mesh_todo; /* meshes to sample after the decode */
  int n_mesh_todo;
  int n_shapes;     /* shape nodes decoded so far (aliases count at every use) */
};

/* --- config.c: paths and errors --- */
size_t config_path_push(struct config_ctx *ctx, const char *key);
size_t config_path_push_index(struct config_ctx *ctx, int index);
void config_path_pop(struct config_ctx *ctx, size_t saved);
/* Fills ctx->err with "FILE:LINE:COL: PATH: REASON" at node `id` (or the --set
 * form when the node came from a --set) and returns CORE_ERR_INPUT. */
int config_fail(struct config_ctx *ctx, int id, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
yaml_node_t *config_node(const struct config_ctx *ctx, int id);

/* --- config_set.c --- */
/* Applies the overrides to doc; origin[i] receives the nodes --set i added. */
int config_apply_sets(yaml_document_t *doc, const char *const *sets, int n_sets,
                      struct config_origin *origin, struct core_err *err);

/* --- config_decode.c --- */
/* Validates the document against the schema and fills c (whose path and geoms
 * are initialised by the caller). */
int config_decode(struct config_ctx *ctx, struct config_case *c);

/* --- schema tables, shared by decode and dump so that both list the same keys
 * in the same order --- */
enum config_field_type {
  FIELD_NUM,    /* double */
  FIELD_INT,    /* int */
  FIELD_INT64,  /* int64_t */
  FIELD_BOOL,   /* int 0/1 */
  FIELD_ENUM,   /* int index into names */
  FIELD_FRONT,  /* "+x".."-z" -> front_axis, front_sign of struct config_output */
  FIELD_VEC3,   /* double[3] */
  FIELD_INT3,   /* int[3], each in the range */
  FIELD_CUSTOM, /* decoded and dumped by hand (sequences, nested mappings) */
};

/* Bound kinds of a numeric range. */
enum config_bound { BOUND_NONE, BOUND_OPEN, BOUND_CLOSED };

struct config_field {
  const char *key;
  enum config_field_type type;
  size_t offset;   /* into the section struct */
  int required;
  double def;      /* default of NUM/INT/INT64/BOOL/ENUM/FRONT */
  enum config_bound lo_kind, hi_kind;
  double lo, hi;
  const char *const *names; /* FIELD_ENUM: NULL-terminated */
};

struct config_section {
  const struct config_field *field;
  int n_field;
};

/* Sections of the schema (config_schema.c). Section rows hold offsets into:
 * fluid -> struct config_fluid, time -> struct config_time, output -> struct
 * config_output, domain -> struct config_case, probe -> struct config_probe
 * (probe_grid, probe_line, probe_average, probe_analysis -> its members),
 * region -> struct config_region_entry, rotate -> struct config_placement,
 * wall -> nothing (all custom), motion -> struct config_motion, shape parameters -> struct
 * geom_node, mesh -> struct config_mesh_spec. */
struct config_region_entry {
  double velocity[3];
};
/* The numeric keys of a `mesh:` shape (file and xxh64 are custom). */
struct config_mesh_spec {
  double grid_dx;  /* [m]; 0 = the default */
  double scale;    /* the file's coordinates times this give metres */
};
extern const struct config_section config_fluid_section, config_time_section,
    config_output_section, config_checkpoint_section, config_run_section, config_domain_section, config_wall_section, config_region_section,
    config_probe_section, config_rotate_section, config_grains_section, config_material_section,
    config_contact_section, config_grain_region_section, config_coupling_section,
    config_probe_grid_section, config_probe_line_section, config_probe_average_section,
    config_probe_analysis_section, config_motion_section, config_mesh_section;
extern const char *const config_wall_stage_names[]; /* "always", "settle" */
/* Parameters of the primitive shapes, indexed by enum geom_kind (< GEOM_UNION). */
extern const struct config_section config_primitive_section[GEOM_UNION];
extern const char *const config_top_keys[];      /* NULL-terminated, schema order */
extern const char *const config_shape_keys[];    /* the kinds, then the modifiers */
extern const char *const config_shape_kinds[];   /* indexed by enum geom_kind */
extern const char *const config_front_names[];   /* "+x", "-x", "+y", ... */
extern const char *const config_side_names[];    /* "inside", "outside" */
extern const char *const config_quantity_names[];
extern const char *const config_probe_kinds[];   /* indexed by enum config_probe_kind */

/* Shortest "%.Ng" text of v that reads back as exactly v (N <= 17). */
void config_format_number(char out[32], double v);

#endif
