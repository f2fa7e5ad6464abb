#!/usr/bin/env bash
# Whether two flexkane binaries write the same numbers, to the bit: the same jobs with both
# (every integrator on the paper's fall, the tracking study, the UR5's sag into the table), then
# `cmp` on every CSV they write and on their exit codes. For builds that must not change results
# (the AVX build of .cargo/config.toml against a baseline one, README "Building"; a refactoring).
#   bash scripts/same_numbers.sh OLD_BINARY NEW_BINARY
# Prints one line per job and exits 1 when any output differs.
set -uo pipefail
A=$1; B=$2
R="$(cd "$(dirname "$0")/.." && pwd)/robots"
out=$(mktemp -d)
jobs=(
  "simulate $R/paper/fall.yaml"
  "simulate $R/paper/fall_locked.yaml"
  "track $R/paper/track.yaml"
  "simulate $R/ur5_flex/sag_into_table.yaml"
)
for m in rk4 symplectic-euler backward-euler implicit-midpoint trapezoidal; do
  jobs+=("simulate $R/paper/fall.yaml --integrator $m --t-end 0.2 --step 1e-4")
done
for m in dopri5 newmark hht-alpha generalized-alpha radau5 rodas; do
  jobs+=("simulate $R/paper/fall.yaml --integrator $m --t-end 1")
done
i=0; bad=0
for j in "${jobs[@]}"; do
  i=$((i + 1))
  for who in A B; do
    # shellcheck disable=SC2086
    "${!who}" $j --out "$out/$who$i" --no-plots --quiet >/dev/null 2>&1
    echo $? >"$out/$who$i.rc"
  done
  same=yes
  cmp -s "$out/A$i.rc" "$out/B$i.rc" || same="no (exit codes)"
  n=0
  for f in $(cd "$out/A$i" 2>/dev/null && find . -name '*.csv'); do
    n=$((n + 1))
    cmp -s "$out/A$i/$f" "$out/B$i/$f" || same="no ($f)"
  done
  [ "$same" = yes ] || bad=1
  echo "$same: exit $(cat "$out/A$i.rc"), $n csv: flexkane $j"
done
rm -rf "$out"
exit $bad
