/* sim_avg: the averaging probes of a run. The case's probe entries become
 * diag_avg parameters here, so that diag never sees the config. */
#include "sim_avg.h"

#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "io.h"

static void avg_params(const struct config_probe *p, struct diag_avg_params *out) {
  memset(out, 0, sizeof *out);
  snprintf(out->name, sizeof out->name, "%s", p->name);
  out->kind = p->kind == PROBE_GRID ? DIAG_AVG_GRID : DIAG_AVG_LINE;
  memcpy(out->lo, p->grid.lo, sizeof out->lo);
  memcpy(out->hi, p->grid.hi, sizeof out->hi);
  memcpy(out->cells, p->grid.cells, sizeof out->cells);
  memcpy(out->from, p->line.from, sizeof out->from);
  memcpy(out->to, p->line.to, sizeof out->to);
  out->points = p->line.points;
  out->width = p->line.width;
  memcpy(out->across, p->line.across, sizeof out->across);
  out->thickness = p->line.thickness;
  out->start = p->average.start;
  out->end = p->average.end;
  out->every = p->average.every;
}

/* The axis a vector lies along (config checked that it lies along one). */
static int axis_of(const double v[3]) { return v[0] != 0 ? 0 : v[1] != 0 ? 1 : 2; }

static void drum_params(const struct config_probe *p, const double gravity[3], struct diag_avg_drum_params *out) {
  memcpy(out->centre, p->analysis.centre, sizeof out->centre);
  out->axis = axis_of(p->analysis.axis);
  out->up = axis_of(gravity);
  out->up_sign = gravity[out->up] < 0 ? 1 : -1;
  out->radius = p->analysis.radius;
  out->band = p->analysis.band;
}

int sim_avg_setup(struct sim_avg *sa, const struct config_case *cfg, struct core_err *err) {
  memset(sa, 0, sizeof *sa);
  for (int k = 0; k < cfg->n_probes; k++) sa->n += cfg->probes[k].kind != PROBE_POINT;
  if (sa->n == 0) return CORE_OK;
  sa->probe = core_calloc((size_t)sa->n, sizeof *sa->probe);
  int rc = CORE_OK;
  for (int k = 0, i = 0; k < cfg->n_probes && !rc; k++) {
    const struct config_probe *p = &cfg->probes[k];
    if (p->kind == PROBE_POINT) continue;
    struct sim_avg_probe *sp = &sa->probe[i++];
    struct diag_avg_params par;
    avg_params(p, &par);
    sp->cfg = p;
    rc = diag_avg_init(&sp->avg, &par, err);
    if (!rc && p->analysis.present) {
      struct diag_avg_drum_params dp;
      drum_params(p, cfg->gravity, &dp);
      rc = diag_avg_drum_init(&sp->drum, &sp->avg, &dp, err);
      sp->has_drum = !rc;
    }
  }
  if (rc) sim_avg_free(sa);
  return rc;
}

void sim_avg_free(struct sim_avg *sa) {
  for (int i = 0; i < sa->n; i++) {
    if (sa->probe[i].has_drum) diag_avg_drum_free(&sa->probe[i].drum);
    diag_avg_free(&sa->probe[i].avg);
  }
  free(sa->probe);
  memset(sa, 0, sizeof *sa);
}

void sim_avg_sample(struct sim_avg *sa, const struct sim *s) {
  for (int i = 0; i < sa->n; i++) {
    struct sim_avg_probe *p = &sa->probe[i];
    if (!p->done && diag_avg_due(&p->avg, s->t)) diag_avg_sample(&p->avg, &s->solid, &s->fluid, s->t);
  }
}

enum avg_file { AVG_BINS, AVG_SUMMARY, AVG_PROFILE, AVG_SURFACE };

/* avg_NAME[suffix].csv, written atomically. */
static int write_file(const struct sim_avg_probe *p, enum avg_file which, const char *dir, const char *comment,
                      int complete, double t, struct core_err *err) {
  static const char *const suffix[] = {"", "_summary", "_profile", "_surface"};
  char path[4200];
  snprintf(path, sizeof path, "%s/avg_%s%s.csv", dir, p->cfg->name, suffix[which]);
  struct io_file f;
  int rc = io_file_open(&f, path, err);
  if (rc) return rc;
  switch (which) {
  case AVG_BINS: diag_avg_write_bins(&p->avg, f.fp, comment, complete, t); break;
  case AVG_SUMMARY: diag_avg_drum_write_summary(&p->drum, &p->avg, f.fp, comment, complete, t); break;
  case AVG_PROFILE: diag_avg_drum_write_profile(&p->drum, &p->avg, f.fp, comment, complete, t); break;
  case AVG_SURFACE: diag_avg_drum_write_surface(&p->drum, &p->avg, f.fp, comment, complete, t); break;
  }
  return io_file_commit(&f, err);
}

