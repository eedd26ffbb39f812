/* Unit tests of the io module: .vtp files parsed back byte by byte, .pvd,
 * CSV, atomic commit/abort and error messages. */
#define _POSIX_C_SOURCE 200809L
#include <criterion/criterion.h>
#include <xxhash.h>

#include "files.h"

#include <dirent.h>
#include <errno.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "io.h"

/* --- helpers ------------------------------------------------------------ */

static char tmpdir[256];

static void make_tmpdir(void) {
  snprintf(tmpdir, sizeof tmpdir, "/tmp/demsph-test-io-XXXXXX");
  cr_assert_not_null(mkdtemp(tmpdir), "mkdtemp: %s", strerror(errno));
}

static void remove_tree(const char *path) {
  DIR *d = opendir(path);
  if (d) {
    struct dirent *e;
    while ((e = readdir(d))) {
      if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
      char sub[1024];
      snprintf(sub, sizeof sub, "%s/%s", path, e->d_name);
      struct stat st;
      if (lstat(sub, &st) == 0 && S_ISDIR(st.st_mode))
        remove_tree(sub);
      else
        remove(sub);
    }
    closedir(d);
  }
  rmdir(path);
}

static void cleanup_tmpdir(void) { remove_tree(tmpdir); }

static const char *in_tmp(const char *name) {
  static char buf[4][512];
  static int k = 0;
  k = (k + 1) % 4;
  snprintf(buf[k], sizeof buf[k], "%s/%s", tmpdir, name);
  return buf[k];
}


/* Number of directory entries other than . and .. whose name contains `part`. */
static int count_entries(const char *dir, const char *part) {
  DIR *d = opendir(dir);
  cr_assert_not_null(d);
  int n = 0;
  struct dirent *e;
  while ((e = readdir(d))) {
    if (!strcmp(e->d_name, ".") || !strcmp(e->d_name, "..")) continue;
    if (!part || strstr(e->d_name, part)) n++;
  }
  closedir(d);
  return n;
}

/* A parsed appended array of a .vtp file. */
struct arr {
  char type[16];
  int ncomp;
  uint64_t nbytes;
  const unsigned char *data;
};

/* Start of the raw data: the byte after '_' that follows <AppendedData ...>. */
static const unsigned char *appended_start(const char *buf) {
  const char *a = strstr(buf, "<AppendedData encoding=\"raw\">");
  cr_assert_not_null(a, "no AppendedData");
  const char *u = strchr(a, '_');
  cr_assert_not_null(u);
  for (const char *p = a + strlen("<AppendedData encoding=\"raw\">"); p < u; p++)
    cr_assert(*p == ' ' || *p == '\n', "unexpected byte before '_'");
  return (const unsigned char *)u + 1;
}

/* Attribute value of `attr` inside the tag starting at `tag` (up to '>'). */
static int get_attr(const char *tag, const char *attr, char *out, size_t cap) {
  const char *end = strchr(tag, '>');
  char key[64];
  snprintf(key, sizeof key, " %s=\"", attr);
  const char *p = strstr(tag, key);
  if (!p || p > end) return 0;
  p += strlen(key);
  const char *q = strchr(p, '"');
  size_t len = (size_t)(q - p);
  cr_assert_lt(len, cap);
  memcpy(out, p, len);
  out[len] = '\0';
  return 1;
}

/* Finds the DataArray named `name` (searching after `after`, if given, e.g.
 * "<Verts>") and reads its block from the appended section. */
