#!/usr/bin/env bash
# GPU timings for docs/benchmarks.md (issue #6): voxcast's GPU path and VTK's
# vtkGPUVolumeRayCastMapper on the same GPU, one run, interleaved A B A B.
#
# Scenes (bench/gpu/): ml256-composite and ml256-shaded at 1024², and a 512³ uint16
# Marschner–Lobb volume at 1024².
#
# The device machine has no Rust and no network: everything travels from here.
#   1. Here (network):      bench/gpu.sh prepare
#        builds target/release/voxcast into bench/gpu-bin/, copies ../shared/peers into
#        bench/gpu-bin/peers, downloads the Vulkan/EGL loaders into .gl/ (device README) and
#        the VTK 9.7.2 wheel (133 MB, over one call's 64 MiB) split into .whl/vtk.part-*.
#   2. Device tool, back to back (the machine stays warm 30 s between calls):
#        run(command="bench/gpu.sh stage", carry=[".whl/vtk.part-aa"], timeout_s=120)
#        run(command="bench/gpu.sh stage", carry=[".whl/vtk.part-ab"], timeout_s=120)
#        run(command="bench/gpu.sh stage", carry=[".whl/vtk.part-ac"], timeout_s=120)
#        run(command="bench/gpu.sh run", carry=[".gl", "bench/gpu-bin"], timeout_s=540)
#      `run` without the staged wheel still times voxcast and says VTK was skipped.
#   3. Copy the table from $OUT/gpu-bench.md into docs/benchmarks.md.
set -euo pipefail
cd "$(dirname "${BASH_SOURCE[0]}")/.."
FRAMES=${FRAMES:-20}
STAGE=/tmp/voxcast-vtk-stage

case "${1:-run}" in
prepare)
  cargo build --release --locked -p voxcast-cli
  mkdir -p bench/gpu-bin .whl .gl /tmp/amd64/partial
  for p in /bench/gpu-bin/ /.whl/ /.gl/; do
    grep -qxF "$p" .git/info/exclude || echo "$p" >> .git/info/exclude
  done
  strip -o bench/gpu-bin/voxcast target/release/voxcast
  rm -rf bench/gpu-bin/peers && cp -r ../shared/peers bench/gpu-bin/peers
  o='-oAPT::Architecture=amd64 -oAPT::Architectures=amd64 -oDir::State::Lists=/tmp/amd64'
  apt-get $o update -qq
  (cd .gl && apt-get $o download libvulkan1 libegl1 libglvnd0 libopengl0 libgl1 libglx0 libgles2)
  python3 -m pip download -q --no-deps --only-binary=:all: --python-version 3.12 \
    --implementation cp --platform manylinux2014_x86_64 --platform manylinux_2_17_x86_64 \
    -d /tmp/voxcast-whl vtk==9.7.2
  rm -f .whl/vtk.part-*
  split -b 50M /tmp/voxcast-whl/vtk-9.7.2-*.whl .whl/vtk.part-
  ls -la bench/gpu-bin .whl .gl
  ;;
stage)
  mkdir -p "$STAGE"
  cp .whl/vtk.part-* "$STAGE"/
  ls -la "$STAGE"
  ;;
run)
  OUT=${OUT:-/tmp/voxcast-gpu-out}
  mkdir -p "$OUT"
  for f in .gl/*.deb; do dpkg -x "$f" /; done
  ldconfig
  if [ -f /usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json ]; then
    export VK_DRIVER_FILES=/usr/local/nvidia/share/vulkan/icd.d/nvidia_icd.json
    export __EGL_VENDOR_LIBRARY_FILENAMES=/usr/local/nvidia/share/glvnd/egl_vendor.d/10_nvidia.json
  fi
  export XDG_RUNTIME_DIR=$(mktemp -d)
  nvidia-smi --query-gpu=name,driver_version,memory.total --format=csv,noheader | tee "$OUT/gpu.txt" || true
  VX=bench/gpu-bin/voxcast
  VTK=""
  if ls "$STAGE"/vtk.part-* >/dev/null 2>&1; then
    cat "$STAGE"/vtk.part-* > /tmp/vtk-9.7.2-cp312-cp312-manylinux2014_x86_64.manylinux_2_17_x86_64.whl
    python3 -m pip install -q --no-index --no-deps --no-compile --no-cache-dir --target /tmp/site \
      /tmp/vtk-9.7.2-cp312-cp312-manylinux2014_x86_64.manylinux_2_17_x86_64.whl && VTK=1
    export PYTHONPATH=/tmp/site
  fi
  SCENES="bench/gpu/ml256-composite-1024.json bench/gpu/ml256-shaded-1024.json bench/gpu/ml512-u16-composite.json"
  LOG="$OUT/gpu-bench.log"
  : > "$LOG"
  for round in 1 2 3; do
    for s in $SCENES; do
      echo "== round $round $s voxcast gpu" | tee -a "$LOG"
      $VX bench "$s" --backend gpu --frames "$FRAMES" --warmup 3 2>&1 | tee -a "$LOG"
      if [ -n "$VTK" ]; then
        echo "== round $round $s vtk gpu" | tee -a "$LOG"
        python3 bench/gpu-bin/peers/vtk_render.py "$s" --mapper gpu --frames "$FRAMES" \
          --warmup 3 --out "$OUT/vtk" 2>&1 | tee -a "$LOG" || echo "vtk failed on $s" | tee -a "$LOG"
      fi
    done
  done
  # One image per scene from each, for the agreement figures.
  for s in $SCENES; do
    n=$(basename "$s" .json)
    $VX render "$s" --backend gpu --opaque -o "$OUT/$n.voxcast-gpu.png" 2>&1 | tail -1
  done
  python3 - "$LOG" "$OUT/gpu-bench.md" <<'PY'
import re, statistics, sys
log, out = sys.argv[1], sys.argv[2]
times = {}
who = None
for line in open(log):
    m = re.match(r"== round \d+ (\S+) (voxcast|vtk) gpu", line)
    if m:
        who = (m.group(1).split("/")[-1], m.group(2))
        continue
    m = re.search(r"(?:voxcast|vtk-gpu) median_ms=([\d.]+)", line)
    if m and who:
        times.setdefault(who, []).append(float(m.group(1)))
rows = ["| scene | voxcast GPU (ms, median of rounds) | VTK GPU mapper | VTK / voxcast |", "|---|---|---|---|"]
for scene in sorted({s for s, _ in times}):
    v = times.get((scene, "voxcast"), [])
    k = times.get((scene, "vtk"), [])
    mv = statistics.median(v) if v else float("nan")
    mk = statistics.median(k) if k else float("nan")
    rows.append(f"| {scene} | {mv:.2f} ({' / '.join(f'{x:.2f}' for x in v)}) | {mk:.2f} ({' / '.join(f'{x:.2f}' for x in k)}) | {mk / mv:.2f}× |")
open(out, "w").write("\n".join(rows) + "\n")
print("\n".join(rows))
PY
  ;;
*)
  echo "usage: bench/gpu.sh prepare | stage | run" >&2
  exit 2
  ;;
esac
