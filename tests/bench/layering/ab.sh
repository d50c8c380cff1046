#!/usr/bin/env bash
# Old and new builds back to back in one invocation, niced, one at a time:
# bench_geo_speed (2 reps), bench_geo_table1 (CSV compared), the HTTP bench,
# then tests/bench/dem/run.sh on the new build. OLD and NEW are directories
# holding tumbler, bench_geo_speed and bench_geo_table1 of each build; BUILD is
# the new build tree (for dem_run). Usage: OLD=/tmp/o NEW=/tmp/n BUILD=build tests/bench/layering/ab.sh
set -u
cd "$(dirname "$0")/../../.."
out=$(mktemp -d /tmp/layering-ab-XXXXXX)
echo "# start $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)"
for r in 1 2; do
  for v in OLD NEW; do
    echo "## geo_speed $v rep $r load $(cut -d' ' -f1-3 /proc/loadavg)"
    nice -n 10 "${!v}/bench_geo_speed" 2048 4 2>&1 | tail -9
  done
done
for v in OLD NEW; do
  echo "## geo_table1 $v load $(cut -d' ' -f1-3 /proc/loadavg)"
  ( time nice -n 10 "${!v}/bench_geo_table1" 256 10 0.025 2 "$out/t1-$v.png" "$out/t1-$v.csv" ) 2>&1 | tail -14
done
cmp "$out/t1-OLD.csv" "$out/t1-NEW.csv" && echo "TABLE1 CSV IDENTICAL"
for v in OLD NEW; do
  echo "## http $v load $(cut -d' ' -f1-3 /proc/loadavg)"
  nice -n 10 bash tests/bench/http/run.sh "${!v}/tumbler" 2>&1 | grep -E "RESULT|commits|warning"
done
echo "## dem load $(cut -d' ' -f1-3 /proc/loadavg)"
nice -n 10 bash tests/bench/dem/run.sh "${BUILD:-build}" 1 2>&1 | tail -12
echo "# end $(date -u +%FT%TZ) load $(cut -d' ' -f1-3 /proc/loadavg)"
