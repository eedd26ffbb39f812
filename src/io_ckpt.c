/* io_ckpt: writing and verifying checkpoint files (layout in io_ckpt.h). */
#define _POSIX_C_SOURCE 200809L
#include "io_ckpt.h"

#include <errno.h>
#include <stdarg.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <xxhash.h>

static const char ckpt_magic[8] = {'D', 'E', 'M', 'S', 'P', 'H', 'C', 'K'};
#define CKPT_BYTE_ORDER 0x01020304u
#define CKPT_END "end"

/* The fixed header, field by field (no struct padding in the file). */
#define CKPT_HEADER_LEN (8 + 4 + 4 + 4 + 4 + 32 + 8 + 8 + 8 + 8)

static void put_raw(struct io_ckpt_writer *w, const void *data, size_t len) {
  if (w->failed || len == 0) return;
  if (fwrite(data, 1, len, w->f.fp) != len) w->failed = errno ? errno : EIO;
  XXH64_update(w->total, data, len);
}

int io_ckpt_create(struct io_ckpt_writer *w, const char *path, const struct io_ckpt_info *info, struct core_err *err) {
  memset(w, 0, sizeof *w);
  int rc = io_file_open(&w->f, path, err);
  if (rc) return rc;
  w->total = XXH64_createState();
  w->block = XXH64_createState();
  CORE_ASSERT(w->total && w->block);
  XXH64_reset(w->total, 0);
  const uint32_t format = IO_CKPT_FORMAT, order = CKPT_BYTE_ORDER, real = sizeof(double),
                 header = CKPT_HEADER_LEN;
  char version[32] = {0};
  snprintf(version, sizeof version, "%s", info->code_version);
  put_raw(w, ckpt_magic, sizeof ckpt_magic);
  put_raw(w, &format, 4);
  put_raw(w, &order, 4);
  put_raw(w, &real, 4);
  put_raw(w, &header, 4);
  put_raw(w, version, sizeof version);
  put_raw(w, &info->case_hash, 8);
  put_raw(w, &info->physics_hash, 8);
  put_raw(w, &info->step, 8);
  put_raw(w, &info->time, 8);
  return CORE_OK;
}

void io_ckpt_begin(struct io_ckpt_writer *w, const char *name, uint64_t len) {
  CORE_ASSERT(!w->open_block && strlen(name) < IO_CKPT_NAME_LEN);
  memset(w->block_name, 0, sizeof w->block_name);
  memcpy(w->block_name, name, strlen(name));
  put_raw(w, w->block_name, IO_CKPT_NAME_LEN);
  put_raw(w, &len, 8);
  XXH64_reset(w->block, 0);
  w->block_len = len;
  w->block_done = 0;
  w->open_block = 1;
}

void io_ckpt_put(struct io_ckpt_writer *w, const void *data, size_t len) {
  CORE_ASSERT(w->open_block && w->block_done + len <= w->block_len);
  put_raw(w, data, len);
  XXH64_update(w->block, data, len);
  w->block_done += len;
}

void io_ckpt_end(struct io_ckpt_writer *w) {
  /* a block shorter than announced would make the file unreadable: a bug */
  CORE_ASSERT(w->open_block && w->block_done == w->block_len);
  const uint64_t sum = XXH64_digest(w->block);
  put_raw(w, &sum, 8);
  w->open_block = 0;
}

void io_ckpt_block(struct io_ckpt_writer *w, const char *name, const void *data, size_t len) {
  io_ckpt_begin(w, name, len);
  io_ckpt_put(w, data, len);
  io_ckpt_end(w);
}

static void free_states(struct io_ckpt_writer *w) {
  XXH64_freeState(w->total);
  XXH64_freeState(w->block);
  w->total = w->block = NULL;
}

int io_ckpt_commit(struct io_ckpt_writer *w, struct core_err *err) {
  const uint64_t total = XXH64_digest(w->total);
  io_ckpt_block(w, CKPT_END, &total, sizeof total);
  free_states(w);
  if (w->failed) {
    io_file_abort(&w->f);
    return core_fail(err, CORE_ERR_IO, "%s: cannot write: %s", w->f.path, strerror(w->failed));
  }
  return io_file_commit(&w->f, err);
}

void io_ckpt_abort(struct io_ckpt_writer *w) {
  free_states(w);
  io_file_abort(&w->f);
}

/* ------------------------------------------------------------------------ */
/* reading                                                                   */

static int refuse(struct io_ckpt_reader *r, struct core_err *err, const char *fmt, ...)
    __attribute__((format(printf, 3, 4)));
