#!/usr/bin/env bash
# README command 2: install what is missing, build with warnings on, run every test through ctest.
# `--sanitize` does the same in a separate ASan+UBSan build (CI runs both).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
if [[ "${1:-}" == "--sanitize" ]]; then
  make --no-print-directory test-asan
else
  make --no-print-directory test
fi
