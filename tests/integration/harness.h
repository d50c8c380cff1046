/* Integration-test harness: starts the real `tumbler serve` on a free loopback
 * port with a temporary SQLite file, talks HTTP to it through libcurl, parses
 * JSON with cJSON, and kills / restarts it. No mocks: every check below goes
 * through the daemon's sockets and its database file. */
#ifndef TUMBLER_TEST_HARNESS_H
#define TUMBLER_TEST_HARNESS_H

#include <cjson/cJSON.h>
#include <stddef.h>
#include <sys/types.h>

/* ---- checks ------------------------------------------------------------- */

extern int th_failures; /* number of failed checks so far */
extern int th_checks;   /* number of checks so far */

/* Records one check; prints "FAIL file:line: ..." with the message on failure.
 * Returns cond so callers can stop early (if (!TH_CHECK(...)) goto out;). */
int th_check(int cond, const char *file, int line, const char *fmt, ...)
    __attribute__((format(printf, 4, 5)));
#define TH_CHECK(cond, ...) th_check(!!(cond), __FILE__, __LINE__, __VA_ARGS__)

/* Prints a progress note to stderr with the elapsed time. */
void th_note(const char *fmt, ...) __attribute__((format(printf, 1, 2)));

/* Prints the summary line "N passed, M failed" for this executable and returns
 * its exit status (0 only when nothing failed and at least one check ran). */
int th_finish(const char *name);

/* Monotonic seconds. */
double th_now(void);
void th_sleep_ms(int ms);

/* ---- the daemon --------------------------------------------------------- */

typedef struct {
  char bin[512];      /* path of the tumbler binary */
  char dir[256];      /* temporary directory (cwd of the daemon, db, logs) */
  char db[320];       /* dir/tumbler.db */
  char base[64];      /* "http://127.0.0.1:PORT" */
  char log[320];      /* stderr log of the current run */
  const char *args[40]; /* extra arguments after the harness's own */
  int nargs;
  pid_t pid;          /* 0 when not running */
  int port;
  int runs;           /* how many times it was started */
  char token[128];    /* bearer token sent with every request, "" for none */
} th_daemon;

/* Prepares a daemon: makes a fresh temp dir. `bin` is the binary path. */
int th_daemon_init(th_daemon *d, const char *bin);
/* Adds an argument passed to `tumbler serve` (the string must outlive d). */
void th_daemon_arg(th_daemon *d, const char *arg);
/* Starts `bin serve --listen 127.0.0.1:0 --db DIR/tumbler.db ARGS...` with
 * cwd DIR and waits (up to 20 s) for the line "listening on http://...:PORT".
 * Returns 0 on success; on failure prints the daemon's stderr and returns -1. */
int th_daemon_start(th_daemon *d);
/* Sends a signal and waits up to timeout_s for the process to end. Returns the
 * exit status (0..255), 128+signal when killed by a signal, or -1 on timeout
 * (the process is then SIGKILLed). */
int th_daemon_signal(th_daemon *d, int sig, double timeout_s);
/* SIGTERM with a 15 s grace; returns the exit status as th_daemon_signal. */
int th_daemon_stop(th_daemon *d);
/* Kills the daemon if running and removes the temp dir. */
void th_daemon_cleanup(th_daemon *d);
/* Prints the last lines of the daemon's stderr (for diagnosing a failure). */
void th_daemon_dump_log(const th_daemon *d);

/* ---- HTTP --------------------------------------------------------------- */

typedef struct {
  long status;       /* HTTP status, 0 when the request failed at transport */
  char *body;        /* NUL-terminated */
  size_t len;
  char *headers;     /* raw header block of the final response */
  char error[256];   /* curl error text when status == 0 */
  double seconds;    /* total time */
} th_resp;

/* One request. `path` starts with '/'. `body` may be NULL; `content_type`
 * NULL means "application/json" when a body is given. `hdrs` is a
 * NULL-terminated list of extra "Name: value" lines (may be NULL). The
 * daemon's token, if set, is sent unless hdrs has an Authorization line.
 * Always fills r (free with th_resp_free). Returns r->status. */
long th_request(const th_daemon *d, const char *method, const char *path,
                const char *body, size_t body_len, const char *content_type,
                const char *const *hdrs, th_resp *r);
long th_get(const th_daemon *d, const char *path, th_resp *r);
long th_post_json(const th_daemon *d, const char *path, const char *json,
                  th_resp *r);