static int refuse(struct io_ckpt_reader *r, struct core_err *err, const char *fmt, ...) {
  char why[512];
  va_list ap;
  va_start(ap, fmt);
  vsnprintf(why, sizeof why, fmt, ap);
  va_end(ap);
  int rc = core_fail(err, CORE_ERR_INPUT, "%s: %s", r->path, why);
  io_ckpt_close(r);
  return rc;
}

/* Reads exactly len bytes (hashing them into `sum` if given); 0 on success. */
static int get_raw(FILE *fp, void *dst, size_t len, XXH64_state_t *sum) {
  if (fread(dst, 1, len, fp) != len) return -1;
  if (sum) XXH64_update(sum, dst, len);
  return 0;
}

/* Streams a payload of `len` bytes through both hashes; 0 on success. */
static int hash_payload(FILE *fp, uint64_t len, XXH64_state_t *total, uint64_t *block_sum) {
  static const size_t chunk = 1u << 20;
  char *buf = core_alloc(chunk);
  XXH64_state_t *b = XXH64_createState();
  XXH64_reset(b, 0);
  int rc = 0;
  while (len > 0 && !rc) {
    size_t n = len < chunk ? (size_t)len : chunk;
    rc = get_raw(fp, buf, n, total);
    if (!rc) XXH64_update(b, buf, n);
    len -= n;
  }
  *block_sum = XXH64_digest(b);
  XXH64_freeState(b);
  free(buf);
  return rc;
}

static int read_header(struct io_ckpt_reader *r, XXH64_state_t *total, uint64_t size, struct core_err *err) {
  FILE *fp = r->fp;
  char magic[8];
  uint32_t order = 0, real = 0, header = 0;
  if (size < CKPT_HEADER_LEN || get_raw(fp, magic, 8, total) || memcmp(magic, ckpt_magic, 8))
    return refuse(r, err, "not a demsph checkpoint (no DEMSPHCK header)");
  if (get_raw(fp, &r->format, 4, total) || get_raw(fp, &order, 4, total) || get_raw(fp, &real, 4, total) ||
      get_raw(fp, &header, 4, total))
    return refuse(r, err, "truncated header");
  if (order != CKPT_BYTE_ORDER)
    return refuse(r, err, "written on a machine of the other byte order (mark %08x); this build reads only its own",
                  (unsigned)order);
  if (r->format != IO_CKPT_FORMAT)
    return refuse(r, err, "checkpoint format %u; this demsph reads format %d only (restart with the version that "
                  "wrote it)", (unsigned)r->format, IO_CKPT_FORMAT);
  if (real != sizeof(double)) return refuse(r, err, "reals of %u bytes; this build uses %zu", (unsigned)real, sizeof(double));
  if (header != CKPT_HEADER_LEN) return refuse(r, err, "header of %u bytes, expected %d", (unsigned)header, CKPT_HEADER_LEN);
  struct io_ckpt_info *in = &r->info;
  if (get_raw(fp, in->code_version, sizeof in->code_version, total) || get_raw(fp, &in->case_hash, 8, total) ||
      get_raw(fp, &in->physics_hash, 8, total) || get_raw(fp, &in->step, 8, total) || get_raw(fp, &in->time, 8, total))
    return refuse(r, err, "truncated header");
  in->code_version[sizeof in->code_version - 1] = '\0';
  return CORE_OK;
}

/* Walks every block, checking lengths and checksums, up to the end marker. */
static int verify_blocks(struct io_ckpt_reader *r, XXH64_state_t *total, uint64_t size, struct core_err *err) {
  FILE *fp = r->fp;
  uint64_t pos = CKPT_HEADER_LEN;
  int cap = 0;
  for (;;) {
    char name[IO_CKPT_NAME_LEN];
    uint64_t len = 0, sum = 0, want = 0;
    const uint64_t before_end = XXH64_digest(total);
    if (size - pos < IO_CKPT_NAME_LEN + 8 + 8 || get_raw(fp, name, sizeof name, total) || get_raw(fp, &len, 8, total))
      return refuse(r, err, "truncated after %llu bytes: no end marker (the write was cut short?)",
                    (unsigned long long)pos);
    if (name[IO_CKPT_NAME_LEN - 1] != '\0') return refuse(r, err, "corrupted: a block name at byte %llu is not text",
                                                          (unsigned long long)pos);
    pos += IO_CKPT_NAME_LEN + 8;
    if (len > size - pos || size - pos - len < 8)
      return refuse(r, err, "truncated: block '%s' needs %llu bytes, %llu are left", name, (unsigned long long)len,
                    (unsigned long long)(size - pos));
    const int is_end = !strcmp(name, CKPT_END);
    if (is_end) {
      uint64_t recorded = 0;
      if (len != 8 || get_raw(fp, &recorded, 8, NULL) || get_raw(fp, &want, 8, NULL))
        return refuse(r, err, "corrupted end marker");
      if (XXH64(&recorded, 8, 0) != want || recorded != before_end)
        return refuse(r, err, "corrupted: the file's checksum does not match its contents");
      if (pos + 16 != size) return refuse(r, err, "corrupted: %llu bytes after the end marker",
                                          (unsigned long long)(size - pos - 16));
      return CORE_OK;
    }
    if (hash_payload(fp, len, total, &sum) || get_raw(fp, &want, 8, total))
      return refuse(r, err, "truncated in block '%s'", name);
    if (sum != want) return refuse(r, err, "corrupted: the checksum of block '%s' does not match", name);
    if (r->n_entry == cap) {
      cap = cap ? 2 * cap : 32;
      r->entry = core_realloc(r->entry, (size_t)cap * sizeof *r->entry);
    }
    struct io_ckpt_entry *e = &r->entry[r->n_entry++];
    memcpy(e->name, name, sizeof name);
    e->offset = pos;
    e->len = len;
    e->sum = sum;
    pos += len + 8;
  }
}

