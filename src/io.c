/* io: atomic files, VTK XML PolyData (.vtp, raw appended binary), ParaView
 * collections (.pvd) and in-memory CSV tables.
 *
 * Every file goes to "<path>.tmp.<pid>" in the same directory first; commit
 * flushes, fsyncs, closes and renames it onto the final name (then fsyncs the
 * directory, best effort), so readers only ever see complete files. */
#define _POSIX_C_SOURCE 200809L
#include "io.h"

#include <errno.h>
#include <fcntl.h>
#include <stdarg.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <sys/types.h>
#include <unistd.h>
#include <xxhash.h>

/* ------------------------------------------------------------------------ */
/* atomic files                                                              */

static int fail_write(struct core_err *err, const char *path, int e) {
  return core_fail(err, CORE_ERR_IO, "%s: cannot write: %s", path, strerror(e ? e : EIO));
}

int io_file_open(struct io_file *f, const char *path, struct core_err *err) {
  f->fp = NULL;
  f->path[0] = '\0';
  f->tmp[0] = '\0';
  if (!path || !path[0]) return core_fail(err, CORE_ERR_IO, "(empty path): cannot write: no file name");
  size_t len = strlen(path);
  if (len >= sizeof f->path) return fail_write(err, path, ENAMETOOLONG);
  memcpy(f->path, path, len + 1);
  int k = snprintf(f->tmp, sizeof f->tmp, "%s.tmp.%ld", path, (long)getpid());
  if (k < 0 || (size_t)k >= sizeof f->tmp) return fail_write(err, path, ENAMETOOLONG);
  f->fp = fopen(f->tmp, "wb");
  if (!f->fp) {
    int e = errno;
    f->tmp[0] = '\0';
    return fail_write(err, path, e);
  }
  return CORE_OK;
}

/* fsync the directory holding `path` so the rename itself is durable; errors
 * are ignored (some file systems refuse to open or sync directories). */
static void sync_parent_dir(const char *path) {
  char dir[4096];
  const char *slash = strrchr(path, '/');
  if (!slash) {
    strcpy(dir, ".");
  } else if (slash == path) {
    strcpy(dir, "/");
  } else {
    size_t len = (size_t)(slash - path);
    if (len >= sizeof dir) return;
    memcpy(dir, path, len);
    dir[len] = '\0';
  }
  int fd = open(dir, O_RDONLY | O_DIRECTORY);
  if (fd < 0) return;
  (void)fsync(fd);
  (void)close(fd);
}

int io_file_commit(struct io_file *f, struct core_err *err) {
  if (!f->fp) return fail_write(err, f->path, EBADF);
  int e = 0;
  if (ferror(f->fp)) e = errno ? errno : EIO;
  if (!e && fflush(f->fp) != 0) e = errno;
  if (!e && fsync(fileno(f->fp)) != 0) {
    /* EINVAL: the file cannot be synced (a pipe, some special file systems). */
    if (errno != EINVAL && errno != EROFS) e = errno;
  }
  if (fclose(f->fp) != 0 && !e) e = errno ? errno : EIO;
  f->fp = NULL;
  if (!e && rename(f->tmp, f->path) != 0) e = errno;
  if (e) {
    (void)remove(f->tmp);
    f->tmp[0] = '\0';
    return fail_write(err, f->path, e);
  }
  f->tmp[0] = '\0';
  sync_parent_dir(f->path);
  return CORE_OK;
}

int io_tmp_name(char *tmp, size_t cap, const char *path, struct core_err *err) {
  if (!path || !path[0]) return core_fail(err, CORE_ERR_IO, "(empty path): cannot write: no file name");
  const int k = snprintf(tmp, cap, "%s.tmp.%ld", path, (long)getpid());
  if (k < 0 || (size_t)k >= cap) return fail_write(err, path, ENAMETOOLONG);
  return CORE_OK;
}

int io_commit_closed(const char *tmp, const char *path, struct core_err *err) {
  int e = 0;
  const int fd = open(tmp, O_RDONLY);
  if (fd < 0) {
    e = errno;
  } else {
    if (fsync(fd) != 0 && errno != EINVAL && errno != EROFS) e = errno;
    (void)close(fd);
  }
  if (!e && rename(tmp, path) != 0) e = errno;
  if (e) {
    (void)remove(tmp);
    return fail_write(err, path, e);
  }
  sync_parent_dir(path);
  return CORE_OK;
}

