# The whole service on one Docker host: `docker compose up --scale worker=4`.
# Images are built from deploy/; runs and reports live on the shared `runs` volume.
x-demdoe-env: &demdoe-env
  DEMDOE_DATABASE_URL: postgresql+psycopg://demdoe:demdoe@postgres:5432/demdoe
  DEMDOE_REDIS_URL: redis://redis:6379/0
  DEMDOE_RUNS_ROOT: /data/runs

services:
  redis:
    image: redis:7-alpine
    command: ["redis-server", "--save", "", "--appendonly", "no"]
    healthcheck:
      test: ["CMD", "redis-cli", "ping"]
      interval: 10s
      timeout: 3s
      retries: 5

  postgres:
    image: postgres:15-alpine
    environment:
      POSTGRES_USER: demdoe
      POSTGRES_PASSWORD: demdoe
      POSTGRES_DB: demdoe
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U demdoe"]
      interval: 10s
      timeout: 3s
      retries: 5

  api:
    build:
      context: .
      dockerfile: deploy/Dockerfile.api
    environment:
      <<: *demdoe-env
      DEMDOE_REQUIRE_SOLVER: "false"
    ports:
      - "${DEMDOE_PORT:-8000}:8000"  # the host's port (DEMDOE_PORT=8080 docker compose up)
    volumes:
      - runs:/data/runs
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy

  worker:
    build:
      context: .
      dockerfile: deploy/Dockerfile.worker
    environment:
      <<: *demdoe-env
      # SIGTERM (docker compose stop, scaling down) ends the run at once and hands it back
      # to the queue instead of waiting for it (docs/cluster.md)
      REMAP_SIGTERM: SIGQUIT
    command: ["demdoe", "worker", "--queues", "simulation"]
    shm_size: 1gb  # OpenMPI's shared-memory transport between a run's ranks
    volumes:
      - runs:/data/runs
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy

  analysis:
    build:
      context: .
      dockerfile: deploy/Dockerfile.api
    environment:
      <<: *demdoe-env
    command: ["demdoe", "worker", "--queues", "analysis", "--concurrency", "1"]
    healthcheck:
      disable: true  # the image's check asks for the API's /health, which only api serves
    volumes:
      - runs:/data/runs
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy

  beat:
    build:
      context: .
      dockerfile: deploy/Dockerfile.api
    environment:
      <<: *demdoe-env
    command: ["demdoe", "beat"]
    healthcheck:
      disable: true  # as for analysis
    depends_on:
      redis:
        condition: service_healthy
      postgres:
        condition: service_healthy

volumes:
  pgdata:
  runs:
