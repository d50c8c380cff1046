/* The route table: method, path pattern ("{}" matches one segment), handler.
 * Handlers parse, check, act and reply; generic checks are in http.c. */
#ifndef SRV_ROUTES_H
#define SRV_ROUTES_H

#include "http.h"

typedef void (*srv_handler)(srv_req *rq, srv_resp *rs);

typedef struct {
  const char *method;
  const char *pattern;
  srv_handler handler;
} srv_route;

extern const srv_route srv_routes[]; /* ends with a NULL method */

/* routes.c: service-level resources. */
void srv_route_root(srv_req *rq, srv_resp *rs);
void srv_route_engines(srv_req *rq, srv_resp *rs);
void srv_route_engine(srv_req *rq, srv_resp *rs);
void srv_route_health(srv_req *rq, srv_resp *rs);
void srv_route_metrics(srv_req *rq, srv_resp *rs);

/* routes_jobs.c: jobs and their outputs. */
void srv_route_jobs_post(srv_req *rq, srv_resp *rs);
void srv_route_jobs_list(srv_req *rq, srv_resp *rs);
void srv_route_job_get(srv_req *rq, srv_resp *rs);
void srv_route_job_delete(srv_req *rq, srv_resp *rs);
void srv_route_job_results(srv_req *rq, srv_resp *rs);
void srv_route_job_series(srv_req *rq, srv_resp *rs);
void srv_route_job_artifact(srv_req *rq, srv_resp *rs);

#endif
