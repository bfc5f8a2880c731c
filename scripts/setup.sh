#!/usr/bin/env bash
# Idempotent set-up: python3.11 venv with the pinned wheels, the three ROS-wheel environment fixes, colcon build,
# the numba kernels compiled into their cache.
# A second run only compares stamps and loads the kernel cache: about 3 s.
# Source scripts/env.sh afterwards (run.sh/test.sh do).
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
VENV="${MERGE_VENV:-$ROOT/.venv}"
PY="${PYTHON:-python3.11}"
log() { echo "[setup] $*" >&2; }

# 1. venv + pinned requirements (re-installed only when requirements.txt changes)
if [ ! -x "$VENV/bin/python" ]; then
  command -v "$PY" >/dev/null 2>&1 || { log "$PY not found: the ROS wheels on PyPI are built for CPython 3.11; install it (e.g. \
'uv python install 3.11', or the deadsnakes PPA on Ubuntu) or point PYTHON at one"; exit 1; }
  log "creating venv $VENV"
  "$PY" -m venv "$VENV"
fi
req_hash="$(sha256sum "$ROOT/requirements.txt" | cut -d' ' -f1)"
if [ "$(cat "$VENV/.requirements.sha" 2>/dev/null)" != "$req_hash" ]; then
  log "installing requirements.txt (about a minute on a fresh machine)"
  mkdir -p "$ROOT/log"
  "$VENV/bin/pip" install --disable-pip-version-check -r "$ROOT/requirements.txt" >"$ROOT/log/pip-install.txt" 2>&1 \
    || { grep -v '^WARNING: Location' "$ROOT/log/pip-install.txt" | tail -n 40 >&2; log "pip install failed"; exit 1; }
  echo "$req_hash" > "$VENV/.requirements.sha"
  rm -f "$VENV/.cmake-fixed"
fi

# 2. the wheels' exported CMake targets name the build host's interpreter: point them at ours
if [ ! -f "$VENV/.cmake-fixed" ]; then
  py_inc="$("$VENV/bin/python" -c 'import sysconfig; print(sysconfig.get_paths()["include"])')"
  np_inc="$("$VENV/bin/python" -c 'import numpy; print(numpy.get_include())')"
  { grep -rl --include='*.cmake' '/opt/python/cp311-cp311' "$VENV/share" 2>/dev/null || true; } | while read -r f; do
    sed -i -e "s#/opt/python/cp311-cp311/lib/python3.11/site-packages/numpy/_core/include#${np_inc}#g" \
           -e "s#/opt/python/cp311-cp311/include/python3.11#${py_inc}#g" "$f"
  done
  touch "$VENV/.cmake-fixed"
  log "patched CMake include paths"
fi

# 3. colcon build (skipped when no file under src/ changed since the last build)
src_hash="$(cd "$ROOT" && find src -type f -not -path '*/__pycache__/*' -not -path '*.egg-info/*' -print0 | sort -z | xargs -0 sha256sum | sha256sum | cut -d' ' -f1)"
mkdir -p "$ROOT/log"
if [ "$(cat "$ROOT/build/.src.sha" 2>/dev/null)" != "$src_hash" ] || [ ! -f "$ROOT/install/setup.bash" ]; then
  log "colcon build"
  (
    cd "$ROOT"
    export VIRTUAL_ENV="$VENV" PATH="$VENV/bin:$PATH" AMENT_PREFIX_PATH="$VENV"
    export PYTHON_EXECUTABLE="$VENV/bin/python"
    colcon --log-base "$ROOT/log" build --symlink-install --base-paths src \
      --cmake-args -DPython3_EXECUTABLE="$VENV/bin/python" -DBUILD_TESTING=OFF \
      --event-handlers console_cohesion- summary- >"$ROOT/log/colcon-build.txt" 2>&1 \
      || { tail -n 60 "$ROOT/log/colcon-build.txt" >&2; log "colcon build failed (full log: log/colcon-build.txt)"; exit 1; }
  )
  mkdir -p "$ROOT/build" && echo "$src_hash" > "$ROOT/build/.src.sha"
fi

# 4. the numba kernels compiled into their on-disk cache: a fresh checkout's nodes would otherwise compile them at
#    start-up, about 40 s, while the bridge waits for the graph. Run every time (2 s when cached): numba's own cache
#    check (source time stamps, its version) is the one that knows whether they are current.
(
  set +u
  # shellcheck disable=SC1091
  MERGE_VENV="$VENV" source "$ROOT/scripts/env.sh"
  python -m merge_offline.kernels >&2
) || { log "compiling the kernels failed (python -m merge_offline.kernels)"; exit 1; }
log "ready"
