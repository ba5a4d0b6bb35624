#!/usr/bin/env bash
# Installs what bench/peers/mtdt2d_classical.py needs (as root): Debian's OpenCV-Python and
# SciPy, the same OpenCV 4.6 the Rust side links, so both pipelines call the same MOG2 code.
# `groundstation bench mtdt2d` runs the peer with /usr/bin/python3 (--python to change it).
# Alternative without apt: python3 -m venv .venv && .venv/bin/pip install
#   opencv-python-headless scipy, then pass --python .venv/bin/python.
set -euo pipefail
need_sudo=""
[ "$(id -u)" -eq 0 ] || need_sudo="sudo"
export DEBIAN_FRONTEND=noninteractive
$need_sudo apt-get install -y -qq --no-install-recommends python3-opencv python3-scipy
