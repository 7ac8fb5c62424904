#!/usr/bin/env bash
# Benchmark (not a test): time per step, particle-steps/s, neighbour pairs/s,
# the share of each pass and of communication, and the 2-rank speed-up, for
# the 2D drop at 10k, 40k and 160k particles and a 3D drop of about 50k,
# each on 1 and 2 ranks. Every case runs REPEATS times (default 3); the
# table quotes medians, and the speed-up is the ratio of the medians of the
# same run of this script (the machine is shared and noisy).
#
# Rank lists name ranks, or ranks x threads ("1x2": one rank of two threads),
# run in a rotated order each repeat;
# "2a" is 2 ranks with decomposition.exchange = "all_to_all" (the default
# "partners" sends point to point: the two paths measured side by side).
# With BASE=REV (a commit), that commit is built in a scratch worktree and
# the cases of BASE_CASES (default 3d-50k 2d-40k) also run with it, each
# repeat of the two binaries back to back, for the per-core speed-up of this
# tree over REV measured in one run. The 3d-1m case is a few steps of a 1M-
# particle 3D ball: start-up time (launch to first step) and peak RSS per rank.
#
#   scripts/bench.sh                 print the table
#   scripts/bench.sh --write         also write it into docs/performance.md
#   REPEATS=5 scripts/bench.sh       more repeats
#   CASES="2d-40k" scripts/bench.sh  a subset (names as in the table)
#   BASE=6ee5efe~1 scripts/bench.sh  also the per-core speed-up over that commit
#   BASE=REV BASE_BIN=path scripts/bench.sh   the same with REV's binary already built
#   PAIRS=16 scripts/bench.sh        interleaved pairs for the threads-against-ranks targets
#
# The targets "1 rank x 2 threads within 5 % of 2 ranks" (2d-40k, 3d-50k)
# are judged by PAIRS (default 12) extra runs of each, back to back in ABBA
# order (scripts/ab-pairs.sh): on this shared machine a run's time swings by
# 20-60 % over minutes, and the per-repeat ratios of the table's rotated
# order (other runs in between) spread by 30 %, too wide for a 5 % target.
set -euo pipefail
cd "$(dirname "$0")/.."
write=0
[[ "${1:-}" == "--write" ]] && write=1
repeats="${REPEATS:-3}"
export HDF5_DIR="${HDF5_DIR:-/usr/lib/x86_64-linux-gnu/hdf5/mpich}"
# The launcher: DROPMPI_MPIRUN (program and flags; scripts/mpi-env.sh sets it), default mpirun.
read -ra mpirun <<< "${DROPMPI_MPIRUN:-mpirun}"
command -v "${mpirun[0]}" >/dev/null || scripts/setup.sh
cargo build --release --locked --quiet
bin="${CARGO_TARGET_DIR:-target}/release/dropmpi"
work=$(mktemp -d)
base_tree=""
cleanup() {
  rm -rf "$work"
  if [[ -n "$base_tree" ]]; then git worktree remove --force "$base_tree" >/dev/null 2>&1 || true; fi
}
trap cleanup EXIT
base_bin="${BASE_BIN:-}"
base_rev=""
if [[ -n "${BASE:-}" ]]; then
  base_rev=$(git rev-parse --short "$BASE")
fi
if [[ -n "$base_rev" && -z "$base_bin" ]]; then
  base_tree="$work/base-tree"
  git worktree add --detach --quiet "$base_tree" "$base_rev"
  echo "building the baseline $base_rev" >&2
  (cd "$base_tree" && CARGO_TARGET_DIR="${BASE_TARGET_DIR:-$PWD/../base-target}" cargo build --release --locked --quiet)
  base_bin="${BASE_TARGET_DIR:-$work/base-target}/release/dropmpi"
fi
base_cases="${BASE_CASES:-3d-50k 2d-40k}"

