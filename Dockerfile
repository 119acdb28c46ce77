# facetfit: the fitting service as a container.
#
# No Docker engine exists where this project is built, so CI cannot build this image; instead
# .ci/run lints this file with hadolint and runs the build stage's `RUN cargo build` line
# below, verbatim, natively (it reads it from this file), then smoke-tests that binary.
#
#   docker build -t facetfit .
#   docker run -p 8080:8080 -v facetfit-data:/data facetfit          # add --demo for a sample
#   curl http://localhost:8080/healthz

ARG RUST_VERSION=1.95.0

FROM rust:${RUST_VERSION}-slim-bookworm AS build
WORKDIR /src
COPY Cargo.toml Cargo.lock ./
COPY src ./src
COPY migrations ./migrations
COPY benches ./benches
RUN cargo build --release --locked --bin facetfit

FROM debian:bookworm-slim AS runtime
# The binary links only libc, libm and libgcc_s (bundled SQLite, no TLS): nothing to install.
RUN useradd --system --uid 10001 --user-group --home-dir /data --no-create-home facetfit \
    && mkdir -p /data \
    && chown facetfit:facetfit /data
COPY --from=build /src/target/release/facetfit /usr/local/bin/facetfit
USER 10001:10001
ENV FACETFIT_DATA_DIR=/data \
    FACETFIT_LISTEN=0.0.0.0:8080 \
    FACETFIT_LOG_JSON=true
VOLUME ["/data"]
EXPOSE 8080
STOPSIGNAL SIGTERM
ENTRYPOINT ["facetfit", "serve"]
