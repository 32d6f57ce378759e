#!/usr/bin/env bash
# The library layout as CMake links it, as text: each lapknot library (and the program) with the
# lapknot libraries it links directly, the users above what they use. The picture in
# docs/architecture.md is this script's output; ctest's layout.diagram_matches_cmake runs
# `tools/layout.sh --check docs/architecture.md` so the two cannot drift apart.
#
#   tools/layout.sh                 print the diagram
#   tools/layout.sh --check FILE    compare it with the block between FILE's layout markers
#                                   (exit 1 and a diff when they differ)
#
# It configures the tree into a scratch folder with `cmake --graphviz` (a few seconds, nothing is
# built; benchmarks off) and keeps the nodes named lapknot or lapknot_*: tests, the OpenIGTLink test
# peer and external packages are left out. A level is one more than the highest level a library
# links, so every arrow points down; a cycle is an error.
set -euo pipefail

root=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
check=""
case "${1:-}" in
  "") ;;
  --check) [[ $# -eq 2 ]] || { echo "usage: tools/layout.sh [--check FILE]" >&2; exit 2; }; check=$2 ;;
  *) echo "usage: tools/layout.sh [--check FILE]" >&2; exit 2 ;;
esac

scratch=$(mktemp -d "${TMPDIR:-/tmp}/lapknot-layout.XXXXXX")
trap 'rm -rf "$scratch"' EXIT
cat > "$scratch/CMakeGraphVizOptions.cmake" <<'OPTIONS'
set(GRAPHVIZ_EXTERNAL_LIBS FALSE)
set(GRAPHVIZ_GENERATE_PER_TARGET FALSE)
set(GRAPHVIZ_GENERATE_DEPENDERS FALSE)
OPTIONS
if ! cmake -S "$root" -B "$scratch" -G Ninja -DLAPKNOT_BENCHMARKS=OFF --graphviz="$scratch/layout.dot" \
     > "$scratch/configure.log" 2>&1; then
  cat "$scratch/configure.log" >&2
  echo "layout: configuring $root failed" >&2
  exit 1
fi

# The dot file names each edge in a trailing comment: `"node1" -> "node2"  // lapknot_a -> lapknot_b`.
diagram=$(awk '
  function short(t) { sub(/^lapknot_/, "", t); return t == "lapknot" ? "lapknot (the program)" : t }
  function ours(t) { return t == "lapknot" || t ~ /^lapknot_/ }
  /label = "/ {
    name = $0; sub(/.*label = "/, "", name); sub(/(\\n|").*/, "", name)
    if (ours(name)) known[short(name)] = 1
  }
  /\/\/ [^ ]+ -> [^ ]+$/ {
    from = $(NF - 2); to = $NF
    if (ours(from) && ours(to) && index(deps[short(from)] " ", " " short(to) " ") == 0)
      deps[short(from)] = deps[short(from)] " " short(to)
  }
  END {
    count = 0
    for (n in known) { names[++count] = n; level[n] = -1 }
    # Sort the names (insertion sort: a dozen of them), so the output does not depend on awk.
    for (i = 2; i <= count; i++) for (j = i; j > 1 && names[j - 1] > names[j]; j--) { t = names[j]; names[j] = names[j - 1]; names[j - 1] = t }
    for (pass = 0; pass <= count; pass++) {
      changed = 0
      for (i = 1; i <= count; i++) {
        n = names[i]; split(deps[n], d, " "); best = 0
        for (k in d) { if (level[d[k]] < 0) { best = -1; break } if (level[d[k]] + 1 > best) best = level[d[k]] + 1 }
        if (best >= 0 && best != level[n]) { level[n] = best; changed = 1 }
      }
      if (!changed) break
    }
    top = 0
    for (i = 1; i <= count; i++) {
      if (level[names[i]] < 0) { print "layout: a cycle through " names[i] > "/dev/stderr"; exit 1 }
      if (level[names[i]] > top) top = level[names[i]]
    }
    for (l = top; l >= 0; l--) {
      first = 1
      for (i = 1; i <= count; i++) {
        n = names[i]
        if (level[n] != l) continue
        split(deps[n], d, " "); m = 0
        for (k in d) sorted[++m] = d[k]
        for (a = 2; a <= m; a++) for (b = a; b > 1 && sorted[b - 1] > sorted[b]; b--) { t = sorted[b]; sorted[b] = sorted[b - 1]; sorted[b - 1] = t }
        line = ""
        for (a = 1; a <= m; a++) line = line " " sorted[a]
        printf "%-8s %-22s%s\n", first ? "level " l : "", n, m ? " ->" line : ""
        first = 0
      }
    }
  }' "$scratch/layout.dot" | sed 's/ *$//')

if [[ -z "$check" ]]; then
  printf '%s\n' "$diagram"
  exit 0
fi

[[ -f "$check" ]] || { echo "layout: $check: no such file" >&2; exit 2; }
# The block between the markers, without the fence lines that open and close it.
written=$(awk '/<!-- layout: begin/ { inside = 1; next } /<!-- layout: end/ { inside = 0 } inside && !/^```/' "$check")
if [[ -z "$written" ]]; then
  echo "layout: $check: no diagram between '<!-- layout: begin' and '<!-- layout: end' markers" >&2
  exit 1
fi
if [[ "$written" != "$diagram" ]]; then
  echo "layout: $check: the diagram differs from what CMake links (-: the file, +: CMake); paste tools/layout.sh's output" >&2
  diff <(printf '%s\n' "$written") <(printf '%s\n' "$diagram") >&2 || true
  exit 1
fi
echo "layout: $check matches CMake's link graph"