# name scene steps ranks overrides...
all_cases=(
  "2d-10k input/bench/drop2d.toml 200 1,2 drop.0.diameter=90.3"
  "2d-40k input/bench/drop2d.toml 100 1,2,2a,1x2 drop.0.diameter=180.5"
  "2d-160k input/bench/drop2d.toml 50 1,2 drop.0.diameter=361.0"
  "3d-50k input/bench/drop3d.toml 20 1,2,2a,1x2 drop.0.diameter=37.9"
  "3d-1m input/bench/drop3d.toml 2 1,2 drop.0.diameter=103.0"
  "2d-40k-skin0 input/bench/drop2d.toml 100 1 drop.0.diameter=180.5 decomposition.skin=0.0"
  "2d-40k-skin0.2 input/bench/drop2d.toml 100 1 drop.0.diameter=180.5 decomposition.skin=0.2"
  "2d-40k-skin0.8 input/bench/drop2d.toml 100 1 drop.0.diameter=180.5 decomposition.skin=0.8"
  "2d-40k-pair input/bench/drop2d.toml 100 pair drop.0.diameter=180.5"
)
selected="${CASES:-2d-10k 2d-40k 2d-160k 3d-50k 3d-1m 2d-40k-skin0 2d-40k-skin0.2 2d-40k-skin0.8 2d-40k-pair}"

