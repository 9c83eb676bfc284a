#!/usr/bin/env bash
# One-time machine set-up, safe to re-run: fetches the ONNX Runtime shared library that the
# detector loads at run time (`ort` with load-dynamic; its own binary download cannot reach
# its host from here). The library comes from the PyPI wheel, which is a plain zip: no Python
# environment is created, pip only downloads.
#
# Result: third_party/onnxruntime/libonnxruntime.so.1.32.0 (gitignored). The detector looks
# there by default; ORT_DYLIB_PATH overrides it (scripts/test.sh and demo.sh export it).
set -euo pipefail
cd "$(dirname "$0")/.."

ORT_VERSION=1.32.0
dest=third_party/onnxruntime
lib="$dest/libonnxruntime.so.$ORT_VERSION"

if [[ -f "$lib" ]]; then
    exit 0
fi

pip_cmd=()
if command -v pip3 >/dev/null 2>&1; then
    pip_cmd=(pip3)
elif command -v pip >/dev/null 2>&1; then
    pip_cmd=(pip)
elif command -v python3 >/dev/null 2>&1 && python3 -m pip --version >/dev/null 2>&1; then
    pip_cmd=(python3 -m pip)
else
    echo "setup.sh: pip is needed to download onnxruntime==$ORT_VERSION from PyPI" >&2
    exit 1
fi

tmp="$(mktemp -d)"
trap 'rm -rf "$tmp"' EXIT
echo "setup.sh: downloading onnxruntime==$ORT_VERSION (wheel) from PyPI" >&2
"${pip_cmd[@]}" download "onnxruntime==$ORT_VERSION" --no-deps --only-binary=:all: \
    --platform manylinux_2_27_x86_64 --platform manylinux_2_28_x86_64 \
    --python-version 3.11 --implementation cp --abi cp311 \
    -d "$tmp" --quiet
wheel="$(ls "$tmp"/onnxruntime-"$ORT_VERSION"-*.whl | head -n1)"

mkdir -p "$dest"
# The wheel is a zip; only the runtime library is needed (it links against libc/libstdc++ only).
# The platform/Python tags are pinned so the same wheel is chosen whatever the local Python is:
# the library inside does not depend on the Python version.
python_unzip() {
    python3 - "$wheel" "$tmp/unz" <<'PY'
import sys, zipfile
with zipfile.ZipFile(sys.argv[1]) as z:
    for n in z.namelist():
        if n.startswith("onnxruntime/capi/libonnxruntime.so"):
            z.extract(n, sys.argv[2])
PY
}
if command -v unzip >/dev/null 2>&1; then
    unzip -q -o "$wheel" 'onnxruntime/capi/libonnxruntime.so*' -d "$tmp/unz"
else
    python_unzip
fi
# Copy under a temporary name first so an interrupted run never leaves a half-written library
# that the "skip if present" check above would accept.
src="$tmp/unz/onnxruntime/capi/libonnxruntime.so.$ORT_VERSION"
if [[ ! -f "$src" ]]; then
    echo "setup.sh: the wheel did not contain libonnxruntime.so.$ORT_VERSION" >&2
    exit 1
fi
cp "$src" "$lib.partial"
mv "$lib.partial" "$lib"
echo "setup.sh: installed $lib" >&2
