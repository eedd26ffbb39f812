/* config --set: "key.path=value" overrides, grafted into the parsed document
 * before validation so that an override is checked by exactly the same code as
 * the key it replaces. The value is itself parsed as YAML (a scalar, a flow
 * sequence or a flow mapping) and its node tree copied into the document. */
#define _POSIX_C_SOURCE 200809L
#include <stdlib.h>
#include <string.h>

#include "config_priv.h"

/* Guard the recursive copy against alias cycles ("&a [*a]") and against
 * aliases that double at every level ("[&a [&b x, *b], *a]"): the copy
 * expands every alias. */
#define SET_MAX_DEPTH 64
#define SET_MAX_NODES 10000

static int node_count(const yaml_document_t *doc) {
  return (int)(doc->nodes.top - doc->nodes.start);
}

/* libyaml returns 0 when out of memory or for text that is not UTF-8, which
 * apply_one refuses before anything is added. */
static int checked(int id) {
  CORE_ASSERT(id > 0);
  return id;
}

static int add_plain_scalar(yaml_document_t *doc, const char *text) {
  return checked(yaml_document_add_scalar(doc, NULL, (const yaml_char_t *)text, (int)strlen(text),
                                          YAML_PLAIN_SCALAR_STYLE));
}

static int graft(yaml_document_t *dst, yaml_document_t *src, int id, int depth, int *left);

static int graft_sequence(yaml_document_t *dst, yaml_document_t *src, yaml_node_t *n, int depth, int *left) {
  int seq = checked(yaml_document_add_sequence(dst, n->tag, n->data.sequence.style));
  for (yaml_node_item_t *it = n->data.sequence.items.start; it < n->data.sequence.items.top; it++) {
    int item = graft(dst, src, *it, depth + 1, left);
    if (!item) return 0;
    CORE_ASSERT(yaml_document_append_sequence_item(dst, seq, item));
  }
  return seq;
}

static int graft_mapping(yaml_document_t *dst, yaml_document_t *src, yaml_node_t *n, int depth, int *left) {
  int map = checked(yaml_document_add_mapping(dst, n->tag, n->data.mapping.style));
  for (yaml_node_pair_t *p = n->data.mapping.pairs.start; p < n->data.mapping.pairs.top; p++) {
    int key = graft(dst, src, p->key, depth + 1, left);
    int value = key ? graft(dst, src, p->value, depth + 1, left) : 0;
    if (!value) return 0;
    CORE_ASSERT(yaml_document_append_mapping_pair(dst, map, key, value));
  }
  return map;
}

/* Copies node `id` of src and everything below it into dst; returns the new
 * id, or 0 if the tree is nested deeper than SET_MAX_DEPTH or the copy would
 * exceed *left more nodes (then *left < 0). */
static int graft(yaml_document_t *dst, yaml_document_t *src, int id, int depth, int *left) {
  yaml_node_t *n = yaml_document_get_node(src, id);
  if (depth > SET_MAX_DEPTH || !n || --*left < 0) return 0;
  switch (n->type) {
  case YAML_SCALAR_NODE:
    return checked(yaml_document_add_scalar(dst, n->tag, n->data.scalar.value,
                                            (int)n->data.scalar.length, n->data.scalar.style));
  case YAML_SEQUENCE_NODE: return graft_sequence(dst, src, n, depth, left);
  case YAML_MAPPING_NODE: return graft_mapping(dst, src, n, depth, left);
  default: return 0;
  }
}

