#!/usr/bin/env bash
# Regenerate this folder's figures, tables and export from the store (results.sqlite).
# Usage, from the repository root:  bash reports/make_reports.sh [OUT]   (OUT defaults to reports)
# Which runs each folder shows is experiments.yaml's `selections:` (`headline` is OUT itself);
# `cgx db import --csv reports/export` first on a new machine.
set -euo pipefail
out="${1:-reports}"
cgx report all --out "$out"
cgx db export --csv "$out/export" --for-reports --carry --gzip metrics   # --carry: unfinished runs resume on the next machine