logs="$work/logs.txt"
: > "$logs"
for case in "${all_cases[@]}"; do
  read -r name scene steps rank_list overrides <<< "$case"
  [[ " $selected " == *" $name "* ]] || continue
  # Repeats outside, rank counts inside: the configurations of a case take
  # turns, so a noisy minute of the shared machine falls on all of them.
  configs=(${rank_list//,/ })
  for ((k = 1; k <= repeats; k++)); do
    # Each repeat starts one configuration later, so none always runs right
    # after the same other one (an order effect of the shared machine would
    # otherwise look like a difference between them).
    order=()
    for ((c = 0; c < ${#configs[@]}; c++)); do
      order+=("${configs[$(((c + k - 1) % ${#configs[@]}))]}")
    done
    for ranks in "${order[@]}"; do
      out="$work/$name-$ranks-$k"
      sets=(--set "run.steps=$steps")
      for o in $overrides; do sets+=(--set "$o"); done
      if [[ "$ranks" == pair ]]; then
        # The control: two independent 1-rank runs at once. Their slowdown
        # against one alone is what sharing the machine costs, MPI or not,
        # so 2 x (alone / together) is the ceiling of a 2-rank speed-up.
        echo "running $name: two 1-rank runs at once, repeat $k" >&2
        started=$(date +%s.%N)
        RUST_LOG=info /usr/bin/time -o "$out-a.rss" -f "%M" "$bin" "$scene" "${sets[@]}" --output "$out-a" > "$out-a.log" 2>&1 &
        RUST_LOG=info /usr/bin/time -o "$out-b.rss" -f "%M" "$bin" "$scene" "${sets[@]}" --output "$out-b" > "$out-b.log" 2>&1
        wait
        finished=$(date +%s.%N)
        for part in a b; do
          echo "== $name 0 $k" >> "$logs"
          grep -E "particles \(|done:|time per part|rebuilt" "$out-$part.log" >> "$logs"
          echo "launch-to-end $(awk -v a="$started" -v b="$finished" "BEGIN { print b - a }") s" >> "$logs"
          echo "peak-rss-kb $(cat "$out-$part.rss")" >> "$logs"
        done
        rm -rf "$out-a" "$out-b"
        continue
      fi
      # "Ra": R ranks, every exchange an all-to-all.
      exchange_args=()
      tag_suffix=""
      if [[ "$ranks" == *a ]]; then
        ranks=${ranks%a}
        exchange_args=(--set 'decomposition.exchange="all_to_all"')
        tag_suffix=a
      fi
      # "RxT": R ranks of T threads each.
      threads=1
      if [[ "$ranks" == *x* ]]; then threads=${ranks#*x}; ranks=${ranks%x*}; fi
      # Only when asked: a baseline from before --threads existed refuses it.
      thread_args=()
      [[ "$threads" != 1 ]] && thread_args=(--threads "$threads")
      binaries=("$bin")
      if [[ -n "$base_bin" && " $base_cases " == *" $name "* && "$ranks" == 1 && "$threads" == 1 ]]; then
        binaries+=("$base_bin")
      fi
      for b in "${binaries[@]}"; do
        tag="$ranks$tag_suffix"
        [[ "$threads" != 1 ]] && tag="${ranks}x$threads"
        [[ "$b" == "$base_bin" ]] && tag="base"
        echo "running $name on $ranks rank(s) x $threads thread(s)$([[ $tag == base ]] && echo " with $base_rev"), repeat $k" >&2
        rm -rf "$out" "$out.rss"
        started=$(date +%s.%N)
        # Peak RSS per rank: GNU time around each rank, one line each.
        if ! RUST_LOG=info "${mpirun[@]}" -n "$ranks" /usr/bin/time -a -o "$out.rss" -f "%M" \
            "$b" "$scene" "${sets[@]}" "${exchange_args[@]}" "${thread_args[@]}" --output "$out" > "$out.log" 2>&1; then
          echo "bench: $name on $ranks rank(s) failed; its log:" >&2
          cat "$out.log" >&2
          exit 1
        fi
        finished=$(date +%s.%N)
        echo "== $name $tag $k" >> "$logs"
        grep -E "particles \(|done:|time per part|rebuilt" "$out.log" >> "$logs"
        echo "launch-to-end $(awk -v a="$started" -v b="$finished" "BEGIN { print b - a }") s" >> "$logs"
        echo "peak-rss-kb $(sort -n "$out.rss" | tail -1)" >> "$logs"
        rm -rf "$out" "$out.rss"
      done
      rm -rf "$out"
    done
  done
done

# The threads-against-ranks targets in interleaved pairs (the header says why).
pairs="${PAIRS:-12}"
pair_log="$work/pairs.txt"
: > "$pair_log"
for case in "${all_cases[@]}"; do
  read -r name scene steps rank_list overrides <<< "$case"
  [[ " $selected " == *" $name "* && ",$rank_list," == *",1x2,"* && ",$rank_list," == *",2,"* ]] || continue
  (( pairs > 0 )) || continue
  echo "running $name: $pairs interleaved pairs of 1 x 2 and 2 x 1" >&2
  sets=(--set "run.steps=$steps")
  for o in $overrides; do sets+=(--set "$o"); done
  SCENE="$scene" scripts/ab-pairs.sh "$pairs" "1 $bin 2" "2 $bin 1" "${sets[@]}" | sed "s/^/$name /" >> "$pair_log"
done

python3 - "$logs" "$write" "$repeats" "$base_rev" "$pair_log" <<'PY'
import re, statistics, sys, datetime, subprocess
logs, write, repeats, base_rev = sys.argv[1], sys.argv[2] == "1", sys.argv[3], sys.argv[4]
# name k seconds(1 x 2) seconds(2 x 1) difference: the interleaved pairs.
pair_runs = {}
for line in open(sys.argv[5]):
    name, _, threads, ranks, _ = line.split()
    pair_runs.setdefault(name, []).append(float(threads) / float(ranks))
runs = {}
key = None
for line in open(logs):
    m = re.match(r"== (\S+) (\S+) (\d+)", line)
    if m:
        key = (m.group(1), m.group(2))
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
    m = re.match(r"launch-to-end ([\d.]+) s", line)
    if m:
        rec["launch"] = float(m.group(1))
    m = re.match(r"peak-rss-kb (\d+)", line)
    if m:
        rec["rss"] = int(m.group(1))

# The log's part names (src/run/progress.rs; parts with no time are left
# out of the line). A renamed part must stop the bench, not read as 0 %.
KNOWN = {"communication", "neighbour search", "pass 1 (densities)", "pass 2 (heat flux)", "pass 3 (forces)",
         "of pass 3, the attraction", "output (snapshots, diagnostics, checkpoints)", "integration and the rest"}
REQUIRED = {"pass 1 (densities)", "pass 3 (forces)", "integration and the rest"}
for key, recs in runs.items():
    for rec in recs:
        for field in ("n", "steps", "rate", "rebuilds", "parts", "launch", "rss"):
            if field not in rec:
                sys.exit(f"bench: {key}: no '{field}' in its log; has src/run/progress.rs changed its wording?")
        unknown = set(rec["parts"]) - KNOWN
        if unknown or not REQUIRED <= set(rec["parts"]):
            sys.exit(f"bench: {key}: time-per-part names {sorted(rec['parts'])} are not those of src/run/progress.rs")

def med(key, field):
    return statistics.median(r[field] for r in runs[key])

def share(key, name):
    return statistics.median(r["parts"].get(name, 0.0) for r in runs[key])

def rest(key):
    # The log's last two parts (src/run/progress.rs): output, and the integration and the rest.
    return statistics.median(r["parts"].get("output (snapshots, diagnostics, checkpoints)", 0.0)
                             + r["parts"].get("integration and the rest", 0.0) for r in runs[key])

def startup(key):
    # Launch to the end of the run, less the stepping loop: MPI start,
    # the initial state, the first neighbour build and force evaluation.
    return statistics.median(r["launch"] - r["wall"] for r in runs[key])

names = []
for (name, _) in runs:
    if name not in names:
        names.append(name)
ORDER = ["0", "1", "2", "2a", "1x2", "base"]
rows, memory = [], []
header = ("| case | particles | ranks x threads | ms/step | particle-steps/s | pairs/s | comm % | search % | pass 1 % | pass 3 % | rest % | rebuilds | busy max/mean | speed-up |\n"
          "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|")
for name in names:
    for tag in ORDER:
        k = (name, tag)
        if k not in runs:
            continue
        steps = runs[k][0]["steps"]
        ms = 1000 * med(k, "wall") / steps
        one = (name, "1")
        speedup = ""
        if tag == "2" and one in runs:
            speedup = f"2 ranks {med(one, 'wall') / med(k, 'wall'):.2f}"
        if tag == "2a" and (name, "2") in runs:
            speedup = f"partner exchanges {med(k, 'wall') / med((name, '2'), 'wall'):.3f}x faster"
        if tag == "1x2" and one in runs:
            two = (name, "2")
            speedup = f"2 threads {med(one, 'wall') / med(k, 'wall'):.2f}"
            if two in runs:
                speedup += f" ({med(two, 'wall') / med(k, 'wall'):.2f} of 2 ranks)"
        if tag == "base" and one in runs:
            speedup = f"this tree over {base_rev}: {med(k, 'wall') / med(one, 'wall'):.2f}"
        pair_base = (name.removesuffix("-pair"), "1")
        if tag == "0" and pair_base in runs:
            speedup = f"ceiling {2 * med(pair_base, 'wall') / med(k, 'wall'):.2f}"
        shown = {"0": "2 x 1 at once", "1": "1 x 1", "2": "2 x 1", "2a": "2 x 1, all-to-all", "1x2": "1 x 2", "base": f"1 x 1, {base_rev}"}[tag]
        rows.append(f"| {name} | {runs[k][0]['n']} | {shown} | {ms:.1f} | {med(k, 'rate'):.3e} | {med(k, 'pairs'):.3e} | "
                    f"{share(k, 'communication'):.1f} | {share(k, 'neighbour search'):.1f} | {share(k, 'pass 1 (densities)'):.1f} | "
                    f"{share(k, 'pass 3 (forces)'):.1f} | {rest(k):.1f} | "
                    f"{runs[k][0]['rebuilds']}/{steps} | {med(k, 'imbalance'):.3f} | {speedup} |")
        if tag in ("1", "2", "1x2") and name.startswith("3d"):
            ratio = ""
            if tag == "2" and one in runs:
                ratio = f"{med(k, 'rss') / med(one, 'rss'):.2f}"
            memory.append(f"| {name} | {runs[k][0]['n']} | {shown} | {startup(k):.1f} | {med(k, 'rss') / 1024:.0f} | {ratio} |")
table = header + "\n" + "\n".join(rows)
if memory:
    table += ("\n\nStart-up (launch to the first step: MPI, the initial state, the first neighbour build and "
              "force evaluation) and peak resident memory of the largest rank:\n\n"
              "| case | particles | ranks x threads | start-up s | peak RSS per rank MB | against 1 rank |\n"
              "|---|---|---|---|---|---|\n" + "\n".join(memory))
# The targets of issue 16, from the rows above (only those this run measured).
# A ratio is judged by the median of its per-repeat ratios: the two runs of
# one repeat follow each other within seconds, while the host's load swings
# over minutes (the same run has taken 1.8x as long ten minutes apart), so
# pairing them cancels most of that swing. The ratio of the medians and the
# range of the paired ratios are printed next to it.
targets = []
def verdict(ok):
    return "met" if ok else "**missed**"
def paired(num, den):
    ratios = [a["wall"] / b["wall"] for a, b in zip(runs[num], runs[den])]
    return statistics.median(ratios), min(ratios), max(ratios), med(num, "wall") / med(den, "wall")
if ("3d-50k", "base") in runs and ("3d-50k", "1") in runs:
    r, lo, hi, of_medians = paired(("3d-50k", "base"), ("3d-50k", "1"))
    targets.append(f"| 3D 50k per core >= 1.6x the baseline {base_rev} | {r:.2f}x (repeats {lo:.2f}-{hi:.2f}x; "
                   f"ratio of medians {of_medians:.2f}x) | {verdict(r >= 1.6)} |")
for name in ("3d-50k", "2d-40k"):
    if (name, "1x2") in runs and (name, "2") in runs:
        r, lo, hi, of_medians = paired((name, "1x2"), (name, "2"))
        in_table = (f"in the table's repeats {100 * (r - 1):+.1f} % (repeats {100 * (lo - 1):+.1f} to "
                    f"{100 * (hi - 1):+.1f} %; ratio of medians {100 * (of_medians - 1):+.1f} %)")
        ratios = pair_runs.get(name)
        if ratios:
            p = statistics.median(ratios)
            targets.append(f"| {name}: 1 rank x 2 threads within 5 % of 2 ranks | step time {100 * (p - 1):+.1f} % "
                           f"over {len(ratios)} interleaved pairs ({100 * (min(ratios) - 1):+.1f} to "
                           f"{100 * (max(ratios) - 1):+.1f} %); {in_table} | {verdict(p <= 1.05)} |")
        else:
            targets.append(f"| {name}: 1 rank x 2 threads within 5 % of 2 ranks | step time {in_table} "
                           f"| {verdict(r <= 1.05)} |")
if ("3d-1m", "2") in runs:
    t = startup(("3d-1m", "2"))
    targets.append(f"| 3D 1M ball starts within 60 s on 2 ranks | {t:.1f} s | {verdict(t <= 60)} |")
    if ("3d-1m", "1") in runs:
        r = med(("3d-1m", "2"), "rss") / med(("3d-1m", "1"), "rss")
        targets.append(f"| 3D 1M: peak RSS per rank on 2 ranks <= 0.6 of 1 rank | {r:.2f} | {verdict(r <= 0.6)} |")
if targets:
    table += "\n\nAgainst the targets of issue 16:\n\n| target | measured | verdict |\n|---|---|---|\n" + "\n".join(targets)
print(table)
if write:
    commit = subprocess.run(["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True).stdout.strip()
    path = "docs/performance.md"
    text = open(path).read()
    begin, end = "<!-- bench:begin -->", "<!-- bench:end -->"
    stamp = f"Measured {datetime.date.today()} at commit {commit} by `scripts/bench.sh --write`, median of {repeats} runs per row"
    if pair_runs:
        stamp += f"; the threads-against-ranks targets also from {max(map(len, pair_runs.values()))} interleaved pairs"
    stamp += ".\n\n"
    new = begin + "\n" + stamp + table + "\n" + end
    if begin in text:
        text = text[: text.index(begin)] + new + text[text.index(end) + len(end):]
    else:
        text += "\n" + new + "\n"
    open(path, "w").write(text)
    print(f"written to {path}")
PY