/* Parses the value text as a tiny YAML document and copies it into doc. */
static int graft_value(yaml_document_t *doc, const char *spec, const char *text, int *out,
                       struct core_err *err) {
  yaml_parser_t parser;
  yaml_document_t value;
  CORE_ASSERT(yaml_parser_initialize(&parser));
  yaml_parser_set_input_string(&parser, (const unsigned char *)text, strlen(text));
  int loaded = yaml_parser_load(&parser, &value);
  if (!loaded) {
    int status = core_fail(err, CORE_ERR_INPUT, "--set %s: yaml: %s", spec,
                           parser.problem ? parser.problem : "unknown error");
    yaml_parser_delete(&parser);
    return status;
  }
  yaml_parser_delete(&parser);
  /* "key=" (nothing after the '=') is an empty scalar, which then fails
   * validation with a message naming the key */
  int left = SET_MAX_NODES;
  *out = yaml_document_get_root_node(&value) ? graft(doc, &value, 1, 0, &left) : add_plain_scalar(doc, "");
  yaml_document_delete(&value);
  if (!*out && left < 0)
    return core_fail(err, CORE_ERR_INPUT, "--set %s: value too large (more than %d nodes with its aliases expanded)",
                     spec, SET_MAX_NODES);
  if (!*out) return core_fail(err, CORE_ERR_INPUT, "--set %s: value nested too deeply", spec);
  return CORE_OK;
}

/* Index of the pair with scalar key `key` in mapping `map`, or -1. */
static int find_pair(yaml_document_t *doc, int map, const char *key) {
  yaml_node_t *m = yaml_document_get_node(doc, map);
  for (yaml_node_pair_t *p = m->data.mapping.pairs.start; p < m->data.mapping.pairs.top; p++) {
    yaml_node_t *k = yaml_document_get_node(doc, p->key);
    if (k->type == YAML_SCALAR_NODE && k->data.scalar.length == strlen(key) &&
        memcmp(k->data.scalar.value, key, k->data.scalar.length) == 0)
      return (int)(p - m->data.mapping.pairs.start);
  }
  return -1;
}

/* A sequence index is a plain run of decimal digits. */
static int parse_index(const char *s, int *out) {
  if (!*s || strspn(s, "0123456789") != strlen(s) || strlen(s) > 9) return 0;
  *out = atoi(s);
  return 1;
}

/* One step of the path walk below mapping `cur`: returns the child to walk
 * into (creating an empty mapping for an absent key), or stores `value`. */
static int step_mapping(yaml_document_t *doc, int cur, const char *key, int last, int value) {
  int p = find_pair(doc, cur, key);
  if (p >= 0) {
    yaml_node_pair_t *pair = &yaml_document_get_node(doc, cur)->data.mapping.pairs.start[p];
    if (last) pair->value = value;
    return pair->value;
  }
  int child = last ? value
                   : checked(yaml_document_add_mapping(doc, NULL, YAML_BLOCK_MAPPING_STYLE));
  int k = add_plain_scalar(doc, key);
  CORE_ASSERT(yaml_document_append_mapping_pair(doc, cur, k, child));
  return child;
}

static int step_sequence(yaml_document_t *doc, int cur, const char *comp, int last, int value,
                         const char *spec, const char *where, int *next, struct core_err *err) {
  yaml_node_t *s = yaml_document_get_node(doc, cur);
  int n_items = (int)(s->data.sequence.items.top - s->data.sequence.items.start);
  int index;
  if (!parse_index(comp, &index))
    return core_fail(err, CORE_ERR_INPUT, "--set %s: %s: expected a sequence index, got '%s'",
                     spec, where, comp);
  if (index >= n_items)
    return core_fail(err, CORE_ERR_INPUT,
                     "--set %s: %s: item %d does not exist (the sequence has %d)", spec, where,
                     index, n_items);
  if (last) s->data.sequence.items.start[index] = value;
  *next = s->data.sequence.items.start[index];
  return CORE_OK;
}

/* Walks the dotted key path from the root, creating absent mapping keys, and
 * stores `value` at its end. `key` is modified (split at the dots). */