int io_ckpt_open(struct io_ckpt_reader *r, const char *path, struct core_err *err) {
  memset(r, 0, sizeof *r);
  snprintf(r->path, sizeof r->path, "%s", path);
  FILE *fp = fopen(path, "rb");
  if (!fp) return core_fail(err, CORE_ERR_INPUT, "%s: cannot open: %s", path, strerror(errno));
  r->fp = fp;
  struct stat st;
  if (fstat(fileno(fp), &st) != 0 || !S_ISREG(st.st_mode)) return refuse(r, err, "not a regular file");
  XXH64_state_t *total = XXH64_createState();
  XXH64_reset(total, 0);
  int rc = read_header(r, total, (uint64_t)st.st_size, err);
  if (!rc) rc = verify_blocks(r, total, (uint64_t)st.st_size, err);
  XXH64_freeState(total);
  return rc;
}

void io_ckpt_close(struct io_ckpt_reader *r) {
  if (r->fp) fclose(r->fp);
  free(r->entry);
  r->fp = NULL;
  r->entry = NULL;
  r->n_entry = 0;
}

static const struct io_ckpt_entry *find(const struct io_ckpt_reader *r, const char *name) {
  for (int i = 0; i < r->n_entry; i++)
    if (!strcmp(r->entry[i].name, name)) return &r->entry[i];
  return NULL;
}

int64_t io_ckpt_len(const struct io_ckpt_reader *r, const char *name) {
  const struct io_ckpt_entry *e = find(r, name);
  return e ? (int64_t)e->len : -1;
}

/* Reads a verified block again, checking its sum once more (the file may
 * have changed since it was opened). */
static int read_entry(struct io_ckpt_reader *r, const struct io_ckpt_entry *e, void *dst, struct core_err *err) {
  FILE *fp = r->fp;
  uint64_t want = 0;
  if (fseeko(fp, (off_t)e->offset, SEEK_SET) != 0 || get_raw(fp, dst, e->len, NULL) || get_raw(fp, &want, 8, NULL) ||
      XXH64(dst, e->len, 0) != want)
    return core_fail(err, CORE_ERR_INPUT, "%s: block '%s' changed while being read", r->path, e->name);
  return CORE_OK;
}

int io_ckpt_read(struct io_ckpt_reader *r, const char *name, void *dst, size_t len, struct core_err *err) {
  const struct io_ckpt_entry *e = find(r, name);
  if (!e) return core_fail(err, CORE_ERR_INPUT, "%s: no block '%s' (written by another kind of case?)", r->path, name);
  if (e->len != len)
    return core_fail(err, CORE_ERR_INPUT, "%s: block '%s' holds %llu bytes, this case needs %zu", r->path, name,
                     (unsigned long long)e->len, len);
  return read_entry(r, e, dst, err);
}

int io_ckpt_read_alloc(struct io_ckpt_reader *r, const char *name, void **dst, size_t *len, struct core_err *err) {
  const struct io_ckpt_entry *e = find(r, name);
  *dst = NULL;
  *len = 0;
  if (!e) return core_fail(err, CORE_ERR_INPUT, "%s: no block '%s'", r->path, name);
  char *buf = core_alloc((size_t)e->len + 1);
  int rc = read_entry(r, e, buf, err);
  if (rc) {
    free(buf);
    return rc;
  }
  buf[e->len] = '\0';
  *dst = buf;
  *len = (size_t)e->len;
  return CORE_OK;
}
