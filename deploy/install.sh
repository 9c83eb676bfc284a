#!/usr/bin/env bash
# Installs graspline on a robot's onboard computer: the binaries, the configuration, the
# detector model and ONNX Runtime, one systemd unit per process, a system user, and the
# /run and /dev/shm set-up. Run as root from the repository after `cargo build --release`.
#
#   deploy/install.sh [--bin-dir target/release] [--model PATH] [--no-start]
#
# DESTDIR=/some/dir stages the same tree under that directory without touching users or
# systemd (for packaging, or to look at what would be installed).
set -euo pipefail
cd "$(dirname "$0")/.."

bin_dir=target/release
model=services/detection/models/drill_detector_int8.onnx
float_model=services/detection/models/drill_detector.onnx
start=1
while [[ $# -gt 0 ]]; do
    case "$1" in
        --bin-dir) bin_dir="$2"; shift 2 ;;
        --model) model="$2"; shift 2 ;;
        --no-start) start=0; shift ;;
        *) echo "install.sh: unknown argument $1" >&2; exit 2 ;;
    esac
done
dest="${DESTDIR:-}"
prefix="$dest/opt/graspline"
staging=0
[[ -n "$dest" ]] && staging=1

bins=(camera-ingest detector grasp-estimator arm-controller recorder sim-camera graspline)
for b in "${bins[@]}"; do
    [[ -x "$bin_dir/$b" ]] || { echo "install.sh: $bin_dir/$b missing: cargo build --release --workspace" >&2; exit 1; }
done
if [[ $staging -eq 0 && $EUID -ne 0 ]]; then
    echo "install.sh: run as root (or set DESTDIR to stage)" >&2
    exit 1
fi

# 1. The user the stages run as (a system user: logind's RemoveIPC never removes its shm).
if [[ $staging -eq 0 ]] && ! id graspline >/dev/null 2>&1; then
    useradd --system --no-create-home --home-dir /nonexistent --shell /usr/sbin/nologin graspline
    # USB depth cameras are usually group video.
    getent group video >/dev/null && usermod -aG video graspline
fi

# 2. Binaries, model, runtime, docs.
install -d "$prefix/bin" "$prefix/models" "$prefix/lib" "$prefix/share"
for b in "${bins[@]}"; do
    install -m 0755 "$bin_dir/$b" "$prefix/bin/$b"
done
if [[ -f "$model" ]]; then
    install -m 0644 "$model" "$prefix/models/drill_detector_int8.onnx"
else
    echo "install.sh: note: no model at $model; copy one to /opt/graspline/models/drill_detector_int8.onnx" >&2
fi
# The float model it was made from, for comparison ([detector] model_path).
if [[ -f "$float_model" ]]; then
    install -m 0644 "$float_model" "$prefix/models/drill_detector.onnx"
fi
ort=third_party/onnxruntime/libonnxruntime.so.1.32.0
if [[ -f "$ort" ]]; then
    install -m 0644 "$ort" "$prefix/lib/"
else
    echo "install.sh: note: no ONNX Runtime at $ort (scripts/setup.sh fetches it)" >&2
fi
install -m 0644 deploy/README.md "$prefix/share/README.md"
# What `graspline sim` / `eval` read by default (found beside bin/, see graspline-assets):
# the mesh drills with their licences, and the paper's tables.
for d in data/drills/*/; do
    name=$(basename "$d")
    install -d "$prefix/share/drills/$name"
    install -m 0644 "$d"* "$prefix/share/drills/$name/"
done
install -m 0644 data/drills/README.md "$prefix/share/drills/README.md"
install -m 0644 data/paper/paper_tables.json "$prefix/share/paper_tables.json"

# 3. Configuration: never overwrite an edited one; iceoryx2 records go to /run/graspline.
install -d "$dest/etc/graspline"
if [[ ! -f "$dest/etc/graspline/graspline.toml" ]]; then
    sed -e 's|^root_dir = .*|root_dir = "/run/graspline/iox2"|' deploy/graspline.toml \
        > "$dest/etc/graspline/graspline.toml"
    chmod 0644 "$dest/etc/graspline/graspline.toml"
else
    echo "install.sh: keeping the existing /etc/graspline/graspline.toml (new defaults: $prefix/share/graspline.toml)" >&2
fi
install -m 0644 deploy/graspline.toml "$prefix/share/graspline.toml"

# 4. /run/graspline for the iceoryx2 records, recreated at boot.
install -d "$dest/etc/tmpfiles.d"
echo "d /run/graspline 0700 graspline graspline -" > "$dest/etc/tmpfiles.d/graspline.conf"

# 5. The units.
install -d "$dest/etc/systemd/system"
install -m 0644 deploy/systemd/*.service deploy/systemd/graspline.target "$dest/etc/systemd/system/"

# 6. /dev/shm: the pipeline maps ~14 MB for VGA (28 MB with a driver process); check room.
shm_kb=$(df -k --output=size /dev/shm 2>/dev/null | tail -1 | tr -d ' ' || echo 0)
if [[ "${shm_kb:-0}" -lt 65536 ]]; then
    echo "install.sh: warning: /dev/shm is ${shm_kb} kB; give it at least 64 MB" \
         "(in a container: --shm-size=256m; on the host: mount -o remount,size=256M /dev/shm)" >&2
fi

if [[ $staging -eq 1 ]]; then
    echo "install.sh: staged under $dest"
    exit 0
fi
systemd-tmpfiles --create /etc/tmpfiles.d/graspline.conf
systemctl daemon-reload
systemctl enable graspline.target graspline-arm-controller.service graspline-grasp-estimator.service \
    graspline-detector.service graspline-camera-ingest.service
if [[ $start -eq 1 ]]; then
    systemctl restart graspline.target
    echo "install.sh: started; journalctl -fu graspline-arm-controller shows the latency table"
fi