void io_file_abort(struct io_file *f) {
  if (f->fp) {
    fclose(f->fp);
    f->fp = NULL;
  }
  if (f->tmp[0]) {
    (void)remove(f->tmp);
    f->tmp[0] = '\0';
  }
}

int io_write_text(const char *path, const char *text, struct core_err *err) {
  struct io_file f;
  int rc = io_file_open(&f, path, err);
  if (rc) return rc;
  size_t len = strlen(text);
  if (len && fwrite(text, 1, len, f.fp) != len) {
    int e = errno;
    io_file_abort(&f);
    return fail_write(err, path, e);
  }
  return io_file_commit(&f, err);
}

static int mkdir_one(const char *dir, const char *full, struct core_err *err) {
  if (mkdir(dir, 0777) == 0) return CORE_OK;
  int e = errno;
  struct stat st;
  if (e == EEXIST && stat(dir, &st) == 0) {
    if (S_ISDIR(st.st_mode)) return CORE_OK;
    return core_fail(err, CORE_ERR_IO, "%s: cannot create directory: %s exists and is not a directory",
                     full, dir);
  }
  return core_fail(err, CORE_ERR_IO, "%s: cannot create directory: %s", full, strerror(e));
}

int io_mkdir_p(const char *path, struct core_err *err) {
  if (!path || !path[0]) return core_fail(err, CORE_ERR_IO, "(empty path): cannot create directory");
  size_t len = strlen(path);
  char buf[4096];
  if (len >= sizeof buf)
    return core_fail(err, CORE_ERR_IO, "%s: cannot create directory: %s", path, strerror(ENAMETOOLONG));
  memcpy(buf, path, len + 1);
  while (len > 1 && buf[len - 1] == '/') buf[--len] = '\0';
  for (size_t i = 1; i < len; i++) {
    if (buf[i] != '/' || buf[i - 1] == '/') continue;
    buf[i] = '\0';
    int rc = mkdir_one(buf, path, err);
    buf[i] = '/';
    if (rc) return rc;
  }
  return mkdir_one(buf, path, err);
}

/* ------------------------------------------------------------------------ */
/* XML helpers                                                               */

static const char *host_byte_order(void) {
  union {
    uint16_t u;
    unsigned char c[2];
  } probe = {.u = 1};
  return probe.c[0] == 1 ? "LittleEndian" : "BigEndian";
}

/* Writes `s` as the body of an XML comment: no "--" inside, only characters
 * XML 1.0 allows (tab, newline, carriage return and the printable rest). */
void io_xml_comment(FILE *fp, const char *s) {
  if (!s) return;
  fputs("<!-- ", fp);
  int prev = 0;
  for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
    int c = *p;
    if (c < 0x20 && c != '\t' && c != '\n' && c != '\r') c = '?';
    if (c == 0x7f) c = '?';
    if (c == '-' && prev == '-') c = '~';
    fputc(c, fp);
    prev = c;
  }
  fputs(" -->\n", fp);
}

/* Writes `s` escaped for a double-quoted XML attribute value. */
void io_xml_attr(FILE *fp, const char *s) {
  for (const unsigned char *p = (const unsigned char *)s; *p; p++) {
    switch (*p) {
    case '&': fputs("&amp;", fp); break;
    case '<': fputs("&lt;", fp); break;
    case '>': fputs("&gt;", fp); break;
    case '"': fputs("&quot;", fp); break;
    case '\t': fputs("&#9;", fp); break;
    case '\n': fputs("&#10;", fp); break;
    case '\r': fputs("&#13;", fp); break;
    default:
      fputc(*p < 0x20 ? '?' : (int)*p, fp);
      break;
    }
  }
}

static void put_array_header(FILE *fp, const char *indent, const char *type, const char *name,
                             int ncomp, uint64_t offset) {
  fprintf(fp, "%s<DataArray type=\"%s\" Name=\"", indent, type);
  io_xml_attr(fp, name);
  fputc('"', fp);
  if (ncomp > 1) fprintf(fp, " NumberOfComponents=\"%d\"", ncomp);
  fprintf(fp, " format=\"appended\" offset=\"%llu\"/>\n", (unsigned long long)offset);
}

/* ------------------------------------------------------------------------ */
/* appended binary blocks                                                    */

