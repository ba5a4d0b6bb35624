# groundstation: build on Debian 12 (OpenCV 4.6 from Debian), run on a slim Debian 12 with the
# OpenCV runtime libraries (the binary links OpenCV dynamically).
FROM rust:1.95-bookworm AS build
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      pkg-config clang libclang-dev libopencv-dev libopencv-contrib-dev protobuf-compiler \
      libsqlite3-dev libfontconfig1-dev libfreetype-dev \
    && rm -rf /var/lib/apt/lists/*
WORKDIR /src
COPY . .
RUN cargo build --release --bin groundstation \
    && cp target/release/groundstation /usr/local/bin/groundstation

# The integration-test image: the toolchain plus the sources, runs the suite against the
# compose PostgreSQL (see docker-compose.yml, service `tests`).
FROM build AS tests
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      python3-venv opencv-data postgresql-client \
    && rm -rf /var/lib/apt/lists/* \
    && python3 -m venv /venv && /venv/bin/pip install -q "grpcio>=1.60" "grpcio-tools>=1.60"
ENV GS_TEST_PYTHON=/venv/bin/python
CMD ["cargo", "test", "--release", "-p", "groundstation", "--tests"]

FROM debian:bookworm-slim AS runtime
RUN apt-get update -qq && apt-get install -y -qq --no-install-recommends \
      libopencv-core406 libopencv-imgproc406 libopencv-imgcodecs406 libopencv-video406 \
      libopencv-videoio406 libopencv-objdetect406 libopencv-features2d406 libopencv-calib3d406 \
      libopencv-flann406 libopencv-contrib406 opencv-data ca-certificates curl \
    && rm -rf /var/lib/apt/lists/*
COPY --from=build /usr/local/bin/groundstation /usr/local/bin/groundstation
RUN useradd --system --home /var/lib/groundstation --create-home groundstation
USER groundstation
WORKDIR /var/lib/groundstation
ENV GS_GRPC_ADDR=0.0.0.0:50051 GS_HTTP_ADDR=0.0.0.0:8080
EXPOSE 50051 8080
HEALTHCHECK --interval=10s --timeout=3s --retries=5 CMD curl -fsS http://127.0.0.1:8080/healthz || exit 1
ENTRYPOINT ["groundstation"]
CMD ["serve"]
