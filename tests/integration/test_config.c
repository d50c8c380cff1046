/* The example configuration that deploy/ ships is accepted by the real daemon
 * and takes effect (workers = 1 in the file shows in /health), command-line
 * options win over the file, and a bad key is refused at start with a message
 * naming it. A second daemon that cannot listen (the port is taken) or whose
 * --db another daemon holds exits with a message and changes nothing: the
 * first daemon's running job stays running, at attempt 1. */
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/wait.h>

#include "harness.h"

/* Runs `tumbler serve ARGS` for at most 10 s; returns its exit code and
 * output. */
static int serve_once(const char *bin, const char *args, char *out, size_t cap) {
  char cmd[2048];
  snprintf(cmd, sizeof cmd, "timeout 10 '%s' serve %s 2>&1 </dev/null", bin, args);
  FILE *p = popen(cmd, "r");
  size_t n = p ? fread(out, 1, cap - 1, p) : 0;
  out[n] = 0;
  int st = p ? pclose(p) : -1;
  return WIFEXITED(st) ? WEXITSTATUS(st) : -1;
}

static void second_daemon(const char *bin) {
  th_daemon d;
  if (th_daemon_init(&d, bin) != 0) return;
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "1");
  if (!TH_CHECK(th_daemon_start(&d) == 0, "first daemon starts")) {
    th_daemon_cleanup(&d);
    return;
  }
  char id[64] = "";
  th_submit(&d, th_scene_long("held", 1), id, sizeof id);
  cJSON_Delete(th_wait_job(&d, id, "running", 20));
  char args[1024], out[2048];
  const struct {
    const char *what, *listen, *word;
  } cases[] = {{"port taken", d.base + strlen("http://"), "in use"},
               {"same --db", "127.0.0.1:0", "another tumbler serve"}};
  for (int k = 0; k < 2; k++) {
    snprintf(args, sizeof args, "--listen %s --db '%s'", cases[k].listen, d.db);
    int code = serve_once(bin, args, out, sizeof out);
    TH_CHECK(code != 0 && code != -1 && code != 124,
             "second daemon, %s: exit status %d, want non-zero (124: it kept running)",
             cases[k].what, code);
    TH_CHECK(strstr(out, cases[k].word) != NULL, "second daemon, %s: message says \"%s\" (%.300s)",
             cases[k].what, cases[k].word, out);
    cJSON *j = th_job(&d, id);
    TH_CHECK(j && strcmp(th_str(j, "status") ? th_str(j, "status") : "", "running") == 0 &&
                 th_num(j, "attempts", 0) == 1,
             "after the second daemon (%s) the first one's job is still running at attempt 1 "
             "(status %s, attempts %g)", cases[k].what, j ? th_str(j, "status") : "?",
             j ? th_num(j, "attempts", 0) : -1);
    cJSON_Delete(j);
  }
  th_resp r;
  char path[160];
  snprintf(path, sizeof path, "/jobs/%s", id);
  th_delete(&d, path, &r);
  th_resp_free(&r);
  TH_CHECK(th_daemon_stop(&d) == 0, "first daemon: SIGTERM, exit 0");
  th_daemon_cleanup(&d);
}

int main(int argc, char **argv) {
  if (argc < 3) {
    fprintf(stderr, "usage: %s TUMBLER_BIN SOURCE_DIR\n", argv[0]);
    return 2;
  }
  char conf[1024];
  snprintf(conf, sizeof conf, "%s/deploy/tumbler.conf.example", argv[2]);
  th_daemon d;
  th_resp r;
  if (th_daemon_init(&d, argv[1]) != 0) return 1;
  th_daemon_arg(&d, "--config");
  th_daemon_arg(&d, conf);
  if (TH_CHECK(th_daemon_start(&d) == 0, "daemon starts with --config %s", conf)) {
    th_get(&d, "/health", &r);
    cJSON *h = th_json(&r);
    TH_CHECK(th_num(h, "workers", -1) == 1, "workers = 1 from the file (health: %.200s)", r.body);
    cJSON_Delete(h);
    th_resp_free(&r);
    TH_CHECK(th_daemon_stop(&d) == 0, "SIGTERM: exit 0");
  }
  /* The command line wins over the file. */
  th_daemon_arg(&d, "--workers");
  th_daemon_arg(&d, "3");
  if (TH_CHECK(th_daemon_start(&d) == 0, "daemon starts with --config and --workers 3")) {
    th_get(&d, "/health", &r);
    cJSON *h = th_json(&r);
    TH_CHECK(th_num(h, "workers", -1) == 3, "--workers 3 beats the file (health: %.200s)", r.body);
    cJSON_Delete(h);
    th_resp_free(&r);
    TH_CHECK(th_daemon_stop(&d) == 0, "SIGTERM: exit 0");
  }
  /* A misspelt key is an error at start, not silently ignored. */
  {
    char bad[400], args[1200], out[2048];
    th_write_file(&d, "bad.conf", "workers = 1\nmax-queu = 5\n", bad, sizeof bad);
    snprintf(args, sizeof args, "--config '%s' --listen 127.0.0.1:0 --db '%s/x.db'", bad, d.dir);
    int code = serve_once(argv[1], args, out, sizeof out);
    TH_CHECK(code != 0 && code != -1 && code != 124, "bad config key: exit status %d, want non-zero (124: it kept running)", code);
    TH_CHECK(strstr(out, "max-queu") != NULL, "bad config key: message names it (%.200s)", out);
  }
  /* A port beyond 65535 is refused, not wrapped (99999 listened on 34463). */
  {
    char args[1200], out[2048];
    snprintf(args, sizeof args, "--listen 127.0.0.1:99999 --db '%s/y.db'", d.dir);
    int code = serve_once(argv[1], args, out, sizeof out);
    TH_CHECK(code != 0 && code != -1 && code != 124, "--listen port 99999: exit status %d, want non-zero (124: it kept running)", code);
    TH_CHECK(strstr(out, "65535") != NULL, "--listen port 99999: message gives the range (%.200s)", out);
  }
  second_daemon(argv[1]);
  th_daemon_cleanup(&d);
  return th_finish("integration_config");
}
