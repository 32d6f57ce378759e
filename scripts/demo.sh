#!/usr/bin/env bash
# README command 1: install what is missing, build, and run the demo (scripted instruments and virtual trainees, SQLite in
# a local file). Extra arguments go to `lapknot demo`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
make --no-print-directory build
./build/apps/lapknot/lapknot demo "$@"
