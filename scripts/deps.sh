#!/usr/bin/env bash
# Installs the Debian packages groundstation needs to build, run and test (as root).
set -euo pipefail
need_sudo=""
[ "$(id -u)" -eq 0 ] || need_sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$need_sudo apt-get update -qq
# OpenCV (only the modules in use are bound; see Cargo.toml), its cascades, the bindings'
# clang, protoc for the gRPC API, fonts for plots, PostgreSQL and Chromium for tests.
$need_sudo apt-get install -y -qq --no-install-recommends \
  build-essential pkg-config clang libclang-dev \
  libopencv-dev libopencv-contrib-dev opencv-data \
  protobuf-compiler libsqlite3-dev fonts-dejavu-core libfontconfig1-dev libfreetype-dev \
  ca-certificates curl "$@"
