#!/usr/bin/env bash
# run-c-tests.sh - run Unity test programs and total their results.
#
# usage: tests/run-c-tests.sh LABEL BIN...      (run from the repository root)
#
# Each BIN is run in turn with its output shown as it comes.  Its Unity
# summary line "N Tests M Failures K Ignored" is parsed and the totals are
# printed at the end as exactly one line
#     c-tests LABEL: P passed, F failed, S skipped
# with P = tests - failures - ignored, F = failures, S = ignored.
#
# A program that crashes (killed by a signal, e.g. an ASan/UBSan abort),
# times out, exits non-zero although it reported no failures (e.g. LeakSanitizer
# at exit), or prints no summary line counts as one failed test in F, since
# its own counts cannot be trusted; it is named in a FAILED line.
# Exit status: 0 only if every program exited 0 with a summary line.
#
# C_TEST_TIMEOUT (seconds, default 600) bounds each program when `timeout`
# is available, so a hanging test cannot stall `make test`.
set -u

if [[ $# -lt 1 ]]; then
    echo "usage: $0 LABEL BIN..." >&2
    exit 2
fi
label=$1
shift

passed=0 failed=0 skipped=0
problems=()
log=$(mktemp "${TMPDIR:-/tmp}/run-c-tests.XXXXXX")
trap 'rm -f "$log"' EXIT

runner=()
if command -v timeout >/dev/null 2>&1; then
    runner=(timeout "${C_TEST_TIMEOUT:-600}")
fi

# Name of a signal from an exit status above 128 (e.g. 134 -> SIGABRT).
signame() {
    local n
    n=$(kill -l "$(( $1 - 128 ))" 2>/dev/null) || n="?"
    echo "signal $(( $1 - 128 )) SIG$n"
}

if [[ $# -eq 0 ]]; then
    problems+=("no test programs given")
fi

for bin in "$@"; do
    echo "=== $bin"
    if [[ ! -x $bin ]]; then
        problems+=("$bin: missing or not executable")
        failed=$((failed + 1))
        continue
    fi

    # Show the output live and keep a copy to parse (stderr too: sanitizer
    # reports belong with the test that caused them).
    ${runner[@]+"${runner[@]}"} "$bin" 2>&1 | tee "$log"
    rc=${PIPESTATUS[0]}

    summary=$(grep -E '^[0-9]+ Tests [0-9]+ Failures [0-9]+ Ignored[[:space:]]*$' "$log" | tail -n 1)
    why=""
    if [[ ${#runner[@]} -gt 0 && $rc -eq 124 ]]; then
        why="timed out after ${C_TEST_TIMEOUT:-600} s"
    elif (( rc > 128 )); then
        why="crashed ($(signame "$rc"))"
    elif [[ -z $summary ]]; then
        why="ended without a Unity summary line (exit status $rc)"
    fi

    if [[ -z $why && -n $summary ]]; then
        read -r n_tests _ n_fail _ n_ign _ <<< "$summary"
        passed=$((passed + n_tests - n_fail - n_ign))
        failed=$((failed + n_fail))
        skipped=$((skipped + n_ign))
        if (( rc != 0 )); then
            if (( n_fail == 0 )); then
                why="exited with status $rc although all its tests passed"
                failed=$((failed + 1))
            else
                why="$n_fail failing test(s)"
            fi
        fi
    else
        failed=$((failed + 1))    # crashed or unreadable: count it once
    fi

    [[ -z $why ]] || problems+=("$bin: $why")
done

echo
for p in ${problems[@]+"${problems[@]}"}; do
    echo "FAILED: $p"
done
echo "c-tests-$label: $passed passed, $failed failed, $skipped skipped"
[[ ${#problems[@]} -eq 0 ]]
