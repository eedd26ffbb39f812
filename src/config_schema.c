/* config schema: every key of the case file with its type, default and range,
 * in the order the docs list them. Decoding (config_decode.c) and dumping
 * (config_dump.c) both walk these tables, so a key cannot be read without
 * also being written back. Keep docs/case-format.md in step with this file. */
#include <stddef.h>
#include <stdio.h>
#include <stdlib.h>

#include "config_priv.h"

/* Enum fields are written through int pointers. */
_Static_assert(sizeof(enum kernel_kind) == sizeof(int), "enum size");
_Static_assert(sizeof(enum config_density_method) == sizeof(int), "enum size");
_Static_assert(sizeof(enum config_wall_shear) == sizeof(int), "enum size");
_Static_assert(sizeof(enum config_probe_quantity) == sizeof(int), "enum size");
_Static_assert(sizeof(enum config_probe_kind) == sizeof(int), "enum size");

#define INF HUGE_VAL
/* Row builders: a numeric range is (lo_kind lo, hi hi_kind). */
#define NUM(k, s, f, req, d, lk, l, h, hk) {k, FIELD_NUM, offsetof(s, f), req, d, lk, hk, l, h, NULL}
#define INT(k, t, s, f, d, l) {k, t, offsetof(s, f), 0, d, BOUND_CLOSED, BOUND_NONE, l, INF, NULL}
#define BOOL(k, s, f, d) {k, FIELD_BOOL, offsetof(s, f), 0, d, BOUND_NONE, BOUND_NONE, 0, 0, NULL}
#define ENUM(k, s, f, names) {k, FIELD_ENUM, offsetof(s, f), 0, 0, BOUND_NONE, BOUND_NONE, 0, 0, names}
#define VEC3(k, s, f, req) {k, FIELD_VEC3, offsetof(s, f), req, 0, BOUND_NONE, BOUND_NONE, 0, 0, NULL}
#define CUSTOM(k, req) {k, FIELD_CUSTOM, 0, req, 0, BOUND_NONE, BOUND_NONE, 0, 0, NULL}
#define SECTION(rows) {rows, (int)(sizeof rows / sizeof rows[0])}

const char *const config_top_keys[] = {"name", "gravity", "domain", "walls", "fluid", "grains",
                                       "coupling", "time", "output", "checkpoint", "run", "probes", NULL};
const char *const config_shape_kinds[] = {"box",   "sphere", "cylinder",     "capsule",
                                          "plane", "mesh",   "union",        "intersection",
                                          "difference", NULL};
const char *const config_shape_keys[] = {"box",   "sphere", "cylinder",     "capsule",
                                         "plane", "mesh",   "union",        "intersection",
                                         "difference", "side", "rotate", "translate", NULL};
const char *const config_front_names[] = {"+x", "-x", "+y", "-y", "+z", "-z", NULL};
const char *const config_side_names[] = {"inside", "outside", NULL};
const char *const config_quantity_names[] = {"pressure", "velocity", "density", NULL};
const char *const config_probe_kinds[] = {"point", "grid", "line", NULL};
/* indexed by the enum values of kernel.h / config.h */
static const char *const kernel_names[] = {"wendland-c2", "cubic-spline", NULL};
static const char *const density_method_names[] = {"continuity", "summation", NULL};
static const char *const wall_shear_names[] = {"no-slip", "free-slip", NULL};
static const char *const grain_model_names[] = {"linear", "hertz-mindlin", NULL};
static const char *const grain_fill_names[] = {"lattice", "random", NULL};
const char *const config_wall_stage_names[] = {"always", "settle", NULL};
static const char *const drag_names[] = {"gidaspow", "di-felice", "schiller-naumann", NULL};
_Static_assert(sizeof(enum config_drag) == sizeof(int), "enum size");
_Static_assert(sizeof(enum config_grain_model) == sizeof(int), "enum size");
_Static_assert(sizeof(enum config_grain_fill) == sizeof(int), "enum size");