static struct arr get_array(const char *buf, size_t len, const char *after, const char *name) {
  struct arr a;
  memset(&a, 0, sizeof a);
  const char *from = buf;
  if (after) {
    from = strstr(buf, after);
    cr_assert_not_null(from, "no %s", after);
  }
  const unsigned char *app = appended_start(buf);
  char key[128];
  snprintf(key, sizeof key, "Name=\"%s\"", name);
  const char *p = strstr(from, key);
  cr_assert_not_null(p, "no array %s", name);
  cr_assert_lt((const unsigned char *)p, app);
  const char *tag = p;
  while (tag > buf && strncmp(tag, "<DataArray", 10) != 0) tag--;
  char val[64];
  cr_assert(get_attr(tag, "type", a.type, sizeof a.type));
  a.ncomp = 1;
  if (get_attr(tag, "NumberOfComponents", val, sizeof val)) a.ncomp = atoi(val);
  cr_assert(get_attr(tag, "format", val, sizeof val));
  cr_assert_str_eq(val, "appended");
  cr_assert(get_attr(tag, "offset", val, sizeof val));
  uint64_t off = strtoull(val, NULL, 10);
  const unsigned char *blk = app + off;
  cr_assert_leq(blk + 8, (const unsigned char *)buf + len, "offset past end of file");
  memcpy(&a.nbytes, blk, 8);
  a.data = blk + 8;
  cr_assert_leq(a.data + a.nbytes, (const unsigned char *)buf + len, "block past end of file");
  return a;
}

static double rd_f64(const struct arr *a, size_t i) {
  double v;
  memcpy(&v, a->data + 8 * i, 8);
  return v;
}
static float rd_f32(const struct arr *a, size_t i) {
  float v;
  memcpy(&v, a->data + 4 * i, 4);
  return v;
}
static int64_t rd_i64(const struct arr *a, size_t i) {
  int64_t v;
  memcpy(&v, a->data + 8 * i, 8);
  return v;
}
static int32_t rd_i32(const struct arr *a, size_t i) {
  int32_t v;
  memcpy(&v, a->data + 4 * i, 4);
  return v;
}

static int have_python3(void) { return system("command -v python3 >/dev/null 2>&1") == 0; }

/* The XML part (everything before the raw bytes, then the closing tags) must
 * be well formed. Skipped quietly without python3. */
static void check_xml_prefix(const char *buf) {
  if (!have_python3()) return;
  const unsigned char *app = appended_start(buf);
  const char *xml_path = in_tmp("prefix.xml");
  FILE *fp = fopen(xml_path, "w");
  cr_assert_not_null(fp);
  fwrite(buf, 1, (size_t)((const char *)app - 1 - buf), fp);
  fputs("</AppendedData></VTKFile>\n", fp);
  fclose(fp);
  char cmd[1024];
  snprintf(cmd, sizeof cmd, "python3 -c 'import sys, xml.dom.minidom; xml.dom.minidom.parse(sys.argv[1])' %s",
           xml_path);
  cr_assert_eq(system(cmd), 0, "XML not well formed");
  remove(xml_path);
}

static int host_little(void) {
  uint16_t u = 1;
  unsigned char c;
  memcpy(&c, &u, 1);
  return c == 1;
}

/* --- .vtp points -------------------------------------------------------- */

TestSuite(io, .init = make_tmpdir, .fini = cleanup_tmpdir);