static int place_value(yaml_document_t *doc, char *key, int value, const char *spec,
                       struct core_err *err) {
  char where[1024] = "(top)";
  int cur = 1; /* the root */
  for (char *comp = key; comp;) {
    char *dot = strchr(comp, '.');
    if (dot) *dot = '\0';
    int last = dot == NULL;
    yaml_node_t *n = yaml_document_get_node(doc, cur);
    if (n->type == YAML_MAPPING_NODE) {
      cur = step_mapping(doc, cur, comp, last, value);
    } else if (n->type == YAML_SEQUENCE_NODE) {
      int status = step_sequence(doc, cur, comp, last, value, spec, where, &cur, err);
      if (status != CORE_OK) return status;
    } else {
      return core_fail(err, CORE_ERR_INPUT, "--set %s: %s: expected a mapping or a sequence",
                       spec, where);
    }
    size_t len = strcmp(where, "(top)") ? strlen(where) : 0;
    snprintf(where + len, sizeof where - len, "%s%s", len ? "." : "", comp);
    comp = dot ? dot + 1 : NULL;
  }
  return CORE_OK;
}

/* Well-formed UTF-8 (RFC 3629: no overlong forms, no surrogates, at most
 * U+10FFFF): libyaml refuses anything else as a key, and the command line
 * can carry any bytes. */
static int valid_utf8(const unsigned char *s) {
  while (*s) {
    const unsigned c = *s;
    const int n = c < 0x80 ? 0 : (c >> 5) == 0x6 ? 1 : (c >> 4) == 0xe ? 2 : (c >> 3) == 0x1e ? 3 : -1;
    if (n < 0) return 0;
    unsigned long v = n == 0 ? c : c & (0x3fu >> n);
    for (int i = 1; i <= n; i++) {
      if ((s[i] & 0xc0) != 0x80) return 0; /* also stops at the NUL */
      v = (v << 6) | (s[i] & 0x3fu);
    }
    static const unsigned long least[4] = {0, 0x80, 0x800, 0x10000};
    if (v < least[n] || v > 0x10ffff || (v >= 0xd800 && v <= 0xdfff)) return 0;
    s += n + 1;
  }
  return 1;
}

/* "a.b.c": non-empty components separated by single dots. */
static int valid_key_path(const char *key) {
  if (!*key || key[0] == '.' || key[strlen(key) - 1] == '.') return 0;
  return strstr(key, "..") == NULL;
}

static int apply_one(yaml_document_t *doc, const char *spec, struct config_origin *o,
                     struct core_err *err) {
  if (!valid_utf8((const unsigned char *)spec))
    return core_fail(err, CORE_ERR_INPUT, "--set %s: not valid UTF-8", spec);
  const char *eq = strchr(spec, '=');
  if (!eq) return core_fail(err, CORE_ERR_INPUT, "--set %s: expected key.path=value", spec);
  char *key = strndup(spec, (size_t)(eq - spec));
  CORE_ASSERT(key);
  int status = CORE_OK;
  o->spec = spec;
  o->key_len = strlen(key);
  o->first = node_count(doc) + 1;
  if (!valid_key_path(key)) {
    status = core_fail(err, CORE_ERR_INPUT, "--set %s: expected key.path=value", spec);
  } else {
    /* an empty file has no root yet: the override starts one */
    if (!yaml_document_get_root_node(doc))
      checked(yaml_document_add_mapping(doc, NULL, YAML_BLOCK_MAPPING_STYLE));
    int value = 0;
    status = graft_value(doc, spec, eq + 1, &value, err);
    if (status == CORE_OK) status = place_value(doc, key, value, spec, err);
  }
  o->end = node_count(doc) + 1;
  free(key);
  return status;
}

int config_apply_sets(yaml_document_t *doc, const char *const *sets, int n_sets,
                      struct config_origin *origin, struct core_err *err) {
  for (int i = 0; i < n_sets; i++) {
    int status = apply_one(doc, sets[i], &origin[i], err);
    if (status != CORE_OK) return status;
  }
  return CORE_OK;
}