long th_delete(const th_daemon *d, const char *path, th_resp *r);
void th_resp_free(th_resp *r);
/* Sends n POST requests of JSON bodies[i] to `path` all at once (curl_multi,
 * one connection each, all in flight together). extra_hdr (may be NULL) is
 * one "Name: value" line sent with every request. Fills out[i]. Returns the
 * wall time in seconds. */
double th_post_parallel(const th_daemon *d, const char *path, int n,
                        const char *const *bodies, const char *extra_hdr,
                        th_resp *out);

/* Copies the value of header `name` (case-insensitive) into out; returns 1 if
 * present. */
int th_header(const th_resp *r, const char *name, char *out, size_t cap);
/* Parses the body as JSON (caller deletes), NULL if not JSON. */
cJSON *th_json(const th_resp *r);

/* Checks an RFC 9457 problem: status `want` (or `want2` if non-zero),
 * Content-Type application/problem+json, members type, title, status (equal to
 * the HTTP status) and detail. Records checks; returns the parsed body (caller
 * deletes) or NULL. `what` names the request in failure messages. */
cJSON *th_check_problem(const th_resp *r, long want, long want2,
                        const char *what);

/* Raw HTTP over one TCP connection, for what curl will not send (conflicting
 * headers, trickled bytes). Connects to the daemon, sends `len` bytes of req
 * in pieces of `chunk` bytes (0 = all at once) with `gap_ms` between them,
 * then reads until the peer closes or timeout_s passes. Copies up to cap-1
 * bytes of the answer into out (may be NULL). Returns the HTTP status of the
 * answer, 0 when the connection closed without one, -1 when the peer never
 * closed within timeout_s, -2 on a connect error. *closed_after (may be
 * NULL) gets the seconds from connect until the peer closed (or stopped
 * taking bytes). */
int th_raw(const th_daemon *d, const char *req, size_t len, size_t chunk, int gap_ms,
           double timeout_s, char *out, size_t cap, double *closed_after);

/* Runs `bin ARGS...` (NULL-terminated) with stdout and stderr captured into
 * the malloc'd *out and *err (may be NULL); optional stdin file. Returns the
 * exit status, 128+signal, or -1. */
int th_run_cli(const char *bin, const char *const *args, const char *stdin_path, char **out,
               char **err);

/* 1 if the n bytes are valid UTF-8 (RFC 3629: no overlongs, no surrogates). */
int th_utf8_valid(const char *s, size_t n);

/* ---- jobs --------------------------------------------------------------- */

/* JSON helpers that tolerate NULL. */
const char *th_str(const cJSON *o, const char *key);
double th_num(const cJSON *o, const char *key, double dflt);

/* Submits a scene. Returns the HTTP status; on 201 copies the job id into id. */
long th_submit(const th_daemon *d, const char *scene, char *id, size_t cap);
/* Fetches GET /jobs/{id}; returns the status info (caller deletes) or NULL. */
cJSON *th_job(const th_daemon *d, const char *id);
/* Polls GET /jobs/{id} every 50 ms until its status is one of `states`
 * (comma-separated, e.g. "successful,failed,dismissed") or timeout_s passes.
 * Returns the last status info (caller deletes) or NULL. */
cJSON *th_wait_job(const th_daemon *d, const char *id, const char *states,
                   double timeout_s);
/* Polls GET /health every 20 ms until busy_workers is 0 or timeout_s passes;
 * returns the last busy_workers seen (-1 if /health did not answer). */
double th_wait_idle(const th_daemon *d, double timeout_s);
/* Checks that a status info document has every contract field with the right
 * type; records checks. */
void th_check_status_info(const cJSON *info, const char *what);
/* 1 if s is an RFC 3339 date-time (YYYY-MM-DDTHH:MM:SS[.frac](Z|+hh:mm)). */
int th_is_rfc3339(const char *s);

/* ---- scenes ------------------------------------------------------------- */

/* A small geometric scene (runs in well under a second) with the given label
 * and seed; returns a static buffer per thread. */
const char *th_scene_small(const char *label, int seed);
/* A long geometric scene for cancel / crash tests: 4000 revolutions at 256
 * cells with only the efficiency output, 5.8 s of `tumbler run` on the
 * reference machine (measured 2026-12-12, load average 3.7);
 * TUMBLER_TEST_LONG_REVS / TUMBLER_TEST_LONG_CELLS override it. */
const char *th_scene_long(const char *label, int seed);
/* Writes text to DIR/name and returns the path in out. */
int th_write_file(const th_daemon *d, const char *name, const char *text,
                  char *out, size_t cap);

#endif
