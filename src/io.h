/* io: files that users open — VTK XML PolyData (.vtp, binary appended), the
 * ParaView time series (.pvd) and CSV tables. Every file is written to a
 * temporary name in the same directory, flushed, fsynced and renamed, so a
 * killed run never leaves a half-written file under the real name. */
#ifndef DEMSPH_IO_H
#define DEMSPH_IO_H

#include <stddef.h>
#include <stdint.h>
#include <stdio.h>

#include "core.h"

/* --- atomic files --- */
struct io_file {
  FILE *fp;                /* write here */
  char path[4096];         /* final name */
  char tmp[4096 + 32];     /* temporary name */
};
/* Opens "<path>.tmp.<pid>" for writing. */
int io_file_open(struct io_file *f, const char *path, struct core_err *err);
/* Flushes, fsyncs, closes and renames onto the final name. */
int io_file_commit(struct io_file *f, struct core_err *err);
/* Closes and removes the temporary (after an error). */
void io_file_abort(struct io_file *f);
/* A file written under a temporary name by another library (HDF5): the
 * name "<path>.tmp.<pid>" to write it under, and its commit once closed
 * (fsync, rename onto path, fsync the directory; removed on failure). */
int io_tmp_name(char *tmp, size_t cap, const char *path, struct core_err *err);
int io_commit_closed(const char *tmp, const char *path, struct core_err *err);
/* Whole text file in one go (atomic). */
int io_write_text(const char *path, const char *text, struct core_err *err);
/* Creates a directory and its parents (like mkdir -p). */
int io_mkdir_p(const char *path, struct core_err *err);

/* --- point data for .vtp --- */
enum io_type { IO_F64 = 0, IO_F32, IO_I64, IO_I32 };
struct io_field {
  const char *name;
  enum io_type type;      /* type of the source arrays */
  int ncomp;              /* 1 or 3 */
  const void *comp[3];    /* one source array per component (structure of arrays) */
  int write_f64;          /* 1: write Float64 (default writes floating fields as Float32) */
};

/* The type a field is stored as (.vtp and .h5): floating fields as Float32
 * unless write_f64, integers as they are; and a type's size in bytes. */
enum io_type io_field_stored_type(const struct io_field *fl);
size_t io_type_size(enum io_type t);
/* Points [i0, i0 + m) of the component arrays comp[0..ncomp-1] (type `in`)
 * into buf, interleaved and converted to `out` (the .vtp and .h5 writers). */
void io_pack(unsigned char *buf, size_t i0, size_t m, int ncomp, const void *const *comp, enum io_type in,
             enum io_type out);
/* XML pieces: `s` as the body of a comment (<!-- s -->, a line), escaped
 * for a double-quoted attribute value. */
void io_xml_comment(FILE *fp, const char *s);
void io_xml_attr(FILE *fp, const char *s);

/* Writes n points (coordinates from separate x, y, z arrays) with their fields
 * as vertices of a PolyData, appended raw binary, UInt64 headers.
 * `comment` (may be NULL) goes into an XML comment (version, case hash). */
int io_write_vtp_points(const char *path, size_t n, const double *x, const double *y, const double *z,
                        const struct io_field *fields, int n_fields, const char *comment,
                        struct core_err *err);

/* Writes a triangle surface (xyz triples, 3 indices per triangle) as PolyData. */
int io_write_vtp_surface(const char *path, size_t n_vert, const double *xyz, size_t n_tri,
                         const int32_t *tri, const char *comment, struct core_err *err);

/* The same file written as the surface comes, holding none of it: open with
 * the counts, then every point, then every triangle (in index order), then
 * close, which commits the file only if the counts were met. */
struct io_vtp_surface {
  struct io_file f;
  uint64_t n_vert, n_tri, put_vert, put_tri;
  int in_polys;       /* the points' block is complete */
  unsigned char *buf; /* a chunk of the block being written */
  size_t used;
};
int io_vtp_surface_open(struct io_vtp_surface *w, const char *path, size_t n_vert, size_t n_tri, const char *comment,
                        struct core_err *err);
void io_vtp_surface_point(struct io_vtp_surface *w, const double p[3]);
void io_vtp_surface_triangle(struct io_vtp_surface *w, const int32_t v[3]);
int io_vtp_surface_close(struct io_vtp_surface *w, struct core_err *err);

/* --- ParaView time series --- */
struct io_pvd {
  char path[4096];
  char comment[256];  /* XML comment at the top (version, case hash); may be empty */
  size_t n, cap;
  double *time;
  char (*file)[256]; /* file names relative to the .pvd's directory */
};
void io_pvd_init(struct io_pvd *p, const char *path, const char *comment);
/* Adds an entry and rewrites the .pvd atomically. */
int io_pvd_add(struct io_pvd *p, double time, const char *file, struct core_err *err);
void io_pvd_free(struct io_pvd *p);
/* Replaces the entries by n given ones (a resumed run) and rewrites the .pvd. */
int io_pvd_set(struct io_pvd *p, size_t n, const double *time, const char (*file)[256], struct core_err *err);

/* --- CSV tables kept in memory and rewritten atomically on each flush --- */
struct io_csv {
  char path[4096];
  char *text;       /* header + rows so far */
  size_t len, cap;
};
void io_csv_init(struct io_csv *c, const char *path, const char *header /* without newline */);
/* Appends one row (printf-style, newline added). */
void io_csv_row(struct io_csv *c, const char *fmt, ...) __attribute__((format(printf, 2, 3)));
int io_csv_flush(struct io_csv *c, struct core_err *err);
void io_csv_free(struct io_csv *c);
/* Replaces header and rows by `text` (a resumed run's table so far). */
void io_csv_set_text(struct io_csv *c, const char *text, size_t len);

/* --- manifest --- */
/* Writes DIR/manifest.csv: a `# comment` line, then file,bytes,xxh64 for each
 * of the named files (relative to dir) that exists, in the order given. */
int io_manifest_write(const char *dir, const char *const *names, int n, const char *comment, struct core_err *err);
/* xxh64 and size of a whole file; CORE_ERR_IO if it cannot be read. */
int io_file_hash(const char *path, uint64_t *hash, uint64_t *bytes, struct core_err *err);

#endif
