openapi: 3.1.0
info:
  title: facetfit
  description: 'Fit measured BRDFs (MERL .binary files) with STD, GGX, Beckmann Cook–Torrance and Löw models: upload a material, queue a fit job, poll it, read the fits table as JSON or CSV. Errors are application/problem+json with an actionable `detail`.'
  license:
    name: MIT OR Apache-2.0
  version: 0.1.0
paths:
  /:
    get:
      tags:
      - pictures
      summary: 'The index page: every stored material (newest first, up to 500) linked to its page.'
      operationId: index
      responses:
        '200':
          description: The index page (plain HTML)
          content:
            text/html:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /healthz:
    get:
      tags:
      - ops
      summary: 'Liveness and readiness: the database answers.'
      operationId: healthz
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Health'
        '503':
          description: The database does not answer
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
      security:
      - {}
  /metrics:
    get:
      tags:
      - ops
      summary: 'Prometheus metrics: jobs by status, queue depth, fit and attempt durations.'
      operationId: metrics
      responses:
        '200':
          description: Prometheus text format 0.0.4
          content:
            text/plain:
              schema:
                type: string
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /openapi.yaml:
    get:
      tags:
      - ops
      summary: This API's OpenAPI 3.1 document.
      operationId: openapi_yaml
      responses:
        '200':
          description: The OpenAPI document
          content:
            application/yaml:
              schema:
                type: object
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits:
    get:
      tags:
      - fits
      summary: |-
        The fits table: ρ, specular factor (ρs or A), ni, σ, γ (or B, C), ε, RMSE, N, wall time,
        evaluations, seed and options key per fit, and a conductor Fresnel term's η and κ per
        channel, as JSON or CSV, filtered by material, model, preset, seed, options key and job.
      operationId: list_fits
      parameters:
      - name: material
        in: query
        description: Only this material (its sha256).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{64}$
      - name: model
        in: query
        description: Only this model.
        required: false
        schema:
          type: string
          description: A model name.
          enum:
          - std
          - ggx
          - beckmann
          - low
      - name: preset
        in: query
        description: Only this preset.
        required: false
        schema:
          type: string
          description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
          enum:
          - fast
          - thorough
          - paper
      - name: seed
        in: query
        description: Only fits with this seed.
        required: false
        schema:
          type: integer
          format: int64
          maximum: 18446744073709551615
          minimum: 0
      - name: options_key
        in: query
        description: Only fits that ran with these options (the `options_key` of a row).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{12}$
      - name: job
        in: query
        description: Only fits stored by this job.
        required: false
        schema:
          type: integer
          format: int64
          minimum: 1
      - name: limit
        in: query
        description: Page size, 1–1000 (default 100).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000
          minimum: 1
      - name: offset
        in: query
        description: Rows to skip (default 0).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000000000
          minimum: 0
      - name: format
        in: query
        description: '`csv` for CSV (same as `Accept: text/csv`), `json` for JSON.'
        required: false
        schema:
          type: string
          description: Response format of the table.
          enum:
          - json
          - csv
      responses:
        '200':
          description: The table
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/FitPage'
            text/csv:
              schema:
                type: string
        '400':
          description: A query parameter the route does not take, with the ones it takes
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}:
    get:
      tags:
      - fits
      summary: One stored fit.
      operationId: get_fit
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Fit'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/curves.json:
    get:
      tags:
      - pictures
      summary: The numbers behind a fit's in-plane curves.
      operationId: curves_json
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: θo and, per incidence angle and channel, the measured and the model's BRDF values (null where the measured cell is invalid)
          content:
            application/json:
              schema:
                type: object
        '304':
          description: Not modified (If-None-Match named the ETag)
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/difference.png:
    get:
      tags:
      - pictures
      summary: The false-colour relative difference of a fit's render from the measured render.
      operationId: fit_difference_png
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      - name: size
        in: query
        description: Width and height in pixels, 16–1024 (default 256).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 16
      - name: spp
        in: query
        description: Samples per pixel, 1–1024 (default 64).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 1
      - name: env
        in: query
        description: 'The lighting: `sky` (default) or `studio`.'
        required: false
        schema:
          type: string
          description: The lighting of a render request.
          enum:
          - sky
          - studio
      responses:
        '200':
          description: '|model − measured| / measured per pixel in false colour, with its colour bar'
          content:
            image/png:
              schema:
                type: array
                items:
                  type: integer
                  format: int32
                  minimum: 0
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: size or spp out of bounds, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/export:
    get:
      tags:
      - fits
      summary: A fit as a renderer's material file.
      operationId: fit_export
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      - name: format
        in: query
        description: |-
          The renderer's format: `mitsuba3` (GGX, Beckmann), `pbrt-v4`, `blender` or `gltf` (GGX).
          Required (a request without it is 422, naming the formats).
        required: true
        schema:
          type: string
          description: A renderer's file format.
          enum:
          - mitsuba3
          - pbrt-v4
          - blender
          - gltf
      responses:
        '200':
          description: The file, as an attachment. X-Facetfit-Note says which fit was exported when it is not the one asked for (the format lacks its model), and why.
          headers:
            content-disposition:
              schema:
                type: string
              description: attachment; filename=NAME-MODEL.EXT
            x-facetfit-note:
              schema:
                type: string
              description: Which fit was exported instead of the one asked for, and why (absent when it is the one asked for)
          content:
            application/xml:
              schema:
                type: string
            text/plain:
              schema:
                type: string
            text/x-python:
              schema:
                type: string
            model/gltf+json:
              schema:
                type: string
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: No format given, an unknown one, or no stored fit of the material under the fit's options has a model the format takes; the detail names them
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/plot.png:
    get:
      tags:
      - pictures
      summary: A fit's in-plane curves as PNG (text in the embedded font).
      operationId: plot_png
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      - name: scale
        in: query
        description: '`log` (the default) or `linear`.'
        required: false
        schema:
          type: string
          description: The vertical scale of a curve plot.
          enum:
          - log
          - linear
      responses:
        '200':
          description: The plot of plot.svg as a 1200×420 PNG
          content:
            image/png:
              schema:
                type: array
                items:
                  type: integer
                  format: int32
                  minimum: 0
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: A scale other than log or linear, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/plot.svg:
    get:
      tags:
      - pictures
      summary: A fit's in-plane curves as SVG.
      operationId: plot_svg
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      - name: scale
        in: query
        description: '`log` (the default) or `linear`.'
        required: false
        schema:
          type: string
          description: The vertical scale of a curve plot.
          enum:
          - log
          - linear
      responses:
        '200':
          description: The measured table and the model in the plane of incidence at θi = 10°, 45° and 80°, one panel per channel
          content:
            image/svg+xml:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: A scale other than log or linear, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/render.exr:
    get:
      tags:
      - pictures
      summary: The sphere rendered with a fitted model, linear OpenEXR.
      operationId: fit_render_exr
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      - name: size
        in: query
        description: Width and height in pixels, 16–1024 (default 256).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 16
      - name: spp
        in: query
        description: Samples per pixel, 1–1024 (default 64).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 1
      - name: env
        in: query
        description: 'The lighting: `sky` (default) or `studio`.'
        required: false
        schema:
          type: string
          description: The lighting of a render request.
          enum:
          - sky
          - studio
      responses:
        '200':
          description: Linear RGB (32-bit float, uncompressed) OpenEXR of the render
          content:
            image/x-exr:
              schema:
                type: array
                items:
                  type: integer
                  format: int32
                  minimum: 0
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: size or spp out of bounds, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/fits/{id}/render.png:
    get:
      tags:
      - pictures
      summary: The sphere rendered with a fitted model, PNG.
      operationId: fit_render_png
      parameters:
      - name: id
        in: path
        description: Fit id
        required: true
        schema:
          type: integer
          format: int64
      - name: size
        in: query
        description: Width and height in pixels, 16–1024 (default 256).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 16
      - name: spp
        in: query
        description: Samples per pixel, 1–1024 (default 64).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 1
      - name: env
        in: query
        description: 'The lighting: `sky` (default) or `studio`.'
        required: false
        schema:
          type: string
          description: The lighting of a render request.
          enum:
          - sky
          - studio
      responses:
        '200':
          description: Tone-mapped sRGB PNG of the sphere shaded by the model (its own importance sampling, MIS with the light)
          content:
            image/png:
              schema:
                type: array
                items:
                  type: integer
                  format: int32
                  minimum: 0
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such fit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: size or spp out of bounds, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/jobs:
    get:
      tags:
      - jobs
      summary: |-
        Jobs, newest first, filtered by status and material. Pages follow `next_cursor`, so a page
        boundary does not move when new jobs arrive.
      operationId: list_jobs
      parameters:
      - name: status
        in: query
        description: Only jobs in this status.
        required: false
        schema:
          type: string
          description: 'Status of a job: `queued → running → succeeded | failed | cancelled`, and `running → queued` on a retry or an interruption (a shutdown, a crash, an expired lease).'
          enum:
          - queued
          - running
          - succeeded
          - failed
          - cancelled
      - name: material
        in: query
        description: Only jobs of this material (its sha256).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{64}$
      - name: limit
        in: query
        description: Page size, 1–1000 (default 100).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000
          minimum: 1
      - name: cursor
        in: query
        description: 'Where the page starts: the `next_cursor` of the previous page (omit for the newest).'
        required: false
        schema:
          type: string
          pattern: ^[0-9]{1,19}$
      - name: owner
        in: query
        description: |-
          Only jobs of this owner: a token's name, or `me` for the caller's own (without a token,
          the jobs queued without one).
        required: false
        schema:
          type: string
          pattern: ^[A-Za-z0-9._-]{1,64}$
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/JobPage'
        '400':
          description: A query parameter the route does not take, with the ones it takes
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
    post:
      tags:
      - jobs
      summary: Queue a fit of a stored material.
      description: |-
        An identical request (same material bytes, same normalised options) returns the existing
        job (200) instead of fitting again; models already fitted with the same options are reused
        and only the missing ones run. A request whose models are all stored already returns a
        succeeded job at once (200).
      operationId: create_job
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/JobRequest'
        required: true
      responses:
        '200':
          description: An identical request exists, or every model is fitted already
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
          links:
            GetJob:
              operationId: get_job
              parameters:
                id: $response.body#/id
        '202':
          description: Queued
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
          links:
            CancelJob:
              operationId: cancel_job
              parameters:
                id: $response.body#/id
            GetJob:
              operationId: get_job
              parameters:
                id: $response.body#/id
            JobEvents:
              operationId: job_events
              parameters:
                id: $response.body#/id
        '400':
          description: The body is not JSON
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such material
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '408':
          description: The body arrived too slowly (by default, fewer than 1024 bytes in 10 s)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: The body is larger than 2 MiB
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: The body is not declared application/json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, or an option past the server's bound (named, with its value and the bound)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '429':
          description: The token's quota of jobs queued plus running is used up (with Retry-After)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/jobs/{id}:
    get:
      tags:
      - jobs
      summary: 'A job: status, progress, timings, the fits stored so far and, once ended, its summary.'
      operationId: get_job
      parameters:
      - name: id
        in: path
        description: Job id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
    delete:
      tags:
      - jobs
      summary: |-
        Cancel a job: a queued job is cancelled at once (200); a running one stops within one
        generation (202, `cancel_requested` is true until it has).
      operationId: cancel_job
      parameters:
      - name: id
        in: path
        description: Job id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: Cancelled
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '202':
          description: Running; it stops within one generation
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Job'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '403':
          description: The job belongs to another token (only its owner or an admin may cancel it)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: Already finished
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/jobs/{id}/events:
    get:
      tags:
      - jobs
      summary: |-
        The job as server-sent events: an `job` event whenever its status or progress changes,
        then a `done` event with the final state, and the stream ends. Streams close when the
        server shuts down.
      operationId: job_events
      parameters:
      - name: id
        in: path
        description: Job id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: '`job` events with the Job JSON, then one `done` event'
          content:
            text/event-stream:
              schema:
                type: string
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/materials:
    get:
      tags:
      - materials
      summary: List materials, newest first.
      operationId: list_materials
      parameters:
      - name: limit
        in: query
        description: Page size, 1–1000 (default 100).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000
          minimum: 1
      - name: offset
        in: query
        description: Items to skip (default 0).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000000000
          minimum: 0
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/MaterialPage'
        '400':
          description: A query parameter the route does not take, with the ones it takes
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
    post:
      tags:
      - materials
      summary: Upload a MERL `.binary` file as the raw request body.
      operationId: upload_material
      parameters:
      - name: name
        in: query
        description: A human name for the material (kept from the first upload of these bytes).
        required: false
        schema:
          type: string
          maxLength: 200
      requestBody:
        description: 'The MERL .binary file: a 12-byte header (int32 90, 90, 180) and 3 × 1,458,000 little-endian doubles, 34,992,012 bytes in all.'
        content:
          application/octet-stream:
            schema:
              type: array
              items:
                type: integer
                format: int32
                minimum: 0
        required: true
      responses:
        '200':
          description: The same bytes were uploaded before
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Material'
          links:
            GetMaterial:
              operationId: get_material
              parameters:
                id: $response.body#/id
        '201':
          description: New bytes, stored
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Material'
          links:
            GetMaterial:
              operationId: get_material
              parameters:
                id: $response.body#/id
        '400':
          description: The body could not be read
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '408':
          description: The body arrived too slowly (by default, fewer than 1024 bytes in 10 s) or not within the upload deadline (120 s by default)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: Larger than the limit
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: A Content-Type other than application/octet-stream
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Not a valid MERL file, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '429':
          description: New bytes past the token's quota of stored bytes (with Retry-After)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/materials/{id}:
    get:
      tags:
      - materials
      summary: One material.
      operationId: get_material
      parameters:
      - name: id
        in: path
        description: The material's sha256
        required: true
        schema:
          type: string
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Material'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
    delete:
      tags:
      - materials
      summary: Delete a material, its jobs and its fits.
      operationId: delete_material
      parameters:
      - name: id
        in: path
        description: The material's sha256
        required: true
        schema:
          type: string
      responses:
        '204':
          description: Deleted
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '403':
          description: The material belongs to another token (only its owner or an admin may delete it)
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: A job on it is queued or running
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/materials/{id}/render.png:
    get:
      tags:
      - pictures
      summary: The sphere rendered with a material's measured table.
      operationId: material_render_png
      parameters:
      - name: id
        in: path
        description: Material sha256
        required: true
        schema:
          type: string
      - name: size
        in: query
        description: Width and height in pixels, 16–1024 (default 256).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 16
      - name: spp
        in: query
        description: Samples per pixel, 1–1024 (default 64).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 1
      - name: env
        in: query
        description: 'The lighting: `sky` (default) or `studio`.'
        required: false
        schema:
          type: string
          description: The lighting of a render request.
          enum:
          - sky
          - studio
      responses:
        '200':
          description: Tone-mapped sRGB PNG of the sphere lit by the environment, shaded by the table's nearest-cell lookup
          content:
            image/png:
              schema:
                type: array
                items:
                  type: integer
                  format: int32
                  minimum: 0
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such material
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: size or spp out of bounds, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/materials/{id}/report.html:
    get:
      tags:
      - pictures
      summary: 'A material''s page: the curves of each model fitted, the parameters, the renders.'
      operationId: report_html
      parameters:
      - name: id
        in: path
        description: Material sha256
        required: true
        schema:
          type: string
      - name: preset
        in: query
        description: 'Only fits of this preset (default: each model''s best fit of any preset).'
        required: false
        schema:
          type: string
          description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
          enum:
          - fast
          - thorough
          - paper
      - name: size
        in: query
        description: Render size in pixels (see the render routes).
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 16
      - name: spp
        in: query
        description: Render samples per pixel.
        required: false
        schema:
          type: integer
          format: int32
          maximum: 1024
          minimum: 1
      - name: env
        in: query
        description: Render environment.
        required: false
        schema:
          type: string
          description: The lighting of a render request.
          enum:
          - sky
          - studio
      responses:
        '200':
          description: The page (plain HTML; its pictures load from this server)
          content:
            text/html:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such material
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: A render setting out of bounds, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/options/{key}:
    get:
      tags:
      - fits
      summary: |-
        The options a fit ran with, by the fit's `options_key`: every option with its default
        filled in, without the model list.
      operationId: get_options
      parameters:
      - name: key
        in: path
        description: An options key, as in a fit's options_key
        required: true
        schema:
          type: string
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/OptionsView'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such resource
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/scenes:
    get:
      tags:
      - scenes
      summary: Scenes, newest first. Pages follow `next_cursor`.
      operationId: list_scenes
      parameters:
      - name: limit
        in: query
        description: Page size, 1–1000 (default 100).
        required: false
        schema:
          type: integer
          format: int64
          maximum: 1000
          minimum: 1
      - name: cursor
        in: query
        description: 'Where the page starts: the `next_cursor` of the previous page (omit for the newest).'
        required: false
        schema:
          type: string
          pattern: ^[0-9]{1,19}$
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/ScenePage'
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: limit or cursor out of range, named
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
    post:
      tags:
      - scenes
      summary: |-
        Submit a scene: one fit request per material, of the models the renderer expresses (or
        those listed in `models`), under the scene's options; identical requests and stored fits
        are reused, so a scene whose fits are all stored queues nothing.
      operationId: create_scene
      requestBody:
        content:
          application/json:
            schema:
              $ref: '#/components/schemas/Manifest'
        required: true
      responses:
        '202':
          description: The scene, with per material the fits it reuses and the job it queued (or follows)
          headers:
            location:
              schema:
                type: string
              description: The scene's URL
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Scene'
        '400':
          description: The body is not JSON
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: A material is not stored; the detail names its index
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '408':
          description: The body arrived too slowly
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '413':
          description: The body is larger than 2 MiB
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '415':
          description: The body is not declared application/json
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: An invalid manifest (unknown renderer, field or output, bad or repeated alias, no or too many materials, domain out of range, invalid options, an option past the server's bound); the detail names the field
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '429':
          description: The token's quota of jobs queued plus running is used up (with Retry-After); jobs queued before it stay queued and a retry reuses them
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/scenes/{id}:
    get:
      tags:
      - scenes
      summary: 'A scene: per material its status, job, fits with their ε, and links.'
      operationId: get_scene
      parameters:
      - name: id
        in: path
        description: Scene id
        required: true
        schema:
          type: integer
          format: int64
      responses:
        '200':
          description: OK
          content:
            application/json:
              schema:
                $ref: '#/components/schemas/Scene'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such scene
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/scenes/{id}/export:
    get:
      tags:
      - scenes
      summary: |-
        The whole scene as one renderer file: one material per alias (a Mitsuba 3 `<bsdf id>`, a
        pbrt-v4 `MakeNamedMaterial`, a Blender node material, a glTF material), each the best-ε
        stored fit of a model the format expresses, with a note where the choice needs one.
      operationId: scene_export
      parameters:
      - name: id
        in: path
        description: Scene id
        required: true
        schema:
          type: integer
          format: int64
      - name: format
        in: query
        description: |-
          The format: `mitsuba3`, `pbrt-v4`, `blender` or `gltf`. Default: the scene's renderer;
          required when the renderer is `any`.
        required: false
        schema:
          type: string
          description: A renderer's file format.
          enum:
          - mitsuba3
          - pbrt-v4
          - blender
          - gltf
      responses:
        '200':
          description: 'The file, as an attachment; X-Facetfit-Note carries the notes of the choices (`alias: note; …`), which the file has as comments'
          headers:
            content-disposition:
              schema:
                type: string
              description: attachment; filename=SCENE.EXT
            x-facetfit-note:
              schema:
                type: string
              description: Which fit each material exports and why, where a note is due
          content:
            application/xml:
              schema:
                type: string
            text/plain:
              schema:
                type: string
            text/x-python:
              schema:
                type: string
            model/gltf+json:
              schema:
                type: string
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '404':
          description: No such scene
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '409':
          description: Some material's fits are unfinished (or failed); the detail names them
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: No format given for a scene of renderer `any`, an unknown format, or a material without a fit the format takes
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/summary/eps.png:
    get:
      tags:
      - pictures
      summary: ε per material for each model (the best stored fit of each), PNG
      operationId: summary_eps_png
      parameters:
      - name: preset
        in: query
        description: 'Only fits of this preset (default: the best fit of any preset).'
        required: false
        schema:
          type: string
          description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
          enum:
          - fast
          - thorough
          - paper
      - name: material
        in: query
        description: Only this material (its sha256).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{64}$
      responses:
        '200':
          description: ε per material for each model (the best stored fit of each), PNG
          content:
            image/png:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/summary/eps.svg:
    get:
      tags:
      - pictures
      summary: ε per material for each model (the best stored fit of each), SVG
      operationId: summary_eps_svg
      parameters:
      - name: preset
        in: query
        description: 'Only fits of this preset (default: the best fit of any preset).'
        required: false
        schema:
          type: string
          description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
          enum:
          - fast
          - thorough
          - paper
      - name: material
        in: query
        description: Only this material (its sha256).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{64}$
      responses:
        '200':
          description: ε per material for each model (the best stored fit of each), SVG
          content:
            image/svg+xml:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/summary/rmse.png:
    get:
      tags:
      - pictures
      summary: RMSE per material for each model (the best stored fit of each), PNG
      operationId: summary_rmse_png
      parameters:
      - name: preset
        in: query
        description: 'Only fits of this preset (default: the best fit of any preset).'
        required: false
        schema:
          type: string
          description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
          enum:
          - fast
          - thorough
          - paper
      - name: material
        in: query
        description: Only this material (its sha256).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{64}$
      responses:
        '200':
          description: RMSE per material for each model (the best stored fit of each), PNG
          content:
            image/png:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
  /v1/summary/rmse.svg:
    get:
      tags:
      - pictures
      summary: RMSE per material for each model (the best stored fit of each), SVG
      operationId: summary_rmse_svg
      parameters:
      - name: preset
        in: query
        description: 'Only fits of this preset (default: the best fit of any preset).'
        required: false
        schema:
          type: string
          description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
          enum:
          - fast
          - thorough
          - paper
      - name: material
        in: query
        description: Only this material (its sha256).
        required: false
        schema:
          type: string
          pattern: ^[0-9a-f]{64}$
      responses:
        '200':
          description: RMSE per material for each model (the best stored fit of each), SVG
          content:
            image/svg+xml:
              schema:
                type: string
        '304':
          description: Not modified (If-None-Match named the ETag)
        '400':
          description: A query parameter the route does not take
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '401':
          description: No token where the server's --auth needs one, or a malformed, unknown or revoked token
          headers:
            WWW-Authenticate:
              schema:
                type: string
              description: Bearer realm="facetfit"
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
        '422':
          description: Invalid request, with the reason
          content:
            application/problem+json:
              schema:
                $ref: '#/components/schemas/Problem'
components:
  schemas:
    Domain:
      type: object
      description: 'The angles a scene is rendered at: the sample set''s cut-offs.'
      required:
      - theta_i_max_deg
      - theta_o_max_deg
      properties:
        theta_i_max_deg:
          type: number
          format: double
          description: Largest incidence angle, degrees, in (0, 90).
          exclusiveMaximum: 90
          exclusiveMinimum: 0
        theta_o_max_deg:
          type: number
          format: double
          description: Largest outgoing angle, degrees, in (0, 90].
          maximum: 90
          exclusiveMinimum: 0
      additionalProperties: false
    Fit:
      type: object
      description: 'One stored fit: the seed''s table row.'
      required:
      - id
      - material
      - model
      - preset
      - rho
      - specular_kind
      - specular
      - eps
      - rmse
      - n_pairs
      - wall_s
      - evaluations
      - warnings
      - seed
      - options_key
      - options
      - created_at_ms
      - links
      properties:
        B:
          type:
          - number
          - 'null'
          format: double
          description: Löw's B.
        C:
          type:
          - number
          - 'null'
          format: double
          description: Löw's C.
        created_at_ms:
          type: integer
          format: int64
          description: Time stored, Unix ms.
        eps:
          type: number
          format: double
          description: Normalised distance ε (seed eq. 4).
        eta:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: 'Conductor Fresnel: η of the complex index per channel (null for a dielectric).'
        evaluations:
          type: integer
          format: int64
          description: Model evaluations spent.
        gamma:
          type:
          - number
          - 'null'
          format: double
          description: 'STD shape γ (2 for GGX, null for Beckmann: γ = ∞).'
        id:
          type: integer
          format: int64
          description: Fit id.
        job_id:
          type:
          - integer
          - 'null'
          format: int64
          description: The job that produced it.
        kappa:
          type:
          - array
          - 'null'
          items:
            type: number
            format: double
          description: 'Conductor Fresnel: κ of the complex index per channel (null for a dielectric).'
        links:
          $ref: '#/components/schemas/FitLinks'
          description: Related resources.
        material:
          type: string
          description: The material's id.
        model:
          $ref: '#/components/schemas/ModelKind'
          description: Model.
        n_pairs:
          type: integer
          format: int64
          description: Direction pairs used (N).
        ni:
          type:
          - number
          - 'null'
          format: double
          description: Refractive index of the dielectric Fresnel term (null for a conductor).
        options:
          type: object
          description: The options the fit ran with (without the model list).
        options_key:
          type: string
          description: |-
            A short name of the options the fit ran with: fits with equal keys ran with equal
            options (`GET /v1/options/{key}` shows them, `?options_key=` filters by them).
        owner:
          type:
          - string
          - 'null'
          description: 'The owner of that job (`null`: queued without a token).'
        preset:
          $ref: '#/components/schemas/Preset'
          description: Preset.
        rho:
          type: array
          items:
            type: number
            format: double
          description: Diffuse albedo ρ (R, G, B).
        rmse:
          type: number
          format: double
          description: RMSE (seed eq. 5).
        seed:
          type: integer
          format: int64
          description: The seed of every random stream of the fit.
          maximum: 18446744073709551615
          minimum: 0
        sigma:
          type:
          - number
          - 'null'
          format: double
          description: Roughness σ (Cook–Torrance).
        specular:
          type: array
          items:
            type: number
            format: double
          description: 'Specular factor (R, G, B): ρs for Cook–Torrance models, A for Löw.'
        specular_kind:
          type: string
          description: 'Which specular factor `specular` holds: `ks` (ρs, Cook–Torrance) or `A` (Löw).'
        wall_s:
          type: number
          format: double
          description: Wall time of the fit, s.
        warnings:
          type: array
          items:
            type: string
          description: Warnings of the fit.
    FitLinks:
      type: object
      description: Links of a fit.
      required:
      - self
      - options
      - material
      - plot
      - render
      - difference
      properties:
        difference:
          type: string
          description: Its render's relative difference from the measured render.
        job:
          type:
          - string
          - 'null'
          description: The job that stored it (null for a fit without one).
        material:
          type: string
          description: Its material.
        options:
          type: string
          description: Its options, in full.
        plot:
          type: string
          description: Its in-plane curves against the measured table (also `plot.png`, `curves.json`).
        render:
          type: string
          description: The sphere rendered with it (also `render.exr`).
        self:
          type: string
          description: This fit.
    FitPage:
      type: object
      description: A page of fits.
      required:
      - items
      - total
      - limit
      - offset
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/Fit'
          description: The fits, in id order.
        limit:
          type: integer
          format: int64
          description: Page size used.
        offset:
          type: integer
          format: int64
          description: Offset used.
        total:
          type: integer
          format: int64
          description: Fits matching the filters in total.
    Fresnel:
      type: string
      description: 'The Fresnel term: `dielectric` (the default, the seed''s real index ni) or `conductor` (a complex index η + iκ per channel; fast engine only).'
      enum:
      - dielectric
      - conductor
    Health:
      type: object
      description: '`GET /healthz`.'
      required:
      - status
      properties:
        status:
          type: string
          description: '`ok` when the database answers.'
    Job:
      type: object
      description: A fit job.
      required:
      - id
      - status
      - material
      - models
      - pending_models
      - options
      - attempts
      - max_attempts
      - interruptions
      - cancel_requested
      - created_at_ms
      - fits
      - links
      properties:
        attempts:
          type: integer
          format: int64
          description: 'Attempts so far: claims by a worker, less those interrupted by the server stopping.'
        cancel_requested:
          type: boolean
          description: A cancel was requested and the worker will stop within one generation.
        created_at_ms:
          type: integer
          format: int64
          description: Creation time, Unix ms.
        error:
          type:
          - string
          - 'null'
          description: The last attempt's error.
        finished_at_ms:
          type:
          - integer
          - 'null'
          format: int64
          description: End, Unix ms.
        fits:
          type: array
          items:
            type: integer
            format: int64
          description: |-
            Ids of the request's stored fits: those reused from earlier jobs and those this job
            stored so far.
        id:
          type: integer
          format: int64
          description: Job id.
        interruptions:
          type: integer
          format: int64
          description: |-
            Attempts interrupted by the server stopping (a crash, a shutdown, an expired lease);
            the models finished before are kept. A job that sees too many crashes fails.
        links:
          $ref: '#/components/schemas/JobLinks'
          description: Related resources.
        material:
          type: string
          description: The material's id.
        max_attempts:
          type: integer
          format: int64
          description: Attempts allowed (an error of the fit uses one; an interruption does not).
        models:
          type: array
          items:
            $ref: '#/components/schemas/ModelKind'
          description: The models requested.
        options:
          type: object
          description: The normalised options the fit runs with (defaults filled in).
        owner:
          type:
          - string
          - 'null'
          description: |-
            The token that queued it (`null`: queued without a token); only it or an admin may
            cancel the job.
        pending_models:
          type: array
          items:
            $ref: '#/components/schemas/ModelKind'
          description: The models this job fits itself (the others were stored already).
        progress:
          oneOf:
          - $ref: '#/components/schemas/JobProgress'
            description: |-
              Progress of the running fit (persisted every second or so); null once the job has
              ended, when `summary` says how it ended.
          - type: 'null'
        started_at_ms:
          type:
          - integer
          - 'null'
          format: int64
          description: First start, Unix ms.
        status:
          $ref: '#/components/schemas/JobStatus'
          description: Status.
        summary:
          oneOf:
          - $ref: '#/components/schemas/JobSummary'
            description: What a finished job did; null while it is queued or running.
          - type: 'null'
    JobLinks:
      type: object
      description: Links of a job.
      required:
      - self
      - events
      - material
      - fits
      properties:
        events:
          type: string
          description: Its server-sent event stream.
        fits:
          type: string
          description: The fits table of its material.
        material:
          type: string
          description: Its material.
        self:
          type: string
          description: This job.
    JobPage:
      type: object
      description: A page of jobs, newest first.
      required:
      - items
      - limit
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/Job'
          description: The jobs.
        limit:
          type: integer
          format: int64
          description: Page size used.
        next_cursor:
          type:
          - string
          - 'null'
          description: Pass as `cursor` for the next page; null on the last page.
    JobProgress:
      type: object
      description: Progress of a running fit.
      required:
      - model
      - channel
      - generation
      - evaluations
      - best_eps
      properties:
        best_eps:
          type: number
          format: double
          description: Best ε of this channel so far.
        channel:
          type: integer
          format: int32
          description: 'Channel: 0 red, 1 green, 2 blue.'
          minimum: 0
        evaluations:
          type: integer
          format: int64
          description: Model evaluations so far in this model's fit.
          minimum: 0
        generation:
          type: integer
          format: int32
          description: Generation (or iteration) within the channel.
          minimum: 0
        model:
          $ref: '#/components/schemas/ModelKind'
          description: Model being fitted.
    JobRequest:
      type: object
      description: '`POST /v1/jobs`: what to fit.'
      required:
      - material
      properties:
        material:
          type: string
          description: The material's id (sha256), as returned by `POST /v1/materials`.
          pattern: ^[0-9a-f]{64}$
        models:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/ModelKind'
          description: 'Models to fit (default: all four). Order and duplicates do not matter.'
        options:
          type:
          - object
          - 'null'
          description: |-
            Further fitting options (sample counts, budgets, …) by name; unknown names are
            rejected with the list of known ones. Among them `fresnel`: `dielectric` (the default,
            the seed's real index ni) or `conductor` (a complex index η + iκ per channel, reported
            as `eta` and `kappa`; the fast and thorough presets), with the search bounds `bounds.eta`
            (default [0.05, 4]) and `bounds.kappa` (default [0, 10]).
        preset:
          oneOf:
          - $ref: '#/components/schemas/Preset'
            description: Preset (default `fast`).
          - type: 'null'
        seed:
          type:
          - integer
          - 'null'
          format: int64
          description: 'Seed of every random stream (default 0): the same seed gives the same fit.'
          maximum: 18446744073709551615
          minimum: 0
      additionalProperties: false
    JobStatus:
      type: string
      description: 'Status of a job: `queued → running → succeeded | failed | cancelled`, and `running → queued` on a retry or an interruption (a shutdown, a crash, an expired lease).'
      enum:
      - queued
      - running
      - succeeded
      - failed
      - cancelled
    JobSummary:
      type: object
      description: The final account of a finished job (succeeded, failed or cancelled).
      required:
      - fitted
      - unfitted
      - evaluations
      properties:
        best_eps:
          type:
          - number
          - 'null'
          format: double
          description: Lowest ε among the request's stored fits (null when none is stored).
        evaluations:
          type: integer
          format: int64
          description: Model evaluations spent by the fits this job stored.
        fitted:
          type: array
          items:
            $ref: '#/components/schemas/ModelKind'
          description: |-
            Models of the request whose fits are stored under its options (by this job or reused
            from an earlier one).
        seconds:
          type:
          - number
          - 'null'
          format: double
          description: |-
            From the first claim to the end, s (null when the job never ran: cancelled while
            queued, or born succeeded with every model stored).
        unfitted:
          type: array
          items:
            $ref: '#/components/schemas/ModelKind'
          description: Models of the request without a stored fit (a failed or cancelled job's remainder).
    Manifest:
      type: object
      description: A scene's manifest.
      required:
      - name
      - renderer
      - materials
      properties:
        domain:
          oneOf:
          - $ref: '#/components/schemas/Domain'
            description: |-
              The angles the scene needs: the sample set is restricted to them (part of the options
              key, so a domain fit is a fit of its own). Default: the whole hemisphere.
          - type: 'null'
        fresnel:
          oneOf:
          - $ref: '#/components/schemas/Fresnel'
            description: The Fresnel term (default dielectric).
          - type: 'null'
        materials:
          type: array
          items:
            $ref: '#/components/schemas/SceneMaterial'
          description: The materials, 1–500, each with a distinct alias.
          maxItems: 500
          minItems: 1
        models:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/ModelKind'
          description: |-
            The models to fit instead of the renderer's (STD and Löw are fitted only when listed
            here or with `any`); with a renderer other than `any`, at least one it expresses.
          minItems: 1
        name:
          type: string
          description: The scene's name (1–64 characters, not only spaces).
          maxLength: 64
          minLength: 1
          pattern: \S
        options:
          type:
          - object
          - 'null'
          description: Further fitting options by name, as in a job request (sample counts, budgets, …).
        outputs:
          type:
          - array
          - 'null'
          items:
            $ref: '#/components/schemas/Output'
          description: 'What to make: `export` (the default: nothing but the fits), `renders`, `report`.'
        preset:
          oneOf:
          - $ref: '#/components/schemas/Preset'
            description: The preset (default `fast`).
          - type: 'null'
        renderer:
          $ref: '#/components/schemas/Renderer'
          description: 'The renderer: decides the models fitted and the default export format.'
        seed:
          type:
          - integer
          - 'null'
          format: int64
          description: The seed (default 0).
          maximum: 18446744073709551615
          minimum: 0
      additionalProperties: false
    Material:
      type: object
      description: A stored material.
      required:
      - id
      - bytes
      - created_at_ms
      - links
      properties:
        bytes:
          type: integer
          format: int64
          description: Size in bytes.
        created_at_ms:
          type: integer
          format: int64
          description: Upload time, Unix milliseconds.
        id:
          type: string
          description: 'The sha256 of the bytes (lowercase hex): the material''s id.'
        links:
          $ref: '#/components/schemas/MaterialLinks'
          description: Related resources.
        name:
          type:
          - string
          - 'null'
          description: The name given at upload (`?name=`).
        owner:
          type:
          - string
          - 'null'
          description: |-
            The token that uploaded these bytes first (`null`: uploaded without a token); only it
            or an admin may delete the material.
    MaterialLinks:
      type: object
      description: Links of a material.
      required:
      - self
      - fits
      - report
      - render
      properties:
        fits:
          type: string
          description: Its stored fits.
        render:
          type: string
          description: The sphere rendered with its measured table.
        report:
          type: string
          description: 'Its page: parameters, curves, renders and differences.'
        self:
          type: string
          description: This material.
    MaterialPage:
      type: object
      description: A page of materials.
      required:
      - items
      - total
      - limit
      - offset
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/Material'
          description: The materials, newest first.
        limit:
          type: integer
          format: int64
          description: Page size used.
        offset:
          type: integer
          format: int64
          description: Offset used.
        total:
          type: integer
          format: int64
          description: Materials in total.
    ModelKind:
      type: string
      description: A model name.
      enum:
      - std
      - ggx
      - beckmann
      - low
    OptionsLinks:
      type: object
      description: Links of an option set.
      required:
      - self
      - fits
      properties:
        fits:
          type: string
          description: The fits that ran with it.
        self:
          type: string
          description: This option set.
    OptionsView:
      type: object
      description: '`GET /v1/options/{key}`: an option set by its key.'
      required:
      - options_key
      - seed
      - options
      - links
      properties:
        links:
          $ref: '#/components/schemas/OptionsLinks'
          description: Related resources.
        options:
          type: object
          description: The normalised options (every default filled in), without the model list.
        options_key:
          type: string
          description: The key.
        seed:
          type: integer
          format: int64
          description: The seed.
          maximum: 18446744073709551615
          minimum: 0
    Output:
      type: string
      description: What a scene makes besides its fits.
      enum:
      - export
      - renders
      - report
    Preset:
      type: string
      description: 'A preset name: `fast` (the default), `thorough` (the fast engine spending about 10 times more) or `paper` (the seed''s GA).'
      enum:
      - fast
      - thorough
      - paper
    Problem:
      type: object
      description: An RFC 9457 problem document.
      required:
      - type
      - title
      - status
      - detail
      properties:
        detail:
          type: string
          description: What went wrong and what to do about it.
        status:
          type: integer
          format: int32
          description: The HTTP status code.
          minimum: 0
        title:
          type: string
          description: Short summary (the status's reason phrase).
        type:
          type: string
          description: A URI naming the problem type; `about:blank` means "see the status code".
    Renderer:
      type: string
      description: 'The scene''s renderer: an export format, or `any`.'
      enum:
      - mitsuba3
      - pbrt-v4
      - blender
      - gltf
      - any
    Scene:
      type: object
      description: A scene with its materials' progress.
      required:
      - id
      - name
      - renderer
      - status
      - models
      - outputs
      - created_at
      - counts
      - materials
      - links
      properties:
        counts:
          $ref: '#/components/schemas/SceneCounts'
          description: Counts.
        created_at:
          type: integer
          format: int64
          description: Creation time, Unix ms.
        domain:
          oneOf:
          - $ref: '#/components/schemas/Domain'
            description: 'Its domain (null: the whole hemisphere).'
          - type: 'null'
        id:
          type: integer
          format: int64
          description: Scene id.
        links:
          $ref: '#/components/schemas/SceneLinks'
          description: Links.
        materials:
          type: array
          items:
            $ref: '#/components/schemas/SceneMaterialView'
          description: The materials, in manifest order.
        models:
          type: array
          items:
            $ref: '#/components/schemas/ModelKind'
          description: The models fitted per material.
        name:
          type: string
          description: Its name.
        outputs:
          type: array
          items:
            $ref: '#/components/schemas/Output'
          description: What it makes.
        renderer:
          $ref: '#/components/schemas/Renderer'
          description: Its renderer.
        status:
          $ref: '#/components/schemas/SceneStatus'
          description: Where it is.
    SceneCounts:
      type: object
      description: Counts over a scene's materials.
      required:
      - materials
      - ready
      - queued_jobs
      properties:
        materials:
          type: integer
          description: Materials.
          minimum: 0
        queued_jobs:
          type: integer
          description: Jobs this scene's request queued.
          minimum: 0
        ready:
          type: integer
          description: Materials whose fits are all stored.
          minimum: 0
    SceneFit:
      type: object
      description: One fit of a scene's material.
      required:
      - id
      - model
      - eps
      - href
      properties:
        eps:
          type: number
          format: double
          description: Its ε over the sample set it was fitted on.
        href:
          type: string
          description: The fit's URL.
        id:
          type: integer
          format: int64
          description: Fit id.
        model:
          $ref: '#/components/schemas/ModelKind'
          description: Its model.
    SceneLinks:
      type: object
      description: Links of a scene.
      required:
      - self
      - export
      properties:
        export:
          type: string
          description: The export file (in the renderer's format; for `any`, add `?format=`).
        self:
          type: string
          description: This scene.
    SceneMaterial:
      type: object
      description: One material of a manifest.
      required:
      - material
      - as
      properties:
        as:
          type: string
          description: |-
            Its name in the scene and in exported files: a letter or `_`, then letters, digits and
            `_`, at most 64 characters (an identifier in every format).
          pattern: ^[A-Za-z_][A-Za-z0-9_]{0,63}$
        material:
          type: string
          description: |-
            The material: its sha256 in the service, a path to a MERL file (relative to the
            manifest) on the command line.
          pattern: ^[0-9a-f]{64}$
      additionalProperties: false
    SceneMaterialLinks:
      type: object
      description: Links of a scene's material.
      required:
      - material
      - fits
      properties:
        fits:
          type: string
          description: Its fits under the scene's options.
        job:
          type:
          - string
          - 'null'
          description: The job fitting it (null when every model was stored already).
        material:
          type: string
          description: The material.
        measured_render:
          type:
          - string
          - 'null'
          description: The measured render (with outputs `renders` or `report`).
        render:
          type:
          - string
          - 'null'
          description: The chosen fit's render (with outputs `renders` or `report`, once fitted).
        report:
          type:
          - string
          - 'null'
          description: The material's page (with output `report`).
    SceneMaterialView:
      type: object
      description: One material of a scene and its progress.
      required:
      - as
      - material
      - options_key
      - models
      - status
      - queued
      - fits
      - links
      properties:
        as:
          type: string
          description: Its alias in the scene.
        chosen_fit:
          type:
          - integer
          - 'null'
          format: int64
          description: |-
            The chosen fit (the best-ε fit the renderer expresses; for `any`, the best-ε fit), once
            fitted.
        fits:
          type: array
          items:
            $ref: '#/components/schemas/SceneFit'
          description: The stored fits of the models it needs, with their ε.
        job:
          type:
          - integer
          - 'null'
          format: int64
          description: The job fitting it; null when every model was stored already.
        links:
          $ref: '#/components/schemas/SceneMaterialLinks'
          description: Links.
        material:
          type: string
          description: Its sha256.
        models:
          type: array
          items:
            $ref: '#/components/schemas/ModelKind'
          description: The models the scene needs of it.
        options_key:
          type: string
          description: The options key its fits are stored under.
        queued:
          type: boolean
          description: |-
            Whether this scene's request queued that job (false: an identical request's job, or
            none).
        reused_fits:
          type:
          - array
          - 'null'
          items:
            type: integer
            format: int64
          description: |-
            Fits stored before the scene was submitted and reused by it (in the response to the
            POST only).
        status:
          $ref: '#/components/schemas/JobStatus'
          description: '`succeeded` once every model needed is stored, else its job''s status.'
    ScenePage:
      type: object
      description: A page of scenes, newest first.
      required:
      - items
      - limit
      properties:
        items:
          type: array
          items:
            $ref: '#/components/schemas/SceneSummary'
          description: The scenes.
        limit:
          type: integer
          format: int64
          description: Page size used.
        next_cursor:
          type:
          - string
          - 'null'
          description: Pass as `cursor` for the next page; null on the last page.
    SceneStatus:
      type: string
      description: Where a scene is.
      enum:
      - fitting
      - ready
      - failed
    SceneSummary:
      type: object
      description: A scene in a listing.
      required:
      - id
      - name
      - renderer
      - created_at
      - links
      properties:
        created_at:
          type: integer
          format: int64
          description: Creation time, Unix ms.
        id:
          type: integer
          format: int64
          description: Scene id.
        links:
          $ref: '#/components/schemas/SceneLinks'
          description: Links.
        name:
          type: string
          description: Its name.
        renderer:
          type: string
          description: Its renderer's name.
  securitySchemes:
    bearer:
      type: http
      scheme: bearer
      bearerFormat: ff_ and 64 hex digits, made by `facetfit token create`
      description: 'A token made by `facetfit token create`. Whether one is needed depends on the server''s --auth: off (never), writes (every method but GET, HEAD and OPTIONS) or all.'
security:
- bearer: []
- {}
tags:
- name: materials
  description: MERL files, content-addressed by sha256
- name: jobs
  description: 'Fit jobs: queue, progress, events, cancel'
- name: fits
  description: The stored fits table
- name: scenes
  description: 'Scenes: the fits a renderer needs for a set of materials, and one export file for them all'
- name: pictures
  description: Plots, renders and pages of materials and fits, made on first request and cached by content
- name: ops
  description: Health, metrics, this document
