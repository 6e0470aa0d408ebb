openapi: 3.0.3
info:
  title: meniscus daemon API
  version: "1.0.0"
  description: |
    meniscusd runs pore-scale capillarity simulations (phase-field LBM + DEM) as jobs. Every path below is
    served by the daemon's route table; tests/server/openapi_routes.sh fails when the two differ.
    Errors are application/problem+json (RFC 9457); spec errors carry `errors: [{pointer, message}]`.
    Authentication: `Authorization: Bearer TOKEN` (the token file maps token hashes to users). Without a
    token file the daemon serves loopback only, unauthenticated, and every caller is the admin user `local`.
    `/healthz`, `/` and `/static/{path}` need no token.
servers:
  - url: http://127.0.0.1:8470
security:
  - bearer: []
tags:
  - name: jobs
  - name: service
paths:
  /healthz:
    get:
      tags: [service]
      summary: Liveness (no token needed)
      security: []
      responses:
        "200":
          description: Serving
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
        "503":
          description: Shutting down
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Health"}
  /metrics:
    get:
      tags: [service]
      summary: Prometheus text exposition (jobs by state, queue depth, steps/s, MLUPS, HTTP replies by status)
      responses:
        "200":
          description: Metrics
          content:
            text/plain:
              schema: {type: string}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /:
    get:
      tags: [service]
      summary: The web dashboard (clients/web/index.html)
      security: []
      responses:
        "200":
          description: The dashboard page
          content:
            text/html:
              schema: {type: string}
        "404": {$ref: "#/components/responses/NotFound"}
  /static/{path}:
    get:
      tags: [service]
      summary: Dashboard assets from the web directory (no directory traversal; hidden files refused)
      security: []
      parameters:
        - name: path
          in: path
          required: true
          description: Relative path of segments [A-Za-z0-9._-]; "." and ".." segments are refused
          schema: {type: string}
      responses:
        "200":
          description: The file, with a content type from its extension
          content:
            application/octet-stream:
              schema: {type: string, format: binary}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/devices:
    get:
      tags: [service]
      summary: Devices (host, CUDA GPUs with free memory) and workers
      responses:
        "200":
          description: Devices and workers
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Devices"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/scenes:
    get:
      tags: [service]
      summary: Preset job specs (the files of api/examples)
      responses:
        "200":
          description: Presets
          content:
            application/json:
              schema:
                type: object
                properties:
                  scenes:
                    type: array
                    items:
                      type: object
                      properties:
                        name: {type: string, description: file name without .json}
                        title: {type: string}
                        spec: {type: object, description: the job spec}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/scenes/{name}:
    get:
      tags: [service]
      summary: One preset job spec
      parameters:
        - name: name
          in: path
          required: true
          schema: {type: string}
      responses:
        "200":
          description: The job spec
          content:
            application/json:
              schema: {$ref: "#/components/schemas/JobSpec"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/schema:
    get:
      tags: [service]
      summary: The job spec JSON schema (api/schema/job-spec.schema.json)
      responses:
        "200":
          description: JSON Schema
          content:
            application/schema+json:
              schema: {type: object}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/jobs:
    post:
      tags: [jobs]
      summary: Submit a job spec
      description: |
        Returns 201 with Location only once the job folder (spec.json, state.json) is on disk. With an
        Idempotency-Key, a retried submit of the same body returns the same job (200); the same key with a
        different body is 409.
      parameters:
        - name: Idempotency-Key
          in: header
          required: false
          description: 1-128 visible ASCII characters, scoped to the caller
          schema: {type: string, maxLength: 128}
        - name: priority
          in: query
          required: false
          description: -10..10, higher runs first; only admins may use > 0
          schema: {type: integer, minimum: -10, maximum: 10, default: 0}
        - name: dry_run
          in: query
          required: false
          description: |
            1 or true: validate only. Runs every check of a submit that does not depend on the queue (spec,
            stability report, cells quota, placeability) and answers 200 with the plan; nothing is stored.
          schema: {type: string, enum: ["1", "true", "0", "false"], default: "0"}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: "#/components/schemas/JobSpec"}
      responses:
        "201":
          description: Accepted and stored
          headers:
            Location: {schema: {type: string}, description: "/v1/jobs/{id}"}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "200":
          description: Idempotent replay, the job made by the first submit; or, with dry_run, the report (DryRun)
          headers:
            Location: {schema: {type: string}}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "403": {$ref: "#/components/responses/Forbidden"}
        "409": {$ref: "#/components/responses/Conflict"}
        "413": {$ref: "#/components/responses/TooLarge"}
        "415": {$ref: "#/components/responses/Problem"}
        "422": {$ref: "#/components/responses/Unprocessable"}
        "429": {$ref: "#/components/responses/TooMany"}
        "503": {$ref: "#/components/responses/Problem"}
    get:
      tags: [jobs]
      summary: List jobs (newest first), paginated
      parameters:
        - name: state
          in: query
          required: false
          description: comma-separated states to keep
          schema: {type: string, example: "queued,running"}
        - name: owner
          in: query
          required: false
          description: keep one owner's jobs (non-admins only ever see their own)
          schema: {type: string}
        - name: limit
          in: query
          required: false
          schema: {type: integer, minimum: 1, maximum: 500, default: 50}
        - name: cursor
          in: query
          required: false
          description: next_cursor of the previous page
          schema: {type: string}
      responses:
        "200":
          description: A page of jobs
          content:
            application/json:
              schema:
                type: object
                properties:
                  jobs: {type: array, items: {$ref: "#/components/schemas/Job"}}
                  next_cursor: {type: string, nullable: true}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
  /v1/jobs/{id}:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: State, stage, progress, ETA, MLUPS, device, plan and stability report
      responses:
        "200":
          description: The job
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
    delete:
      tags: [jobs]
      summary: Remove a finished job's record and files
      responses:
        "204": {description: Deleted}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/jobs/{id}/cancel:
    parameters:
      - $ref: "#/components/parameters/JobId"
    post:
      tags: [jobs]
      summary: Cancel (a queued job at once, a running one at its next step); recorded data is kept
      responses:
        "200":
          description: Was queued, now cancelled
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "202":
          description: Running; it stops at the next step
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Job"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "409": {$ref: "#/components/responses/Conflict"}
  /v1/jobs/{id}/series:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: The time series so far, incrementally (since), thinned (max_points), long-polled (wait)
      parameters:
        - name: since
          in: query
          required: false
          description: first record number wanted; pass the previous reply's `next`
          schema: {type: integer, minimum: 0, default: 0}
        - name: fields
          in: query
          required: false
          description: comma-separated record fields (seq is always included); per-grain ones only in JSON
          schema: {type: string, example: "time,saturation,suction"}
        - name: format
          in: query
          required: false
          schema: {type: string, enum: [json, csv], default: json}
        - name: max_points
          in: query
          required: false
          description: at most this many records, evenly spaced, first and last included
          schema: {type: integer, minimum: 1}
        - name: wait
          in: query
          required: false
          description: seconds to wait for a record at or after since (long-poll; capped by --max-wait)
          schema: {type: number, minimum: 0}
      responses:
        "200":
          description: Records
          headers:
            X-Next-Seq: {schema: {type: integer}, description: the since of the next call (immediate replies)}
          content:
            application/json:
              schema: {$ref: "#/components/schemas/Series"}
            text/csv:
              schema: {type: string}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/jobs/{id}/events:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: Live stream of state, record, stage and progress events; ends when the job is finished
      description: |
        Server-Sent Events (`event: record|stage|state|progress`, `id:` = record seq, `: heartbeat` comments)
        or NDJSON (one `{"event", "id", "data"}` per line) with `Accept: application/x-ndjson` or
        `format=ndjson`. Resume with `Last-Event-ID` (records after it) or `since` (records from it).
      parameters:
        - name: format
          in: query
          required: false
          schema: {type: string, enum: [sse, ndjson], default: sse}
        - name: since
          in: query
          required: false
          schema: {type: integer, minimum: 0, default: 0}
        - name: Last-Event-ID
          in: header
          required: false
          schema: {type: integer}
      responses:
        "200":
          description: The stream
          content:
            text/event-stream:
              schema: {type: string}
            application/x-ndjson:
              schema: {type: string}
        "400": {$ref: "#/components/responses/BadRequest"}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
  /v1/jobs/{id}/result:
    parameters:
      - $ref: "#/components/parameters/JobId"
    get:
      tags: [jobs]
      summary: The HDF5 results file (single byte ranges supported)
      parameters:
        - name: Range
          in: header
          required: false
          schema: {type: string, example: "bytes=0-1023"}
      responses:
        "200":
          description: The whole file
          content:
            application/x-hdf5:
              schema: {type: string, format: binary}
        "206":
          description: The requested range
          headers:
            Content-Range: {schema: {type: string}}
          content:
            application/x-hdf5:
              schema: {type: string, format: binary}
        "401": {$ref: "#/components/responses/Unauthorized"}
        "404": {$ref: "#/components/responses/NotFound"}
        "416":
          description: The range lies outside the file
          headers:
            Content-Range: {schema: {type: string}, description: "bytes */SIZE"}
          content:
            application/problem+json:
              schema: {$ref: "#/components/schemas/Problem"}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
  parameters:
    JobId:
      name: id
      in: path
      required: true
      description: 16 lowercase hex digits
      schema: {type: string, pattern: "^[0-9a-f]{16}$"}
  responses:
    Problem:
      description: Problem details
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    BadRequest:
      description: Invalid JSON, spec or parameter (errors name the JSON pointers)
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Unauthorized:
      description: No or unknown bearer token
      headers:
        WWW-Authenticate: {schema: {type: string}}
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Forbidden:
      description: Not allowed for this user
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    NotFound:
      description: No such resource (or another user's job)
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Conflict:
      description: Not in a state that allows this
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    TooLarge:
      description: Body larger than --max-body
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    Unprocessable:
      description: The scene cannot run here (stability, memory, no suitable worker, cells quota)
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
    TooMany:
      description: A per-user quota (jobs, GPU hours) is exhausted
      content:
        application/problem+json:
          schema: {$ref: "#/components/schemas/Problem"}
  schemas:
    Problem:
      type: object
      properties:
        type: {type: string}
        title: {type: string}
        status: {type: integer}
        detail: {type: string}
        instance: {type: string}
        code: {type: string, description: "machine-readable reason, e.g. invalid-spec, quota-jobs, body-too-large"}
        errors:
          type: array
          items:
            type: object
            properties:
              pointer: {type: string, description: JSON pointer into the spec}
              message: {type: string}
    JobSpec:
      type: object
      description: Job spec v1 (see /v1/schema and DESIGN 5a); unknown keys are errors
    JobError:
      type: object
      nullable: true
      properties:
        kind: {type: string, description: "validation, divergence, stability, out_of_memory, engine, io, cancelled"}
        message: {type: string}
        pointer: {type: string, nullable: true}
        step: {type: integer, nullable: true}
    Job:
      type: object
      required: [id, state, owner, created_at, progress, stage, eta_s, error]
      properties:
        id: {type: string}
        name: {type: string, nullable: true}
        state: {type: string, enum: [queued, running, succeeded, failed, cancelled]}
        owner: {type: string}
        priority: {type: integer}
        created_at: {type: string, format: date-time}
        started_at: {type: string, format: date-time, nullable: true}
        finished_at: {type: string, format: date-time, nullable: true}
        progress: {type: number, minimum: 0, maximum: 1}
        stage: {type: string, nullable: true}
        stage_index: {type: integer}
        n_stages: {type: integer}
        step: {type: integer}
        eta_s: {type: number, nullable: true}
        mlups: {type: number, nullable: true}
        steps_per_s: {type: number, nullable: true}
        device: {type: string, nullable: true, example: "cuda:0"}
        device_note: {type: string, description: "why the job runs where it does (present only when there is something to say), e.g. a device \"auto\" job that fell back to the CPU"}
        records: {type: integer}
        memory_bytes: {type: integer}
        cells: {type: integer}
        error: {$ref: "#/components/schemas/JobError"}
        backend: {type: string}
        plan: {type: object, nullable: true}
        stability: {type: object, nullable: true}
        lattice: {type: object, nullable: true}
        stages: {type: array, items: {type: object}}
        links: {type: object}
    Series:
      type: object
      properties:
        job: {type: string}
        state: {type: string}
        since: {type: integer}
        next: {type: integer}
        total: {type: integer}
        count: {type: integer}
        records: {type: array, items: {type: object}}
    Health:
      type: object
      properties:
        status: {type: string, enum: [ok, stopping]}
        version: {type: string}
        commit: {type: string}
        uptime_s: {type: number}
        auth: {type: boolean}
        workers: {type: integer}
    Devices:
      type: object
      properties:
        devices: {type: array, items: {type: object}}
        workers: {type: array, items: {type: object}}
