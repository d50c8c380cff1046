/* Entry points of the two subcommands (main.c dispatches). argv[0] is the
 * first argument after the subcommand name. Each returns the exit status. */
#ifndef SRV_CLI_H
#define SRV_CLI_H

int srv_serve_main(int argc, char **argv);
int srv_run_main(int argc, char **argv);
int srv_backup_main(int argc, char **argv);

#endif
