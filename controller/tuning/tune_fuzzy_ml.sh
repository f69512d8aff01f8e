#!/usr/bin/env bash
# Reproduces fuzzy_ml's shipped controller/data/fuzzy_mode.fll and
# controller/data/fuzzy_ml_tuned.pbtxt (whose values are FuzzyMlSpec's defaults in
# idl/controllers.proto): builds tune_fuzzy_ml and runs it (NLopt Subplex over the
# training trips of controller/tuning/tune_fuzzy_ml.cpp; no evaluation trip among them).
# Deterministic; a few minutes on one core.
#
# usage: controller/tuning/tune_fuzzy_ml.sh [BUILD_DIR] [tune_fuzzy_ml options...]
#   BUILD_DIR default: build (configured as in README.md)
set -euo pipefail
here="$(cd "$(dirname "$0")/../.." && pwd)"
build="${1:-$here/build}"
shift || true
cmake --build "$build" -j2 --target tune_fuzzy_ml
"$build/controller/tuning/tune_fuzzy_ml" "$@"
