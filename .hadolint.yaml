# hadolint settings for Dockerfile (run by .ci/run). Every finding at warning level or above
# fails CI; no rule is ignored.
failure-threshold: warning