/* The files of one probe, and its log line. */
static int write_probe(struct sim_avg_probe *p, const struct sim *s, const char *dir, const char *comment,
                       sim_avg_log_fn log, void *ctx, struct core_err *err) {
  const struct config_probe_average *w = &p->cfg->average;
  const int complete = diag_avg_ended(&p->avg, s->t);
  char line[1024];
  int len;
  if (complete)
    len = snprintf(line, sizeof line, "probe %s: window [%g, %g] s averaged over %lld samples", p->cfg->name,
                   w->start, w->end, (long long)p->avg.n_samples);
  else
    len = snprintf(line, sizeof line, "probe %s: window [%g, %g] s cut short at t = %g s (the run stopped): %lld "
                   "samples", p->cfg->name, w->start, w->end, s->t, (long long)p->avg.n_samples);
  int rc = write_file(p, AVG_BINS, dir, comment, complete, s->t, err);
  if (!rc && p->has_drum) {
    diag_avg_drum_analyse(&p->drum, &p->avg);
    const enum avg_file more[] = {AVG_SUMMARY, AVG_PROFILE, AVG_SURFACE};
    for (int k = 0; k < 3 && !rc; k++) rc = write_file(p, more[k], dir, comment, complete, s->t, err);
    const struct diag_avg_drum *d = &p->drum;
    snprintf(line + len, sizeof line - (size_t)len,
             "; angle %.2f deg (%d points, residual %.3g m), active layer %.4g m, surface velocity %.4g m/s, "
             "liquid surface at %.4g m", d->angle_deg, d->n_fit, d->residual, d->active_layer, d->surface_velocity,
             d->liquid_surface);
  }
  if (!rc) log(ctx, line);
  p->done = 1;
  return rc;
}

int sim_avg_write(struct sim_avg *sa, const struct sim *s, const char *dir, const char *comment, int stopping,
                  sim_avg_log_fn log, void *log_ctx, struct core_err *err) {
  int rc = CORE_OK;
  for (int i = 0; i < sa->n && !rc; i++) {
    struct sim_avg_probe *p = &sa->probe[i];
    if (p->done || !(stopping || diag_avg_ended(&p->avg, s->t))) continue;
    if (p->avg.n_samples > 0) {
      rc = write_probe(p, s, dir, comment, log, log_ctx, err);
      continue;
    }
    /* a window the run never reached, or one that a single step jumped over */
    char line[512];
    const struct config_probe_average *w = &p->cfg->average;
    snprintf(line, sizeof line, "probe %s: window [%g, %g] s %s t = %g s: no sample, nothing written", p->cfg->name,
             w->start, w->end, s->t < w->start ? "not reached by" : "stepped over by the step to", s->t);
    log(log_ctx, line);
    p->done = 1;
  }
  return rc;
}

/* The sums of one probe in a fixed order (12 arrays of n_bins). */
static void avg_sums(struct diag_avg *a, double *sums[12]) {
  double *list[12] = {a->solid_vol,     a->solid_mass,    a->solid_mom[0],  a->solid_mom[1],
                      a->solid_mom[2],  a->grains,        a->liquid_vol,    a->wet_vol,
                      a->liquid_mass,   a->liquid_mom[0], a->liquid_mom[1], a->liquid_mom[2]};
  memcpy(sums, list, sizeof list);
}

/* What a probe carries between samples besides its sums. */
struct avg_ckpt_head {
  int64_t n_bins, n_samples, next_k, done;
  double t_first, t_last;
};

void sim_avg_ckpt_put(const struct sim_avg *sa, struct io_ckpt_writer *w) {
  for (int k = 0; k < sa->n; k++) {
    struct diag_avg *a = (struct diag_avg *)&sa->probe[k].avg; /* the sums table is not const; read only */
    const struct avg_ckpt_head h = {(int64_t)a->n_bins, a->n_samples, a->next_k, sa->probe[k].done, a->t_first,
                                    a->t_last};
    double *sums[12];
    avg_sums(a, sums);
    char name[IO_CKPT_NAME_LEN];
    snprintf(name, sizeof name, "avg.%d", k);
    io_ckpt_begin(w, name, sizeof h + 12 * a->n_bins * sizeof(double));
    io_ckpt_put(w, &h, sizeof h);
    for (int q = 0; q < 12; q++) io_ckpt_put(w, sums[q], a->n_bins * sizeof(double));
    io_ckpt_end(w);
  }
}

int sim_avg_ckpt_get(struct sim_avg *sa, struct io_ckpt_reader *r, struct core_err *err) {
  for (int k = 0; k < sa->n; k++) {
    struct diag_avg *a = &sa->probe[k].avg;
    char name[IO_CKPT_NAME_LEN];
    snprintf(name, sizeof name, "avg.%d", k);
    const size_t len = sizeof(struct avg_ckpt_head) + 12 * a->n_bins * sizeof(double);
    char *buf = core_alloc(len);
    int rc = io_ckpt_read(r, name, buf, len, err);
    if (!rc) {
      struct avg_ckpt_head h;
      memcpy(&h, buf, sizeof h);
      a->n_samples = h.n_samples, a->next_k = h.next_k, a->t_first = h.t_first, a->t_last = h.t_last;
      sa->probe[k].done = (int)h.done;
      double *sums[12];
      avg_sums(a, sums);
      for (int q = 0; q < 12; q++)
        memcpy(sums[q], buf + sizeof h + (size_t)q * a->n_bins * sizeof(double), a->n_bins * sizeof(double));
    }
    free(buf);
    if (rc) return rc;
  }
  char extra[IO_CKPT_NAME_LEN];
  snprintf(extra, sizeof extra, "avg.%d", sa->n);
  if (io_ckpt_len(r, extra) >= 0)
    return core_fail(err, CORE_ERR_INPUT, "%s: the checkpoint has averaging probes this case does not", r->path);
  return CORE_OK;
}
