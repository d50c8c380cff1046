/* The web page served by the daemon: GET / for Accept: text/html, the
 * embedded assets (server/web/, compiled in by CMake) and the page's own
 * paths under /ui. The page uses only the public API (via /client.js). */
#ifndef SRV_ROUTES_UI_H
#define SRV_ROUTES_UI_H

#include <stdbool.h>

#include "http.h"

/* True for a request the dispatcher serves without a token: a GET of the
 * page or an asset (they hold no data; the page asks for the token). */
bool srv_ui_public(const srv_req *rq);
/* True when the client asks for HTML rather than JSON (a browser). */
bool srv_ui_wants_html(const srv_req *rq);

/* The page (index.html); the view comes from the path and query. */
void srv_route_ui(srv_req *rq, srv_resp *rs);
/* GET /app.js, /client.js, /style.css, ... (the embedded file by name). */
void srv_route_asset(srv_req *rq, srv_resp *rs);

/* GET /schema/{file}, /schema/engines/{file}: the embedded JSON Schemas. */
void srv_route_schema(srv_req *rq, srv_resp *rs);
/* GET /examples and /examples/{name}: the scenes of schema/examples. */
void srv_route_examples(srv_req *rq, srv_resp *rs);
void srv_route_example(srv_req *rq, srv_resp *rs);

/* plot.c: GET /jobs/{id}/plots/{series}.svg | .png */
void srv_route_job_plot(srv_req *rq, srv_resp *rs);

#endif
