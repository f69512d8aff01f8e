#!/usr/bin/env bash
# The one style (.clang-format, docs/architecture.md rule 9) over every C++ file git
# tracks: `deploy/format.sh` rewrites them in place, `deploy/format.sh --check` lists
# the files that differ and exits 1 (CI runs it). clang-format is Debian's
# (deploy/install-deps.sh); the version is pinned by the package list, and the check
# refuses another major version, whose output differs.
set -euo pipefail
cd "$(dirname "$0")/.."
expected_major=14
format="${CLANG_FORMAT:-clang-format}"
if ! command -v "$format" >/dev/null; then
  echo "format: $format not found (Debian package clang-format, see deploy/install-deps.sh)" >&2
  exit 2
fi
major=$("$format" --version | sed -E 's/.*version ([0-9]+).*/\1/')
if [ "$major" != "$expected_major" ]; then
  echo "format: clang-format $major found, $expected_major expected (its output differs by version)" >&2
  exit 2
fi
mapfile -t files < <(git ls-files '*.cpp' '*.h' '*.cc' '*.hpp')
case "${1:-}" in
  --check)
    bad=()
    for f in "${files[@]}"; do
      if ! "$format" --dry-run --Werror "$f" >/dev/null 2>&1; then bad+=("$f"); fi
    done
    if [ ${#bad[@]} -gt 0 ]; then
      printf 'format: %d of %d files differ from .clang-format (run deploy/format.sh):\n' "${#bad[@]}" "${#files[@]}" >&2
      printf '  %s\n' "${bad[@]}" >&2
      exit 1
    fi
    echo "format: ${#files[@]} files follow .clang-format"
    ;;
  "")
    "$format" -i "${files[@]}"
    ;;
  *)
    echo "usage: deploy/format.sh [--check]" >&2
    exit 2
    ;;
esac
