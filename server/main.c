/* tumbler: one binary, two subcommands. `tumbler serve` runs the daemon
 * (serve.c), `tumbler run SCENE.json` runs one scene without it (run_cli.c). */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "tumbler/engine.h"

static int usage(FILE *f) {
  fprintf(f,
          "usage: tumbler serve [--listen ADDR:PORT] [--db PATH] [--workers N] ... (--help)\n"
          "       tumbler run SCENE.json|- [--threads N] [--artifacts DIR] [--max-seconds S] ...\n"
          "       tumbler backup --db FILE OUT\n"
          "       tumbler --version\n");
  return f == stderr ? 2 : 0;
}

int main(int argc, char **argv) {
  if (argc < 2) return usage(stderr);
  const char *cmd = argv[1];
  if (strcmp(cmd, "serve") == 0) return srv_serve_main(argc - 2, argv + 2);
  if (strcmp(cmd, "run") == 0) return srv_run_main(argc - 2, argv + 2);
  if (strcmp(cmd, "backup") == 0) return srv_backup_main(argc - 2, argv + 2);
  if (strcmp(cmd, "--version") == 0 || strcmp(cmd, "version") == 0) {
    printf("tumbler %s\n", tm_version());
    return 0;
  }
  if (strcmp(cmd, "--help") == 0 || strcmp(cmd, "-h") == 0 || strcmp(cmd, "help") == 0)
    return usage(stdout);
  fprintf(stderr, "tumbler: unknown command '%s'\n", cmd);
  return usage(stderr);
}
