openapi: 3.1.0
info:
  title: Tumbler
  version: 0.1.0
  summary: Simulations of granular mixing in slowly rotated containers, over HTTP/JSON.
  description: |
    `tumbler serve` runs simulations of granular mixing in slowly rotated
    containers (tumblers, drum mixers, kilns) as jobs. Resources follow OGC API –
    Processes where it fits: submit a scene to `POST /jobs`, poll `GET /jobs/{id}`,
    fetch `GET /jobs/{id}/results`, series (JSON or CSV) and artifacts (PNG
    snapshots), list and filter past jobs, cancel with `DELETE`.

    * Every error is `application/problem+json` (RFC 9457) with `type`, `title`,
      `status`, `detail`; a 422 adds `errors: [{pointer, detail}]`, one item per
      invalid field, named by JSON pointer (RFC 6901).
    * An unknown route answers 404; a known route with a wrong method answers 405
      with an `Allow` header listing the methods it accepts.
    * With `--token-file`, every route but `GET /health` needs
      `Authorization: Bearer TOKEN`; otherwise the answer is 401 with
      `WWW-Authenticate: Bearer`. Without it, no token is needed.
    * With `--cors-origin ORIGIN`, responses to requests from that origin carry
      `Access-Control-Allow-Origin`, and `OPTIONS` preflights answer 204.
    * A 201 is sent only after the job is committed to the SQLite store; a job
      left running by a dead process runs again on restart (`attempts` counts).
    * The scene document is described in full by `scene.schema.json` (JSON Schema
      2020-12) beside this file; the result by `result.schema.json`.
servers:
  - url: http://127.0.0.1:8080
    description: the default listen address of `tumbler serve`
security:
  - bearerAuth: []
  - {}
tags:
  - name: discovery
  - name: jobs
  - name: operations
