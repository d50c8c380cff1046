/* Studies and sweeps as parent jobs whose children are ordinary jobs. The
 * numerics stay in libtumbler (tumbler/study.h): this module only spawns the
 * children a study asks for, hands their stored results back to it, and
 * stores the parent's result. A parent holds no worker while its children
 * run: it is started by a worker like any job (srv_children_start), and
 * advanced by every child that ends (srv_children_job_ended). After a
 * restart a study is rebuilt by replaying its stored children in index
 * order, so it asks for the same children and gives the same answer.
 * Thread-safe (one mutex over the studies in progress). */
#ifndef SRV_CHILDREN_H
#define SRV_CHILDREN_H

#include <cjson/cJSON.h>
#include <stdbool.h>
#include <stdint.h>

#include "store.h"

typedef struct srv_children srv_children;
struct srv_jobs;

/* NULL on allocation failure. */
srv_children *srv_children_create(srv_store *store, struct srv_jobs *jobs);
void srv_children_destroy(srv_children *c);

/* A worker has started job seq (running) whose body is a study: builds the
 * study (replaying children that exist) and spawns its next batch, or
 * stores its result when nothing is left to run. Returns at once. */
void srv_children_start(srv_children *c, int64_t seq, const cJSON *body);
/* Job seq has reached an end state: if it is a child, its study advances. */
void srv_children_job_ended(srv_children *c, int64_t seq);
/* Parent seq has been dismissed: forgets its study and dismisses its
 * unfinished children (all of them with `all`), cancelling queued and
 * running ones. Returns the number dismissed, -1 on a storage error. */
long srv_children_dismiss(srv_children *c, int64_t seq, bool all);

#endif