#define IO_CHUNK_BYTES 65536

size_t io_type_size(enum io_type t) {
  switch (t) {
  case IO_F64: return 8;
  case IO_F32: return 4;
  case IO_I64: return 8;
  case IO_I32: return 4;
  }
  CORE_ASSERT(0);
  return 0;
}

enum io_type io_field_stored_type(const struct io_field *fl) {
  if (fl->type == IO_F64 || fl->type == IO_F32) return fl->write_f64 ? IO_F64 : IO_F32;
  return fl->type;
}

static const char *vtk_type_name(enum io_type t) {
  switch (t) {
  case IO_F64: return "Float64";
  case IO_F32: return "Float32";
  case IO_I64: return "Int64";
  case IO_I32: return "Int32";
  }
  CORE_ASSERT(0);
  return "";
}

static void put_u64(FILE *fp, uint64_t v) { fwrite(&v, sizeof v, 1, fp); }

/* Element i of a source array of type t, as a double or int64. */
static double get_f(const void *a, enum io_type t, size_t i) {
  switch (t) {
  case IO_F64: return ((const double *)a)[i];
  case IO_F32: return (double)((const float *)a)[i];
  case IO_I64: return (double)((const int64_t *)a)[i];
  case IO_I32: return (double)((const int32_t *)a)[i];
  }
  return 0.0;
}
static int64_t get_i(const void *a, enum io_type t, size_t i) {
  switch (t) {
  case IO_F64: return (int64_t)((const double *)a)[i];
  case IO_F32: return (int64_t)((const float *)a)[i];
  case IO_I64: return ((const int64_t *)a)[i];
  case IO_I32: return (int64_t)((const int32_t *)a)[i];
  }
  return 0;
}

void io_pack(unsigned char *buf, size_t i0, size_t m, int ncomp, const void *const *comp, enum io_type in,
             enum io_type out) {
  const size_t osz = io_type_size(out), tuple = osz * (size_t)ncomp;
  for (size_t i = 0; i < m; i++) {
    for (int c = 0; c < ncomp; c++) {
      unsigned char *dst = buf + i * tuple + (size_t)c * osz;
      switch (out) {
      case IO_F64: {
        double v = get_f(comp[c], in, i0 + i);
        memcpy(dst, &v, 8);
      } break;
      case IO_F32: {
        float v = (float)get_f(comp[c], in, i0 + i);
        memcpy(dst, &v, 4);
      } break;
      case IO_I64: {
        int64_t v = get_i(comp[c], in, i0 + i);
        memcpy(dst, &v, 8);
      } break;
      case IO_I32: {
        int32_t v = (int32_t)get_i(comp[c], in, i0 + i);
        memcpy(dst, &v, 4);
      } break;
      }
    }
  }
}

/* Writes n tuples of ncomp components taken from the component arrays
 * comp[0..ncomp-1] (each of type `in`), interleaved and converted to `out`,
 * through the bounded buffer `buf` (IO_CHUNK_BYTES). */
static void put_interleaved(FILE *fp, unsigned char *buf, size_t n, int ncomp, const void *const *comp,
                            enum io_type in, enum io_type out) {
  const size_t tuple = io_type_size(out) * (size_t)ncomp, per_chunk = IO_CHUNK_BYTES / tuple;
  for (size_t i0 = 0; i0 < n; i0 += per_chunk) {
    const size_t m = n - i0 < per_chunk ? n - i0 : per_chunk;
    io_pack(buf, i0, m, ncomp, comp, in, out);
    fwrite(buf, tuple, m, fp);
  }
}

/* Int64 sequence start, start+step, ... (n values). */
static void put_i64_seq(FILE *fp, unsigned char *buf, size_t n, int64_t start, int64_t step) {
  size_t per_chunk = IO_CHUNK_BYTES / 8;
  int64_t v = start;
  for (size_t i0 = 0; i0 < n; i0 += per_chunk) {
    size_t m = n - i0 < per_chunk ? n - i0 : per_chunk;
    for (size_t i = 0; i < m; i++, v += step) memcpy(buf + 8 * i, &v, 8);
    fwrite(buf, 8, m, fp);
  }
}

static void put_block_header(FILE *fp, uint64_t nbytes) { put_u64(fp, nbytes); }