paths:
  /:
    get:
      tags: [discovery]
      operationId: getLanding
      summary: Landing page with links to the other resources
      description: |
        With `Accept: text/html` (a browser) the answer is the web page, which
        needs no token (it holds no data and asks for the token itself); JSON
        clients get the links document.
      responses:
        "200":
          description: Links, or the web page for Accept text/html
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Landing"}
            text/html:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /engines:
    get:
      tags: [discovery]
      operationId: listEngines
      summary: The simulation engines and what each accepts
      responses:
        "200":
          description: Engines
          content:
            application/json:
              schema: {$ref: "#/components/schemas/EngineList"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /engines/{name}:
    get:
      tags: [discovery]
      operationId: getEngine
      summary: One engine - its outputs, containers, defaults and limits
      parameters:
        - name: name
          in: path
          required: true
          schema: {type: string, examples: [geometric]}
      responses:
        "200":
          description: The engine's description
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Engine"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /jobs:
    post:
      tags: [jobs]
      operationId: submitJob
      summary: Submit a scene as a job
      description: |
        Validates the scene (schema, engine rules, cost against the configured
        limits), stores it and queues it. The 201 is sent only after the job is
        committed. With `Idempotency-Key`, a retry with the same key and the same
        body returns the existing job (200) instead of creating a second one; the
        same key with a different body is refused.

        A study body `{"study": KIND, "scene": {...}, ...}` (study.schema.json:
        optimum, work_precision, boundary_layer_fit, precession) and a scene with a `sweep`
        block create a parent job whose children are ordinary jobs (listed by
        `GET /jobs?parent=ID`, filtered and sorted like any job); the parent's
        progress is the share of its children done, its result holds the
        analysis (`study` or `sweep`), its summary the optimum
        (`optimum_value`, `optimum_<metric>`) and for a fill sweep `core_onset`.
        A restart finishes a study with the same answer.
      parameters:
        - $ref: "#/components/parameters/IdempotencyKey"
      requestBody:
        required: true
        content:
          application/json:
            schema:
              oneOf:
                - {$ref: "#/components/schemas/Scene"}
                - {$ref: "#/components/schemas/Study"}
            examples:
              optimum:
                summary: The fill level of the best efficiency in the Table 1 triangle
                value:
                  study: optimum
                  scene:
                    engine: geometric
                    container: {shape: regular_polygon, sides: 3, radius: 0.1}
                    rotation: {revolutions: 10}
                    material: {dynamic_angle: 60, static_angle: 52}
                    outputs: [efficiency]
                  replicates: 4
              work_precision:
                summary: Error of the efficiency against run time over a ladder of grids
                value:
                  study: work_precision
                  scene:
                    engine: geometric
                    container: {shape: regular_polygon, sides: 3, radius: 0.1}
                    fill: {level: 0.3}
                    material: {dynamic_angle: 60, static_angle: 52}
                    outputs: [efficiency]
                  target_error: 0.01
              boundary_layer_fit:
                summary: The boundary layer that explains measured core areas
                value:
                  study: boundary_layer_fit
                  scene:
                    engine: geometric
                    container: {shape: regular_polygon, sides: 4, radius: 0.1}
                    material: {dynamic_angle: 60, static_angle: 52}
                    outputs: [core]
                  particle_diameter: 0.001
                  data: [{fill: 0.7, core_fraction: 0.0511}, {fill: 0.9, core_fraction: 0.3795}]
              precession:
                summary: Core precession per revolution, two frictions and three fill levels (dem)
                value:
                  study: precession
                  scene:
                    engine: dem
                    species: [{radius: 0.0005, density: 2500, youngs_modulus: 1e5, friction: 0.5, count: 1000}]
                    container: {shape: slab, radius: 0.015, length: 0.0022}
                    fill: {method: lattice}
                    rotation: {rpm: 40, revolutions: 3}
                    dem: {contact_steps: 16, series_points: 45}
                    outputs: [core, interface_angle]
                  counts: [930, 1100, 1220]
                  materials: [{name: low friction, set: {/species/0/friction: 0.1}}, {name: high friction, set: {/species/0/friction: 0.8}}]
                  fit_from: 1
              circle:
                summary: A circular drum 30 % full, 5 revolutions
                value:
                  engine: geometric
                  label: circle 30 %
                  container: {shape: circle, radius: 0.1}
                  fill: {level: 0.3}
                  material: {dynamic_angle: 60, static_angle: 52}
                  rotation: {direction: cw, revolutions: 5}
                  resolution: {cells: 128}
                  initial: {layout: side_by_side}
                  outputs: [interface, efficiency, snapshots]
                  seed: 1
      responses:
        "201":
          description: Job created and committed
          headers:
            Location:
              description: /jobs/{id} of the new job
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StatusInfo"}
        "200":
          description: An idempotent retry - the job created earlier with this Idempotency-Key
          headers:
            Location:
              description: /jobs/{id} of the existing job
              schema: {type: string}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StatusInfo"}
        "400": {$ref: "#/components/responses/MalformedJson"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "413": {$ref: "#/components/responses/PayloadTooLarge"}
        "415": {$ref: "#/components/responses/UnsupportedMediaType"}
        "422": {$ref: "#/components/responses/InvalidScene"}
        "429": {$ref: "#/components/responses/QueueFull"}
        "503": {$ref: "#/components/responses/QueueFull"}
    get:
      tags: [jobs]
      operationId: listJobs
      summary: List, filter, sort and page past and current jobs
      description: |
        Filters combine with AND. Besides the metrics listed, every summary
        metric `M` of the result can be filtered with `M_min` / `M_max` and
        sorted with `sort=M` / `sort=-M`. Paging is by opaque cursor: follow
        `next` until it is null; a walk neither skips nor repeats a job, also
        while new jobs arrive. An unknown or malformed parameter is a 400 that
        names it.
      parameters:
        - name: state
          in: query
          schema: {$ref: "#/components/schemas/JobState"}
        - name: engine
          in: query
          schema: {type: string}
        - name: shape
          in: query
          description: Container shape - circle, regular_polygon, polygon, cylinder, double_cone, v_blender, sphere, slab, or a regular polygon (2-D section or 3-D polygonal drum) by its number of sides (triangle, square, pentagon, hexagon).
          schema: {type: string, examples: [triangle]}
        - name: fill_min
          in: query
          description: Lowest fill level (height fraction), inclusive
          schema: {type: number, minimum: 0, maximum: 1}
        - name: fill_max
          in: query
          description: Highest fill level (height fraction), inclusive
          schema: {type: number, minimum: 0, maximum: 1}
        - name: created_after
          in: query
          schema: {type: string, format: date-time}
        - name: created_before
          in: query
          schema: {type: string, format: date-time}
        - name: label
          in: query
          description: Exact label
          schema: {type: string}
        - name: parent
          in: query
          description: The children of a study or sweep (its id), or `none` for the jobs that are no study's child
          schema: {type: string}
        - name: kind
          in: query
          description: Studies of one kind (sweep, optimum, work_precision, boundary_layer_fit, precession)
          schema: {type: string}
        - name: efficiency_min
          in: query
          schema: {type: number}
        - name: efficiency_max
          in: query
          schema: {type: number}
        - name: rate_per_rev_min
          in: query
          schema: {type: number}
        - name: rate_per_rev_max
          in: query
          schema: {type: number}
        - name: core_fraction_min
          in: query
          schema: {type: number}
        - name: core_fraction_max
          in: query
          schema: {type: number}
        - name: sort
          in: query
          description: created, -created (default, newest first), or a summary metric with an optional leading '-' for descending (efficiency, -efficiency, ...)
          schema: {type: string, default: -created, examples: [-efficiency]}
        - name: limit
          in: query
          schema: {type: integer, minimum: 1, maximum: 1000, default: 50}
        - name: cursor
          in: query
          description: Opaque; taken from a previous response's `next`
          schema: {type: string}
      responses:
        "200":
          description: One page of jobs
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobList"}
        "400": {$ref: "#/components/responses/BadParameter"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJob
      summary: Status of a job
      responses:
        "200":
          description: Status info
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StatusInfo"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      tags: [jobs]
      operationId: dismissJob
      summary: Cancel or dismiss a job
      description: |
        An accepted job is dismissed at once; a running job is stopped between engine steps and dismissed within a second.
        A study or sweep (a parent): its unfinished children are dismissed with it; its finished children are kept
        (they are results of their own, still listed by `GET /jobs?parent=ID`) unless `children=dismiss`.
      parameters:
        - name: children
          in: query
          description: What happens to a parent's finished children
          schema: {type: string, enum: [keep, dismiss], default: keep}
      responses:
        "200":
          description: Status info after the dismissal
          content:
            application/json:
              schema: {$ref: "#/components/schemas/StatusInfo"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "404": {$ref: "#/components/responses/NotFound"}
  /jobs/{id}/results:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getResults
      summary: The result document of a finished job
      responses:
        "200":
          description: Result
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Result"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotFinished"}
  /jobs/{id}/series/{name}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: name
        in: path
        required: true
        description: A series of the result (interface, efficiency, ...)
        schema: {type: string, examples: [interface]}
      - name: format
        in: query
        description: csv for text/csv (same as Accept text/csv)
        schema: {type: string, enum: [json, csv]}
    get:
      tags: [jobs]
      operationId: getSeries
      summary: One series of a result, as JSON or CSV
      responses:
        "200":
          description: The series
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Series"}
            text/csv:
              schema:
                type: string
                description: Header line of the x label and the series name (`revolutions,interface`), then one line `x,y` per point
                examples: ["revolutions,interface\n0,0.02\n1,0.31\n"]
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotFinished"}
  /jobs/{id}/artifacts/{name}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: name
        in: path
        required: true
        schema: {type: string, examples: [snapshot-rev2.png]}
    get:
      tags: [jobs]
      operationId: getArtifact
      summary: A binary output of a result (PNG snapshot, VTK file)
      responses:
        "200":
          description: The artifact with its media type
          content:
            image/png:
              schema: {type: string, contentMediaType: image/png}
            application/octet-stream:
              schema: {type: string, contentMediaType: application/octet-stream}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /jobs/{id}/events:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      operationId: getJobEvents
      summary: Live events of a job (Server-Sent Events)
      description: |
        A `text/event-stream` (`curl -N`). The first event is `status` with the
        job's status info; then, as they happen, `status` ({status, progress}:
        running, accepted again after a drain, and the terminal successful,
        failed or dismissed), `progress` ({progress} 0-100, every report of
        the engine) and `point` ({series, x, y}: a sweep's metric at one value
        as each run finishes). Each event has an `id` (1, 2, ... per stream).
        The stream ends after a terminal status; for a finished job it is the
        status alone. Idle streams carry a comment line every few seconds.
        Each watcher has a bounded buffer (64 KiB): a client that stops
        reading is disconnected, never waited for; it reconnects and gets the
        current status first. Browsers that must send a token read the stream
        with fetch (client.js `jobEvents`), as EventSource cannot send headers.
      responses:
        "200":
          description: The event stream
          content:
            text/event-stream:
              schema:
                type: string
                examples: ["retry: 2000\n\nevent: status\nid: 1\ndata: {\"id\":\"…\",\"status\":\"running\",…}\n\nevent: point\nid: 2\ndata: {\"series\":\"efficiency\",\"x\":0.25,\"y\":0.75}\n\n"]
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /jobs/{id}/plots/{plot}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: plot
        in: path
        required: true
        description: |
          `NAME.svg` or `NAME.png`, NAME a series of the result (interface,
          centroid, lacey, kinetic_energy, ...) or, for a sweep, `sweep` (also
          its metric name, e.g. `efficiency`). Interface plots carry the
          fitted exponential of the summary; a series NAME_model is drawn
          dashed over NAME; sweeps mark the optimum and the core onset.
        schema: {type: string, examples: [interface.svg, sweep.png]}
      - name: width
        in: query
        schema: {type: integer, minimum: 240, maximum: 2400, default: 720}
      - name: height
        in: query
        schema: {type: integer, minimum: 160, maximum: 1600, default: 440}
      - name: compare
        in: query
        description: Comma-separated ids of up to 8 other jobs whose same plot is overlaid
        schema: {type: string}
    get:
      tags: [jobs]
      operationId: getPlot
      summary: A plot of a finished job drawn by the server (axes, units, labels)
      responses:
        "200":
          description: The plot (the PNG is the SVG rendered by librsvg)
          content:
            image/svg+xml:
              schema: {type: string}
            image/png:
              schema: {type: string, contentMediaType: image/png}
        "400": {$ref: "#/components/responses/BadParameter"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/NotFinished"}
  /schema/{file}:
    parameters:
      - name: file
        in: path
        required: true
        schema: {type: string, examples: [scene.schema.json]}
    get:
      tags: [discovery]
      operationId: getSchema
      summary: A JSON Schema the daemon validates with (also /schema/engines/{file})
      responses:
        "200":
          description: The schema
          content:
            application/schema+json:
              schema: {type: object}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /schema/engines/{file}:
    parameters:
      - name: file
        in: path
        required: true
        schema: {type: string, examples: [geometric.schema.json]}
    get:
      tags: [discovery]
      operationId: getEngineSchema
      summary: An engine's part of the scene schema (the `schema` of /engines/{name})
      responses:
        "200":
          description: The schema
          content:
            application/schema+json:
              schema: {type: object}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /examples:
    get:
      tags: [discovery]
      operationId: listExamples
      summary: Ready-to-submit scenes (schema/examples)
      responses:
        "200":
          description: name, engine, label and href of each example
          content:
            application/json:
              schema:
                type: object
                required: [examples]
                properties:
                  examples:
                    type: array
                    items:
                      type: object
                      required: [name, engine, label, href]
                      properties:
                        name: {type: string}
                        engine: {type: string}
                        label: {type: string}
                        href: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /examples/{name}:
    parameters:
      - name: name
        in: path
        required: true
        schema: {type: string, examples: [geometric-fill-sweep]}
    get:
      tags: [discovery]
      operationId: getExample
      summary: One example scene, ready for POST /jobs
      responses:
        "200":
          description: The scene
          content:
            application/json:
              schema: {type: object}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /client.js:
    get:
      tags: [discovery]
      operationId: getClient
      summary: ES module client of this API (one method per operationId; no token needed)
      security: []
      responses:
        "200":
          description: JavaScript module
          content:
            text/javascript:
              schema: {type: string}
  /ui/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
      - name: embed
        in: query
        description: 1 hides the page chrome, for an iframe on another site
        schema: {type: string, enum: ["1"]}
    get:
      tags: [discovery]
      operationId: getJobPage
      summary: The web page's view of one job (also /ui/jobs, /ui/submit, /ui/compare)
      security: []
      responses:
        "200":
          description: The page (HTML)
          content:
            text/html:
              schema: {type: string}
  /health:
    get:
      tags: [operations]
      operationId: getHealth
      summary: Liveness and load; never needs a token
      security: []
      responses:
        "200":
          description: The daemon is up
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "503":
          description: Storage is failing (a corrupt database, or writes that cannot be committed, e.g. a full disk); a problem document whose `detail` and `storage` say why, with queue_depth, busy_workers and workers besides
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
  /metrics:
    get:
      tags: [operations]
      operationId: getMetrics
      summary: Prometheus text exposition
      description: tumbler_jobs{state=...}, tumbler_job_duration_seconds (histogram), tumbler_http_requests_total{code=...}.
      responses:
        "200":
          description: Metrics
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
components:
  securitySchemes:
    bearerAuth:
      type: http
      scheme: bearer
      description: Only when the daemon runs with --token-file.
  parameters:
    JobId:
      name: id
      in: path
      required: true
      schema: {type: string}
    IdempotencyKey:
      name: Idempotency-Key
      in: header
      required: false
      description: A client-chosen key (up to 255 characters); a retry with the same key and body returns the same job.
      schema: {type: string, minLength: 1, maxLength: 255}
  headers:
    RetryAfter:
      description: Seconds to wait before submitting again
      schema: {type: integer, minimum: 1}
  responses:
    MalformedJson:
      description: The body is not JSON; detail gives the byte offset of the fault
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    BadParameter:
      description: A query parameter is unknown or malformed; detail names it
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Unauthorized:
      description: Authentication is on and the bearer token is missing or wrong
      headers:
        WWW-Authenticate:
          schema: {type: string, examples: ['Bearer realm="tumbler"']}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotFound:
      description: No such job, engine, series, artifact or route
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotFinished:
      description: The job has not finished successfully (yet), so it has no results
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Forbidden:
      description: The bearer token's scope (read, submit) does not allow this method
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    PayloadTooLarge:
      description: The body is larger than --max-body
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    UnsupportedMediaType:
      description: The body is not application/json
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    InvalidScene:
      description: The scene is invalid (one item in `errors` per invalid field), its cost exceeds a configured limit (detail names the limit), or the Idempotency-Key was used before with a different body
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/ValidationProblem"}
    QueueFull:
      description: The queue holds --max-queue accepted jobs; retry later
      headers:
        Retry-After: {$ref: "#/components/headers/RetryAfter"}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      description: RFC 9457 problem details
      required: [type, title, status, detail]
      properties:
        type: {type: string, description: A URI reference naming the problem type}
        title: {type: string}
        status: {type: integer, minimum: 400, maximum: 599}
        detail: {type: string}
        instance: {type: string}
        offset: {type: integer, minimum: 0, description: Byte offset of a JSON syntax error}
    ValidationProblem:
      description: A problem whose `errors` lists every invalid field (invalid scene, cost over a limit); a reused Idempotency-Key has no field list.
      allOf:
        - $ref: "#/components/schemas/Problem"
        - type: object
          properties:
            errors:
              type: array
              minItems: 1
              items:
                type: object
                required: [pointer, detail]
                properties:
                  pointer:
                    type: string
                    description: 'JSON pointer of the field at fault ("" for the whole document)'
                  detail:
                    type: string
                    description: What is wrong and what would be accepted
    Link:
      type: object
      required: [href]
      properties:
        href: {type: string}
        rel: {type: string}
        type: {type: string}
        title: {type: string}
    Landing:
      type: object
      required: [links]
      properties:
        title: {type: string}
        version: {type: string}
        links:
          type: array
          items: {$ref: "#/components/schemas/Link"}
    Engine:
      type: object
      required: [name]
      description: What the engine accepts (its part of the scene schema, outputs, defaults, limits)
      properties:
        name: {type: string}
        title: {type: string}
      additionalProperties: true
    EngineList:
      type: object
      required: [engines]
      properties:
        engines:
          type: array
          items: {$ref: "#/components/schemas/Engine"}
        links:
          type: array
          items: {$ref: "#/components/schemas/Link"}
    JobState:
      type: string
      enum: [accepted, running, successful, failed, dismissed]
    Timestamp:
      description: RFC 3339 date-time, or null while it has not happened
      oneOf:
        - {type: string, format: date-time}
        - {type: "null"}
    StatusInfo:
      type: object
      required: [jobID, id, status, engine, progress, created, started, finished, attempts, links]
      properties:
        jobID: {type: string}
        id: {type: string, description: Same as jobID}
        status: {$ref: "#/components/schemas/JobState"}
        engine: {type: string}
        label: {type: [string, "null"]}
        progress: {type: number, minimum: 0, maximum: 100}
        created: {type: string, format: date-time}
        started: {$ref: "#/components/schemas/Timestamp"}
        finished: {$ref: "#/components/schemas/Timestamp"}
        attempts: {type: integer, minimum: 0, description: Runs started; 2 after a crash and a re-run}
        message: {type: [string, "null"]}
        parent: {type: [string, "null"], description: The id of the study or sweep this job is a child of}
        child_index: {type: integer, minimum: 0, description: Position among its parent's children}
        kind: {type: string, description: 'Study kind of a parent: sweep, optimum, work_precision, boundary_layer_fit, precession'}
        links:
          type: array
          items: {$ref: "#/components/schemas/Link"}
    JobList:
      type: object
      required: [jobs, next, count]
      properties:
        jobs:
          type: array
          items: {$ref: "#/components/schemas/StatusInfo"}
        next:
          description: The next page (/jobs?...cursor=...), null on the last page
          type: [string, "null"]
        count: {type: integer, minimum: 0}
    Scene:
      type: object
      description: A scene as described by scene.schema.json (JSON Schema 2020-12) beside this file; the server validates against that schema and the engine's own rules.
      required: [engine]
      properties:
        engine: {type: string, examples: [geometric, drum3d, dem, hybrid]}
        label: {type: string}
        container: {type: object}
        fill: {type: object}
        rotation: {type: object}
        material: {type: object}
        initial: {type: object}
        resolution: {type: object}
        outputs:
          type: array
          items: {type: string}
        seed: {type: integer}
        sweep: {type: object}
      additionalProperties: true
    Study:
      type: object
      description: A study body as described by study.schema.json beside this file.
      required: [study, scene]
      properties:
        study: {type: string, enum: [optimum, work_precision, boundary_layer_fit, precession]}
        label: {type: string}
        scene: {$ref: "#/components/schemas/Scene"}
      additionalProperties: true
    Series:
      type: object
      required: [name, x, y, points]
      properties:
        name: {type: string}
        x: {type: string, description: 'Label of the x axis (revolutions, ...)'}
        y: {type: string}
        points:
          type: array
          items:
            type: array
            prefixItems: [{type: number}, {type: number}]
            minItems: 2
            maxItems: 2
    Result:
      type: object
      description: The result document (DESIGN.md "Result"; result.schema.json). Key names are a contract.
      required: [job, engine, status]
      properties:
        job: {type: string}
        engine: {type: string}
        status: {$ref: "#/components/schemas/JobState"}
        label: {type: [string, "null"]}
        fill:
          type: object
          properties:
            level: {type: number}
            mass_fraction: {type: number}
        summary:
          type: object
          properties:
            efficiency: {type: number}
            rate_per_rev: {type: number}
            core_fraction: {type: number}
            interface_final: {type: number}
            fit: {type: object}
          additionalProperties: true
        series:
          type: object
          additionalProperties:
            type: object
            properties:
              x: {type: string}
              y: {type: string}
              points:
                type: array
                items: {type: array, items: {type: number}}
        sweep: {type: object}
        cost:
          type: object
          properties:
            wall_seconds: {type: number}
            cpu_seconds: {type: number}
            cells: {type: number}
            steps: {type: number}
        error: {type: object}
        artifacts:
          type: array
          items:
            type: object
            required: [name, type, href]
            properties:
              name: {type: string}
              type: {type: string}
              href: {type: string}
      additionalProperties: true
    Health:
      type: object
      required: [status, queue_depth, busy_workers, workers]
      properties:
        status: {type: string, enum: [ok, draining]}
        storage: {type: string, description: "ok, or why storage is failing"}
        slow_requests_dropped: {type: integer, minimum: 0, description: "connections dropped for missing --request-timeout"}
        queue_depth: {type: integer, minimum: 0}
        busy_workers: {type: integer, minimum: 0}
        workers: {type: integer, minimum: 1}
        executor: {type: string, enum: [local, slurm], description: "where jobs run (serve --executor)"}
        slurm:
          type: object
          description: "with --executor slurm: the cluster as the daemon last saw it"
          properties:
            partition: {type: string}
            shared_dir: {type: string}
            jobs:
              type: object
              description: "this daemon's jobs on the cluster, by Slurm state"
              properties:
                pending: {type: integer, minimum: 0}
                running: {type: integer, minimum: 0}
                completing: {type: integer, minimum: 0}
                requeued: {type: integer, minimum: 0}
                other: {type: integer, minimum: 0}
                submitting: {type: integer, minimum: 0}
            sbatch_calls: {type: integer, minimum: 0}
            submitted: {type: integer, minimum: 0, description: "jobs handed to Slurm (array tasks' jobs one each)"}
            imported: {type: integer, minimum: 0}
            failed: {type: integer, minimum: 0}
            requeues_seen: {type: integer, minimum: 0}
            reattached: {type: integer, minimum: 0, description: "jobs found on the cluster at a restart"}
            found_after_restart: {type: integer, minimum: 0, description: "submissions found by name after a death between sbatch and its record"}
            import_lag_last_s: {type: number, minimum: 0}
            import_lag_mean_s: {type: number, minimum: 0}
            import_lag_max_s: {type: number, minimum: 0}
            last_poll_age_s: {type: number}
            controller: {type: string, description: "ok, or why squeue failed"}
