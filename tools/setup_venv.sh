#!/usr/bin/env bash
# Create .venv with a Python >= 3.12 found on this machine, and install the pinned dependencies.
# Idempotent: a venv whose stamp matches requirements.lock and pyproject.toml is left alone.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=.venv
STAMP="$VENV/.femdem-setup-stamp"
want="$(cat requirements.lock pyproject.toml | sha256sum | cut -d' ' -f1)"
if [ -x "$VENV/bin/python" ] && [ -f "$STAMP" ] && [ "$(cat "$STAMP")" = "$want" ]; then
  exit 0
fi

find_python() {
  local cands=("${PYTHON:-}" python3.13 python3.12 python3)
  local d
  for d in "$HOME"/.pyenv/versions/3.1[2-9]*/bin/python /usr/local/bin/python3.1[2-9] /usr/bin/python3.1[2-9]; do
    [ -x "$d" ] && cands+=("$d")
  done
  local c
  for c in "${cands[@]}"; do
    [ -n "$c" ] || continue
    command -v "$c" >/dev/null 2>&1 || [ -x "$c" ] || continue
    if "$c" -c 'import sys, venv; sys.exit(0 if sys.version_info >= (3, 12) else 1)' 2>/dev/null; then
      echo "$c"; return 0
    fi
  done
  return 1
}

if [ ! -x "$VENV/bin/python" ]; then
  PY="$(find_python)" || {
    echo "make setup: no Python >= 3.12 with the venv module was found." >&2
    echo "  looked at \$PYTHON, python3.13, python3.12, python3, ~/.pyenv/versions/3.12+ and /usr/(local/)bin." >&2
    echo "  install one (e.g. pyenv install 3.12) or run: make setup PYTHON=/path/to/python3.12" >&2
    exit 1
  }
  echo "make setup: creating $VENV with $PY ($("$PY" --version 2>&1))"
  "$PY" -m venv "$VENV"
fi
"$VENV/bin/python" -m pip install -q --upgrade pip >/dev/null 2>&1 || true
"$VENV/bin/python" -m pip install -q -r requirements.lock
"$VENV/bin/python" -m pip install -q --no-deps --no-build-isolation -e . 
"$VENV/bin/python" -c 'import femdem, rve' 
echo "$want" > "$STAMP"
echo "make setup: $VENV ready"
