#!/usr/bin/env bash
# Builds the operator UI into web/ui/dist (npm ci from the committed lock file, then esbuild).
set -euo pipefail
cd "$(dirname "$0")/../web/ui" && npm ci --no-audit --no-fund --loglevel=error && npm run build --silent
