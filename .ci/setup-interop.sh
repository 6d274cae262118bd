#!/usr/bin/env bash
# Installs the independent tools our interop tests check against (see ARCHITECTURE.md, "Interop"):
# Debian packages (CloudCompare, CalculiX) and a project-local Python venv in .venv.
# Idempotent: a second run only verifies. Fails loudly if a tool cannot be installed.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v CloudCompare >/dev/null 2>&1 || need_apt+=(cloudcompare)
command -v ccx >/dev/null 2>&1 || need_apt+=(calculix-ccx)
[ -e /usr/lib/x86_64-linux-gnu/libusb-1.0.so.0 ] || need_apt+=(libusb-1.0-0)
if [ ${#need_apt[@]} -gt 0 ]; then
  echo "setup-interop: installing Debian packages: ${need_apt[*]}"
  export DEBIAN_FRONTEND=noninteractive
  apt-get update -qq
  apt-get install -y -qq "${need_apt[@]}" >/dev/null
fi

PY_PACKAGES=(
  "ifcopenshell==0.9.0.post1" pytest "cadquery-ocp==8.0.1" gmsh "open3d-cpu"
  laspy lazrs pymeshlab fast-simplification trimesh geomdl pymeshfix numpy pyinstantmeshes
)
stamp=.venv/.montedoro-interop-v1
if [ ! -f "$stamp" ]; then
  echo "setup-interop: creating .venv with ${PY_PACKAGES[*]}"
  python3 -m venv .venv
  .venv/bin/pip install -q --no-cache-dir --disable-pip-version-check "${PY_PACKAGES[@]}"
  touch "$stamp"
fi
.venv/bin/python -c "import ifcopenshell, OCP, gmsh, open3d, laspy, pymeshlab, fast_simplification, trimesh, geomdl, pymeshfix" \
  || { echo "setup-interop: a Python interop package failed to import" >&2; exit 1; }
command -v CloudCompare >/dev/null || { echo "setup-interop: CloudCompare missing" >&2; exit 1; }
command -v ccx >/dev/null || { echo "setup-interop: CalculiX ccx missing" >&2; exit 1; }
echo "setup-interop: ok"
