#!/usr/bin/env bash
# check.sh - verify the Unity self-test program behaved as its test names say.
#
# usage: tests/unity_selftest/check.sh BUILD/unity_selftest
#
# The expectations come from unity_selftest.c next to this script: every
# RUN_TEST(name) there is one test, and its name ends in _must_pass,
# _must_fail or _must_ignore.  The binary is run and its output read using
# only Unity's documented format:
#     FILE:LINE:TEST:PASS | FILE:LINE:TEST:FAIL[: why] | FILE:LINE:TEST:IGNORE[: why]
#     (FILE:LINE:TEST:INFO: text lines from TEST_MESSAGE are not verdicts)
#     N Tests M Failures K Ignored            (summary from UNITY_END)
# so the check holds for our tests/unity and for a real Unity alike.
#
# Required: a non-zero exit status equal to the failure count (UNITY_END's
# return value) modulo 256, the exact summary line (derived from the names
# and also pinned below as PINNED_SUMMARY, so a RUN_TEST line lost by an edit
# is noticed), exactly one verdict per test matching its suffix, and
# "SELFTEST_MSG" in the verdict line of every failing/ignored test whose name
# contains "_msg" (the message must be shown).  Before running anything it
# also requires, for every TEST_ASSERT_* macro used in tests/test_*.c, a
# MUST_PASS(...) and a MUST_FAIL(...) in unity_selftest.c that use it.
# Prints "unity-selftest: ok (...)" or "unity-selftest: FAILED: reason".
set -u

# The summary unity_selftest.c must produce; update it together with the
# RUN_TEST list there.
PINNED_SUMMARY="68 Tests 38 Failures 1 Ignored"

fail() { echo "unity-selftest: FAILED: $*" >&2; exit 1; }

[[ $# -eq 1 ]] || fail "usage: $0 path/to/unity_selftest"
bin=$1
src="$(dirname "${BASH_SOURCE[0]}")/unity_selftest.c"
[[ -x $bin ]] || fail "$bin is not an executable"
[[ -r $src ]] || fail "cannot read $src"

# ---- expectations from the source ------------------------------------------
mapfile -t names < <(sed -n 's/^[[:space:]]*RUN_TEST(\([A-Za-z_][A-Za-z0-9_]*\));.*/\1/p' "$src")
[[ ${#names[@]} -gt 0 ]] || fail "no RUN_TEST(...) lines found in $src"
n_pass=0 n_fail=0 n_ignore=0
declare -A want=()
for t in "${names[@]}"; do
    [[ -z ${want[$t]+x} ]] || fail "test $t is run twice in $src"
    case $t in
        *_must_pass)   want[$t]=PASS;   n_pass=$((n_pass + 1)) ;;
        *_must_fail)   want[$t]=FAIL;   n_fail=$((n_fail + 1)) ;;
        *_must_ignore) want[$t]=IGNORE; n_ignore=$((n_ignore + 1)) ;;
        *) fail "test $t: name must end in _must_pass, _must_fail or _must_ignore" ;;
    esac
done
n_tests=${#names[@]}
expected_summary="$n_tests Tests $n_fail Failures $n_ignore Ignored"
[[ $expected_summary == "$PINNED_SUMMARY" ]] ||
    fail "$src runs '$expected_summary', but check.sh pins '$PINNED_SUMMARY'"

# ---- every assertion the tests use has a must_pass and a must_fail case --------
# A MUST_PASS(/MUST_FAIL( in column 0 opens a case; indented lines continue it.
tests_dir="$(dirname "${BASH_SOURCE[0]}")/.."
mapfile -t used < <(grep -oh 'TEST_ASSERT_[A-Z0-9_]*' "$tests_dir"/test_*.c | sort -u)
[[ ${#used[@]} -gt 0 ]] || fail "no TEST_ASSERT_* found in $tests_dir/test_*.c"
cases=$(awk '
    /^MUST_PASS\(/ { kind = "pass" }
    /^MUST_FAIL\(/ { kind = "fail" }
    /^[^[:space:]]/ && !/^MUST_(PASS|FAIL)\(/ { kind = "" }
    kind != "" {
        line = $0
        while (match(line, /TEST_ASSERT_[A-Z0-9_]*/)) {
            print kind, substr(line, RSTART, RLENGTH)
            line = substr(line, RSTART + RLENGTH)
        }
    }' "$src" | sort -u)
for m in "${used[@]}"; do
    for k in pass fail; do
        grep -qx "$k $m" <<< "$cases" || fail "$m has no MUST_${k^^}(...) case in $src"
    done
done

# ---- run --------------------------------------------------------------------
out=$("$bin" 2>&1)
rc=$?
if (( rc >= 128 )); then
    printf '%s\n' "$out" | tail -n 20 >&2
    fail "$bin died (exit status $rc, signal $((rc - 128)))"
fi

# ---- per-test verdicts ----------------------------------------------------------
declare -A got=() line_of=()
re='^.*:[0-9]+:([A-Za-z_][A-Za-z0-9_]*):(PASS|FAIL|IGNORE)([: ].*)?$'
while IFS= read -r line; do
    [[ $line =~ $re ]] || continue
    t=${BASH_REMATCH[1]} v=${BASH_REMATCH[2]}
    [[ -n ${want[$t]+x} ]] || fail "output names test '$t' that $src does not run: $line"
    [[ -z ${got[$t]+x} ]] || fail "test $t reported twice (${got[$t]}, then $v)"
    got[$t]=$v
    line_of[$t]=$line
done <<< "$out"

for t in "${names[@]}"; do
    [[ -n ${got[$t]+x} ]] || fail "test $t has no PASS/FAIL/IGNORE line"
    [[ ${got[$t]} == "${want[$t]}" ]] ||
        fail "test $t reported ${got[$t]}, expected ${want[$t]}: ${line_of[$t]}"
    if [[ $t == *_msg* && ${want[$t]} != PASS && ${line_of[$t]} != *SELFTEST_MSG* ]]; then
        fail "test $t: its message is missing from: ${line_of[$t]}"
    fi
done

# ---- summary line -------------------------------------------------------------
summary=$(printf '%s\n' "$out" | grep -E '^[0-9]+ Tests [0-9]+ Failures [0-9]+ Ignored[[:space:]]*$' | tail -n 1)
summary=${summary%"${summary##*[![:space:]]}"}    # drop Unity's trailing blank
[[ -n $summary ]] || fail "no 'N Tests M Failures K Ignored' line in the output"
[[ $summary == "$expected_summary" ]] || fail "summary '$summary', expected '$expected_summary'"
last=$(printf '%s\n' "$out" | grep -v '^[[:space:]]*$' | tail -n 1)
[[ $last == FAIL* ]] || fail "last line is '$last', expected FAIL (there are failing tests)"

# ---- exit status: UNITY_END() returns the failure count ---------------------------
(( rc != 0 )) || fail "$bin exited 0, but its must_fail tests should make it exit non-zero"
(( rc == n_fail % 256 )) || fail "exit status $rc, expected the failure count $n_fail (mod 256)"

echo "unity-selftest: ok ($n_tests tests: $n_pass passed, $n_fail failed, $n_ignore ignored, all as intended; ${#used[@]} assertion macros each pass and fail)"
