/* config: loading a case file. Reads the YAML into a libyaml document, applies
 * the --set overrides to the document (so that they are validated exactly like
 * keys of the file), decodes it (config_decode.c) and hashes the resolved dump.
 * This file also owns the error format "FILE:LINE:COL: key.path: reason". */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <xxhash.h>

#include "config_priv.h"

/* --- dotted key paths --- */

size_t config_path_push(struct config_ctx *ctx, const char *key) {
  size_t saved = ctx->path_len;
  size_t room = sizeof ctx->path - saved;
  int n = snprintf(ctx->path + saved, room, "%s%s", saved ? "." : "", key);
  /* an absurdly deep path is truncated rather than overflowing */
  ctx->path_len = (n < 0 || (size_t)n >= room) ? sizeof ctx->path - 1 : saved + (size_t)n;
  return saved;
}

size_t config_path_push_index(struct config_ctx *ctx, int index) {
  char key[16];
  snprintf(key, sizeof key, "%d", index);
  return config_path_push(ctx, key);
}

void config_path_pop(struct config_ctx *ctx, size_t saved) {
  ctx->path_len = saved;
  ctx->path[saved] = '\0';
}

yaml_node_t *config_node(const struct config_ctx *ctx, int id) {
  return yaml_document_get_node(ctx->doc, id);
}

/* --- errors --- */

static const struct config_origin *origin_of(const struct config_ctx *ctx, int id) {
  for (int i = ctx->n_origin - 1; i >= 0; i--)
    if (id >= ctx->origin[i].first && id < ctx->origin[i].end) return &ctx->origin[i];
  return NULL;
}

int config_fail(struct config_ctx *ctx, int id, const char *fmt, ...) {
  char reason[CORE_ERRLEN];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(reason, sizeof reason, fmt, ap);
  va_end(ap);
  const char *path = ctx->path_len ? ctx->path : "(top)";
  const struct config_origin *o = origin_of(ctx, id);
  if (o) {
    /* The user typed this value on the command line: quote their text, and
     * name the key only if the problem lies below the key they set. */
    int same = strlen(path) == o->key_len && strncmp(path, o->spec, o->key_len) == 0;
    if (same) return core_fail(ctx->err, CORE_ERR_INPUT, "--set %s: %s", o->spec, reason);
    return core_fail(ctx->err, CORE_ERR_INPUT, "--set %s: %s: %s", o->spec, path, reason);
  }
  yaml_node_t *n = config_node(ctx, id);
  size_t line = n ? n->start_mark.line + 1 : 1, col = n ? n->start_mark.column + 1 : 1;
  return core_fail(ctx->err, CORE_ERR_INPUT, "%s:%zu:%zu: %s: %s", ctx->file, line, col, path,
                   reason);
}

/* --- loading --- */

static int read_document(const char *path, yaml_document_t *doc, struct core_err *err) {
  FILE *f = fopen(path, "rb");
  if (!f) return core_fail(err, CORE_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno));
  yaml_parser_t parser;
  CORE_ASSERT(yaml_parser_initialize(&parser));
  yaml_parser_set_input_file(&parser, f);
  int status = CORE_OK;
  if (!yaml_parser_load(&parser, doc)) {
    status = core_fail(err, CORE_ERR_INPUT, "%s:%zu:%zu: yaml: %s", path,
                       parser.problem_mark.line + 1, parser.problem_mark.column + 1,
                       parser.problem ? parser.problem : "unknown error");
  }
  yaml_parser_delete(&parser);
  fclose(f);
  return status;
}

static void init_case(struct config_case *c, const char *path) {
  memset(c, 0, sizeof *c);
  snprintf(c->path, sizeof c->path, "%s", path);
  geom_init(&c->walls);
  geom_init(&c->fluid.regions);
  geom_init(&c->grains.regions);
}

static int decode_document(const char *path, yaml_document_t *doc, const char *const *sets,
                           int n_sets, struct config_case *out, struct core_err *err) {
  struct config_origin *origin = core_calloc((size_t)(n_sets > 0 ? n_sets : 1), sizeof *origin);
  int status = config_apply_sets(doc, sets, n_sets, origin, err);
  if (status == CORE_OK) {
    struct config_ctx ctx = {.doc = doc, .file = path, .origin = origin, .n_origin = n_sets,
                             .err = err};
    status = config_decode(&ctx, out);
  }
  free(origin);
  return status;
}

int config_load(const char *path, const char *const *sets, int n_sets, struct config_case *out,
                struct core_err *err) {
  return config_load_cache(path, sets, n_sets, NULL, out, err);
}

int config_load_cache(const char *path, const char *const *sets, int n_sets, const struct config_cache *cache,
                      struct config_case *out, struct core_err *err) {
  init_case(out, path);
  if (cache) out->cache = *cache;
  yaml_document_t doc;
  int status = read_document(path, &doc, err);
  if (status != CORE_OK) return status;
  status = decode_document(path, &doc, sets, n_sets, out, err);
  yaml_document_delete(&doc);
  if (status != CORE_OK) {
    /* leave nothing half-built behind: the caller need not free on error */
    config_free(out);
    init_case(out, path);
    if (cache) out->cache = *cache;
    return status;
  }
  char *text = config_dump(out);
  out->hash = XXH64(text, strlen(text), 0);
  free(text);
  return CORE_OK;
}

const char *config_cache_prefix(const struct config_cache *cache, const char *source, char *buf, size_t cap) {
  if (cache->off || !source || !source[0]) return NULL;
  if (!cache->dir[0]) return source;
  const char *slash = strrchr(source, '/');
  const int n = snprintf(buf, cap, "%s/%s", cache->dir, slash ? slash + 1 : source);
  return n > 0 && (size_t)n < cap ? buf : NULL; /* a path too long for buf: no cache rather than a wrong one */
}

void config_free(struct config_case *c) {
  geom_free(&c->walls);
  geom_free(&c->fluid.regions);
  geom_init(&c->walls); /* so that a second config_free is harmless */
  geom_init(&c->fluid.regions);
  geom_free(&c->grains.regions);
  geom_init(&c->grains.regions);
  free(c->grains.region_place);
  free(c->grains.region);
  free(c->grains.materials);
  free(c->wall_settle_only);
  free(c->wall_motion);
  free(c->wall_contact);
  free(c->wall_place);
  free(c->fluid.region_place);
  free(c->fluid.region_velocity);
  free(c->probes);
  c->wall_place = NULL;
  c->fluid.region_place = NULL;
  c->fluid.region_velocity = NULL;
  c->probes = NULL;
  c->n_probes = 0;
  c->grains.region_place = NULL;
  c->grains.region = NULL;
  c->grains.materials = NULL;
  c->grains.n_materials = 0;
  c->wall_settle_only = NULL;
  c->wall_motion = NULL;
  c->wall_contact = NULL;
}