/* ------------------------------------------------------------------------ */
/* .vtp points                                                               */

/* XML declaration, comment and the PolyData piece header shared by both writers. */
static void vtp_begin(FILE *fp, const char *comment, size_t n_points, size_t n_verts, size_t n_polys) {
  fputs("<?xml version=\"1.0\"?>\n", fp);
  io_xml_comment(fp, comment);
  fprintf(fp, "<VTKFile type=\"PolyData\" version=\"1.0\" byte_order=\"%s\" header_type=\"UInt64\">\n",
          host_byte_order());
  fputs("  <PolyData>\n", fp);
  fprintf(fp,
          "    <Piece NumberOfPoints=\"%zu\" NumberOfVerts=\"%zu\" NumberOfLines=\"0\" "
          "NumberOfStrips=\"0\" NumberOfPolys=\"%zu\">\n",
          n_points, n_verts, n_polys);
}

int io_write_vtp_points(const char *path, size_t n, const double *x, const double *y, const double *z,
                        const struct io_field *fields, int n_fields, const char *comment,
                        struct core_err *err) {
  CORE_ASSERT(n_fields >= 0);
  CORE_ASSERT(n_fields == 0 || fields);
  CORE_ASSERT(n == 0 || (x && y && z));
  for (int k = 0; k < n_fields; k++) {
    const struct io_field *fl = &fields[k];
    CORE_ASSERT(fl->name && (fl->ncomp == 1 || fl->ncomp == 3));
    CORE_ASSERT(fl->type >= IO_F64 && fl->type <= IO_I32);
    for (int c = 0; c < fl->ncomp; c++) CORE_ASSERT(n == 0 || fl->comp[c]);
  }

  struct io_file f;
  int rc = io_file_open(&f, path, err);
  if (rc) return rc;
  FILE *fp = f.fp;

  vtp_begin(fp, comment, n, n, 0);

  /* Offsets count from the first byte after '_' and include the 8-byte headers. */
  uint64_t off = 0;
  const uint64_t n64 = (uint64_t)n;
  fputs("      <PointData>\n", fp);
  for (int k = 0; k < n_fields; k++) {
    const struct io_field *fl = &fields[k];
    enum io_type out = io_field_stored_type(fl);
    put_array_header(fp, "        ", vtk_type_name(out), fl->name, fl->ncomp, off);
    off += 8 + n64 * (uint64_t)fl->ncomp * io_type_size(out);
  }
  fputs("      </PointData>\n", fp);
  fputs("      <Points>\n", fp);
  put_array_header(fp, "        ", "Float64", "Points", 3, off);
  off += 8 + n64 * 24;
  fputs("      </Points>\n", fp);
  fputs("      <Verts>\n", fp);
  put_array_header(fp, "        ", "Int64", "connectivity", 1, off);
  off += 8 + n64 * 8;
  put_array_header(fp, "        ", "Int64", "offsets", 1, off);
  off += 8 + n64 * 8;
  fputs("      </Verts>\n", fp);
  fputs("    </Piece>\n", fp);
  fputs("  </PolyData>\n", fp);
  fputs("  <AppendedData encoding=\"raw\">\n   _", fp);

  unsigned char *buf = core_alloc(IO_CHUNK_BYTES);
  for (int k = 0; k < n_fields; k++) {
    const struct io_field *fl = &fields[k];
    enum io_type out = io_field_stored_type(fl);
    put_block_header(fp, n64 * (uint64_t)fl->ncomp * io_type_size(out));
    put_interleaved(fp, buf, n, fl->ncomp, fl->comp, fl->type, out);
  }
  const void *xyz[3] = {x, y, z};
  put_block_header(fp, n64 * 24);
  put_interleaved(fp, buf, n, 3, xyz, IO_F64, IO_F64);
  put_block_header(fp, n64 * 8);
  put_i64_seq(fp, buf, n, 0, 1);
  put_block_header(fp, n64 * 8);
  put_i64_seq(fp, buf, n, 1, 1);
  free(buf);

  fputs("\n  </AppendedData>\n</VTKFile>\n", fp);
  return io_file_commit(&f, err);
}

/* ------------------------------------------------------------------------ */
/* .vtp triangle surface                                                     */

