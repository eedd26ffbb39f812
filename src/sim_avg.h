/* sim_avg: the averaging probes of a run (diag_avg.h) — set up from the case,
 * sampled after the steps that fall in their windows, written when a window
 * closes, or when the run stops first (then marked as cut short). Used by
 * sim_run only; everything is allocated by sim_avg_setup. */
#ifndef DEMSPH_SIM_AVG_H
#define DEMSPH_SIM_AVG_H

#include "config.h"
#include "diag_avg.h"
#include "sim.h"

struct sim_avg_probe {
  const struct config_probe *cfg;
  struct diag_avg avg;
  int has_drum;              /* the probe has `analysis:` */
  struct diag_avg_drum drum;
  int done;                  /* written (or found empty); nothing more to do */
};

struct sim_avg {
  int n;
  struct sim_avg_probe *probe;
};

/* Receives each line the probes have to log. */
typedef void (*sim_avg_log_fn)(void *ctx, const char *line);

/* One entry per grid or line probe of the case (none for point probes). */
int sim_avg_setup(struct sim_avg *sa, const struct config_case *cfg, struct core_err *err);
void sim_avg_free(struct sim_avg *sa);
/* Samples every probe due at s->t. */
void sim_avg_sample(struct sim_avg *sa, const struct sim *s);
/* Writes the probes whose window has closed by s->t into dir; with
 * `stopping` (the run ends here) also those still open, as cut short, and
 * logs those that never took a sample. */
int sim_avg_write(struct sim_avg *sa, const struct sim *s, const char *dir, const char *comment, int stopping,
                  sim_avg_log_fn log, void *log_ctx, struct core_err *err);

/* The probes' sums and schedules into a checkpoint, and back (the same case:
 * the same probes and bins, else CORE_ERR_INPUT). */
void sim_avg_ckpt_put(const struct sim_avg *sa, struct io_ckpt_writer *w);
int sim_avg_ckpt_get(struct sim_avg *sa, struct io_ckpt_reader *r, struct core_err *err);

#endif
