# Used by `python -m bench.docker` only, on top of docker-compose.yml, where no image
# registry answers: the services' images come from stand-ins built on this machine from
# Debian's archive (Dockerfile.redis, Dockerfile.postgres, and the Python base the check
# makes with debootstrap; Dockerfile.node for the API image's dashboard stage), so that
# docker-compose.yml itself is what runs.
services:
  redis:
    image: demdoe-standin/redis:7
  postgres:
    image: demdoe-standin/postgres:15
  api:
    build:
      args:
        BASE: demdoe-standin/python:3.11-bookworm
        NODE_BASE: demdoe-standin/node:20
  worker:
    build:
      args:
        BASE: demdoe-standin/python:3.11-bookworm
        DEMDOE_BUILD_JOBS: "2"
  analysis:
    build:
      args:
        BASE: demdoe-standin/python:3.11-bookworm
        NODE_BASE: demdoe-standin/node:20
  beat:
    build:
      args:
        BASE: demdoe-standin/python:3.11-bookworm
        NODE_BASE: demdoe-standin/node:20
