# PostgreSQL + groundstation, and a `tests` service that runs the integration suite against
# the compose PostgreSQL:  docker-compose up -d groundstation ; docker-compose run --rm tests
version: "3.8"

services:
  postgres:
    image: postgres:15-bookworm
    environment:
      POSTGRES_USER: groundstation
      POSTGRES_PASSWORD: groundstation
      POSTGRES_DB: groundstation
    volumes:
      - pgdata:/var/lib/postgresql/data
    healthcheck:
      test: ["CMD-SHELL", "pg_isready -U groundstation -d groundstation"]
      interval: 5s
      timeout: 3s
      retries: 10

  groundstation:
    build:
      context: .
      target: runtime
    environment:
      GS_DATABASE_URL: postgres://groundstation:groundstation@postgres:5432/groundstation
      GS_GRPC_ADDR: 0.0.0.0:50051
      GS_HTTP_ADDR: 0.0.0.0:8080
      RUST_LOG: info
    ports:
      - "50051:50051"
      - "8080:8080"
    depends_on:
      postgres:
        condition: service_healthy
    healthcheck:
      test: ["CMD", "curl", "-fsS", "http://127.0.0.1:8080/readyz"]
      interval: 10s
      timeout: 3s
      retries: 10
    restart: unless-stopped

  tests:
    build:
      context: .
      target: tests
    environment:
      # The tests create a fresh database per test on this server.
      GS_TEST_POSTGRES_URL: postgres://groundstation:groundstation@postgres:5432/groundstation
      GS_SHARED_DATA: /shared/data
    volumes:
      - ../shared/data:/shared/data:ro
    depends_on:
      postgres:
        condition: service_healthy
    profiles: ["tests"]

volumes:
  pgdata:
