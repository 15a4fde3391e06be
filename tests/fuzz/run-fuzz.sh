#!/usr/bin/env bash
# run-fuzz.sh MODE N FUZZDIR TARGET... - run libFuzzer targets, one line each.
#
#   MODE ci:   N executions per target (bounded; part of `make test`)
#   MODE long: N seconds per target (`make fuzz`)
#
# Each target starts from its committed seeds (tests/fuzz/corpus/<target>/)
# plus what earlier runs found (FUZZDIR/corpus/<target>/, where new inputs
# go).  Prints, per target: executions, exec/s, coverage (edges), features,
# corpus size and the verdict; a finding (a crash, an abort, a sanitizer
# report, a leak) fails the run and names the file that reproduces it.
set -u
mode=$1; n=$2; dir=$3; shift 3
here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
status=0
for t in "$@"; do
    seeds="$here/corpus/${t#fuzz_}"
    work="$dir/corpus/${t#fuzz_}"
    mkdir -p "$work" "$dir/findings"
    case $mode in
        ci)   limit=(-runs="$n") ;;
        long) limit=(-max_total_time="$n") ;;
        *)    echo "run-fuzz.sh: mode is ci or long" >&2; exit 2 ;;
    esac
    log="$dir/$t.log"
    "$dir/$t" "${limit[@]}" -print_final_stats=1 -max_len=2048 -timeout=10 \
        -artifact_prefix="$dir/findings/$t-" "$work" "$seeds" >"$log" 2>&1
    rc=$?
    execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -n 1)
    rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log" | tail -n 1)
    cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
    ft=$(grep -o 'ft: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
    corp=$(grep -o 'corp: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
    if [ $rc -eq 0 ]; then
        verdict="0 findings"
    else
        verdict="FINDING (exit $rc): $(ls "$dir"/findings/"$t"-* 2>/dev/null | head -n 1); see $log"
        status=1
    fi
    echo "fuzz $t: ${execs:-?} executions, ${rate:-?} exec/s, coverage ${cov:-?} edges, ${ft:-?} features, corpus ${corp:-?}: $verdict"
done
exit $status
