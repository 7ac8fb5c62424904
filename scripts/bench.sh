#!/usr/bin/env bash
# Benchmark (not a test): time per step, particle-steps/s, neighbour pairs/s,
# the share of each pass and of communication, and the 2-rank speed-up, for
# the 2D drop at 10k, 40k and 160k particles and a 3D drop of about 50k,
# each on 1 and 2 ranks. Every case runs REPEATS times (default 3); the
# table quotes medians, and the speed-up is the ratio of the medians of the
# same run of this script (the machine is shared and noisy).
#
#   scripts/bench.sh                 print the table
#   scripts/bench.sh --write         also write it into docs/performance.md
#   REPEATS=5 scripts/bench.sh       more repeats
#   CASES="2d-40k" scripts/bench.sh  a subset (names as in the table)
set -euo pipefail
cd "$(dirname "$0")/.."
write=0
[[ "${1:-}" == "--write" ]] && write=1
repeats="${REPEATS:-3}"
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
command -v mpirun >/dev/null || scripts/setup.sh
cargo build --release --locked --quiet
bin=target/release/dropmpi
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

# name scene steps ranks overrides...
all_cases=(
  "2d-10k input/bench/drop2d.toml 200 1,2 drop.0.diameter=90.3"
  "2d-40k input/bench/drop2d.toml 100 1,2 drop.0.diameter=180.5"
  "2d-160k input/bench/drop2d.toml 50 1,2 drop.0.diameter=361.0"
  "3d-50k input/bench/drop3d.toml 20 1,2 drop.0.diameter=37.9"
  "2d-40k-skin0 input/bench/drop2d.toml 100 1 drop.0.diameter=180.5 decomposition.skin=0.0"
  "2d-40k-skin0.2 input/bench/drop2d.toml 100 1 drop.0.diameter=180.5 decomposition.skin=0.2"
  "2d-40k-skin0.8 input/bench/drop2d.toml 100 1 drop.0.diameter=180.5 decomposition.skin=0.8"
  "2d-40k-pair input/bench/drop2d.toml 100 pair drop.0.diameter=180.5"
)
selected="${CASES:-2d-10k 2d-40k 2d-160k 3d-50k 2d-40k-skin0 2d-40k-skin0.2 2d-40k-skin0.8 2d-40k-pair}"