Test(io, vtp_points_fields_round_trip) {
  enum { N = 5 };
  double x[N], y[N], z[N], p[N], vx[N], vy[N], vz[N];
  float rho[N];
  int32_t id[N];
  int64_t cell[N];
  for (int i = 0; i < N; i++) {
    x[i] = 0.1 * i + 1e-12;
    y[i] = -0.3 * i;
    z[i] = 1.0 / (i + 3);
    p[i] = 1000.0 + 0.123456789 * i;
    vx[i] = 1.0 + i;
    vy[i] = 2.0 + i;
    vz[i] = 3.0 + i;
    rho[i] = 998.25f + (float)i;
    id[i] = 100 - i;
    cell[i] = (int64_t)1 << (40 + i);
  }
  struct io_field fields[] = {
      {.name = "pressure", .type = IO_F64, .ncomp = 1, .comp = {p}},
      {.name = "velocity", .type = IO_F64, .ncomp = 3, .comp = {vx, vy, vz}},
      {.name = "pressure64", .type = IO_F64, .ncomp = 1, .comp = {p}, .write_f64 = 1},
      {.name = "density", .type = IO_F32, .ncomp = 1, .comp = {rho}},
      {.name = "id", .type = IO_I32, .ncomp = 1, .comp = {id}},
      {.name = "cell", .type = IO_I64, .ncomp = 1, .comp = {cell}},
  };
  struct core_err err = {{0}};
  const char *path = in_tmp("points.vtp");
  int rc = io_write_vtp_points(path, N, x, y, z, fields, 6, "demsph 0.1 -- case <hash> ---x-", &err);
  cr_assert_eq(rc, CORE_OK, "%s", err.msg);

  size_t len;
  char *buf = slurp(path, &len);
  cr_assert(strncmp(buf, "<?xml version=\"1.0\"?>\n", 22) == 0);
  cr_assert_not_null(strstr(buf, "type=\"PolyData\""));
  cr_assert_not_null(strstr(buf, "version=\"1.0\""));
  cr_assert_not_null(strstr(buf, "header_type=\"UInt64\""));
  cr_assert_not_null(strstr(buf, host_little() ? "byte_order=\"LittleEndian\"" : "byte_order=\"BigEndian\""));
  cr_assert_not_null(strstr(buf, "NumberOfPoints=\"5\""));
  cr_assert_not_null(strstr(buf, "NumberOfVerts=\"5\""));

  /* The comment comes after the declaration and has no "--" inside. */
  const char *c0 = strstr(buf, "<!-- ");
  cr_assert_not_null(c0);
  cr_assert_lt(c0, strstr(buf, "<VTKFile"));
  const char *c1 = strstr(c0 + 4, " -->");
  cr_assert_not_null(c1);
  for (const char *q = c0 + 4; q + 1 < c1; q++) cr_assert(!(q[0] == '-' && q[1] == '-'), "'--' in comment");
  cr_assert_not_null(strstr(c0, "demsph 0.1"));
  cr_assert_not_null(strstr(c0, "<hash>"));

  struct arr a = get_array(buf, len, "<Points>", "Points");
  cr_assert_str_eq(a.type, "Float64");
  cr_assert_eq(a.ncomp, 3);
  cr_assert_eq(a.nbytes, (uint64_t)N * 24);
  for (int i = 0; i < N; i++) {
    cr_assert_eq(rd_f64(&a, 3 * i + 0), x[i]);
    cr_assert_eq(rd_f64(&a, 3 * i + 1), y[i]);
    cr_assert_eq(rd_f64(&a, 3 * i + 2), z[i]);
  }

  a = get_array(buf, len, "<Verts>", "connectivity");
  cr_assert_str_eq(a.type, "Int64");
  cr_assert_eq(a.nbytes, (uint64_t)N * 8);
  for (int i = 0; i < N; i++) cr_assert_eq(rd_i64(&a, i), i);
  a = get_array(buf, len, "<Verts>", "offsets");
  cr_assert_str_eq(a.type, "Int64");
  cr_assert_eq(a.nbytes, (uint64_t)N * 8);
  for (int i = 0; i < N; i++) cr_assert_eq(rd_i64(&a, i), i + 1);

  a = get_array(buf, len, "<PointData>", "pressure");
  cr_assert_str_eq(a.type, "Float32");
  cr_assert_eq(a.ncomp, 1);
  cr_assert_eq(a.nbytes, (uint64_t)N * 4);
  for (int i = 0; i < N; i++) cr_assert_eq(rd_f32(&a, i), (float)p[i]);
  cr_assert_neq((double)rd_f32(&a, 1), p[1]); /* really rounded to single precision */

  a = get_array(buf, len, "<PointData>", "velocity");
  cr_assert_str_eq(a.type, "Float32");
  cr_assert_eq(a.ncomp, 3);
  cr_assert_eq(a.nbytes, (uint64_t)N * 12);
  for (int i = 0; i < N; i++) {
    cr_assert_eq(rd_f32(&a, 3 * i + 0), (float)vx[i]);
    cr_assert_eq(rd_f32(&a, 3 * i + 1), (float)vy[i]);
    cr_assert_eq(rd_f32(&a, 3 * i + 2), (float)vz[i]);
  }

  a = get_array(buf, len, "<PointData>", "pressure64");
  cr_assert_str_eq(a.type, "Float64");
  cr_assert_eq(a.nbytes, (uint64_t)N * 8);
  for (int i = 0; i < N; i++) cr_assert_eq(rd_f64(&a, i), p[i]);

  a = get_array(buf, len, "<PointData>", "density");
  cr_assert_str_eq(a.type, "Float32");
  for (int i = 0; i < N; i++) cr_assert_eq(rd_f32(&a, i), rho[i]);

  a = get_array(buf, len, "<PointData>", "id");
  cr_assert_str_eq(a.type, "Int32");
  cr_assert_eq(a.nbytes, (uint64_t)N * 4);
  for (int i = 0; i < N; i++) cr_assert_eq(rd_i32(&a, i), id[i]);

  a = get_array(buf, len, "<PointData>", "cell");
  cr_assert_str_eq(a.type, "Int64");
  for (int i = 0; i < N; i++) cr_assert_eq(rd_i64(&a, i), cell[i]);

  /* The file ends right after the last block. */
  const char *tail = "\n  </AppendedData>\n</VTKFile>\n";
  cr_assert_eq((const char *)a.data + 8 * N, buf + len - strlen(tail) - (8 + 8 * N) - (8 + 8 * N) - (8 + 24 * N));
  cr_assert_str_eq(buf + len - strlen(tail), tail);

  check_xml_prefix(buf);
  free(buf);
  cr_assert_eq(count_entries(tmpdir, ".tmp."), 0);
}

