/* `tumbler backup --db FILE OUT`: a consistent copy of a (possibly live)
 * database through SQLite's online backup API; the daemon keeps serving and
 * committing meanwhile. Restore = stop the daemon, put OUT in place of FILE
 * (removing FILE-wal and FILE-shm), start it (README "Backups"). */
#include <stdio.h>
#include <string.h>

#include "cli.h"
#include "store.h"

int srv_backup_main(int argc, char **argv) {
  const char *db = NULL, *out = NULL;
  for (int i = 0; i < argc; i++) {
    if (strcmp(argv[i], "--db") == 0 && i + 1 < argc)
      db = argv[++i];
    else if (strncmp(argv[i], "--db=", 5) == 0)
      db = argv[i] + 5;
    else if (argv[i][0] == '-' && argv[i][1]) {
      fprintf(stderr, "usage: tumbler backup --db FILE OUT\n");
      return strcmp(argv[i], "--help") == 0 ? 0 : 2;
    } else if (!out)
      out = argv[i];
    else {
      fprintf(stderr, "tumbler backup: one output file only\n");
      return 2;
    }
  }
  if (!db || !out) {
    fprintf(stderr, "usage: tumbler backup --db FILE OUT\n");
    return 2;
  }
  char err[1400];
  if (srv_store_backup(db, out, err, sizeof err) != 0) {
    fprintf(stderr, "tumbler backup: %s\n", err);
    return 1;
  }
  fprintf(stderr, "tumbler backup: %s -> %s (integrity_check ok)\n", db, out);
  return 0;
}
