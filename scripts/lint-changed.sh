#!/usr/bin/env bash
# clang-tidy (.clang-tidy) on the C++ sources a branch changes against BASE (default: main), and
# clang-format (.clang-format) on the lines it changes. Exit 0: clean; 1: findings (printed);
# 2: a tool is missing (Debian: apt-get install clang-tidy clang-format).
#
#   scripts/lint-changed.sh [BASE]
#
# Library and program sources only (not tests/ or bench/: GoogleTest's macros are not lapknot's
# naming). A changed header is checked through its library's .cpp of the same name, if there is
# one, else through every changed .cpp that includes it. clang-tidy needs each file's compile
# command: it configures a build tree of its own, build-lint/ (no unity batches, nothing built;
# about 10 s the first time).
set -uo pipefail
cd "$(dirname "$0")/.."
base="${1:-main}"
for tool in clang-tidy git-clang-format; do
  command -v "$tool" > /dev/null || { echo "lint: $tool not found (apt-get install clang-tidy clang-format)" >&2; exit 2; }
done
fork=$(git merge-base "$base" HEAD) || { echo "lint: no common ancestor with '$base'" >&2; exit 2; }
mapfile -t changed < <(git diff --name-only --diff-filter=d "$fork" -- '*.cpp' '*.hpp' | grep -vE '^(tests|bench)/')
# Uncommitted work counts too.
mapfile -t -O "${#changed[@]}" changed < <(git diff --name-only --diff-filter=d HEAD -- '*.cpp' '*.hpp' | grep -vE '^(tests|bench)/')
sources=()
for f in $(printf '%s\n' "${changed[@]}" | sort -u); do
  case "$f" in
    *.cpp) sources+=("$f") ;;
    *.hpp)
      stem=$(basename "$f" .hpp)
      library=${f%%/*}
      found=$(find "$library/src" -name "$stem.cpp" 2> /dev/null | head -1)
      [[ -n "$found" ]] && sources+=("$found")
      ;;
  esac
done
mapfile -t sources < <(printf '%s\n' "${sources[@]}" | grep -v '^$' | sort -u)
status=0
if ((${#sources[@]})); then
  if [[ ! -f build-lint/compile_commands.json ]]; then
    mkdir -p build-lint
    cmake -S . -B build-lint -G Ninja -DCMAKE_BUILD_TYPE=Release -DLAPKNOT_UNITY_BUILD=OFF -DLAPKNOT_BENCHMARKS=OFF \
      > build-lint/configure.log 2>&1 || { echo "lint: cmake configure failed (build-lint/configure.log)" >&2; exit 2; }
  fi
  echo "lint: clang-tidy on ${#sources[@]} file(s) changed since $(git rev-parse --short "$fork"): ${sources[*]}"
  for f in "${sources[@]}"; do
    out=$(clang-tidy -p build-lint --quiet "$f" 2> /dev/null)
    if grep -qE ': (warning|error):' <<< "$out"; then
      echo "$out"
      status=1
    fi
  done
else
  echo "lint: no library or program source changed since $(git rev-parse --short "$fork")"
fi
format=""
if ((${#changed[@]})); then
  format=$(git clang-format --quiet --diff "$fork" -- $(printf '%s\n' "${changed[@]}" | sort -u) 2> /dev/null)
fi
if [[ -n "$format" && "$format" != *"no modified files"* && "$format" != *"did not modify"* ]]; then
  echo "lint: changed lines not in .clang-format's layout (git clang-format $base to fix):"
  echo "$format"
  status=1
fi
[[ $status -eq 0 ]] && echo "lint: clean"
exit $status
