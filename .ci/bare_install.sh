#!/usr/bin/env bash
# CI: a plain `pip install .` (no extras) in a fresh virtual environment runs every command that
# names no extra: one short command of each kind (run, lesion, selection, describe, plot), and
# `export` (which needs the `exchange` extra) refuses with one line naming it.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3}
WORK=$(mktemp -d "${TMPDIR:-/tmp}/neurorat-bare.XXXXXX")
trap 'rm -rf "$WORK"' EXIT

echo "bare install: a fresh virtual environment in $WORK"
"$PYTHON" -m venv "$WORK/venv"
"$WORK/venv/bin/python" -m pip install --quiet --upgrade pip
"$WORK/venv/bin/python" -m pip install --quiet .
BIN="$WORK/venv/bin"
OUT="$WORK/out"
export MPLBACKEND=Agg

# nothing of the test extras may have come along
for extra in pytest pynwb distributed; do
    if "$BIN/python" -c "import $extra" 2>/dev/null; then
        echo "bare install: $extra is installed, the check is not bare" >&2
        exit 1
    fi
done

step() {
    echo "bare install: neurorat $*"
    (cd "$WORK" && "$BIN/neurorat" "$@" > "$WORK/log" 2>&1) || {
        cat "$WORK/log" >&2
        echo "bare install: 'neurorat $*' failed" >&2
        exit 1
    }
    if grep -q "Traceback" "$WORK/log"; then
        cat "$WORK/log" >&2
        exit 1
    fi
}

step run plus-maze --steps-per-stage 20 --out "$OUT/run"
step lesion --condition sham --condition amygdala --seeds 2 --steps-per-stage 20 \
    --resamples 99 --quiet --out "$OUT/study"
step lesion --protocol selection --condition sham --condition stn --seeds 2 \
    --steps-per-stage 50 --resamples 99 --quiet --out "$OUT/selection-study"
step selection --out "$OUT/selection"
step describe --out "$OUT/brain.png"
step plot "$OUT/run/recording.nc" --kind heatmap --out "$OUT/heatmap.png"

echo "bare install: neurorat export (needs the exchange extra: one line naming it)"
set +e
"$BIN/neurorat" export "$OUT/run/recording.nc" --out "$OUT/nwb" > "$WORK/log" 2>&1
status=$?
set -e
if [ "$status" -eq 0 ] || grep -q "Traceback" "$WORK/log" \
        || ! grep -q "neurorat\[exchange\]" "$WORK/log"; then
    cat "$WORK/log" >&2
    echo "bare install: export did not refuse with one line naming the exchange extra" >&2
    exit 1
fi
echo "bare install: every command ran"