/* The surface's arrays: Float32 points (ParaView draws them; 7 digits are
 * 1 µm in a 10 m container) and Int32 connectivity, half the bytes of
 * doubles and Int64 (a 0.46 m channel at 2Δx: 175 000 triangles); offsets in
 * Int64 only where 3 n_tri would not fit an Int32. */
static int surface_i64_offsets(uint64_t n_tri) { return 3 * n_tri > (uint64_t)INT32_MAX; }

int io_vtp_surface_open(struct io_vtp_surface *w, const char *path, size_t n_vert, size_t n_tri, const char *comment,
                        struct core_err *err) {
  memset(w, 0, sizeof *w);
  CORE_ASSERT(n_vert <= (size_t)INT32_MAX);
  int rc = io_file_open(&w->f, path, err);
  if (rc) return rc;
  FILE *fp = w->f.fp;
  w->n_vert = n_vert;
  w->n_tri = n_tri;
  w->buf = core_alloc(IO_CHUNK_BYTES);
  vtp_begin(fp, comment, n_vert, 0, n_tri);
  const uint64_t nv = w->n_vert, nt = w->n_tri, off_size = surface_i64_offsets(nt) ? 8 : 4;
  uint64_t off = 0;
  fputs("      <Points>\n", fp);
  put_array_header(fp, "        ", "Float32", "Points", 3, off);
  off += 8 + nv * 12;
  fputs("      </Points>\n", fp);
  fputs("      <Polys>\n", fp);
  put_array_header(fp, "        ", "Int32", "connectivity", 1, off);
  off += 8 + nt * 12;
  put_array_header(fp, "        ", off_size == 8 ? "Int64" : "Int32", "offsets", 1, off);
  fputs("      </Polys>\n", fp);
  fputs("    </Piece>\n", fp);
  fputs("  </PolyData>\n", fp);
  fputs("  <AppendedData encoding=\"raw\">\n   _", fp);
  put_block_header(fp, nv * 12);
  return CORE_OK;
}

static void surface_put(struct io_vtp_surface *w, const void *v, size_t len) {
  if (w->used + len > IO_CHUNK_BYTES) {
    fwrite(w->buf, 1, w->used, w->f.fp);
    w->used = 0;
  }
  memcpy(w->buf + w->used, v, len);
  w->used += len;
}

void io_vtp_surface_point(struct io_vtp_surface *w, const double p[3]) {
  CORE_ASSERT(!w->in_polys);
  const float v[3] = {(float)p[0], (float)p[1], (float)p[2]};
  surface_put(w, v, sizeof v);
  w->put_vert++;
}

/* Ends the points' block (all of them written) and opens the connectivity's. */
static void surface_begin_polys(struct io_vtp_surface *w) {
  if (w->in_polys) return;
  fwrite(w->buf, 1, w->used, w->f.fp);
  w->used = 0;
  put_block_header(w->f.fp, w->n_tri * 12);
  w->in_polys = 1;
}

void io_vtp_surface_triangle(struct io_vtp_surface *w, const int32_t v[3]) {
  surface_begin_polys(w);
  surface_put(w, v, 3 * sizeof *v);
  w->put_tri++;
}

int io_vtp_surface_close(struct io_vtp_surface *w, struct core_err *err) {
  surface_begin_polys(w);
  fwrite(w->buf, 1, w->used, w->f.fp);
  w->used = 0;
  const int wide = surface_i64_offsets(w->n_tri);
  put_block_header(w->f.fp, w->n_tri * (wide ? 8 : 4));
  for (uint64_t t = 1; t <= w->n_tri; t++) {
    if (wide) {
      const int64_t o = (int64_t)(3 * t);
      surface_put(w, &o, sizeof o);
    } else {
      const int32_t o = (int32_t)(3 * t);
      surface_put(w, &o, sizeof o);
    }
  }
  fwrite(w->buf, 1, w->used, w->f.fp);
  free(w->buf);
  w->buf = NULL;
  fputs("\n  </AppendedData>\n</VTKFile>\n", w->f.fp);
  if (w->put_vert != w->n_vert || w->put_tri != w->n_tri) {
    io_file_abort(&w->f);
    return core_fail(err, CORE_ERR_IO, "%s: not written: %llu points and %llu triangles announced, %llu and %llu came",
                     w->f.path, (unsigned long long)w->n_vert, (unsigned long long)w->n_tri,
                     (unsigned long long)w->put_vert, (unsigned long long)w->put_tri);
  }
  return io_file_commit(&w->f, err);
}

