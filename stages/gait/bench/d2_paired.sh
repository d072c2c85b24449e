#!/usr/bin/env bash
# Paired D2 timing of two gaitlab binaries on the same demo session (seed 5, as track_bench):
# each row is one `gaitlab run` in which only the track node reruns (a changed max_wall_time_s
# keeps the key fresh), the two binaries alternating so that they share the machine's state.
#   usage: d2_paired.sh OLD_GAITLAB NEW_GAITLAB WORKDIR [REPS]
# Prints one line per solve: binary, trial, threads, iterations, objective, solve_s.
set -euo pipefail
OLD=$1; NEW=$2; W=$3; REPS=${4:-3}
mkdir -p "$W"
for b in old new; do
  bin=$OLD; [ $b = new ] && bin=$NEW
  [ -d "$W/$b" ] || { "$bin" demo "$W/$b" --seed 5 >/dev/null; "$bin" run "$W/$b/session.toml" -q; cp "$W/$b/session.toml" "$W/$b/session.base.toml"; }
done
solve() { # bin dir trial threads wall
  python3 - "$2" "$3" "$4" "$5" <<'PY'
import sys
d, trial, th, wall = sys.argv[1:]
base = open(d + '/session.base.toml').read()
cfg = f'[track]\nenabled = true\ntrials = ["{trial}"]\nformulation = "D2"\nthreads = {th}\nmax_wall_time_s = {wall}\n'
assert '[track]\nenabled = true\n' in base
open(d + '/session.toml', 'w').write(base.replace('[track]\nenabled = true\n', cfg))
PY
  "$1" run "$2/session.toml" -q
  python3 -c "import json,sys; s=json.load(open(sys.argv[1])); print(sys.argv[2], sys.argv[3], sys.argv[4], s['iterations'], repr(s['objective']), s['solve_s'])" \
    "$("$1" show "$2/session.toml" "track/$3" | grep 'summary.json$')" "$6" "$3" "$4"
}
for rep in $(seq "$REPS"); do
  for trial in walk_normal walk_pass; do
    for th in 1 2; do
      wall=$((600 + rep * 10 + th))
      solve "$OLD" "$W/old" $trial $th $wall old
      solve "$NEW" "$W/new" $trial $th $wall new
    done
  done
done
