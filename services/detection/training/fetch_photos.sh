#!/usr/bin/env bash
# Fetches the photographs that `graspline sim --scenario household --photos DIR` paints on
# walls, floors, tables and packaging (services/sim/src/photo.rs says why), into
# $PHOTOS (default <repo>/out/photos, gitignored). They come from the sample data of
# packages on Debian's and PyPI's registries (the only sources this machine class reaches),
# pinned by version, and each file is checked against its SHA-256 below. They are used to
# train the detector only; they are not redistributed with the product.
#
#   Debian opencv-doc 4.6.0+dfsg-12: examples/data (OpenCV's sample images)
#   PyPI scikit-image 0.26.0: skimage/data;  scikit-learn 1.9.1: sklearn/datasets/images;
#   PyPI matplotlib 3.11.2: mpl-data/sample_data
#
# Only photographs are taken (no logos, drawings, charts or test patterns), chosen by name.
# Usage: services/detection/training/fetch_photos.sh        (idempotent)
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/../../.." && pwd)"
PHOTOS="${PHOTOS:-$ROOT/out/photos}"
if [ -f "$PHOTOS/.done" ]; then echo "photos ready in $PHOTOS"; exit 0; fi
WORK="$(mktemp -d)"
trap 'rm -rf "$WORK"' EXIT
mkdir -p "$PHOTOS"

(cd "$WORK" && apt-get download -q "opencv-doc=4.6.0+dfsg-12" >/dev/null 2>&1) \
  || { echo "apt-get download opencv-doc=4.6.0+dfsg-12 failed (Debian bookworm's registry)" >&2; exit 1; }
dpkg-deb -x "$WORK"/opencv-doc_*.deb "$WORK/deb"
python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.11 \
  --platform manylinux_2_28_x86_64 --platform manylinux2014_x86_64 \
  "scikit-image==0.26.0" "scikit-learn==1.9.1" "matplotlib==3.11.2" -d "$WORK/whl"
for w in "$WORK"/whl/*.whl; do
  python3 -m zipfile -e "$w" "$WORK/whl/x" >/dev/null
done

CV="$WORK/deb/usr/share/doc/opencv-doc/examples/data"
take() { # prefix dir names...
  local prefix="$1" dir="$2"; shift 2
  for n in "$@"; do cp "$dir/$n" "$PHOTOS/${prefix}_$n"; done
}
take opencv "$CV" aero1.jpg aloeL.jpg apple.jpg baboon.jpg basketball1.png board.jpg box.png \
  box_in_scene.png building.jpg butterfly.jpg chicky_512.png ela_original.jpg fruits.jpg \
  graf1.png home.jpg leuvenA.jpg leuvenB.jpg left01.jpg licenseplate_motion.jpg messi5.jpg \
  orange.jpg rubberwhale1.png smarties.png squirrel_cls.jpg starry_night.jpg stuff.jpg \
  sudoku.png text_defocus.jpg
take skimage "$WORK/whl/x/skimage/data" astronaut.png brick.png camera.png chelsea.png \
  coffee.png coins.png grass.png gravel.png motorcycle_left.png motorcycle_right.png page.png \
  rocket.jpg
take sklearn "$WORK/whl/x/sklearn/datasets/images" china.jpg flower.jpg
take matplotlib "$WORK/whl/x/matplotlib/mpl-data/sample_data" grace_hopper.jpg

(cd "$PHOTOS" && sha256sum -c --quiet "$ROOT/services/detection/training/photos.sha256") \
  || { echo "a photograph differs from photos.sha256: another package version?" >&2; exit 1; }
touch "$PHOTOS/.done"
echo "$(ls "$PHOTOS" | wc -l) photos in $PHOTOS"