int io_write_vtp_surface(const char *path, size_t n_vert, const double *xyz, size_t n_tri,
                         const int32_t *tri, const char *comment, struct core_err *err) {
  CORE_ASSERT(n_vert == 0 || xyz);
  CORE_ASSERT(n_tri == 0 || tri);
  for (size_t i = 0; i < 3 * n_tri; i++) CORE_ASSERT(tri[i] >= 0 && (size_t)tri[i] < n_vert);
  struct io_vtp_surface w;
  int rc = io_vtp_surface_open(&w, path, n_vert, n_tri, comment, err);
  if (rc) return rc;
  for (size_t v = 0; v < n_vert; v++) io_vtp_surface_point(&w, xyz + 3 * v);
  for (size_t t = 0; t < n_tri; t++) io_vtp_surface_triangle(&w, tri + 3 * t);
  return io_vtp_surface_close(&w, err);
}

/* ------------------------------------------------------------------------ */
/* .pvd                                                                      */

static void copy_path(char *dst, size_t cap, const char *src) {
  /* An empty stored path marks "missing or too long"; writing reports it. */
  size_t len = src ? strlen(src) : 0;
  if (len == 0 || len >= cap) {
    dst[0] = '\0';
  } else {
    memcpy(dst, src, len + 1);
  }
}

void io_pvd_init(struct io_pvd *p, const char *path, const char *comment) {
  memset(p, 0, sizeof *p);
  copy_path(p->path, sizeof p->path, path);
  if (comment) snprintf(p->comment, sizeof p->comment, "%s", comment);
}

static int pvd_write(const struct io_pvd *p, struct core_err *err) {
  struct io_file f;
  int rc = io_file_open(&f, p->path, err);
  if (rc) return rc;
  FILE *fp = f.fp;
  fputs("<?xml version=\"1.0\"?>\n", fp);
  if (p->comment[0]) io_xml_comment(fp, p->comment);
  fprintf(fp, "<VTKFile type=\"Collection\" version=\"0.1\" byte_order=\"%s\">\n", host_byte_order());
  fputs("  <Collection>\n", fp);
  for (size_t i = 0; i < p->n; i++) {
    fprintf(fp, "    <DataSet timestep=\"%.9g\" group=\"\" part=\"0\" file=\"", p->time[i]);
    io_xml_attr(fp, p->file[i]);
    fputs("\"/>\n", fp);
  }
  fputs("  </Collection>\n", fp);
  fputs("</VTKFile>\n", fp);
  return io_file_commit(&f, err);
}

int io_pvd_add(struct io_pvd *p, double time, const char *file, struct core_err *err) {
  if (!p->path[0]) return core_fail(err, CORE_ERR_IO, "(.pvd): cannot write: path empty or too long");
  size_t len = strlen(file);
  if (len == 0 || len >= sizeof p->file[0])
    return core_fail(err, CORE_ERR_IO, "%s: cannot write: data set file name empty or too long (%zu bytes)",
                     p->path, len);
  if (p->n == p->cap) {
    size_t cap = p->cap ? 2 * p->cap : 64;
    p->time = core_realloc(p->time, cap * sizeof *p->time);
    p->file = core_realloc(p->file, cap * sizeof *p->file);
    p->cap = cap;
  }
  p->time[p->n] = time;
  memcpy(p->file[p->n], file, len + 1);
  p->n++;
  /* The entry stays even if this rewrite fails; the next add writes it. */
  return pvd_write(p, err);
}

int io_pvd_set(struct io_pvd *p, size_t n, const double *time, const char (*file)[256], struct core_err *err) {
  if (n > p->cap) {
    p->time = core_realloc(p->time, n * sizeof *p->time);
    p->file = core_realloc(p->file, n * sizeof *p->file);
    p->cap = n;
  }
  for (size_t i = 0; i < n; i++) {
    p->time[i] = time[i];
    memcpy(p->file[i], file[i], sizeof p->file[i]);
    p->file[i][sizeof p->file[i] - 1] = '\0';
  }
  p->n = n;
  if (!p->path[0]) return core_fail(err, CORE_ERR_IO, "(.pvd): cannot write: path empty or too long");
  return pvd_write(p, err);
}

