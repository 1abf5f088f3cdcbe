#!/usr/bin/env bash
# Time-limited frames as users get them, through dtracer_server with local
# clients, against fixed frames of the same server at equal wall time
# (docs/accuracy.md §4, "Through the server"):
#
#   bench/accuracy/display_time_limit.sh [OUT]     # default out/display-time-limit
#
# Per scene (SCENES, default cornell; 320x240, B = 5, CLIENTS local clients,
# default 2) and time limit (LIMITS, default "1 3 10" seconds), three ways
# of asking for the same frame: headless (--time-limit T), the display
# (its time limit set to T, under xvfb-run; skipped without it) and the
# real-time mode (--mode realtime, a camera path that stands still for
# 3 T, every frame time-limited). Fixed frames of FIXED spp (default "16 32
# 64 128 256 512") give the curve of RMSE against frame time. A frame's time
# is the server's "frame k in T s"; RMSE is against the 2048-spp references
# of bench/peer/peer_compare.py (out/peer/refs, their own variance taken
# out: bench/peer/image_mse.py, which needs Mitsuba: bench/peer/install-peer.sh).
# BUILD (default build) holds dtracer_server. TABLE_ONLY=1 prints the table
# again from OUT without rendering. The host's speed can drift between the
# fixed frames and the others (two cores shared with other machines): the
# column "speed" is each frame's samples/s over the fixed frames' median, so
# a row whose frame ran slow shows it (a time-limited frame's samples cost a
# few per cent more than a fixed frame's, its pixels being the harder ones).
set -euo pipefail
cd "$(dirname "$0")/../.."
out=${1:-out/display-time-limit}
build=${BUILD:-build}
scenes=${SCENES:-cornell}
limits=${LIMITS:-1 3 10}
fixed=${FIXED:-16 32 64 128 256 512}
clients=${CLIENTS:-2}
refs=${REFS:-out/peer/refs}

python3 -c "import mitsuba" 2> /dev/null || {
  echo "display_time_limit.sh: needs Mitsuba 3's Python module for the EXRs (bash bench/peer/install-peer.sh)" >&2
  exit 2
}

server() {  # server LOG ARGS...: runs dtracer_server, its log in LOG
  local log=$1
  shift
  "$build/dtracer_server" "$@" > "$log" 2>&1 || { cat "$log" >&2; exit 1; }
}

for s in $scenes; do
  [[ -z ${TABLE_ONLY:-} ]] || break
  [[ -f $refs/$s-dt-ref-a.exr ]] || {
    echo "display_time_limit.sh: no $refs/$s-dt-ref-a.exr (run bench/peer/peer_compare.py first)" >&2
    exit 2
  }
  d=$out/$s
  mkdir -p "$d"
  common=("scenes/$s/$s.3ds" "scenes/$s/$s.cfg" 320 240 --local-clients "$clients" --algorithm pt
    --bounces 5)
  for n in $fixed; do
    server "$d/fixed-$n.log" "${common[@]}" --headless --psm off --spp "$n" -o "$d/fixed-$n.exr"
  done
  # A path that stands still at the scene's own camera (--describe's), for the real-time mode.
  view=$("$build/dtracer_server" "scenes/$s/$s.3ds" "scenes/$s/$s.cfg" 320 240 --describe 2> /dev/null |
    sed -n 's/^camera *at \(.*\) looking at \(.*\), vertical fov \(.*\)$/\1 \2 \3/p')
  [[ -n $view ]] || { echo "display_time_limit.sh: --describe printed no camera for $s" >&2; exit 1; }
  for t in $limits; do
    server "$d/headless-$t.log" "${common[@]}" --headless --time-limit "$t" -o "$d/headless-$t.exr"
    printf '0 %s\n%s %s\n' "$view" "$(python3 -c "print(3 * $t)")" "$view" > "$d/still.txt"
    rm -f "$d/realtime-$t-"*.exr  # a frame count of an earlier run would linger
    server "$d/realtime-$t.log" "${common[@]}" --headless --time-limit "$t" --path "$d/still.txt" \
      --mode realtime -o "$d/realtime-$t-%04d.exr"
    if command -v xvfb-run > /dev/null; then
      printf 'wait 600\nexport %s\nquit\n' "$d/display-$t.exr" > "$d/display-$t.txt"
      xvfb-run -a -s "-screen 0 1280x800x24" "$build/dtracer_server" "${common[@]}" \
        --time-limit "$t" --gui-script "$d/display-$t.txt" > "$d/display-$t.log" 2>&1 ||
        { cat "$d/display-$t.log" >&2; exit 1; }
    fi
  done
