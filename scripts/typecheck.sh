#!/usr/bin/env bash
# Type-check furuta_pin as installed, so that the folders pyproject.toml maps into the
# package (controllers/, viz/) are checked under their package names. mypy --strict;
# its settings are in pyproject.toml. Usage: bash scripts/typecheck.sh
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
site="$(mktemp -d)"
trap 'rm -rf "$site"' EXIT
python -m pip install --quiet --no-deps --no-build-isolation --target "$site" "$root" 2>/dev/null \
    || python -m pip install --quiet --no-deps --target "$site" "$root"
cd "$site"
MYPYPATH="$site" python -m mypy --config-file "$root/pyproject.toml" -p furuta_pin
