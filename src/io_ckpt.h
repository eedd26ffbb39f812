/* io_ckpt: the checkpoint file — our own binary container for everything a
 * run needs to continue exactly (sim_ckpt.c decides what goes in).
 *
 * Layout (native byte order; the header says which):
 *   header  magic "DEMSPHCK", format version, byte-order mark 0x01020304,
 *           sizeof(double), code version, case hash, physics hash, step, time
 *   blocks  name (24 bytes, NUL-padded), payload length (u64), payload,
 *           xxh64 of the payload (u64)
 *   end     a block named "end" whose payload is the xxh64 of every byte
 *           before it; nothing may follow it
 * The file is written under a temporary name, fsynced and renamed (io_file),
 * so a killed write leaves no file under the real name. Opening verifies the
 * whole file (every checksum, the end marker) before any block is read: a
 * truncated or damaged file is refused with a message, never read as data. */
#ifndef DEMSPH_IO_CKPT_H
#define DEMSPH_IO_CKPT_H

#include <stddef.h>
#include <stdint.h>

#include "core.h"
#include "io.h"

#define IO_CKPT_FORMAT 2 /* 2 (0.12): the wall sample in single precision, block fluid.f32 */
#define IO_CKPT_NAME_LEN 24

struct io_ckpt_info {
  char code_version[32]; /* DEMSPH_VERSION of the writer */
  uint64_t case_hash;    /* xxh64 of the resolved case */
  uint64_t physics_hash; /* xxh64 of the case without its run-control keys */
  int64_t step;
  double time;           /* simulated time [s] */
};

struct io_ckpt_writer {
  struct io_file f;
  void *total;           /* XXH64 state over every byte so far */
  void *block;           /* XXH64 state of the open block */
  uint64_t block_len, block_done;
  char block_name[IO_CKPT_NAME_LEN];
  int open_block;
  int failed;            /* a write failed: commit reports it */
};

int io_ckpt_create(struct io_ckpt_writer *w, const char *path, const struct io_ckpt_info *info, struct core_err *err);
/* A block of `len` bytes written in pieces (io_ckpt_put), then closed. */
void io_ckpt_begin(struct io_ckpt_writer *w, const char *name, uint64_t len);
void io_ckpt_put(struct io_ckpt_writer *w, const void *data, size_t len);
void io_ckpt_end(struct io_ckpt_writer *w);
/* A whole block in one piece. */
void io_ckpt_block(struct io_ckpt_writer *w, const char *name, const void *data, size_t len);
/* Writes the end marker, fsyncs and renames onto the final name. */
int io_ckpt_commit(struct io_ckpt_writer *w, struct core_err *err);
void io_ckpt_abort(struct io_ckpt_writer *w);

struct io_ckpt_entry {
  char name[IO_CKPT_NAME_LEN];
  uint64_t offset;       /* of the payload */
  uint64_t len;
  uint64_t sum;          /* xxh64 of the payload */
};

struct io_ckpt_reader {
  char path[4096];
  void *fp;              /* FILE */
  struct io_ckpt_info info;
  uint32_t format;
  struct io_ckpt_entry *entry;
  int n_entry;
};

/* Opens and verifies the whole file. CORE_ERR_INPUT with "PATH: reason" for
 * anything that is not an intact checkpoint of this format. */
int io_ckpt_open(struct io_ckpt_reader *r, const char *path, struct core_err *err);
void io_ckpt_close(struct io_ckpt_reader *r);
/* Length of block `name`, or -1 if absent. */
int64_t io_ckpt_len(const struct io_ckpt_reader *r, const char *name);
/* Reads block `name`, which must be exactly `len` bytes, into dst. */
int io_ckpt_read(struct io_ckpt_reader *r, const char *name, void *dst, size_t len, struct core_err *err);
/* Reads block `name` into a new buffer (NUL-terminated one byte past *len). */
int io_ckpt_read_alloc(struct io_ckpt_reader *r, const char *name, void **dst, size_t *len, struct core_err *err);

#endif