#define F struct config_fluid
static const struct config_field fluid_rows[] = {
    NUM("density", F, density, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("viscosity", F, viscosity, 0, 1e-3, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("dx", F, dx, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("h_factor", F, h_factor, 0, 1.5, BOUND_CLOSED, 1, 3, BOUND_CLOSED),
    ENUM("kernel", F, kernel, kernel_names),
    NUM("sound_speed", F, sound_speed, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("sound_speed_factor", F, sound_speed_factor, 0, 10, BOUND_CLOSED, 1, INF, BOUND_NONE),
    NUM("eos_gamma", F, eos_gamma, 0, 7, BOUND_CLOSED, 1, 10, BOUND_CLOSED),
    ENUM("density_method", F, density_method, density_method_names),
    NUM("delta", F, delta, 0, 0.1, BOUND_CLOSED, 0, 1, BOUND_CLOSED),
    NUM("artificial_viscosity", F, alpha, 0, 0.02, BOUND_CLOSED, 0, INF, BOUND_NONE),
    ENUM("wall_shear", F, wall_shear, wall_shear_names),
    BOOL("pressure_floor", F, pressure_floor, 0),
    NUM("wall_guard", F, wall_guard, 0, 0.25, BOUND_OPEN, 0, 0.5, BOUND_CLOSED),
    NUM("wall_barrier", F, wall_barrier, 0, 0.45, BOUND_CLOSED, 0, 0.5, BOUND_CLOSED),
    NUM("wall_barrier_strength", F, wall_barrier_strength, 0, 0.01, BOUND_CLOSED, 0, INF, BOUND_NONE),
    BOOL("hydrostatic_init", F, hydrostatic_init, 1),
    NUM("gamma_grid_dx", F, gamma_grid_dx, 0, 0, BOUND_NONE, 0, 0, BOUND_NONE),
    BOOL("gamma_box_template", F, gamma_box_template, 1),
    NUM("density_ratio_min", F, density_ratio_min, 0, 0.5, BOUND_CLOSED, 0, 1, BOUND_OPEN),
    NUM("density_ratio_max", F, density_ratio_max, 0, 2, BOUND_OPEN, 1, INF, BOUND_NONE),
    CUSTOM("regions", 1),
};
#undef F

#define CP struct config_coupling
static const struct config_field coupling_rows[] = {
    ENUM("drag", CP, drag, drag_names),
    NUM("length", CP, length, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("voidage_min", CP, voidage_min, 0, 0.2, BOUND_OPEN, 0, 1, BOUND_OPEN),
    NUM("wall_gap", CP, wall_gap, 0, 0.35, BOUND_CLOSED, 0, 1, BOUND_CLOSED),
};
#undef CP

#define T struct config_time
static const struct config_field time_rows[] = {
    NUM("end", T, end, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("cfl", T, cfl, 0, 0.25, BOUND_OPEN, 0, 1, BOUND_CLOSED),
    NUM("force_factor", T, force_factor, 0, 0.25, BOUND_OPEN, 0, 1, BOUND_CLOSED),
    NUM("viscous_factor", T, visc_factor, 0, 0.125, BOUND_OPEN, 0, 1, BOUND_CLOSED),
    NUM("dt_max", T, dt_max, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("dt_min", T, dt_min, 0, 1e-9, BOUND_OPEN, 0, INF, BOUND_NONE),
    INT("max_steps", FIELD_INT64, T, max_steps, 0, 0),
    NUM("settle", T, settle, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("settle_damping", T, settle_damping, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("settle_speed", T, settle_speed, 0, 1e-3, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("settle_liquid", T, settle_liquid, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("settle_residual", T, settle_residual, 0, 0, BOUND_CLOSED, 0, 1, BOUND_OPEN),
};
#undef T

#define O struct config_output
static const struct config_field output_rows[] = {
    NUM("interval", O, interval, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    BOOL("vtk", O, vtk, 1),
    BOOL("hdf5", O, hdf5, 0),
    {"front", FIELD_FRONT, offsetof(O, front_axis), 0, 0, BOUND_NONE, BOUND_NONE, 0, 0,
     config_front_names},
    INT("front_min_neighbours", FIELD_INT, O, front_min_neighbours, 4, 0),
    NUM("walls_dx", O, walls_dx, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("log_interval", O, log_interval, 0, 10, BOUND_OPEN, 0, INF, BOUND_NONE),
};
#undef O
static const struct config_field run_rows[] = {
    NUM("max_memory", struct config_run, max_memory, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
};

#define CK struct config_checkpoint
static const struct config_field checkpoint_rows[] = {
    INT("every_steps", FIELD_INT64, CK, every_steps, 0, 0),
    NUM("every_seconds", CK, every_seconds, 0, 3600, BOUND_CLOSED, 0, INF, BOUND_NONE),
    BOOL("at_end", CK, at_end, 1),
    INT("keep", FIELD_INT, CK, keep, 2, 1),
};
#undef CK

static const struct config_field domain_rows[] = {
    VEC3("min", struct config_case, domain_lo, 1),
    VEC3("max", struct config_case, domain_hi, 1),
    CUSTOM("periodic", 0),
};
static const struct config_field wall_rows[] = {CUSTOM("name", 0), CUSTOM("shape", 1), CUSTOM("stage", 0),
                                                CUSTOM("motion", 0), CUSTOM("contact", 0)};
#define MO struct config_motion
static const struct config_field motion_rows[] = {
    VEC3("centre", MO, centre, 0),
    VEC3("axis", MO, axis, 0),
    NUM("angular_velocity", MO, angular_velocity, 0, 0, BOUND_NONE, 0, 0, BOUND_NONE),
    VEC3("velocity", MO, velocity, 0),
    NUM("start", MO, start, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("end", MO, end, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("spin_up", MO, spin_up, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
};
#undef MO

#define GR struct config_grains
static const struct config_field grains_rows[] = {
    ENUM("model", GR, model, grain_model_names),
    NUM("skin", GR, skin, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("dt_factor", GR, dt_factor, 0, 0.05, BOUND_OPEN, 0, 0.2, BOUND_CLOSED),
    NUM("impact_speed", GR, impact_speed, 0, 1, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("max_overlap", GR, max_overlap, 0, 0.5, BOUND_OPEN, 0, 2, BOUND_CLOSED),
    CUSTOM("materials", 1),
    CUSTOM("regions", 1),
};
#undef GR
#define M struct config_material
static const struct config_field material_rows[] = {
    CUSTOM("name", 1),
    NUM("density", M, density, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("restitution", M, grain.restitution, 0, 0.9, BOUND_OPEN, 0, 1, BOUND_CLOSED),
    NUM("friction", M, grain.friction, 0, 0.5, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("rolling_friction", M, grain.rolling_friction, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("stiffness", M, grain.stiffness, 0, 1e4, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("stiffness_ratio", M, grain.stiffness_ratio, 0, 2.0 / 7.0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("young", M, young, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("poisson", M, poisson, 0, 0.25, BOUND_CLOSED, 0, 0.5, BOUND_OPEN),
    CUSTOM("wall", 0),
};
#undef M
#define C struct config_contact
static const struct config_field contact_rows[] = {
    NUM("restitution", C, restitution, 0, 0.9, BOUND_OPEN, 0, 1, BOUND_CLOSED),
    NUM("friction", C, friction, 0, 0.5, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("rolling_friction", C, rolling_friction, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("stiffness", C, stiffness, 0, 1e4, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("stiffness_ratio", C, stiffness_ratio, 0, 2.0 / 7.0, BOUND_OPEN, 0, INF, BOUND_NONE),
};
#undef C
_Static_assert(sizeof contact_rows / sizeof contact_rows[0] == CONFIG_CONTACT_KEYS, "config_wall_contact.given");
#define R struct config_grain_region
static const struct config_field grain_region_rows[] = {
    CUSTOM("shape", 1),
    CUSTOM("material", 0),
    NUM("diameter", R, diameter, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("diameter_max", R, diameter_max, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    ENUM("fill", R, fill, grain_fill_names),
    NUM("spacing", R, spacing, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("jitter", R, jitter, 0, 0.5, BOUND_CLOSED, 0, 1, BOUND_CLOSED),
    NUM("solid_fraction", R, solid_fraction, 0, 0.3, BOUND_OPEN, 0, 0.74, BOUND_CLOSED),
    INT("count", FIELD_INT64, R, count, 0, 0),
    INT("seed", FIELD_INT64, R, seed, 1, 0),
    VEC3("velocity", R, velocity, 0),
};
#undef R
static const struct config_field region_rows[] = {
    CUSTOM("shape", 1),
    VEC3("velocity", struct config_region_entry, velocity, 0),
};
/* A probe holds exactly one of point, grid, line; config_decode checks which
 * keys go with which kind. */
static const struct config_field probe_rows[] = {
    CUSTOM("name", 1),
    VEC3("point", struct config_probe, point, 0),
    ENUM("quantity", struct config_probe, quantity, config_quantity_names),
    CUSTOM("grid", 0),
    CUSTOM("line", 0),
    CUSTOM("average", 0),
    CUSTOM("analysis", 0),
};
/* Far more cells than any analysis needs, yet a bound: a typo such as
 * [5000, 1, 5000] is refused before it allocates gigabytes. */
#define PROBE_MAX_CELLS 1e8
static const struct config_field probe_grid_rows[] = {
    VEC3("min", struct config_probe_grid, lo, 1),
    VEC3("max", struct config_probe_grid, hi, 1),
    {"cells", FIELD_INT3, offsetof(struct config_probe_grid, cells), 1, 1, BOUND_CLOSED, BOUND_CLOSED, 1,
     PROBE_MAX_CELLS, NULL},
};
#define PL struct config_probe_line
static const struct config_field probe_line_rows[] = {
    VEC3("from", PL, from, 1),
    VEC3("to", PL, to, 1),
    {"points", FIELD_INT, offsetof(PL, points), 1, 1, BOUND_CLOSED, BOUND_CLOSED, 1, PROBE_MAX_CELLS, NULL},
    NUM("width", PL, width, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    VEC3("across", PL, across, 0),
    NUM("thickness", PL, thickness, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
};
#undef PL
#define PA struct config_probe_average
static const struct config_field probe_average_rows[] = {
    NUM("start", PA, start, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("end", PA, end, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("every", PA, every, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
};
#undef PA
#define PN struct config_probe_analysis
static const struct config_field probe_analysis_rows[] = {
    VEC3("centre", PN, centre, 1),
    VEC3("axis", PN, axis, 1),
    NUM("radius", PN, radius, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
    NUM("band", PN, band, 0, 0.6, BOUND_OPEN, 0, 1, BOUND_CLOSED),
};
#undef PN
static const struct config_field rotate_rows[] = {
    VEC3("axis", struct config_placement, axis, 1),
    NUM("degrees", struct config_placement, degrees, 1, 0, BOUND_NONE, 0, 0, BOUND_NONE),
};

#define G struct geom_node
static const struct config_field box_rows[] = {VEC3("min", G, a, 1), VEC3("max", G, b, 1)};
static const struct config_field sphere_rows[] = {
    VEC3("center", G, a, 1),
    NUM("radius", G, r, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
};
static const struct config_field segment_rows[] = { /* cylinder and capsule */
    VEC3("p0", G, a, 1),
    VEC3("p1", G, b, 1),
    NUM("radius", G, r, 1, 0, BOUND_OPEN, 0, INF, BOUND_NONE),
};
static const struct config_field plane_rows[] = {VEC3("point", G, a, 1), VEC3("normal", G, b, 1)};
#undef G
static const struct config_field mesh_rows[] = {
    CUSTOM("file", 1),
    NUM("grid_dx", struct config_mesh_spec, grid_dx, 0, 0, BOUND_CLOSED, 0, INF, BOUND_NONE),
    NUM("scale", struct config_mesh_spec, scale, 0, 1, BOUND_OPEN, 0, INF, BOUND_NONE),
    CUSTOM("xxh64", 0),
};

const struct config_section config_fluid_section = SECTION(fluid_rows);
const struct config_section config_time_section = SECTION(time_rows);
const struct config_section config_coupling_section = SECTION(coupling_rows);
const struct config_section config_output_section = SECTION(output_rows);
const struct config_section config_checkpoint_section = SECTION(checkpoint_rows);
const struct config_section config_run_section = SECTION(run_rows);
const struct config_section config_domain_section = SECTION(domain_rows);
const struct config_section config_wall_section = SECTION(wall_rows);
const struct config_section config_motion_section = SECTION(motion_rows);
const struct config_section config_region_section = SECTION(region_rows);
const struct config_section config_probe_section = SECTION(probe_rows);
const struct config_section config_probe_grid_section = SECTION(probe_grid_rows);
const struct config_section config_probe_line_section = SECTION(probe_line_rows);
const struct config_section config_probe_average_section = SECTION(probe_average_rows);
const struct config_section config_probe_analysis_section = SECTION(probe_analysis_rows);
const struct config_section config_grains_section = SECTION(grains_rows);
const struct config_section config_material_section = SECTION(material_rows);
const struct config_section config_contact_section = SECTION(contact_rows);
const struct config_section config_grain_region_section = SECTION(grain_region_rows);
const struct config_section config_rotate_section = SECTION(rotate_rows);
const struct config_section config_mesh_section = SECTION(mesh_rows);
const struct config_section config_primitive_section[GEOM_UNION] = {
    [GEOM_BOX] = SECTION(box_rows),
    [GEOM_SPHERE] = SECTION(sphere_rows),
    [GEOM_CYLINDER] = SECTION(segment_rows),
    [GEOM_CAPSULE] = SECTION(segment_rows),
    [GEOM_PLANE] = SECTION(plane_rows),
};

void config_format_number(char out[32], double v) {
  for (int digits = 15; digits <= 17; digits++) {
    snprintf(out, 32, "%.*g", digits, v);
    if (strtod(out, NULL) == v) return;
  }
}