void io_pvd_free(struct io_pvd *p) {
  free(p->time);
  free(p->file);
  p->time = NULL;
  p->file = NULL;
  p->n = p->cap = 0;
}

/* ------------------------------------------------------------------------ */
/* CSV                                                                       */

static void csv_reserve(struct io_csv *c, size_t extra) {
  if (c->len + extra + 1 <= c->cap) return;
  size_t cap = c->cap ? c->cap : 4096;
  while (cap < c->len + extra + 1) cap *= 2;
  c->text = core_realloc(c->text, cap);
  c->cap = cap;
}

void io_csv_init(struct io_csv *c, const char *path, const char *header) {
  memset(c, 0, sizeof *c);
  copy_path(c->path, sizeof c->path, path);
  size_t hl = header ? strlen(header) : 0;
  csv_reserve(c, hl + 1);
  if (hl) memcpy(c->text, header, hl);
  c->len = hl;
  if (hl) c->text[c->len++] = '\n';
  c->text[c->len] = '\0';
}

void io_csv_row(struct io_csv *c, const char *fmt, ...) {
  va_list ap;
  va_start(ap, fmt);
  size_t room = c->cap - c->len;
  int k = vsnprintf(c->text + c->len, room, fmt, ap);
  va_end(ap);
  CORE_ASSERT(k >= 0);
  if ((size_t)k + 2 > room) { /* row + newline + NUL did not fit */
    csv_reserve(c, (size_t)k + 1);
    va_start(ap, fmt);
    vsnprintf(c->text + c->len, c->cap - c->len, fmt, ap);
    va_end(ap);
  }
  c->len += (size_t)k;
  c->text[c->len++] = '\n';
  c->text[c->len] = '\0';
}

int io_csv_flush(struct io_csv *c, struct core_err *err) {
  if (!c->path[0]) return core_fail(err, CORE_ERR_IO, "(.csv): cannot write: path empty or too long");
  return io_write_text(c->path, c->text ? c->text : "", err);
}

void io_csv_set_text(struct io_csv *c, const char *text, size_t len) {
  c->len = 0;
  csv_reserve(c, len + 1);
  memcpy(c->text, text, len);
  c->len = len;
  c->text[len] = '\0';
}

void io_csv_free(struct io_csv *c) {
  free(c->text);
  c->text = NULL;
  c->len = c->cap = 0;
}

/* ------------------------------------------------------------------------ */
/* manifest                                                                  */

int io_file_hash(const char *path, uint64_t *hash, uint64_t *bytes, struct core_err *err) {
  FILE *fp = fopen(path, "rb");
  if (!fp) return core_fail(err, CORE_ERR_IO, "%s: cannot read: %s", path, strerror(errno));
  XXH64_state_t *st = XXH64_createState();
  XXH64_reset(st, 0);
  static const size_t chunk = 1u << 20;
  char *buf = core_alloc(chunk);
  uint64_t total = 0;
  size_t k;
  while ((k = fread(buf, 1, chunk, fp)) > 0) {
    XXH64_update(st, buf, k);
    total += k;
  }
  const int bad = ferror(fp);
  fclose(fp);
  free(buf);
  *hash = XXH64_digest(st);
  *bytes = total;
  XXH64_freeState(st);
  return bad ? core_fail(err, CORE_ERR_IO, "%s: read error", path) : CORE_OK;
}

int io_manifest_write(const char *dir, const char *const *names, int n, const char *comment, struct core_err *err) {
  struct io_csv csv;
  char path[4200], head[512];
  snprintf(path, sizeof path, "%s/manifest.csv", dir);
  snprintf(head, sizeof head, "# %s\nfile,bytes,xxh64", comment ? comment : "");
  io_csv_init(&csv, path, head);
  int rc = CORE_OK;
  for (int i = 0; i < n && !rc; i++) {
    char file[4200];
    snprintf(file, sizeof file, "%s/%s", dir, names[i]);
    struct stat st;
    if (stat(file, &st) != 0 || !S_ISREG(st.st_mode)) continue;
    uint64_t h = 0, b = 0;
    rc = io_file_hash(file, &h, &b, err);
    if (!rc) io_csv_row(&csv, "%s,%llu,%016llx", names[i], (unsigned long long)b, (unsigned long long)h);
  }
  if (!rc) rc = io_csv_flush(&csv, err);
  io_csv_free(&csv);
  return rc;
}
