/* `tumbler run SCENE.json|- [--threads N] [--artifacts DIR] [--progress FILE]
 * [--max-seconds S]`: runs a scene
 * without the daemon through the same pipeline as a worker, prints the result
 * document (as GET /jobs/{id}/results gives it, series inline, "job": null).
 * Exit 0 on success, 2 with a problem+json document on stderr for a malformed
 * or invalid scene (or bad usage; also a scene found invalid only when its
 * run is set up), 1 when the run itself fails. */
#include <errno.h>
#include <gsl/gsl_errno.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/stat.h>
#include <unistd.h>

#include "cli.h"
#include "pipeline.h"
#include "problem.h"
#include "util.h"

#define MAX_SCENE_BYTES (64u << 20)

static int usage(const char *msg) {
  if (msg) fprintf(stderr, "tumbler run: %s\n", msg);
  fprintf(stderr, "usage: tumbler run SCENE.json|- [--threads N] [--artifacts DIR]"
                  " [--checkpoint FILE [--checkpoint-every S]] [--progress FILE]"
                  " [--max-seconds S]\n");
  return 2;
}

/* --checkpoint FILE: resume from FILE when it holds a checkpoint of this
 * scene, and keep FILE up to date every --checkpoint-every seconds (written
 * beside it and renamed, so a kill never leaves half a file); removed when
 * the run ends. For runs under a scheduler that may kill and requeue them. */
static const char *ckpt_path;

static void ckpt_write(void *user, const void *data, size_t len) {
  (void)user;
  char tmp[1100];
  snprintf(tmp, sizeof tmp, "%s.part", ckpt_path);
  FILE *f = fopen(tmp, "wb");
  if (!f) return;
  bool ok = fwrite(data, 1, len, f) == len;
  ok &= fflush(f) == 0 && fsync(fileno(f)) == 0;
  ok &= fclose(f) == 0;
  if (ok) rename(tmp, ckpt_path);
}

/* --progress FILE: the run's fraction done (0..1, one number), rewritten at
 * most twice a second through a rename, for a scheduler-side reader (the
 * daemon's Slurm executor polls it). */
static const char *progress_path;
static double progress_last = -1;

static void progress_write(void *user, double fraction) {
  (void)user;
  double t = srv_mono();
  if (t - progress_last < 0.5 && fraction < 1) return;
  progress_last = t;
  char tmp[1100];
  snprintf(tmp, sizeof tmp, "%s.part", progress_path);
  FILE *f = fopen(tmp, "w");
  if (!f) return;
  bool ok = fprintf(f, "%.6f\n", fraction) > 0;
  ok &= fclose(f) == 0;
  if (ok) rename(tmp, progress_path);
}

static unsigned char *ckpt_read(const char *path, size_t *len) {
  FILE *f = fopen(path, "rb");
  if (!f) return NULL;
  char *p = srv_read_stream(f, (size_t)1 << 32, len);
  fclose(f);
  if (p && *len == 0) { /* an empty file holds no checkpoint */
    free(p);
    return NULL;
  }
  return (unsigned char *)p;
}


static void print_problem(cJSON *p) {
  char *t = cJSON_Print(p);
  fprintf(stderr, "%s\n", t ? t : "{\"title\":\"error\"}");
  free(t);
  cJSON_Delete(p);
}

static int write_artifacts(const char *dir, const tm_result *res) {
  if (mkdir(dir, 0755) != 0 && errno != EEXIST) {
    fprintf(stderr, "tumbler run: cannot create %s: %s\n", dir, strerror(errno));
    return -1;
  }
  for (size_t i = 0; i < res->n_artifacts; i++) {
    const tm_artifact *a = &res->artifacts[i];
    if (strchr(a->name, '/') || a->name[0] == '.' || !a->name[0]) continue;
    char path[1200];
    snprintf(path, sizeof path, "%s/%s", dir, a->name);
    FILE *f = fopen(path, "wb");
    if (!f || fwrite(a->data, 1, a->size, f) != a->size) {
      fprintf(stderr, "tumbler run: cannot write %s\n", path);
      if (f) fclose(f);
      return -1;
    }
    fclose(f);
    fprintf(stderr, "tumbler run: wrote %s (%zu bytes)\n", path, a->size);
  }
  return 0;
}

