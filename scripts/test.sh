#!/usr/bin/env bash
# The test command of README.md: installs what the tests need when it is
# missing (as root through apt-get and npm; otherwise it says what to install),
# then runs the whole workspace's tests.
set -euo pipefail
cd "$(dirname "$0")/.."

need_apt=()
# Mesa's software Vulkan driver (llvmpipe) for the renderer's tests.
ls /usr/share/vulkan/icd.d/lvp_icd*.json >/dev/null 2>&1 || need_apt+=(mesa-vulkan-drivers libvulkan1 libegl1 libegl-mesa0 libgl1-mesa-dri)
# Mesa's OpenGL (EGL and GLX over llvmpipe): the viewer's window draws with it.
{ ldconfig -p | grep -q 'libEGL_mesa.so.0' && ldconfig -p | grep -q 'libGLX_mesa.so.0'; } ||
  need_apt+=(libegl1 libegl-mesa0 libgl1 libglx-mesa0 libgl1-mesa-dri)
# A virtual X display and input for the viewer's tests.
command -v Xvfb >/dev/null || need_apt+=(xvfb)
command -v xdotool >/dev/null || need_apt+=(xdotool)
command -v xdpyinfo >/dev/null || need_apt+=(x11-utils)
# The X clipboard, for the viewer's clipboard test.
command -v xclip >/dev/null || need_apt+=(xclip)
# A headless Wayland compositor for the viewer's Wayland run.
command -v weston >/dev/null || need_apt+=(weston)
command -v import >/dev/null || need_apt+=(imagemagick)
command -v node >/dev/null || need_apt+=(nodejs npm)
# A C++ compiler for the meshopt crate (meshoptimizer, built from source).
command -v c++ >/dev/null || need_apt+=(g++)

if ((${#need_apt[@]})); then
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
    echo "scripts/test.sh: installing ${need_apt[*]}" >&2
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "${need_apt[@]}" >/dev/null
  else
    echo "scripts/test.sh: missing system packages; install them with:" >&2
    echo "  sudo apt-get install -y --no-install-recommends ${need_apt[*]}" >&2
    exit 1
  fi
fi

# The Khronos glTF validator and three.js, for the export tests.
# (again when the lock file is newer than the installed tree: a package was added)
if [[ -f tests/js/package.json ]] && { [[ ! -f tests/js/node_modules/.package-lock.json ]] ||
  [[ tests/js/package-lock.json -nt tests/js/node_modules/.package-lock.json ]]; }; then
  npm ci --prefix tests/js --no-audit --no-fund --loglevel=error
fi

# manifold3d and trimesh in a local virtual environment, for the STL check
# (crates/sylva-cli/tests/stl_py.rs runs tests/py/check_stl.py with it).
if [[ ! -x tests/py/.venv/bin/python ]]; then
  python3 -m venv tests/py/.venv 2>/dev/null || {
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends python3-venv >/dev/null
      python3 -m venv tests/py/.venv
    else
      echo "scripts/test.sh: install python3-venv (sudo apt-get install python3-venv)" >&2
      exit 1
    fi
  }
  tests/py/.venv/bin/pip install -q manifold3d trimesh numpy
fi
# Blender 5 as a Python module (bpy 5.0.1 is built for Python 3.11), for the
# glTF import check (crates/sylva-cli/tests/blender_py.rs runs
# tests/py/check_gltf_blender.py); it loads libSM, libXi and libxkbcommon.
if ! tests/py/.venv/bin/python -c 'import bpy' >/dev/null 2>&1; then
  need_bpy_libs=()
  for lib in libSM.so.6 libXi.so.6 libxkbcommon.so.0; do
    ldconfig -p 2>/dev/null | grep -q "$lib" || need_bpy_libs+=("$lib")
  done
  if ((${#need_bpy_libs[@]})); then
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null; then
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends libsm6 libxi6 libxkbcommon0 >/dev/null
    else
      echo "scripts/test.sh: Blender's module needs ${need_bpy_libs[*]}; install them with:" >&2
      echo "  sudo apt-get install -y --no-install-recommends libsm6 libxi6 libxkbcommon0" >&2
      exit 1
    fi
  fi
  tests/py/.venv/bin/pip install -q bpy==5.0.1
fi
export SYLVA_TEST_PYTHON="$PWD/tests/py/.venv/bin/python"

cargo test --workspace "$@"