/* More points than one conversion chunk holds, with a 3-component field. */
Test(io, vtp_points_many_chunks) {
  const size_t n = 20011;
  double *x = malloc(n * sizeof *x), *y = malloc(n * sizeof *y), *z = malloc(n * sizeof *z);
  float *u = malloc(n * sizeof *u);
  int32_t *k = malloc(n * sizeof *k);
  for (size_t i = 0; i < n; i++) {
    x[i] = (double)i;
    y[i] = 2.0 * (double)i;
    z[i] = -(double)i;
    u[i] = 0.5f * (float)i;
    k[i] = (int32_t)i;
  }
  struct io_field f[] = {
      {.name = "v", .type = IO_F64, .ncomp = 3, .comp = {x, y, z}, .write_f64 = 1},
      {.name = "u", .type = IO_F32, .ncomp = 3, .comp = {u, u, u}},
      {.name = "k", .type = IO_I32, .ncomp = 1, .comp = {k}},
  };
  struct core_err err = {{0}};
  const char *path = in_tmp("many.vtp");
  cr_assert_eq(io_write_vtp_points(path, n, x, y, z, f, 3, NULL, &err), CORE_OK, "%s", err.msg);
  size_t len;
  char *buf = slurp(path, &len);
  cr_assert_null(strstr(buf, "<!--"));
  struct arr a = get_array(buf, len, "<Points>", "Points");
  cr_assert_eq(a.nbytes, n * 24);
  for (size_t i = 0; i < n; i++) {
    cr_assert_eq(rd_f64(&a, 3 * i + 0), x[i]);
    cr_assert_eq(rd_f64(&a, 3 * i + 1), y[i]);
    cr_assert_eq(rd_f64(&a, 3 * i + 2), z[i]);
  }
  a = get_array(buf, len, "<PointData>", "v");
  cr_assert_str_eq(a.type, "Float64");
  for (size_t i = 0; i < n; i++) cr_assert_eq(rd_f64(&a, 3 * i + 1), y[i]);
  a = get_array(buf, len, "<PointData>", "u");
  cr_assert_eq(a.nbytes, n * 12);
  for (size_t i = 0; i < n; i++) cr_assert_eq(rd_f32(&a, 3 * i + 2), u[i]);
  a = get_array(buf, len, "<PointData>", "k");
  for (size_t i = 0; i < n; i++) cr_assert_eq(rd_i32(&a, i), k[i]);
  a = get_array(buf, len, "<Verts>", "offsets");
  cr_assert_eq(rd_i64(&a, n - 1), (int64_t)n);
  free(buf);
  free(x);
  free(y);
  free(z);
  free(u);
  free(k);
}

