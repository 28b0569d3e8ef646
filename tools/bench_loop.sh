#!/usr/bin/env bash
# The loop's wake-up latency against cyclictest, same policy (SCHED_FIFO), priority, interval,
# number of loops, CPU affinity and PM QoS wake-up latency request, run one after the other
# RUNS times (the order alternating), and the compute time per tick (figures, not a gate).
# Goal: the loop adds nothing measurable to cyclictest's latency.
#   tools/bench_loop.sh [TICKS] [PERIOD_US] [PRIORITY]     (defaults 10000, 1000, 80)
# Environment:
#   RUNS=N           interleaved pairs (default 1); with N > 1 the medians and ranges follow
#   CPU=C            pin both to CPU C (bench_loop --cpu, cyclictest -a); default: no affinity
#   DMA_LATENCY=US   both hold /dev/cpu_dma_latency at US µs (bench_loop --cpu-dma-latency,
#                    cyclictest --latency); default -1: neither does (cyclictest --laptop).
#                    cyclictest on its own holds it at 0, which the loop does not by default.
#   CT_DMA_LATENCY=US  cyclictest's alone (default: DMA_LATENCY); DMA_LATENCY=-1 CT_DMA_LATENCY=0
#                    is the comparison this script made before issue 11 item 3 (unfair to the loop)
#   BENCH_ARGS="..." more bench_loop options (e.g. --config FILE)
# Needs rt-tests (cyclictest) and a release build (tools/build.sh release).
set -euo pipefail
cd "$(dirname "$0")/.."
TICKS=${1:-10000}
PERIOD=${2:-1000}
PRIO=${3:-80}
RUNS=${RUNS:-1}
CPU=${CPU:--1}
DMA=${DMA_LATENCY:--1}
CT_DMA=${CT_DMA_LATENCY:-$DMA}
BENCH=${DOCKHIL_BUILD:-build/release}/bench/bench_loop
command -v cyclictest >/dev/null || { echo "bench_loop: cyclictest missing (apt-get install rt-tests)"; exit 2; }
[ -x "$BENCH" ] || { echo "bench_loop: $BENCH missing (bash tools/build.sh release)"; exit 2; }
bargs=(--ticks "$TICKS" --period-us "$PERIOD" --priority "$PRIO" --cpu "$CPU" --cpu-dma-latency "$DMA")
# cyclictest: one thread, SCHED_FIFO at the same priority and interval, mlockall (-m, as the
# loop), histogram up to 2000 us (or two periods) for percentiles.
HIST_US=$(( PERIOD * 2 > 2000 ? PERIOD * 2 : 2000 ))  # the histogram reaches past a period: misses are in range
cargs=(-m -t1 -p "$PRIO" -i "$PERIOD" -l "$TICKS" -q -h "$HIST_US")
[ "$CPU" -ge 0 ] && cargs+=(-a "$CPU")
if [ "$CT_DMA" -ge 0 ]; then cargs+=(--latency="$CT_DMA"); else cargs+=(--laptop); fi
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
for ((r = 0; r < RUNS; r++)); do
  if ((r % 2 == 0)); then
    # shellcheck disable=SC2086
    "$BENCH" "${bargs[@]}" ${BENCH_ARGS:-} >"$out/loop$r"
    cyclictest "${cargs[@]}" >"$out/ct$r" 2>/dev/null || true
  else
    cyclictest "${cargs[@]}" >"$out/ct$r" 2>/dev/null || true
    # shellcheck disable=SC2086
    "$BENCH" "${bargs[@]}" ${BENCH_ARGS:-} >"$out/loop$r"
  fi
  cat "$out/loop$r"
done
python3 - "$PERIOD" "$RUNS" "$out" <<'PY'
import re, statistics, sys
period, runs, d = float(sys.argv[1]), int(sys.argv[2]), sys.argv[3]
def fig(text, key):
    m = re.search(key + r" p50 (\S+) p99 (\S+) max (\S+)", text)
    return dict(zip(("p50", "p99", "max"), map(float, m.groups())))
def pct(bins, total, q):
    seen = 0
    for us, c in bins:
        seen += c
        if seen >= q * total:
            return float(us)
    return float("nan")
rows = {k: [] for k in ("ratio p50", "ratio p99", "ratio max", "loop p50", "loop p99", "ct p50", "ct p99",
                         "compute p99", "running compute p99", "overruns", "minflt in cycles", "involuntary cs")}
for r in range(runs):
    loop = open(f"{d}/loop{r}").read()
    hist = open(f"{d}/ct{r}").read()
    lat, comp = fig(loop, "latency_us"), fig(loop, "compute_us")
    run = fig(loop, "running_compute_us")
    bins = [(int(a), int(b)) for a, b in re.findall(r"^(\d+)\s+(\d+)\s*$", hist, re.M)]
    # Samples beyond the histogram's range (-h 2000: the host stalls of several ms) are not in
    # the bins; cyclictest counts them as overflows. They belong to the percentiles and to the
    # misses (as one bin beyond the range: percentiles that fall there read as its bound).
    m = re.search(r"# Histogram Overflows:\s+(\d+)", hist)
    overflows = int(m.group(1)) if m else 0
    if overflows:
        bins.append((max((us for us, _ in bins), default=0) + 1, overflows))
    total = sum(c for _, c in bins)
    if total == 0:
        print("cyclictest: no histogram (needs root / CAP_SYS_NICE?)")
        sys.exit(0)
    mx = re.search(r"# Max Latencies:\s+(\d+)", hist)
    ct = {"p50": pct(bins, total, 0.5), "p99": pct(bins, total, 0.99), "max": float(mx.group(1)) if mx else float("nan")}
    print(f"run {r + 1}: cyclictest latency_us p50 {ct['p50']:.1f} p99 {ct['p99']:.1f} max {ct['max']:.1f}")
    for k in ("p50", "p99", "max"):
        ratio = lat[k] / ct[k] if ct[k] > 0 else float("nan")
        rows["ratio " + k].append(ratio)
        print(f"run {r + 1}: loop/cyclictest {k}: {ratio:.2f}")
    print(f"run {r + 1}: compute p99 = {100 * comp['p99'] / period:.1f} % of the period")
    rows["loop p50"].append(lat["p50"]); rows["loop p99"].append(lat["p99"])
    rows["ct p50"].append(ct["p50"]); rows["ct p99"].append(ct["p99"])
    rows["compute p99"].append(comp["p99"]); rows["running compute p99"].append(run["p99"])
    rows["overruns"].append(float(re.search(r"overruns (\d+)", loop).group(1)))
    m = re.search(r"overruns by cause: own work (\d+) .*late wake-up (\d+), elsewhere (\d+)", loop)
    for key, g in (("own work", 1), ("late wake-up", 2), ("elsewhere", 3)):
        rows.setdefault("overruns: " + key, []).append(float(m.group(g)) if m else float("nan"))
    m = re.search(r"faults in cycles: minflt (\d+)", loop)
    rows["minflt in cycles"].append(float(m.group(1)) if m else float("nan"))
    m = re.search(r"involuntary (\d+)", loop)
    rows["involuntary cs"].append(float(m.group(1)) if m else float("nan"))
    ctover = sum(c for us, c in bins if us * 1.0 >= period)
    rows.setdefault("cyclictest >= period", []).append(float(ctover))
if runs > 1:
    print(f"median (range) of {runs} interleaved runs:")
    for k, v in rows.items():
        print(f"  {k}: {statistics.median(v):.2f} ({min(v):.2f}-{max(v):.2f})")
PY