int srv_run_main(int argc, char **argv) {
  const char *path = NULL, *art_dir = NULL;
  long threads = 0;
  double ckpt_every = 60;
  double max_seconds = -1; /* < 0: the safe default of tm_limits_default() */
  for (int i = 0; i < argc; i++) {
    const char *a = argv[i];
    if (strcmp(a, "--threads") == 0 && i + 1 < argc) {
      if (!srv_parse_long(argv[++i], &threads) || threads < 1 || threads > 1024)
        return usage("--threads: expected an integer in 1..1024");
    } else if (strncmp(a, "--threads=", 10) == 0) {
      if (!srv_parse_long(a + 10, &threads) || threads < 1 || threads > 1024)
        return usage("--threads: expected an integer in 1..1024");
    } else if (strcmp(a, "--artifacts") == 0 && i + 1 < argc) {
      art_dir = argv[++i];
    } else if (strncmp(a, "--artifacts=", 12) == 0) {
      art_dir = a + 12;
    } else if (strcmp(a, "--checkpoint") == 0 && i + 1 < argc) {
      ckpt_path = argv[++i];
    } else if (strcmp(a, "--progress") == 0 && i + 1 < argc) {
      progress_path = argv[++i];
    } else if (strcmp(a, "--checkpoint-every") == 0 && i + 1 < argc) {
      if (!srv_parse_double(argv[++i], &ckpt_every) || ckpt_every <= 0 || ckpt_every > 1e6)
        return usage("--checkpoint-every: expected seconds > 0");
    } else if (strcmp(a, "--max-seconds") == 0 && i + 1 < argc) {
      /* the estimate's limit (the daemon's max-seconds): a long run the
       * user means to make, such as the hybrid's 75,000-particle revolution */
      if (!srv_parse_double(argv[++i], &max_seconds) || max_seconds < 0 || max_seconds > 1e9)
        return usage("--max-seconds: expected seconds in 0..1e9 (0 = no limit)");
    } else if (strcmp(a, "--help") == 0 || strcmp(a, "-h") == 0) {
      usage(NULL);
      return 0;
    } else if (a[0] == '-' && a[1]) {
      return usage("unknown option");
    } else if (!path) {
      path = a;
    } else {
      return usage("only one scene file");
    }
  }
  if (!path) return usage("no scene given");
  gsl_set_error_handler_off();

  FILE *f = strcmp(path, "-") == 0 ? stdin : fopen(path, "rb");
  if (!f) {
    fprintf(stderr, "tumbler run: cannot open %s: %s\n", path, strerror(errno));
    return 2;
  }
  size_t len = 0;
  char *text = srv_read_stream(f, MAX_SCENE_BYTES, &len);
  if (f != stdin) fclose(f);
  if (!text) {
    fprintf(stderr, "tumbler run: cannot read %s (or larger than %u bytes)\n", path,
            MAX_SCENE_BYTES);
    return 2;
  }
  tm_limits limits = tm_limits_default();
  if (max_seconds >= 0) limits.max_seconds = max_seconds;
  cJSON *problem = NULL;
  cJSON *scene = srv_scene_load(text, len, &limits, NULL, &problem);
  free(text);
  if (!scene) {
    print_problem(problem);
    return 2;
  }
  tm_result res;
  tm_errors errs = {0};
  if (tm_result_init(&res) != TM_OK) {
    cJSON_Delete(scene);
    return 1;
  }
  tm_run_opts opts = {.threads = (int)threads, .limits = limits};
  if (progress_path) opts.progress = progress_write;
  unsigned char *resume = NULL;
  long resumed = 0;
  if (ckpt_path) {
    opts.checkpoint = ckpt_write;
    opts.checkpoint_interval = ckpt_every;
    resume = ckpt_read(ckpt_path, &opts.resume_len);
    opts.resume = resume;
    opts.resumed_steps = &resumed;
  }
  tm_status st = srv_scene_run(scene, &opts, &res, &errs);
  if (resume && resumed)
    fprintf(stderr, "tumbler run: resumed from step %ld of %s\n", resumed, ckpt_path);
  else if (resume)
    fprintf(stderr, "tumbler run: %s is not a checkpoint of this scene; ran from the start\n",
            ckpt_path);
  free(resume);
  if (ckpt_path && (st == TM_OK || st == TM_EINVAL || st == TM_ELIMIT)) remove(ckpt_path);
  cJSON_Delete(scene);
  int rc = 0;
  if (st == TM_EINVAL || st == TM_ELIMIT) {
    /* Found only when the run was set up (dem particles that do not fit the
     * container): still an invalid scene, so 422 and exit 2 as at check. */
    print_problem(srv_problem_from_check(st, &errs));
    rc = 2;
  } else if (st != TM_OK) {
    char *msg = srv_errors_text(st, &errs);
    cJSON *p = srv_problem_new(500, "run-failed", "Run failed", msg);
    if (p) srv_problem_add_errors(p, &errs);
    print_problem(p);
    free(msg);
    rc = 1;
  } else {
    if (art_dir && write_artifacts(art_dir, &res) != 0) rc = 1;
    cJSON *series = srv_result_take_series(res.doc);
    srv_result_publish(res.doc, NULL, series);
    char *out = cJSON_Print(res.doc);
    if (!out || printf("%s\n", out) < 0 || fflush(stdout) != 0) rc = 1;
    free(out);
  }
  tm_errors_free(&errs);
  tm_result_free(&res);
  return rc;
}
