#!/usr/bin/env bash
# Lint: clang-format (.clang-format) on every C++ source, then clang-tidy (.clang-tidy) on the translation units
# of core/src and model/src (the ones without PCL/OpenCV headers, so the run stays short).
#   bash scripts/lint.sh [BUILD_DIR]     BUILD_DIR (default build) must hold compile_commands.json:
#                                        a configure is enough, clang-tidy needs no build of core/model.
# Exits non-zero on any finding. LINT_JOBS sets clang-tidy's parallelism (default: nproc).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd -P)
build=${1:-$root/build}
case "$build" in /*) ;; *) build=$PWD/$build ;; esac  # relative to where it was called from
cd "$root"
jobs=${LINT_JOBS:-$(nproc)}
start=$(date +%s)

pick() {  # the first of the named tools that exists
  for t in "$@"; do
    if command -v "$t" >/dev/null 2>&1; then echo "$t"; return 0; fi
  done
  echo "lint: none of $* found (bash scripts/install-deps.sh)" >&2
  return 1
}
clang_format=$(pick clang-format clang-format-14)
clang_tidy=$(pick clang-tidy clang-tidy-14)

status=0

# ---- clang-format ------------------------------------------------------------------------------
mapfile -t format_files < <(git ls-files '*.cpp' '*.h' | grep -v -e '^tests/data/' -e '^fuzz/corpus')
echo "lint: $clang_format --dry-run --Werror on ${#format_files[@]} source files"
if "$clang_format" --dry-run --Werror "${format_files[@]}"; then
  echo "lint: clang-format: clean"
else
  echo "lint: clang-format: sources differ from .clang-format (fix: git ls-files '*.cpp' '*.h' | xargs $clang_format -i)"
  status=1
fi

# ---- clang-tidy --------------------------------------------------------------------------------
if [ ! -f "$build/compile_commands.json" ]; then
  echo "lint: $build/compile_commands.json missing: configure first (cmake -S . -B $build -G Ninja)" >&2
  exit 1
fi
# The CGAL translation unit (triangulate.cpp, ~100 s here) takes as long as most of the others together:
# it goes first so that it never starts last with the other core idle. That is why this is an xargs loop and not
# run-clang-tidy: run-clang-tidy takes the files in Python's set order, which changes from run to run.
heavy=(model/src/triangulate.cpp)
tidy_files=("${heavy[@]}")
for f in core/src/*.cpp model/src/*.cpp; do
  case " ${heavy[*]} " in *" $f "*) ;; *) tidy_files+=("$f") ;; esac
done
missing=()
for f in "${tidy_files[@]}"; do
  grep -q "\"file\": \"$root/$f\"" "$build/compile_commands.json" || missing+=("$f")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "lint: not in $build/compile_commands.json: ${missing[*]} (configure $build anew)" >&2
  exit 1
fi
echo "lint: $clang_tidy -p $build on ${#tidy_files[@]} files, $jobs at a time (checks: .clang-tidy)"
logs=$(mktemp -d)
trap 'rm -rf "$logs"' EXIT
export clang_tidy build logs
# One log per file, printed whole once that file is done, so that parallel output does not interleave.
printf '%s\n' "${tidy_files[@]}" | xargs -P "$jobs" -I{} bash -c '
  f=$1; log=$logs/$(echo "$f" | tr / _).log; t0=$(date +%s)
  if "$clang_tidy" -p "$build" --quiet "$f" >"$log" 2>&1; then rc=0; else rc=$?; fi
  out=$(grep -v -e "^[0-9]* warnings\? generated\.$" -e "^Suppressed [0-9]* warnings" \
          -e "^Use -header-filter=" "$log" || true)
  if [ $rc -eq 0 ]; then line="lint:   $f ($(( $(date +%s) - t0 )) s)"; else line="lint:   $f FAILED (clang-tidy exit $rc)"; fi
  if [ -n "$out" ]; then printf "%s\n%s\n" "$out" "$line"; else printf "%s\n" "$line"; fi
  exit $(( rc == 0 ? 0 : 1 ))' _ {} || status=1

if [ "$status" -eq 0 ]; then
  echo "lint: clang-tidy: clean ($(( $(date +%s) - start )) s)"
else
  echo "lint: FAILED ($(( $(date +%s) - start )) s)"
fi
exit "$status"