logs="$work/logs.txt"
: > "$logs"
for case in "${all_cases[@]}"; do
  read -r name scene steps rank_list overrides <<< "$case"
  [[ " $selected " == *" $name "* ]] || continue
  for ranks in ${rank_list//,/ }; do
    for ((k = 1; k <= repeats; k++)); do
      out="$work/$name-$ranks-$k"
      sets=(--set "run.steps=$steps")
      for o in $overrides; do sets+=(--set "$o"); done
      if [[ "$ranks" == pair ]]; then
        # The control: two independent 1-rank runs at once. Their slowdown
        # against one alone is what sharing the machine costs, MPI or not,
        # so 2 x (alone / together) is the ceiling of a 2-rank speed-up.
        echo "running $name: two 1-rank runs at once, repeat $k" >&2
        RUST_LOG=info "$bin" "$scene" "${sets[@]}" --output "$out-a" > "$out-a.log" 2>&1 &
        RUST_LOG=info "$bin" "$scene" "${sets[@]}" --output "$out-b" > "$out-b.log" 2>&1
        wait
        for part in a b; do
          echo "== $name 0 $k" >> "$logs"
          grep -E "particles \(|done:|time per part|rebuilt" "$out-$part.log" >> "$logs"
        done
        rm -rf "$out-a" "$out-b"
        continue
      fi
      echo "running $name on $ranks rank(s), repeat $k" >&2
      if ! RUST_LOG=info mpirun -n "$ranks" "$bin" "$scene" "${sets[@]}" --output "$out" > "$out.log" 2>&1; then
        echo "bench: $name on $ranks rank(s) failed; its log:" >&2
        cat "$out.log" >&2
        exit 1
      fi
      echo "== $name $ranks $k" >> "$logs"
      grep -E "particles \(|done:|time per part|rebuilt" "$out.log" >> "$logs"
      rm -rf "$out"
    done
  done
done

python3 - "$logs" "$write" "$repeats" <<'PY'
import re, statistics, sys, datetime, subprocess
logs, write, repeats = sys.argv[1], sys.argv[2] == "1", sys.argv[3]
runs = {}
key = None
for line in open(logs):
    m = re.match(r"== (\S+) (\d) (\d+)", line)
    if m:
        key = (m.group(1), int(m.group(2)))
        runs.setdefault(key, []).append({})
        continue
    rec = runs[key][-1]
    m = re.search(r"(\d+) particles \((\d+) fluid\)", line)
    if m:
        rec["n"] = int(m.group(1))
    m = re.search(r"done: (\d+) steps .* in ([\d.]+) s; ([\d.e+-]+) fluid particle-steps/s, ([\d.e+-]+) neighbour pairs/s", line)
    if m:
        rec["steps"], rec["wall"] = int(m.group(1)), float(m.group(2))
        rec["rate"], rec["pairs"] = float(m.group(3)), float(m.group(4))
    m = re.search(r"rebuilt (\d+) times in (\d+) steps; load imbalance \(max/mean busy time over ranks\) ([\d.]+)", line)
    if m:
        rec["rebuilds"], rec["imbalance"] = int(m.group(1)), float(m.group(3))
    m = re.search(r"time per part \(rank 0\): (.*)", line)
    if m:
        rec["parts"] = dict((name.strip(), float(v)) for name, v in re.findall(r"([^;]+?) ([\d.]+)%", m.group(1)))

def med(key, field):
    return statistics.median(r[field] for r in runs[key])

def share(key, name):
    return statistics.median(r["parts"].get(name, 0.0) for r in runs[key])

def rest(key):
    # The log's last two parts (src/run/progress.rs): output, and the integration and the rest.
    return statistics.median(r["parts"].get("output (snapshots, diagnostics, checkpoints)", 0.0)
                             + r["parts"].get("integration and the rest", 0.0) for r in runs[key])

names = []
for (name, _) in runs:
    if name not in names:
        names.append(name)
rows = []
header = ("| case | particles | ranks | ms/step | particle-steps/s | pairs/s | comm % | search % | pass 1 % | pass 3 % | rest % | rebuilds | busy max/mean | 2-rank speed-up |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for name in names:
    for ranks in (0, 1, 2):
        k = (name, ranks)
        if k not in runs:
            continue
        steps = runs[k][0]["steps"]
        ms = 1000 * med(k, "wall") / steps
        speedup = ""
        if ranks == 2 and (name, 1) in runs:
            speedup = f"{med((name, 1), 'wall') / med(k, 'wall'):.2f}"
        base = name.removesuffix("-pair")
        if ranks == 0 and (base, 1) in runs:
            speedup = f"ceiling {2 * med((base, 1), 'wall') / med(k, 'wall'):.2f}"
        shown = "2 x 1 at once" if ranks == 0 else ranks
        rows.append(f"| {name} | {runs[k][0]['n']} | {shown} | {ms:.1f} | {med(k, 'rate'):.3e} | {med(k, 'pairs'):.3e} | "
                    f"{share(k, 'communication'):.1f} | {share(k, 'neighbour search'):.1f} | {share(k, 'pass 1 (densities)'):.1f} | "
                    f"{share(k, 'pass 3 (forces)'):.1f} | {rest(k):.1f} | "
                    f"{runs[k][0]['rebuilds']}/{steps} | {med(k, 'imbalance'):.3f} | {speedup} |")
table = header + "\n" + "\n".join(rows)
print(table)
if write:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    path = "docs/performance.md"
    text = open(path).read()
    begin, end = "<!-- bench:begin -->", "<!-- bench:end -->"
    stamp = f"Measured {datetime.date.today()} at commit {commit} by `scripts/bench.sh --write`, median of {repeats} runs per row.\n\n"
    new = begin + "\n" + stamp + table + "\n" + end
    if begin in text:
        text = text[: text.index(begin)] + new + text[text.index(end) + len(end):]
    else:
        text += "\n" + new + "\n"
    open(path, "w").write(text)
    print(f"written to {path}")
PY
