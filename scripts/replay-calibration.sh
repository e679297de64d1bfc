#!/usr/bin/env bash
# Replay calibration: how well the plans' predicted p_s,T(t) match replayed real people.
#
# Usage: scripts/replay-calibration.sh OUT_DIR [DATA_DIR]
#
#   OUT_DIR   where everything is written (created; files in it are overwritten)
#   DATA_DIR  the shared real data (default: ../shared/data relative to the repository)
#
# Environment: RUNS (runs per strategy and help location, default 40), SEED (default 1),
# CARGO_TARGET_DIR (as cargo uses it), HELD_OUT (set to 1: the held-out check described at the
# end).
#
# For each real track dataset,
#
#   edinburgh  edinburgh_forum/tracks.01Jul.txt  (import edinburgh; no map: map from-tracks)
#   zara01     eth_ucy/zara01/obsmat.txt         (import eth-ucy;   no map: map from-tracks)
#   eth        eth_ucy/eth/obsmat.txt            (import eth-ucy;   eth_ucy/eth/map_world.yaml)
#   hotel      eth_ucy/hotel/obsmat.txt          (import eth-ucy;   eth_ucy/hotel/map_world.yaml)
#
# the script
#
#  1. imports the tracks (OUT/<name>/tracks.csv, map frame, seconds);
#  2. makes a map where the dataset has none: `map from-tracks` (0.1 m cells, all free inside an
#     occupied 1-cell border: walls unknown, nothing blocks the view) with a 4 m margin, not the
#     command's default 2 m: the found-person layer watches a cell only when its whole r = 2 m
#     detection disc lies on 1 m model cells whose centres are free, so with 2 m the busiest cells
#     (the entries, at the edge of the camera view) were never observed for waiting;
#  3. learns the model with the found-person layer from the same tracks: `learn --static` with ONE
#     time bin over the whole log (bin length = period = max(86400 s, the log's last time)), and
#     `[found] join_gap = 0` and `flicker = 0` (OUT/replay.toml): `learn` stitches tracker
#     breaks shorter than join_gap into one person and bridges moments out of view up to
#     flicker, but in a replay the tracks are the simulated people, a break is a real
#     disappearance and the simulator resets a person's 3 s at the first step out of view; fails when the
#     layer has no cell observed for waiting;
#  4. checks the tracks against the map (example `replay_places`: fails below 90 % of the points on
#     free cells) and chooses the help locations (same example, written to OUT/<name>/places.txt):
#     the 4 busiest 1 m cells (most track points, aligned with the map frame's integer metres; each
#     place at the mean of its cell's points) and 2 uniform random points of the map (ChaCha8
#     seed SEED), all in the largest region of the planning space (robot radius 0.3 m) and at least
#     3 m apart; it also shows the found layer's waiting posterior at each place and warns about
#     places in cells the layer did not observe for waiting (kept: the harness measures the
#     estimator as it is);
#  5. runs `trials --replay` (all eight strategies, RUNS runs per place, seed SEED) into
#     OUT/<name>/trials;
#  6. pools all runs (example `pool_calibration`): per strategy over all datasets and places the
#     gap mean exact p_s,T(t_max) − share found and back by t_max (criterion |gap| <= 0.07), and
#     the reliability diagram over all runs (10 bins of the exact prediction; criterion: the mean
#     forecast of >= 80 % of the bins with >= 20 runs inside the bin's 95 % Wilson interval).
#     Both again over the places whose cell the found layer observed for waiting (the camera
#     maps of eth and hotel have such places at the edge of the view). Written to
#     OUT/pooled.json and OUT/pooled.md, and printed.
#
# With HELD_OUT=1 the model never sees the people it is judged on: each dataset's tracks are
# split at the middle of the log, and each half is replayed with a model learned from the other
# (two folds, pooled as <name>-a: learned on the first half, replayed on the second, and
# <name>-b the other way round); the map and the help locations are those of the whole log.
#
# Runtime: about a minute on 2 cores after the build (4 datasets x 6 places x 8 strategies x 40
# runs = 7,680 replayed runs).
set -euo pipefail

