#!/usr/bin/env bash
# One-shot, idempotent set-up for a fresh Debian machine (run as root):
# system packages, a virtual environment at .venv/ and the srmgen package in it.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
command -v liggghts >/dev/null 2>&1 || need_apt+=(liggghts)
command -v mpirun >/dev/null 2>&1 || need_apt+=(openmpi-bin)
python3 -c "import venv, ensurepip" >/dev/null 2>&1 || need_apt+=(python3 python3-venv python3-pip)
# The tests open the report in a real headless browser (--browser, from scripts/test.sh).
if [ "${1:-}" = "--browser" ]; then
    command -v chromium >/dev/null 2>&1 || need_apt+=(chromium)
    command -v chromedriver >/dev/null 2>&1 || need_apt+=(chromium-driver)
fi
# Off-screen rendering of stone templates (pyvista/VTK through EGL, no X server).
for pkg in libegl1 libegl-mesa0 libgl1-mesa-dri; do
    dpkg-query -W -f='${Status}' "$pkg" 2>/dev/null | grep -q "ok installed" || need_apt+=("$pkg")
done
if [ ${#need_apt[@]} -gt 0 ]; then
    echo "setup: installing Debian packages: ${need_apt[*]}"
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    # --no-install-recommends: otherwise liggghts pulls ParaView and ~280 packages.
    apt-get install -y -qq --no-install-recommends "${need_apt[@]}"
fi

if [ ! -x .venv/bin/python ]; then
    python3 -m venv .venv
fi
stamp=.venv/.srmgen-installed
if [ ! -f "$stamp" ] || [ pyproject.toml -nt "$stamp" ]; then
    .venv/bin/python -m pip install -q --upgrade pip
    # the tests render stones, read mesh/vtk dumps and sweep on Dask: every extra
    .venv/bin/python -m pip install -q -e ".[viz,dask,test]"
    touch "$stamp"
fi