Test(io, vtp_points_empty) {
  struct io_field f[] = {{.name = "pressure", .type = IO_F64, .ncomp = 1, .comp = {NULL}}};
  struct core_err err = {{0}};
  const char *path = in_tmp("empty.vtp");
  cr_assert_eq(io_write_vtp_points(path, 0, NULL, NULL, NULL, f, 1, "empty", &err), CORE_OK, "%s", err.msg);
  size_t len;
  char *buf = slurp(path, &len);
  cr_assert_not_null(strstr(buf, "NumberOfPoints=\"0\""));
  cr_assert_not_null(strstr(buf, "NumberOfVerts=\"0\""));
  const char *names[] = {"pressure", "Points", "connectivity", "offsets"};
  for (int i = 0; i < 4; i++) {
    struct arr a = get_array(buf, len, NULL, names[i]);
    cr_assert_eq(a.nbytes, 0, "%s", names[i]);
  }
  /* four 8-byte headers and nothing else between '_' and the closing tags */
  const unsigned char *app = appended_start(buf);
  const char *tail = "\n  </AppendedData>\n</VTKFile>\n";
  cr_assert_eq((const char *)app + 32, buf + len - strlen(tail));
  check_xml_prefix(buf);
  free(buf);
}

/* --- .vtp surface ------------------------------------------------------- */

Test(io, vtp_surface) {
  const double xyz[] = {0, 0, 0, 1, 0, 0, 1, 1, 0, 0, 1, 0.5};
  const int32_t tri[] = {0, 1, 2, 0, 2, 3};
  struct core_err err = {{0}};
  const char *path = in_tmp("surf.vtp");
  cr_assert_eq(io_write_vtp_surface(path, 4, xyz, 2, tri, "wall -- box", &err), CORE_OK, "%s", err.msg);
  size_t len;
  char *buf = slurp(path, &len);
  cr_assert_not_null(strstr(buf, "NumberOfPoints=\"4\""));
  cr_assert_not_null(strstr(buf, "NumberOfPolys=\"2\""));
  cr_assert_null(strstr(buf, "<Verts>"));
  struct arr a = get_array(buf, len, "<Points>", "Points");
  cr_assert_str_eq(a.type, "Float32");
  cr_assert_eq(a.ncomp, 3);
  cr_assert_eq(a.nbytes, 12 * 4);
  for (int i = 0; i < 12; i++) cr_assert_eq(rd_f32(&a, i), (float)xyz[i]);
  a = get_array(buf, len, "<Polys>", "connectivity");
  cr_assert_str_eq(a.type, "Int32");
  cr_assert_eq(a.nbytes, 6 * 4);
  for (int i = 0; i < 6; i++) cr_assert_eq(rd_i32(&a, i), tri[i]);
  a = get_array(buf, len, "<Polys>", "offsets");
  cr_assert_str_eq(a.type, "Int32");
  cr_assert_eq(a.nbytes, 2 * 4);
  cr_assert_eq(rd_i32(&a, 0), 3);
  cr_assert_eq(rd_i32(&a, 1), 6);
  check_xml_prefix(buf);
  free(buf);

  /* an empty surface is valid too */
  cr_assert_eq(io_write_vtp_surface(in_tmp("surf0.vtp"), 0, NULL, 0, NULL, NULL, &err), CORE_OK, "%s", err.msg);
  buf = slurp(in_tmp("surf0.vtp"), &len);
  cr_assert_not_null(strstr(buf, "NumberOfPolys=\"0\""));
  a = get_array(buf, len, "<Polys>", "offsets");
  cr_assert_eq(a.nbytes, 0);
  free(buf);
}

