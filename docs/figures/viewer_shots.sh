#!/bin/sh
# The viewer screenshots in docs/figures (viewer_<world>.png), taken by the
# Rerun viewer itself from each world's saved recording, headless, on Mesa's
# software Vulkan (a machine without a GPU will do).
#
# Needs: a `rerun` of the SDK's version on PATH and Pillow in its Python
# (`pip install rerun-sdk==0.36.3 pillow`), and Debian's `mesa-vulkan-drivers`.
# Each shot is cropped to the layout's views (the viewer's side panels and
# notices cut away) and halved. From the checkout:
#
#     sh docs/figures/viewer_shots.sh
#
# COBOT names the cobot binary (default: `cargo run --release --`).
set -eu
cd "$(dirname "$0")/../.."
cobot=${COBOT:-"cargo run --quiet --release --"}
command -v rerun >/dev/null || {
    echo "no rerun on PATH: pip install rerun-sdk==0.36.3" >&2
    exit 2
}
rerun --version | grep -q " 0.36.3 " || {
    echo "rerun is not 0.36.3: pip install rerun-sdk==0.36.3" >&2
    exit 2
}
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
for world in study_walls jib_load scooter_obstacle arm4_paper; do
    $cobot run "$world" --save "$work/$world.rrd" --quiet
    RERUN_ANALYTICS=0 rerun --headless --renderer vulkan --bind 127.0.0.1 \
        --screenshot-to "$work/$world.png" \
        --window-size 1600x1000 "$work/$world.rrd" 2>/dev/null
    python3 - "$work/$world.png" "docs/figures/viewer_$world.png" <<'PY'
import sys
from PIL import Image
shot = Image.open(sys.argv[1]).convert("RGB")
w, h = shot.size
# The views: right of the sources and blueprint panel, left of the selection
# panel and its notices, above the time panel (in shares of the window).
views = shot.crop((int(0.125 * w), int(0.027 * h), int(0.79 * w), int(0.75 * h)))
views = views.resize((views.width // 2, views.height // 2), Image.LANCZOS)
views.save(sys.argv[2], optimize=True)
PY
    echo "docs/figures/viewer_$world.png"
done