if [[ $# -lt 1 || $# -gt 2 || $1 == -h || $1 == --help ]]; then
    sed -n '2,/^set -euo/p' "$0" | sed '$d' | sed 's/^# \{0,1\}//'
    [[ $# -ge 1 && ( $1 == -h || $1 == --help ) ]] && exit 0
    exit 2
fi

REPO=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
OUT=$1
DATA=${2:-$REPO/../shared/data}
RUNS=${RUNS:-40}
SEED=${SEED:-1}
TARGET=${CARGO_TARGET_DIR:-$REPO/target}
[[ $TARGET = /* ]] || TARGET=$REPO/$TARGET

if [[ ! -d $DATA ]]; then
    echo "error: data folder $DATA not found (give it as the second argument)" >&2
    exit 1
fi
DATA=$(cd "$DATA" && pwd)
mkdir -p "$OUT"
OUT=$(cd "$OUT" && pwd)

echo "== building (release)"
(cd "$REPO" && cargo build --release --quiet --bin person-search \
    --example replay_places --example pool_calibration)
BIN=$TARGET/release/person-search
PLACES=$TARGET/release/examples/replay_places
POOL=$TARGET/release/examples/pool_calibration

# Learning configuration: the simulator's success rule exactly (if this version has the keys):
# no stitching of track breaks, and no bridging of moments out of view.
if "$BIN" config | grep -q '^flicker'; then
    printf '[found]\njoin_gap = 0.0\nflicker = 0.0\n' > "$OUT/replay.toml"
elif "$BIN" config | grep -q '^join_gap'; then
    printf '[found]\njoin_gap = 0.0\n' > "$OUT/replay.toml"
else
    echo "warning: no [found] join_gap in \`person-search config\`; learning with the defaults" >&2
    : > "$OUT/replay.toml"
fi

# name | importer | input (relative to DATA) | map (relative to DATA, or - to make one)
DATASETS=(
    "edinburgh|edinburgh|edinburgh_forum/tracks.01Jul.txt|-"
    "zara01|eth-ucy|eth_ucy/zara01/obsmat.txt|-"
    "eth|eth-ucy|eth_ucy/eth/obsmat.txt|eth_ucy/eth/map_world.yaml"
    "hotel|eth-ucy|eth_ucy/hotel/obsmat.txt|eth_ucy/hotel/map_world.yaml"
)

POOLED=()
for entry in "${DATASETS[@]}"; do
    IFS='|' read -r name importer input map <<< "$entry"
    D=$OUT/$name
    mkdir -p "$D"
    echo "== $name"
    start=$SECONDS

    # 1. Tracks.
    "$BIN" import "$importer" "$DATA/$input" --out "$D" > "$D/import.log"
    sed 's/^/   /' "$D/import.log"
    T=$D/tracks.csv

    # 2. The map.
    if [[ $map == - ]]; then
        MAP=$D/map.yaml
        "$BIN" map from-tracks "$T" --out "$MAP" --cell 0.1 --margin 4 | sed 's/^/   /'
    else
        MAP=$DATA/$map
        echo "   map $MAP"
    fi

    # 3. The model: one bin over the whole log.
    last=$(tail -n 1 "$T" | cut -d, -f1)
    bin=$(awk -v t="$last" 'BEGIN { b = int(t) + 1; print (b > 86400 ? b : 86400) }')
    learn() { # tracks model log
        "$BIN" learn --map "$MAP" --tracks "$1" --static --bin-length "$bin" --period "$bin" \
            --config "$OUT/replay.toml" --out "$2" > "$3"
        sed 's/^/   /' "$3"
        if ! grep -q 'cells observed for waiting' "$3"; then
            echo "error: $name: the model has no found-person layer ($3)" >&2
            exit 1
        fi
        observed=$(sed -n 's/.* \([0-9][0-9]*\) cells observed for waiting.*/\1/p' "$3")
        if [[ ${observed:-0} -eq 0 ]]; then
            echo "error: $name: no cell of the found-person layer is observed ($3)" >&2
            exit 1
        fi
    }
    learn "$T" "$D/model.json" "$D/learn.log"

    # 4. Tracks on the map, help locations.
    "$PLACES" "$MAP" "$T" --busy 4 --random 2 --min-sep 3 --seed "$SEED" --model "$D/model.json" \
        --found-csv "$D/places_found.csv" > "$D/places.txt" 2> "$D/places.log" || { cat "$D/places.log" >&2; exit 1; }
    sed 's/^/   /' "$D/places.log"
    AT=()
    while read -r place; do AT+=(--at "$place"); done < "$D/places.txt"
    if [[ ${#AT[@]} -lt 8 ]]; then
        echo "error: $name: fewer than 4 help locations ($D/places.txt)" >&2
        exit 1
    fi

    # 5. Replay trials.
    if [[ ${HELD_OUT:-} == 1 ]]; then
        # Split at the middle of the log (the header line is kept in both halves).
        first=$(sed -n 2p "$T" | cut -d, -f1)
        mid=$(awk -v a="$first" -v b="$last" 'BEGIN { printf "%.3f", (a + b) / 2 }')
        awk -F, -v m="$mid" 'NR == 1 || $1 < m' "$T" > "$D/tracks_a.csv"
        awk -F, -v m="$mid" 'NR == 1 || $1 >= m' "$T" > "$D/tracks_b.csv"
        for fold in a b; do
            other=$([[ $fold == a ]] && echo b || echo a)
            learn "$D/tracks_$fold.csv" "$D/model_$fold.json" "$D/learn_$fold.log"
            "$BIN" trials --map "$MAP" --model "$D/model_$fold.json" \
                --replay "$D/tracks_$other.csv" "${AT[@]}" \
                --runs "$RUNS" --seed "$SEED" --out "$D/trials_$fold" > "$D/trials_$fold.log"
            grep -E '^(calibration|warning)' "$D/trials_$fold.log" | sed 's/^/   /' || true
            POOLED+=("$name-$fold=$D/trials_$fold")
        done
    else
        "$BIN" trials --map "$MAP" --model "$D/model.json" --replay "$T" "${AT[@]}" \
            --runs "$RUNS" --seed "$SEED" --out "$D/trials" > "$D/trials.log"
        grep -E '^(calibration|warning)' "$D/trials.log" | sed 's/^/   /' || true
        cp "$D/places_found.csv" "$D/trials/places_found.csv"
        POOLED+=("$name=$D/trials")
    fi
    echo "   ($((SECONDS - start)) s)"
done

# 6. Pooling.
echo "== pooled"
"$POOL" --out "$OUT/pooled.json" "${POOLED[@]}"
echo
echo "wrote $OUT/pooled.json and $OUT/pooled.md"
