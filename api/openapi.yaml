openapi: 3.0.3
info:
  title: msm job service
  version: 0.1.0
  description: |
    Physically calibrated mass-spring models as a job service. Post a job (the
    format of `api/job-format.md`), follow its events over server-sent events,
    read its result. Units: lengths a0, spring constants k0, moduli k0/a0.
    Every error is `{"error": {"code", "message", "field"?, ...}}`.
    When the server has a token (`--token` or `MSM_TOKEN`), every endpoint but
    /health and /metrics needs `Authorization: Bearer <token>` (docs/security.md).
security:
  - bearer: []
paths:
  /jobs:
    post:
      summary: Submit a job
      description: |
        Validated and checked against the size limits before it is accepted; an
        accepted job is on disk before the response is sent. With an
        `Idempotency-Key` header, a repeated key returns the first job's 202 body
        (with `Idempotent-Replayed: true`) instead of a new job; the same key with
        a different body is refused with 422 `idempotency_key_reused`.
      parameters:
        - {name: Idempotency-Key, in: header, required: false, description: 1 to 255 visible ASCII characters, schema: {type: string, maxLength: 255}}
      requestBody:
        required: true
        content:
          application/json:
            schema: {$ref: '#/components/schemas/Job'}
            examples:
              bar: {externalValue: examples/bar-s18.json}
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '202':
          description: Accepted and queued.
          headers:
            Location: {schema: {type: string}, description: '/jobs/{id}'}
            Idempotent-Replayed: {schema: {type: string, enum: ['true']}, description: present when a repeated Idempotency-Key returned the first job}
          content:
            application/json:
              schema: {$ref: '#/components/schemas/Accepted'}
        '400': {description: Not JSON or not UTF-8 (code malformed_job or bad_request), content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        '408': {description: 'The body did not arrive within the request timeout (code request_timeout); nothing was stored', content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        '413': {description: Body over the size limit (code body_too_large), content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        '415':
          description: 'The body is not sent as Content-Type: application/json (code unsupported_media_type, field content-type); a charset other than utf-8 counts as not JSON'
          headers:
            Accept-Post: {schema: {type: string}, description: application/json}
          content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}
        '422': {description: 'Well-formed but invalid (code invalid_job, `field` names the dotted path), over a size limit (code job_too_big, with `estimate` and `limit`), or an Idempotency-Key reused with another body (code idempotency_key_reused)', content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        '503':
          description: Queue full (code queue_full) or shutting down (code shutting_down).
          headers:
            Retry-After: {schema: {type: integer}, description: seconds}
          content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}
    get:
      summary: List jobs, newest first
      parameters:
        - {name: status, in: query, description: 'one status or several, comma-separated (queued, running, succeeded, failed, canceled), e.g. `succeeded,failed`', schema: {type: string}}
        - {name: name_prefix, in: query, description: jobs whose name starts with this, schema: {type: string}}
        - {name: created_after, in: query, description: 'created at or after this RFC 3339 UTC time, e.g. 2026-01-31T12:00:00Z', schema: {type: string, format: date-time}}
        - {name: created_before, in: query, description: created before this RFC 3339 UTC time, schema: {type: string, format: date-time}}
        - {name: limit, in: query, schema: {type: integer, minimum: 1, maximum: 500, default: 50}}
        - {name: after, in: query, description: id of the last job of the previous page, schema: {type: string}}
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '200':
          description: A page of jobs (without results); `total` counts the whole filtered set; `next` is the cursor of the next page or null.
          content:
            application/json:
              schema:
                type: object
                required: [jobs, total, next]
                properties:
                  jobs: {type: array, items: {$ref: '#/components/schemas/JobView'}}
                  total: {type: integer}
                  next: {type: string, nullable: true}
        '400': {description: Bad query, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
  /jobs/{id}:
    get:
      summary: A job, with its result once it succeeded
      parameters: [{$ref: '#/components/parameters/Id'}]
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '200': {description: The job, content: {application/json: {schema: {$ref: '#/components/schemas/JobView'}}}}
        '404': {description: Unknown id, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
    delete:
      summary: Delete a finished job with its events and artifacts
      parameters: [{$ref: '#/components/parameters/Id'}]
      responses:
        '204': {description: Deleted}
        '404': {description: Unknown id, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
        '409': {description: 'The job is queued or running (code job_not_finished); cancel it first', content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
  /jobs/{id}/events:
    get:
      summary: The job's events as server-sent events
      description: |
        Events `status` ({status, attempt?, reason?}), `progress` ({stage,
        stage_fraction, fraction (overall), eta_seconds (null until there is a
        pace), iteration?, residual?, ...}, a few per second at most), `scene`
        ({index, result}), then `result` (the whole result) or `error` ({error}),
        and last exactly one terminal `status` event (succeeded, failed or
        canceled); the stream ends after it. Every event has an increasing `id`;
        with a `Last-Event-ID` header exactly the events after it are sent. A
        finished job's whole log is replayed. Idle streams get keep-alive
        comments. A stream of a job requeued by a shutdown ends after its
        `status` {status: queued} event; reconnect with Last-Event-ID.
      parameters:
        - {$ref: '#/components/parameters/Id'}
        - {name: Last-Event-ID, in: header, schema: {type: integer}}
        - {name: token, in: query, description: 'the bearer token, for EventSource clients that cannot set headers (this endpoint only)', schema: {type: string}}
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '200': {description: Event stream, content: {text/event-stream: {schema: {type: string}}}}
        '404': {description: Unknown id, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
  /jobs/{id}/cancel:
    post:
      summary: Cancel a job
      description: A queued job ends at once; a running one stops within about a second, and a job whose cancel was accepted (202) always ends `canceled`, even if a shutdown or its timeout comes too.
      parameters: [{$ref: '#/components/parameters/Id'}]
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '202': {description: Canceled or cancel requested, content: {application/json: {schema: {type: object}}}}
        '409': {description: The job already succeeded or failed, content: {application/json: {schema: {type: object}}}}
        '404': {description: Unknown id, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
  /jobs/{id}/artifacts/{name}:
    get:
      summary: A file a scene wrote (VTK, LAMMPS data, JSON, CSV, SVG)
      parameters:
        - {$ref: '#/components/parameters/Id'}
        - {name: name, in: path, required: true, schema: {type: string}}
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '200':
          description: The file with its content type
          content:
            text/plain: {schema: {type: string}}
            application/json: {schema: {type: object}}
            text/csv: {schema: {type: string}}
            image/svg+xml: {schema: {type: string}}
        '404': {description: No such job or artifact, content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}}
  /health:
    get:
      summary: Liveness, queue depth and busy workers
      security: []
      responses:
        '503':
          description: Unhealthy (the job store failed where no job could report it); same body with status unhealthy and a `problem`.
        '200':
          description: OK
          content:
            application/json:
              schema:
                type: object
                properties:
                  status: {type: string, enum: [ok, shutting_down, unhealthy]}
                  problem: {type: string, nullable: true}
                  queue_depth: {type: integer}
                  queue_capacity: {type: integer}
                  workers: {type: integer}
                  workers_busy: {type: integer}
  /metrics:
    get:
      summary: Prometheus metrics (msm_jobs by status, msm_queue_depth, msm_workers_busy, msm_job_seconds)
      security: []
      responses:
        '200': {description: Text exposition format, content: {text/plain: {schema: {type: string}}}}
  /openapi.yaml:
    get:
      summary: This document
      responses:
        '401': {$ref: '#/components/responses/Unauthorized'}
        '200': {description: OpenAPI 3 YAML, content: {application/yaml: {schema: {type: string}}}}
components:
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      description: The server's token (`--token` or `MSM_TOKEN`); not needed when none is set.
  responses:
    Unauthorized:
      description: 'No valid bearer token (code unauthorized); only when the server has a token'
      headers:
        WWW-Authenticate: {schema: {type: string}, description: 'Bearer realm="msm"'}
      content: {application/json: {schema: {$ref: '#/components/schemas/Error'}}}
  parameters:
    Id: {name: id, in: path, required: true, schema: {type: string}}
  schemas:
    Accepted:
      type: object
      required: [id, status, links]
      properties:
        id: {type: string}
        status: {type: string, enum: [queued]}
        links:
          type: object
          properties:
            self: {type: string}
            events: {type: string}
            cancel: {type: string}
    JobView:
      type: object
      required: [id, status, created_at, progress, links]
      properties:
        id: {type: string}
        name: {type: string, nullable: true}
        status: {type: string, enum: [queued, running, succeeded, failed, canceled]}
        created_at: {type: string, format: date-time}
        started_at: {type: string, format: date-time, nullable: true}
        finished_at: {type: string, format: date-time, nullable: true}
        attempts: {type: integer, description: 'starts charged (2 after a crash interrupted a run; a graceful shutdown refunds its attempt); at --max-attempts the job ends failed with attempts_exhausted'}
        progress:
          type: object
          properties:
            stage: {type: string, nullable: true}
            stage_fraction: {type: number, description: fraction of the current stage}
            fraction: {type: number, description: fraction of the whole job, across stages}
            eta_seconds: {type: number, nullable: true, description: seconds left at the pace so far (running jobs only)}
        result: {type: object, description: 'the job result (see api/job-format.md), once succeeded'}
        error: {$ref: '#/components/schemas/ErrorBody'}
        links: {type: object}
    Error:
      type: object
      required: [error]
      properties:
        error: {$ref: '#/components/schemas/ErrorBody'}
    ErrorBody:
      type: object
      required: [code, message]
      properties:
        code: {type: string, enum: [malformed_job, invalid_job, job_too_big, failed, canceled, not_found, bad_request, body_too_large, queue_full, shutting_down, internal, timeout, attempts_exhausted, store, job_not_finished, idempotency_key_reused, unauthorized, unsupported_media_type, request_timeout]}
        stage: {type: string, description: 'for a failed job: the stage it was in (internal, failed)'}
        field: {type: string, description: dotted path of the offending field, e.g. network.spacing}
        message: {type: string}
        estimate: {type: number}
        limit: {type: number}
        request_id: {type: string, description: 'internal errors only: the X-Request-Id under which the server logged the details'}
    Job:
      type: object
      description: See api/job-format.md for every field.
      required: [network, shape, material, scenes]
      additionalProperties: false
      properties:
        name: {type: string, maxLength: 200}
        network:
          oneOf:
            - type: object
              additionalProperties: false
              required: [kind, spacing]
              properties:
                kind: {type: string, enum: [cubic]}
                connectivity: {type: string, enum: [s18, s14], default: s18}
                spacing: {type: number, exclusiveMinimum: true, minimum: 0}
                placement: {type: string, enum: [node_centered, corner], default: node_centered}
            - type: object
              additionalProperties: false
              required: [kind, min_distance, max_distance]
              properties:
                kind: {type: string, enum: [random]}
                min_distance: {type: number}
                max_distance: {type: number}
                density: {type: number}
                nodes: {type: integer, minimum: 1}
                seed: {type: integer, minimum: 0, default: 0}
            - type: object
              additionalProperties: false
              required: [kind, spacing]
              properties:
                kind: {type: string, enum: [triangular]}
                spacing: {type: number}
                angular:
                  oneOf:
                    - {type: number, minimum: 0}
                    - {type: string, enum: [auto]}
        shape:
          oneOf:
            - {type: object, additionalProperties: false, required: [kind, size], properties: {kind: {type: string, enum: [box]}, size: {type: array, items: {type: number}, minItems: 3, maxItems: 3}}}
            - {type: object, additionalProperties: false, required: [kind, radius], properties: {kind: {type: string, enum: [sphere]}, radius: {type: number}}}
            - {type: object, additionalProperties: false, required: [kind, radius, height], properties: {kind: {type: string, enum: [cylinder]}, radius: {type: number}, height: {type: number}}}
            - {type: object, additionalProperties: false, required: [kind, size], properties: {kind: {type: string, enum: [rectangle]}, size: {type: array, items: {type: number}, minItems: 2, maxItems: 2}}}
            - {type: object, additionalProperties: false, required: [kind, radius], properties: {kind: {type: string, enum: [disk]}, radius: {type: number}}}
        material:
          type: object
          additionalProperties: false
          properties:
            youngs_modulus: {type: number}
            spring_constant: {type: number}
            poisson_ratio: {type: number}
            density: {type: number}
        scenes:
          type: array
          items:
            oneOf:
              - {type: object, additionalProperties: false, required: [kind], properties: {kind: {type: string, enum: [moduli]}}}
              - type: object
                additionalProperties: false
                required: [kind]
                properties:
                  kind: {type: string, enum: [uniaxial]}
                  axis: {type: string, enum: [x, y, z], default: x}
                  strain: {type: number, default: -0.001}
                  ends: {type: string, enum: [free, clamped], default: free}
                  grip_depth: {type: number}
              - type: object
                additionalProperties: false
                required: [kind]
                properties:
                  kind: {type: string, enum: [cantilever]}
                  force: {type: number, default: 0.1}
                  direction: {type: string, enum: [-y, +y, y, -z, +z, z], default: -y}
                  nonlinear: {type: boolean, default: false}
                  samples: {type: integer, minimum: 2, maximum: 10000}
              - type: object
                additionalProperties: false
                required: [kind]
                properties:
                  kind: {type: string, enum: [homogenize]}
                  cells: {type: integer, minimum: 1}
                  size: {type: number}
              - type: object
                additionalProperties: false
                required: [kind]
                properties:
                  kind: {type: string, enum: [point_force]}
                  force: {type: array, items: {type: number}, minItems: 3, maxItems: 3}
                  outer: {type: string, enum: [fixed, kelvin]}
                  samples: {type: integer}
                  window: {type: array, items: {type: integer}, minItems: 2, maxItems: 2}
                  radius: {type: number}
              - type: object
                additionalProperties: false
                required: [kind]
                description: Drying cracks on the top face of a block bonded at its base (physics.md 4.4; api/job-format.md).
                properties:
                  kind: {type: string, enum: [drying]}
                  shrinkage: {type: number, exclusiveMinimum: 0, maximum: 0.5, default: 0.05}
                  depth: {type: number, exclusiveMinimum: 0, description: "decay length of the shrinkage below the top face; default a quarter of the height"}
                  steps: {type: integer, minimum: 1, maximum: 10000, default: 10}
                  threshold: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 0.01}
                  threshold_spread: {type: number, minimum: 0, exclusiveMaximum: 1, default: 0}
                  seed: {type: integer, minimum: 0, default: 1}
                  batch: {type: integer, minimum: 1, maximum: 100000, default: 1}
                  max_breaks: {type: integer, minimum: 1, default: 100000}
                  base_depth: {type: number, exclusiveMinimum: 0}
                  refactor: {type: string, enum: [update, rebuild], default: update}
        solver:
          type: object
          additionalProperties: false
          properties:
            method: {type: string, enum: [auto, direct, cg, multigrid], default: auto}
            tolerance: {type: number, exclusiveMinimum: 0, exclusiveMaximum: 1, default: 1e-10}
            max_iterations: {type: integer, minimum: 1, default: 20000}
