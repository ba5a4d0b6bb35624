#!/usr/bin/env bash
# The main job on a fresh Debian 12 machine, as root: installs what the service needs,
# builds it, starts it on the embedded SQLite default and flies the simulated drone into it.
# Pass --exit to stop after the flight; otherwise it keeps serving until Ctrl-C.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/deps.sh python3-pip
# The learned person detector (without it the 2D stage falls back to HOG with a warning).
bash scripts/models.sh
cargo build --release --bin groundstation
exec ./target/release/groundstation demo "$@"
