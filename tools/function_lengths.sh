#!/usr/bin/env bash
# The functions of lapknot's libraries and programs (every tracked .cpp/.hpp outside tests/ and
# bench/) longer than N lines (default 80), longest first, from universal-ctags' start and end
# lines (a lambda counts in the function that holds it). Issue 27: a function that long is split
# into named steps that read top-down.
#
#   tools/function_lengths.sh [--check] [N]
#
# --check: exit 1 when any function is longer than N (ctest layout.functions_within_80_lines).
set -euo pipefail
cd "$(dirname "$0")/.."
check=0
if [[ "${1:-}" == "--check" ]]; then
  check=1
  shift
fi
limit="${1:-80}"
command -v ctags > /dev/null || { echo "function_lengths: ctags not found (apt-get install universal-ctags)" >&2; exit 2; }
ctags --version 2> /dev/null | grep -q "Universal Ctags" || { echo "function_lengths: needs Universal Ctags (apt-get install universal-ctags)" >&2; exit 2; }
mapfile -t files < <(git ls-files '*.cpp' '*.hpp' | grep -vE '^(tests|bench)/')
long=$(ctags --languages=C++ --kinds-C++=f --fields=+ne -f - "${files[@]}" |
  awk -F'\t' -v limit="$limit" '
    $1 !~ /^__anon/ {
      start = ""; end = ""
      for (i = 4; i <= NF; ++i) {
        if ($i ~ /^line:/) start = substr($i, 6)
        if ($i ~ /^end:/) end = substr($i, 5)
      }
      if (start != "" && end != "" && end - start + 1 > limit) printf "%d %s:%d %s\n", end - start + 1, $2, start, $1
    }' | sort -rn)
if [[ -z "$long" ]]; then
  echo "function_lengths: no function over $limit lines in ${#files[@]} files"
  exit 0
fi
echo "function_lengths: over $limit lines (lines, where, name):"
echo "$long"
[[ $check -eq 1 ]] && exit 1
exit 0