/* The streamed writer commits only the counts it announced: a surface that
 * came short leaves no file (and no temporary) behind. */
Test(io, vtp_surface_stream_refuses_a_short_surface) {
  const double p[3] = {0, 0, 0};
  const int32_t t[3] = {0, 0, 0};
  struct core_err err = {{0}};
  const char *path = in_tmp("short.vtp");
  struct io_vtp_surface w;
  cr_assert_eq(io_vtp_surface_open(&w, path, 2, 1, NULL, &err), CORE_OK, "%s", err.msg);
  io_vtp_surface_point(&w, p);
  io_vtp_surface_triangle(&w, t);
  cr_assert_eq(io_vtp_surface_close(&w, &err), CORE_ERR_IO);
  cr_expect(strstr(err.msg, "2 points and 1 triangles announced, 1 and 1 came") != NULL, "%s", err.msg);
  cr_expect(access(path, F_OK) != 0, "%s was left behind", path);
  char tmp[512];
  snprintf(tmp, sizeof tmp, "%s.tmp.%ld", path, (long)getpid());
  cr_expect(access(tmp, F_OK) != 0, "%s was left behind", tmp);
}

/* --- .pvd --------------------------------------------------------------- */

Test(io, pvd_three_entries) {
  struct io_pvd p;
  const char *path = in_tmp("series.pvd");
  io_pvd_init(&p, path, "demsph test -- case x");
  struct core_err err = {{0}};
  cr_assert_eq(io_pvd_add(&p, 0.0, "fluid_000000.vtp", &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(io_pvd_add(&p, 0.0125, "fluid_000001.vtp", &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(io_pvd_add(&p, 1.0 / 3.0, "vtk/fluid_000002.vtp", &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(p.n, 3);
  char *buf = slurp(path, NULL);
  cr_assert_not_null(strstr(buf, "type=\"Collection\""));
  cr_assert_not_null(strstr(buf, "<!-- demsph test -~ case x -->"), "the provenance comment, without '--': %s", buf);
  const char *want[] = {
      "<DataSet timestep=\"0\" group=\"\" part=\"0\" file=\"fluid_000000.vtp\"/>",
      "<DataSet timestep=\"0.0125\" group=\"\" part=\"0\" file=\"fluid_000001.vtp\"/>",
      "<DataSet timestep=\"0.333333333\" group=\"\" part=\"0\" file=\"vtk/fluid_000002.vtp\"/>",
  };
  const char *at = buf;
  for (int i = 0; i < 3; i++) {
    const char *q = strstr(at, want[i]);
    cr_assert_not_null(q, "missing or out of order: %s\n%s", want[i], buf);
    at = q + 1;
  }
  int n = 0;
  for (const char *q = buf; (q = strstr(q, "<DataSet")); q++) n++;
  cr_assert_eq(n, 3);
  if (have_python3()) {
    char cmd[1024];
    snprintf(cmd, sizeof cmd, "python3 -c 'import sys, xml.dom.minidom; xml.dom.minidom.parse(sys.argv[1])' %s",
             path);
    cr_assert_eq(system(cmd), 0, "pvd not well formed");
  }
  free(buf);
  io_pvd_free(&p);
  cr_assert_eq(count_entries(tmpdir, ".tmp."), 0);
}

/* --- CSV ---------------------------------------------------------------- */

Test(io, csv_flush) {
  struct io_csv c;
  const char *path = in_tmp("diagnostics.csv");
  io_csv_init(&c, path, "step,time,name");
  struct core_err err = {{0}};
  cr_assert_eq(io_csv_flush(&c, &err), CORE_OK, "%s", err.msg);
  char *buf = slurp(path, NULL);
  cr_assert_str_eq(buf, "step,time,name\n");
  free(buf);

  io_csv_row(&c, "%d,%.6g,%s", 0, 0.0, "a");
  io_csv_row(&c, "%d,%.6g,%s", 1, 0.5, "b");
  cr_assert_eq(io_csv_flush(&c, &err), CORE_OK, "%s", err.msg);
  buf = slurp(path, NULL);
  cr_assert_str_eq(buf, "step,time,name\n0,0,a\n1,0.5,b\n");
  free(buf);

  /* many rows, and one longer than the initial buffer: growth path */
  char *big = malloc(10001);
  memset(big, 'x', 10000);
  big[10000] = '\0';
  io_csv_row(&c, "2,1,%s", big);
  for (int i = 3; i < 2000; i++) io_csv_row(&c, "%d,%d,r", i, i * 2);
  cr_assert_eq(io_csv_flush(&c, &err), CORE_OK, "%s", err.msg);
  size_t len;
  buf = slurp(path, &len);
  cr_assert_eq(len, c.len);
  cr_assert_eq(strlen(buf), len);
  cr_assert_not_null(strstr(buf, "\n1,0.5,b\n2,1,xxxx"));
  cr_assert_eq(strncmp(buf + strlen("step,time,name\n0,0,a\n1,0.5,b\n2,1,") + 10000, "\n3,6,r\n", 7), 0);
  cr_assert_not_null(strstr(buf, "\n1999,3998,r\n"));
  cr_assert_eq(buf[len - 1], '\n');
  free(buf);
  free(big);
  io_csv_free(&c);
  cr_assert_eq(count_entries(tmpdir, ".tmp."), 0);
}

/* --- atomic files and errors -------------------------------------------- */

Test(io, atomic_commit_and_abort) {
  struct io_file f;
  struct core_err err = {{0}};
  const char *path = in_tmp("a.txt");
  cr_assert_eq(io_file_open(&f, path, &err), CORE_OK, "%s", err.msg);
  fputs("hello\n", f.fp);
  /* before commit only the temporary exists */
  cr_assert_eq(count_entries(tmpdir, ".tmp."), 1);
  cr_assert_eq(access(path, F_OK), -1);
  cr_assert_eq(io_file_commit(&f, &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(count_entries(tmpdir, ".tmp."), 0);
  cr_assert_eq(count_entries(tmpdir, NULL), 1);
  char *buf = slurp(path, NULL);
  cr_assert_str_eq(buf, "hello\n");
  free(buf);

  /* abort leaves neither the temporary nor a (new) final file */
  cr_assert_eq(io_file_open(&f, in_tmp("b.txt"), &err), CORE_OK, "%s", err.msg);
  fputs("partial", f.fp);
  io_file_abort(&f);
  cr_assert_eq(count_entries(tmpdir, NULL), 1);
  cr_assert_eq(access(in_tmp("b.txt"), F_OK), -1);

  /* abort of an overwrite keeps the old content */
  cr_assert_eq(io_file_open(&f, path, &err), CORE_OK, "%s", err.msg);
  fputs("new", f.fp);
  io_file_abort(&f);
  buf = slurp(path, NULL);
  cr_assert_str_eq(buf, "hello\n");
  free(buf);

  /* io_write_text replaces atomically */
  cr_assert_eq(io_write_text(path, "second\n", &err), CORE_OK, "%s", err.msg);
  buf = slurp(path, NULL);
  cr_assert_str_eq(buf, "second\n");
  free(buf);
  cr_assert_eq(count_entries(tmpdir, NULL), 1);
}

Test(io, missing_directory_fails) {
  struct core_err err = {{0}};
  char path[512];
  snprintf(path, sizeof path, "%s/no/such/dir/x.vtp", tmpdir);
  double x = 0, y = 0, z = 0;
  int rc = io_write_vtp_points(path, 1, &x, &y, &z, NULL, 0, NULL, &err);
  cr_assert_eq(rc, CORE_ERR_IO);
  cr_assert_not_null(strstr(err.msg, path), "message does not name the path: %s", err.msg);
  cr_assert_not_null(strstr(err.msg, "cannot write"), "%s", err.msg);
  cr_assert_not_null(strstr(err.msg, strerror(ENOENT)), "%s", err.msg);

  memset(&err, 0, sizeof err);
  snprintf(path, sizeof path, "%s/nodir/t.txt", tmpdir);
  cr_assert_eq(io_write_text(path, "x", &err), CORE_ERR_IO);
  cr_assert_not_null(strstr(err.msg, path), "%s", err.msg);

  memset(&err, 0, sizeof err);
  snprintf(path, sizeof path, "%s/nodir/s.pvd", tmpdir);
  struct io_pvd p;
  io_pvd_init(&p, path, NULL);
  cr_assert_eq(io_pvd_add(&p, 0.0, "a.vtp", &err), CORE_ERR_IO);
  cr_assert_not_null(strstr(err.msg, path), "%s", err.msg);
  io_pvd_free(&p);

  memset(&err, 0, sizeof err);
  snprintf(path, sizeof path, "%s/nodir/d.csv", tmpdir);
  struct io_csv c;
  io_csv_init(&c, path, "a,b");
  cr_assert_eq(io_csv_flush(&c, &err), CORE_ERR_IO);
  cr_assert_not_null(strstr(err.msg, path), "%s", err.msg);
  io_csv_free(&c);

  memset(&err, 0, sizeof err);
  snprintf(path, sizeof path, "%s/nodir/f.vtp", tmpdir);
  cr_assert_eq(io_write_vtp_surface(path, 0, NULL, 0, NULL, NULL, &err), CORE_ERR_IO);
  cr_assert_not_null(strstr(err.msg, path), "%s", err.msg);

  cr_assert_eq(count_entries(tmpdir, NULL), 0);
}

Test(io, mkdir_p) {
  struct core_err err = {{0}};
  char path[512];
  snprintf(path, sizeof path, "%s/a/b//c/", tmpdir);
  cr_assert_eq(io_mkdir_p(path, &err), CORE_OK, "%s", err.msg);
  struct stat st;
  snprintf(path, sizeof path, "%s/a/b/c", tmpdir);
  cr_assert_eq(stat(path, &st), 0);
  cr_assert(S_ISDIR(st.st_mode));
  /* existing directories are fine */
  cr_assert_eq(io_mkdir_p(path, &err), CORE_OK, "%s", err.msg);
  /* then a file written there works */
  snprintf(path, sizeof path, "%s/a/b/c/f.txt", tmpdir);
  cr_assert_eq(io_write_text(path, "ok", &err), CORE_OK, "%s", err.msg);
  /* a path component that is a regular file fails, naming the path */
  snprintf(path, sizeof path, "%s/a/b/c/f.txt/sub", tmpdir);
  cr_assert_eq(io_mkdir_p(path, &err), CORE_ERR_IO);
  cr_assert_not_null(strstr(err.msg, path), "%s", err.msg);
}

/* --- manifest ----------------------------------------------------------- */

/* Each named file that exists gets its size and xxh64 (the library's own
 * one-shot hash as reference); a missing one is left out. */
Test(io, manifest_lists_sizes_and_checksums) {
  struct core_err err = {{0}};
  const char *text[2] = {"step,time\n0,0\n", "a longer file\nwith two lines\n"};
  const char *names[3] = {"m_a.csv", "m_missing.csv", "m_b.txt"};
  cr_assert_eq(io_write_text(in_tmp("m_a.csv"), text[0], &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(io_write_text(in_tmp("m_b.txt"), text[1], &err), CORE_OK, "%s", err.msg);
  cr_assert_eq(io_manifest_write(tmpdir, names, 3, "demsph test", &err), CORE_OK, "%s", err.msg);
  char *buf = slurp(in_tmp("manifest.csv"), NULL);
  char want[256];
  snprintf(want, sizeof want, "# demsph test\nfile,bytes,xxh64\nm_a.csv,%zu,%016llx\nm_b.txt,%zu,%016llx\n",
           strlen(text[0]), (unsigned long long)XXH64(text[0], strlen(text[0]), 0), strlen(text[1]),
           (unsigned long long)XXH64(text[1], strlen(text[1]), 0));
  cr_assert_str_eq(buf, want);
  free(buf);
}
