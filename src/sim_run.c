/* sim_run: the run loop — steps to the end time, writes outputs on schedule,
 * and stops with the last state written when the run goes unstable. */
#define _POSIX_C_SOURCE 200809L
#include <omp.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>

#include "diag.h"
#include "io.h"
#include "sim.h"
#include "sim_avg.h"
#include "version.h"

/* Everything the run loop writes, kept together. */
struct run_out {
  const char *dir;
  FILE *log_file;
  FILE *log_echo;
  struct io_pvd pvd;
  struct io_pvd solid_pvd;
  struct io_csv diag;
  struct io_csv probes;
  struct sim_avg avg;   /* the grid and line probes */
  int frame;
  uint64_t clamps_at_last_row;
  char comment[256];
  double *liquid_wall;  /* 6 per wall: the liquid's force and torque on it (at each output) */
};

static void run_log(struct run_out *o, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
static void run_log(struct run_out *o, const char *fmt, ...) {
  FILE *dst[2] = {o->log_file, o->log_echo};
  for (int k = 0; k < 2; k++) {
    if (!dst[k]) continue;
    va_list ap;
    va_start(ap, fmt);
    vfprintf(dst[k], fmt, ap);
    va_end(ap);
    fputc('\n', dst[k]);
    fflush(dst[k]);
  }
}

static void avg_log(void *ctx, const char *line) { run_log(ctx, "%s", line); }

static void path_join(char *out, size_t len, const char *dir, const char *name) {
  snprintf(out, len, "%s/%s", dir, name);
}

/* Grains only: the smallest diameter, but at most 200 cells along the
 * domain's longest side (a plane floor under a tall box needs no more). */
static double walls_dx_for_grains(const struct sim *s) {
  double dmin = INFINITY, len = 0.0;
  for (size_t i = 0; i < s->solid.n_local; i++) dmin = fmin(dmin, s->solid.diam[i]);
  for (int d = 0; d < 3; d++) len = fmax(len, s->domain_hi[d] - s->domain_lo[d]);
  return fmax(dmin, len / 200.0);
}

static int write_walls(const struct sim *s, struct run_out *o, struct core_err *err) {
  const struct config_case *cfg = s->cfg;
  /* 2Δx by default: flat walls come out exact at any spacing, and a finer
   * surface of a large container would dominate the run's peak memory */
  double dx = cfg->output.walls_dx;
  if (!(dx > 0)) dx = s->has_fluid ? 2.0 * cfg->fluid.dx : walls_dx_for_grains(s);
  double lo[3], hi[3];
  for (int d = 0; d < 3; d++) {
    lo[d] = s->domain_lo[d] - 2 * dx;
    hi[d] = s->domain_hi[d] + 2 * dx;
  }
  struct geom_surface surf;
  geom_surface_extract(s->walls_now, lo, hi, dx, &surf);
  char path[4200];
  path_join(path, sizeof path, o->dir, "walls.vtp");
  int rc = io_write_vtp_surface(path, surf.n_vert, surf.xyz, surf.n_tri, surf.tri, o->comment, err);
  geom_surface_free(&surf);
  return rc;
}

/* One frame of a particle set: PREFIX_NNNNNN.vtp, added to its .pvd. */
static int write_points(const struct sim *s, struct run_out *o, const char *prefix, struct io_pvd *pvd, size_t n,
                        const double *x, const double *y, const double *z, const struct io_field *fields,
                        int n_fields, struct core_err *err) {
  char name[96], path[4200];
  snprintf(name, sizeof name, "%s_%06d.vtp", prefix, o->frame);
  path_join(path, sizeof path, o->dir, name);
  int rc = io_write_vtp_points(path, n, x, y, z, fields, n_fields, o->comment, err);
  return rc ? rc : io_pvd_add(pvd, s->t, name, err);
}

static int write_frame(const struct sim *s, struct run_out *o, struct core_err *err) {
  const struct part_fluid *p = &s->fluid;
  const struct io_field fields[] = {
      {"id", IO_I64, 1, {p->id, NULL, NULL}, 0},
      {"velocity", IO_F64, 3, {p->vx, p->vy, p->vz}, 0},
      {"pressure", IO_F64, 1, {p->pres, NULL, NULL}, 0},
      {"density", IO_F64, 1, {p->dens, NULL, NULL}, 0},
      {"mass", IO_F64, 1, {p->mass, NULL, NULL}, 0},
      {"gamma", IO_F64, 1, {p->gamma, NULL, NULL}, 0},
      {"wall_distance", IO_F64, 1, {p->phi, NULL, NULL}, 0},
      {"neighbours", IO_I32, 1, {p->n_nbr, NULL, NULL}, 0},
      /* with grains (last: left out without them); density above is the mixture's n = ε ρ */
      {"voidage", IO_F64, 1, {p->eps, NULL, NULL}, 0},
      {"grain_force_accel", IO_F64, 3, {p->cax, p->cay, p->caz}, 0},
  };
  const int n_fields = (int)(sizeof fields / sizeof fields[0]) - (s->coupled ? 0 : 2);
  return write_points(s, o, "fluid", &o->pvd, p->n_local, p->x, p->y, p->z, fields, n_fields, err);
}

static int write_solid_frame(const struct sim *s, struct run_out *o, struct core_err *err) {
  const struct part_solid *p = &s->solid;
  const struct io_field fields[] = {
      {"id", IO_I64, 1, {p->id, NULL, NULL}, 0},
      {"diameter", IO_F64, 1, {p->diam, NULL, NULL}, 0},
      {"velocity", IO_F64, 3, {p->vx, p->vy, p->vz}, 0},
      {"spin", IO_F64, 3, {p->ox, p->oy, p->oz}, 0},
      {"force", IO_F64, 3, {p->fx, p->fy, p->fz}, 0},
      {"contacts", IO_I32, 1, {p->n_contact, NULL, NULL}, 0},
      {"material", IO_I32, 1, {p->mat, NULL, NULL}, 0},
      /* with liquid (last: left out without it) */
      {"pressure_force", IO_F64, 3, {p->fpx, p->fpy, p->fpz}, 0},
      {"drag_force", IO_F64, 3, {p->fdx, p->fdy, p->fdz}, 0},
      {"voidage", IO_F64, 1, {p->eps, NULL, NULL}, 0},
      {"liquid_velocity", IO_F64, 3, {p->ulx, p->uly, p->ulz}, 0},
  };
  const int n_fields = (int)(sizeof fields / sizeof fields[0]) - (s->coupled ? 0 : 4);
  return write_points(s, o, "solid", &o->solid_pvd, p->n_local, p->x, p->y, p->z, fields, n_fields, err);
}

static void probe_row(const struct sim *s, struct run_out *o) {
  const struct config_case *cfg = s->cfg;
  char row[8192];
  size_t len = (size_t)snprintf(row, sizeof row, "%.9g", s->t);
  for (int k = 0; k < cfg->n_probes && len < sizeof row - 128; k++) {
    if (cfg->probes[k].kind != PROBE_POINT) continue; /* averaging probes write their own files */
    struct diag_probe_value v;
    int ok = diag_probe_sample(&s->fluid, &s->grid, &s->sph.kern, cfg->probes[k].point, &v) == 0;
    switch (cfg->probes[k].quantity) {
    case PROBE_PRESSURE: len += (size_t)snprintf(row + len, sizeof row - len, ",%.9g", ok ? v.pressure : NAN); break;
    case PROBE_DENSITY: len += (size_t)snprintf(row + len, sizeof row - len, ",%.9g", ok ? v.density : NAN); break;
    case PROBE_VELOCITY:
      for (int d = 0; d < 3; d++)
        len += (size_t)snprintf(row + len, sizeof row - len, ",%.9g", ok ? v.velocity[d] : NAN);
      break;
    }
  }
  io_csv_row(&o->probes, "%s", row);
}

/* Torque about wall w's motion centre (the origin for a static wall) from
 * one about the origin: T_c = T_0 − c × F. */
static void torque_about_centre(const struct geom *walls, int w, const double force[3], const double t0[3],
                                double out[3]) {
  memcpy(out, t0, 3 * sizeof(double));
  if (!geom_motion_moving(walls, w)) return;
  double cf[3];
  vec3_cross(walls->pose[w].centre, force, cf);
  for (int k = 0; k < 3; k++) out[k] -= cf[k];
}

/* The liquid's per-wall columns: force and torque (about the wall's motion centre). */
static size_t liquid_wall_columns(const struct sim *s, const double *lw, char *row, size_t len, size_t cap) {
  for (int w = 0; w < s->walls_run.n_obj && len < cap - 128; w++)
    len += (size_t)snprintf(row + len, cap - len, ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", lw[3 * w], lw[3 * w + 1],
                            lw[3 * w + 2], lw[3 * (s->walls_run.n_obj + w)], lw[3 * (s->walls_run.n_obj + w) + 1],
                            lw[3 * (s->walls_run.n_obj + w) + 2]);
  return len;
}

/* The grains' columns of a diagnostics row, the per-wall forces last. */
static size_t solid_columns(const struct sim *s, char *row, size_t cap) {
  const struct config_case *cfg = s->cfg;
  struct diag_solid d;
  diag_solid_compute(&s->solid, cfg->gravity, cfg->output.front_axis, cfg->output.front_sign, &d);
  size_t len = (size_t)snprintf(row, cap, ",%zu,%.9g,%.6g,%.9g,%.9g,%.4g,%.4g", d.n, d.ke, d.max_speed, d.front,
                                d.height, d.contacts, s->has_grains ? s->dem.max_overlap : 0.0);
  for (int w = 0; w < cfg->walls.n_obj && s->has_grains && len < cap - 128; w++) {
    double tq[3];
    torque_about_centre(s->walls_now, w, s->dem.wall_force + 3 * w, s->dem.wall_torque + 3 * w, tq);
    len += (size_t)snprintf(row + len, cap - len, ",%.9g,%.9g,%.9g,%.9g,%.9g,%.9g", s->dem.wall_force[3 * w],
                            s->dem.wall_force[3 * w + 1], s->dem.wall_force[3 * w + 2], tq[0], tq[1], tq[2]);
  }
  return len;
}

static int n_point_probes(const struct config_case *cfg) {
  int n = 0;
  for (int k = 0; k < cfg->n_probes; k++) n += cfg->probes[k].kind == PROBE_POINT;
  return n;
}

static int write_output(const struct sim *s, struct run_out *o, struct core_err *err) {
  const struct config_case *cfg = s->cfg;
  struct diag_fluid d;
  diag_fluid_compute(&s->fluid, cfg->output.front_axis, cfg->output.front_sign, cfg->output.front_min_neighbours, &d);
  char solid[16384];
  size_t solid_len = solid_columns(s, solid, sizeof solid);
  if (s->has_fluid) {
    const int nw = s->walls_run.n_obj;
    sph_wall_force(&s->sph, sim_liquid_walls(s), &s->fluid, o->liquid_wall, o->liquid_wall + 3 * nw);
    liquid_wall_columns(s, o->liquid_wall, solid, solid_len, sizeof solid);
  }
  io_csv_row(&o->diag, "%lld,%.9g,%.6g,%zu,%.9g,%.9g,%.9g,%.9g,%.6g,%.9g,%llu,%llu,%.9g,%.9g,%.9g,%s%s",
             (long long)s->step, s->t, s->dt, d.n, d.ke, d.mom[0], d.mom[1], d.mom[2], d.max_speed, d.front,
             (unsigned long long)(s->wall_clamps - o->clamps_at_last_row), (unsigned long long)s->lost,
             d.rho_min, d.rho_max, d.p_max, sim_dt_limit_name(s->dt_limit), solid);
  o->clamps_at_last_row = s->wall_clamps;
  int rc = io_csv_flush(&o->diag, err);
  if (!rc && n_point_probes(cfg) > 0 && s->has_fluid) {
    probe_row(s, o);
    rc = io_csv_flush(&o->probes, err);
  }
  if (!rc && cfg->output.vtk && s->has_fluid) rc = write_frame(s, o, err);
  if (!rc && cfg->output.vtk && s->has_grains) rc = write_solid_frame(s, o, err);
  if (!rc && cfg->output.vtk) o->frame++;
  return rc;
}

static void probes_header(const struct config_case *cfg, struct io_csv *csv, const char *path) {
  char header[8192];
  size_t len = (size_t)snprintf(header, sizeof header, "time");
  for (int k = 0; k < cfg->n_probes && len < sizeof header - 256; k++) {
    if (cfg->probes[k].kind != PROBE_POINT) continue;
    const char *nm = cfg->probes[k].name;
    if (cfg->probes[k].quantity == PROBE_VELOCITY)
      len += (size_t)snprintf(header + len, sizeof header - len, ",%s_vx,%s_vy,%s_vz", nm, nm, nm);
    else
      len += (size_t)snprintf(header + len, sizeof header - len, ",%s", nm);
  }
  io_csv_init(csv, path, header);
}

static int open_outputs(const struct sim *s, struct run_out *o, const char *outdir, FILE *echo,
                        struct core_err *err) {
  const struct config_case *cfg = s->cfg;
  char path[4200];
  memset(o, 0, sizeof *o);
  o->dir = outdir;
  o->log_echo = echo;
  snprintf(o->comment, sizeof o->comment, "demsph %s (%s) case %s hash %016llx", DEMSPH_VERSION, DEMSPH_GIT_HASH,
           cfg->name, (unsigned long long)cfg->hash);
  path_join(path, sizeof path, outdir, "run.log");
  o->log_file = fopen(path, "w");
  if (!o->log_file) return core_fail(err, CORE_ERR_IO, "%s: cannot write", path);
  path_join(path, sizeof path, outdir, "fluid.pvd");
  io_pvd_init(&o->pvd, path);
  path_join(path, sizeof path, outdir, "solid.pvd");
  io_pvd_init(&o->solid_pvd, path);
  path_join(path, sizeof path, outdir, "diagnostics.csv");
  char header[8192];
  size_t len = (size_t)snprintf(header, sizeof header, "%s",
                                "step,time,dt,n_fluid,ke_fluid,mom_x,mom_y,mom_z,max_speed,front_fluid,wall_clamps,"
                                "lost,rho_min,rho_max,p_max,dt_limit,n_solid,ke_solid,max_speed_solid,front_solid,"
                                "height_solid,contacts_solid,max_overlap_solid");
  for (int w = 0; w < cfg->walls.n_obj && s->has_grains && len < sizeof header - 256; w++) {
    const char *nm = cfg->walls.name[w];
    len += (size_t)snprintf(header + len, sizeof header - len,
                            ",wall_%s_fx,wall_%s_fy,wall_%s_fz,wall_%s_tx,wall_%s_ty,wall_%s_tz", nm, nm, nm, nm, nm, nm);
  }
  for (int w = 0; w < cfg->walls.n_obj && s->has_fluid && len < sizeof header - 256; w++) {
    const char *nm = cfg->walls.name[w];
    len += (size_t)snprintf(header + len, sizeof header - len,
                            ",wall_%s_liquid_fx,wall_%s_liquid_fy,wall_%s_liquid_fz,wall_%s_liquid_tx,"
                            "wall_%s_liquid_ty,wall_%s_liquid_tz",
                            nm, nm, nm, nm, nm, nm);
  }
  o->liquid_wall = core_calloc(6 * (size_t)(cfg->walls.n_obj > 0 ? cfg->walls.n_obj : 1), sizeof(double));
  io_csv_init(&o->diag, path, header);
  path_join(path, sizeof path, outdir, "probes.csv");
  probes_header(cfg, &o->probes, path);
  return sim_avg_setup(&o->avg, cfg, err);
}

static void close_outputs(struct run_out *o) {
  if (o->log_file) fclose(o->log_file);
  io_pvd_free(&o->pvd);
  io_pvd_free(&o->solid_pvd);
  io_csv_free(&o->diag);
  io_csv_free(&o->probes);
  free(o->liquid_wall);
  sim_avg_free(&o->avg);
}

/* One line per mesh: what the walls (or regions) were built from. */
static void log_meshes(struct run_out *o, const struct geom *g) {
  for (int i = 0; i < g->n_mesh; i++) {
    const struct geom_mesh *m = &g->mesh[i];
    run_log(o, "mesh %s (xxh64 %016llx): %d triangles, grid_dx %g m, %d x %d x %d nodes, %s in %.2f s", m->source,
            (unsigned long long)m->file_hash, m->n_tri, m->sdf.dx, m->sdf.n[0], m->sdf.n[1], m->sdf.n[2],
            m->from_cache ? "read from the cache" : "built", m->build_seconds);
  }
}

static void log_header(const struct sim *s, struct run_out *o) {
  const struct config_case *cfg = s->cfg;
  run_log(o, "demsph %s (git %s, %s build), %d threads", DEMSPH_VERSION, DEMSPH_GIT_HASH, DEMSPH_BUILD_TYPE,
          omp_get_max_threads());
  run_log(o, "case %s (%s), hash %016llx", cfg->name, cfg->path, (unsigned long long)cfg->hash);
  for (int w = 0; w < cfg->walls.n_obj; w++)
    if (geom_motion_moving(&cfg->walls, w)) {
      const struct geom_motion *m = &cfg->walls.motion[w];
      run_log(o, "wall %s moves: %g rad/s about [%g, %g, %g] through [%g, %g, %g], velocity [%g, %g, %g] m/s, "
              "from %g s (spin-up %g s) to %g s",
              cfg->walls.name[w], m->omega, m->axis[0], m->axis[1], m->axis[2], m->centre[0], m->centre[1],
              m->centre[2], m->velocity[0], m->velocity[1], m->velocity[2], m->start, m->ramp, m->end);
    }
  log_meshes(o, &cfg->walls);
  log_meshes(o, &cfg->fluid.regions);
  log_meshes(o, &cfg->grains.regions);
  if (s->has_fluid) {
    run_log(o, "liquid: %zu particles, dx = %g m, h = %g m, c0 = %g m/s, height %g m", s->fluid.n_local,
            s->sph.dx, s->sph.kern.h, s->sph.c0, s->fluid_height);
    run_log(o, "dt = %.3g s set by %s (cfl %.3g, force %.3g, viscous %.3g)", s->dt, sim_dt_limit_name(s->dt_limit),
            s->dt_limits[SIM_DT_CFL], s->dt_limits[SIM_DT_FORCE], s->dt_limits[SIM_DT_VISCOUS]);
  }
  if (s->has_grains) {
    run_log(o, "grains: %zu, model %s, skin %g m", s->solid.n_local, dem_model_name(s->dem_par.model),
            s->dem_par.skin);
    if (s->coupled)
      run_log(o, "grain dt = %.3g s (contact time t_c = %.3g s, dt_factor %g): %.0f sub-steps per liquid step",
              s->dem_dt, s->dem_tc, cfg->grains.dt_factor, ceil(s->dt / s->dem_dt * (1.0 - 1e-12)));
    else
      run_log(o, "dt = %.3g s set by %s (contact time t_c = %.3g s, dt_factor %g)", s->dt,
              sim_dt_limit_name(s->dt_limit), s->dem_tc, cfg->grains.dt_factor);
  }
  if (s->coupled)
    run_log(o, "coupling: drag %s, h_c = %g m, voidage floor %g; drag limit %.3g s (liquid side; the grains' drag "
            "is implicit, K/M up to %.3g 1/s), smallest voidage %.3g",
            couple_drag_name(s->couple.par.drag), s->couple.par.kern.h, s->couple.par.eps_min,
            s->dt_limits[SIM_DT_DRAG], s->couple.ext.max_grain_rate, s->couple.ext.min_eps);
  if (s->coupled && cfg->time.settle_liquid > 0.0)
    run_log(o, "the liquid settled %g s around the grains held still: %lld steps, %llu wall clamps",
            cfg->time.settle_liquid, (long long)s->settle_liquid_steps, (unsigned long long)s->settle_clamps);
  if (cfg->time.settle > 0.0)
    run_log(o, "settled for %g s (of at most %g) before t = 0: %lld steps, %llu wall clamps", s->settle_time,
            cfg->time.settle, (long long)s->settle_steps, (unsigned long long)s->settle_clamps);
  if (s->has_fluid)
    run_log(o, "gamma: residual grid %zu nodes, built in %.2f s", s->gamma.n_residual_nodes, s->gamma.build_seconds);
  run_log(o, "memory %.1f MB", (double)sim_bytes(s) / 1e6);
}

int sim_run(struct sim *s, const char *outdir, const struct sim_observer *obs, struct sim_failure *fail,
            struct core_err *err) {
  const struct config_case *cfg = s->cfg;
  struct run_out o;
  int rc = open_outputs(s, &o, outdir, obs ? obs->log : NULL, err);
  if (!rc) rc = write_walls(s, &o, err);
  if (!rc) {
    log_header(s, &o);
    rc = write_output(s, &o, err);
    sim_avg_sample(&o.avg, s); /* a window that opens at 0 starts with the initial state */
  }
  const double end = cfg->time.end, interval = cfg->output.interval;
  double next_out = interval;
  const double t0 = core_time();
  int64_t steps0 = s->step;
  double interval_t0 = t0;
  int64_t interval_steps0 = s->step;
  while (!rc && s->t < end * (1.0 - 1e-12)) {
    const double cap = fmin(next_out, end) - s->t;
    rc = sim_step(s, cap, fail);
    if (rc) {
      char what[1024];
      sim_failure_describe(fail, what, sizeof what);
      run_log(&o, "UNSTABLE at step %lld, t = %.9g s, %s", (long long)fail->step, fail->time, what);
      struct core_err werr;
      if (write_output(s, &o, &werr)) run_log(&o, "could not write the last state: %s", werr.msg);
      if (sim_crash_write(s, fail, o.dir, o.comment, fail->crash, sizeof fail->crash, &werr))
        run_log(&o, "could not write the crash neighbourhood: %s", werr.msg);
      else
        run_log(&o, "the neighbourhood of the failure (within %.3g m) is in %s", sim_crash_radius(s), fail->crash);
      break;
    }
    sim_avg_sample(&o.avg, s);
    rc = sim_avg_write(&o.avg, s, o.dir, o.comment, 0, avg_log, &o, err);
    if (rc) break;
    const int at_output = s->t >= next_out * (1.0 - 1e-12) || s->t >= end * (1.0 - 1e-12);
    const int at_limit = cfg->time.max_steps > 0 && s->step >= cfg->time.max_steps;
    if (at_output || at_limit) {
      /* the rate of the interval just done: a benchmark reads the settled
       * phase from the last lines, not the average of the whole run */
      const double now = core_time();
      const double n_part = (double)(s->fluid.n_local + s->solid.n_local);
      char extra[64] = "";
      if (s->has_grains) snprintf(extra, sizeof extra, ", grain list rebuilds so far %lld", (long long)s->dem.n_rebuild);
      run_log(&o, "output at t = %.6g s, step %lld: particle_steps_per_s=%.4g over the last %lld steps%s", s->t,
              (long long)s->step,
              now > interval_t0 ? (double)(s->step - interval_steps0) * n_part / (now - interval_t0) : 0.0,
              (long long)(s->step - interval_steps0), extra);
      rc = write_output(s, &o, err);
      while (next_out <= s->t * (1.0 + 1e-12)) next_out += interval;
      interval_t0 = core_time();
      interval_steps0 = s->step;
    }
    if (obs && obs->on_step) {
      const double el = core_time() - t0;
      obs->on_step(obs->ctx, s, el > 0 ? (double)(s->step - steps0) / el : 0.0);
    }
    if (at_limit) break;
  }
  /* windows still open when the run stops (at its end, its step limit or
   * when unstable) are written as they stand, marked as cut short */
  struct core_err aerr;
  const int arc = sim_avg_write(&o.avg, s, o.dir, o.comment, 1, avg_log, &o, &aerr);
  if (arc && rc) run_log(&o, "could not write the averages: %s", aerr.msg);
  if (arc && !rc) {
    rc = arc;
    if (err) *err = aerr;
  }
  if (!rc) {
    const double el = core_time() - t0;
    run_log(&o,
            "done: %lld steps, t = %.6g s, %.1f s wall in the step loop, particle_steps_per_s=%.4g, "
            "peak_rss_mb=%.1f, %llu wall clamps",
            (long long)s->step, s->t, el, el > 0 ? (double)(s->step - steps0) * (double)(s->fluid.n_local + s->solid.n_local) / el : 0.0,
            (double)core_peak_rss() / 1e6, (unsigned long long)s->wall_clamps);
  }
  close_outputs(&o);
  return rc;
}
