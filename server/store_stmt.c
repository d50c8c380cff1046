/* The store's connections: the statement cache every connection carries, and
 * one read-only connection per calling thread. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "store_impl.h"

static uint64_t sql_hash(const char *s) {
  uint64_t h = 0xcbf29ce484222325ULL;
  for (; *s; s++) h = (h ^ (unsigned char)*s) * 0x100000001b3ULL;
  return h;
}

sqlite3_stmt *store_prep(conn *c, const char *sql) {
  uint64_t h = sql_hash(sql);
  for (int i = 0; i < c->n; i++)
    if (c->c[i].hash == h && strcmp(c->c[i].sql, sql) == 0) {
      sqlite3_reset(c->c[i].st);
      sqlite3_clear_bindings(c->c[i].st);
      return c->c[i].st;
    }
  sqlite3_stmt *st = NULL;
  if (sqlite3_prepare_v3(c->db, sql, -1, SQLITE_PREPARE_PERSISTENT, &st, NULL) !=
      SQLITE_OK) {
    fprintf(stderr, "store: prepare failed: %s\n  %s\n", sqlite3_errmsg(c->db), sql);
    return NULL;
  }
  char *copy = strdup(sql);
  if (!copy) {
    sqlite3_finalize(st);
    return NULL;
  }
  /* Callers finish (reset) one statement before preparing the next, so the
   * entry evicted here is never in use. */
  int slot;
  if (c->n < CACHE_SIZE) {
    slot = c->n++;
  } else {
    slot = c->next_evict;
    c->next_evict = (c->next_evict + 1) % CACHE_SIZE;
    sqlite3_finalize(c->c[slot].st);
    free(c->c[slot].sql);
  }
  c->c[slot].sql = copy;
  c->c[slot].hash = h;
  c->c[slot].st = st;
  return st;
}

void store_conn_close(conn *c) {
  if (!c) return;
  for (int i = 0; i < c->n; i++) {
    sqlite3_finalize(c->c[i].st);
    free(c->c[i].sql);
  }
  sqlite3_close(c->db);
  free(c);
}


void store_reader_free(void *p) { store_conn_close(p); }

conn *store_reader(srv_store *s) {
  conn *c = pthread_getspecific(s->reader_key);
  if (c) return c;
  c = calloc(1, sizeof *c);
  if (!c) return NULL;
  if (sqlite3_open_v2(s->path, &c->db, SQLITE_OPEN_READONLY | SQLITE_OPEN_NOMUTEX,
                      NULL) != SQLITE_OK) {
    fprintf(stderr, "store: cannot open reader: %s\n", sqlite3_errmsg(c->db));
    store_conn_close(c);
    return NULL;
  }
  sqlite3_busy_timeout(c->db, 5000);
  pthread_setspecific(s->reader_key, c);
  return c;
}

int store_exec(sqlite3 *db, const char *sql) {
  char *msg = NULL;
  int rc = sqlite3_exec(db, sql, NULL, NULL, &msg);
  if (rc != SQLITE_OK) {
    fprintf(stderr, "store: %s\n  in: %.200s\n", msg ? msg : sqlite3_errstr(rc), sql);
    sqlite3_free(msg);
  }
  return rc;
}

bool store_step_once(conn *c, const char *sql) {
  sqlite3_stmt *st = store_prep(c, sql);
  if (!st) return false;
  int rc = sqlite3_step(st);
  sqlite3_reset(st);
  if (rc != SQLITE_DONE) {
    fprintf(stderr, "store: %s: %s\n", sql, sqlite3_errmsg(c->db));
    return false;
  }
  return true;
}