done

python3 - "$out" "$refs" "$clients" "$scenes" "$limits" "$fixed" <<'EOF'
import glob, math, os, re, subprocess, sys
out, refs, clients, scenes, limits, fixed = *sys.argv[1:4], *[a.split() for a in sys.argv[4:]]
import mitsuba as mi
mi.set_variant("scalar_rgb")
import numpy as np

def frame_seconds(log):  # the server's "frame k (...) in T s" or the display's "refined frame k (...) in T s"
    return [float(m.group(1)) for m in re.finditer(r"frame \d+ \(.*?\) in ([0-9.e-]+) s", open(log).read())]

def mse_of(ref_a, ref_b, images):  # one image_mse.py run: the references are read once
    text = subprocess.run(["python3", "bench/peer/image_mse.py", ref_a, ref_b, *images],
                          capture_output=True, text=True, check=True).stdout
    return {m.group(1): float(m.group(2)) for m in re.finditer(r"^(.+): MSE ([0-9.e+-]+)", text, re.M)}

def speed(log):  # the last samples/s the log reports (a sequence's: over all its frames)
    rates = re.findall(r"([0-9.e+]+) samples/s", open(log).read())
    return float(rates[-1]) if rates else float("nan")

def spp(image):
    return float(np.array(mi.Bitmap(image))[..., 3].mean())

print("| clients | scene | asked as | limit s | frame s | mean spp | speed | RMSE "
      "| fixed RMSE at equal time | **RMSE / fixed's** |")
print("|---:|---|---|---:|---:|---:|---:|---:|---:|---:|")
for s in scenes:
    d = os.path.join(out, s)
    a, b = (os.path.join(refs, f"{s}-dt-ref-{h}.exr") for h in "ab")
    mse = mse_of(a, b, sorted(glob.glob(f"{d}/*.exr")))
    curve = sorted((frame_seconds(f"{d}/fixed-{n}.log")[0], math.sqrt(mse[f"{d}/fixed-{n}.exr"]))
                   for n in fixed)
    def fixed_at(t):  # log-log between the fixed frames' points, extended at the ends
        pts = [(math.log(x), math.log(y)) for x, y in curve]
        i = max(1, min(len(pts) - 1, sum(1 for x, _ in pts if x < math.log(t))))
        (x0, y0), (x1, y1) = pts[i - 1], pts[i]
        return math.exp(y0 + (y1 - y0) * (math.log(t) - x0) / (x1 - x0))
    fixed_speed = sorted(speed(f"{d}/fixed-{n}.log") for n in fixed)[len(fixed) // 2]
    for t in limits:
        runs = [("headless", [f"{d}/headless-{t}.exr"], f"{d}/headless-{t}.log")]
        frames = sorted(glob.glob(f"{d}/realtime-{t}-*.exr"))
        runs.append(("realtime", frames, f"{d}/realtime-{t}.log"))
        if os.path.exists(f"{d}/display-{t}.exr"):
            runs.append(("display", [f"{d}/display-{t}.exr"], f"{d}/display-{t}.log"))
        for name, images, log in runs:
            seconds = frame_seconds(log)[: len(images)]
            rmse = [math.sqrt(mse[im]) for im in images]
            ratios = [r / fixed_at(x) for r, x in zip(rmse, seconds)]
            mean = lambda v: sum(v) / len(v)
            print(f"| {clients} | {s} | {name} ({len(images)} frame{'s' if len(images) > 1 else ''}) | {t} "
                  f"| {mean(seconds):.2f} | {mean([spp(im) for im in images]):.1f} "
                  f"| {speed(log) / fixed_speed:.2f} | {mean(rmse):.5f} "
                  f"| {mean([fixed_at(x) for x in seconds]):.5f} | **{mean(ratios):.3f}** |")
EOF
