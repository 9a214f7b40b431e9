#!/usr/bin/env bash
# gdem-run refuses bad protocols with exit status 2, a message naming the JSON path and
# value, and writes nothing.   bad_input.sh GDEM_RUN WORK_DIR
set -uo pipefail
bin=$1 work=$2
rm -rf "$work" && mkdir -p "$work"
fail=0
check() {  # check NAME JSON EXPECTED_TEXT
  printf '%s\n' "$2" > "$work/$1.json"
  "$bin" "$work/$1.json" --out "$work/out-$1" 2> "$work/$1.err"
  rc=$?
  if [ $rc -ne 2 ]; then echo "FAIL $1: exit $rc, expected 2"; fail=1; fi
  if ! grep -qF -- "$3" "$work/$1.err"; then echo "FAIL $1: message lacks '$3':"; cat "$work/$1.err"; fail=1; fi
  if [ -e "$work/out-$1" ]; then echo "FAIL $1: the output directory was created"; fail=1; fi
  [ $fail -eq 0 ] && echo "ok   $1: $(cat "$work/$1.err")"
}
ok='"particles": {"count": 16}'
check negative_mu "{$ok, \"stages\": [{\"type\": \"lattice\"}, {\"type\": \"compress\", \"mu\": -0.5}]}" '$.stages[1].mu: must be >= 0, got -0.5'
check unknown_key "{$ok, \"stages\": [{\"type\": \"lattice\", \"eo\": 1}]}" '$.stages[0].eo: unknown key'
check bad_kappa "{$ok, \"model\": {\"kappa\": -1}, \"stages\": [{\"type\": \"lattice\"}]}" '$.model.kappa: must be > 0, got -1'
check not_json "{$ok, \"stages\": [" 'not valid JSON'
check twice "{$ok, \"stages\": [{\"type\": \"lattice\"}, {\"type\": \"compress\", \"mu\": -1, \"mu\": 0.5}]}" '$.stages[1].mu: the key is given twice'
check twice_nested "{$ok, \"model\": {\"kappa\": 1e4}, \"stages\": [[1, {\"a\": 1}], {\"b\": [2, {\"c\": 3, \"c\": 4}]}]}" '$.stages[1].b[1].c: the key is given twice'
check missing_state '{"particles": {"from": "nowhere.json"}, "stages": [{"type": "compress"}]}' '$.particles.from: '"$work"'/nowhere.json: cannot open the state file'
check missing_sibling '{"particles": {"after": "no-such-run"}, "stages": [{"type": "compress"}]}' '$.particles.after: the run "no-such-run" has no final state: '
check radius "{\"particles\": {\"count\": 16, \"diameter_min\": 0}, \"stages\": [{\"type\": \"lattice\"}]}" '$.particles.diameter_min: must be > 0, got 0'
check diameters "{\"particles\": {\"count\": 16, \"diameter_min\": 1, \"diameter_max\": 0.5}, \"stages\": [{\"type\": \"lattice\"}]}" '$.particles.diameter_max: must be >= diameter_min (1), got 0.5'
# A state whose cell's first side is not along x, for a compression (cell::Controlled keeps it
# along x): refused before anything runs. (The same state may go to a fixed cell's stages.)
printf '{"format": "gdem-state", "version": 1, "density": 1, "h": [[4, 0.5], [0.25, 4]], "discs": {"s": [[0.2, 0.3], [0.6, 0.7]], "radius": [0.5, 0.5]}}\n' > "$work/tilted-state.json"
check tilted '{"particles": {"from": "tilted-state.json"}, "stages": [{"type": "compress"}]}' '$.particles.from: '"$work"'/tilted-state.json: h[1][0] is 0.25, but a compress or shear stage needs the cell'"'"'s first side along x'
# Not a protocol at all: a directory in its place, a checkpoint whose fields have other types.
check_run() {  # check_run NAME EXPECTED_TEXT ARGS...
  name=$1 text=$2
  shift 2
  "$bin" "$@" 2> "$work/$name.err"
  rc=$?
  if [ $rc -ne 2 ]; then echo "FAIL $name: exit $rc, expected 2"; cat "$work/$name.err"; fail=1; fi
  if ! grep -qF -- "$text" "$work/$name.err"; then echo "FAIL $name: message lacks '$text':"; cat "$work/$name.err"; fail=1; fi
  [ $fail -eq 0 ] && echo "ok   $name: $(cat "$work/$name.err")"
}
mkdir -p "$work/a-directory.json"
check_run directory 'a-directory.json: the protocol file is not a regular file' "$work/a-directory.json" --out "$work/out-directory"
if [ -e "$work/out-directory" ]; then echo "FAIL directory: the output directory was created"; fail=1; fi
mkdir -p "$work/typed"
printf '{"format": 1, "version": "1"}\n' > "$work/typed/checkpoint.json"
check_run typed_checkpoint 'not a gdem checkpoint' --resume "$work/typed"
# A checkpoint whose protocol is refused: named where it is in the checkpoint.
mkdir -p "$work/embedded"
printf '{"format": "gdem-checkpoint", "version": 1, "base_dir": "%s", "stage": 1, "summary": {}, "state": {},
  "protocol": {%s, "stages": [{"type": "lattice"}, {"type": "compress", "mu": -1}]}}\n' "$work" "$ok" > "$work/embedded/checkpoint.json"
check_run embedded_protocol '$.protocol.stages[1].mu: must be >= 0, got -1' --resume "$work/embedded"
# A resume from a directory whose summary is not JSON (and no checkpoint): named by its file.
mkdir -p "$work/corrupt"
printf '{"stages": [\n' > "$work/corrupt/summary.json"
check_run corrupt_summary "gdem-run: error: $work/corrupt/summary.json: not valid JSON" --resume "$work/corrupt"
# A results directory that cannot be made: under a file.
printf '{%s, "stages": [{"type": "lattice"}]}\n' "$ok" > "$work/good.json"
: > "$work/a-file"
check_run out_under_file "cannot make the results directory $work/a-file/out: Not a directory" "$work/good.json" --out "$work/a-file/out"
exit $fail
