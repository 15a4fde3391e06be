#!/usr/bin/env bash
# check-subset.sh - our Unity (tests/unity/) must provide exactly the part of
# Unity's API that epac's tests use: nothing missing, nothing extra.
#
# usage: tests/unity_selftest/check-subset.sh        (from anywhere)
#
# "Used" is every TEST_* name and UNITY_BEGIN / UNITY_END / RUN_TEST found in
# tests/test_*.c and tests/fakes/* (a plain text search, the same as
#     grep -oh "TEST_[A-Z0-9_]*\|UNITY_[A-Z0-9_]*\|RUN_TEST" tests/test_*.c
# so a name in a comment counts too).  "Defined" is every such name that
# tests/unity/unity.h or the unity_internals.h it includes #defines.
# Fails, naming the macro, when
#   - a used name is not defined (the tests would not build with our Unity);
#   - a TEST_* / UNITY_BEGIN / UNITY_END / RUN_TEST defined in unity.h or
#     unity_internals.h (or #defined in unity.c) is used by no test.  Internal
#     helpers must therefore not be named TEST_*; the one exception is Unity's
#     own TEST_PROTECT / TEST_ABORT, which the engine uses internally.
# On success prints exactly one line:
#     unity-subset: ok (N macros, exactly the subset the tests use)
# The check is about our implementation only; with a real Unity (UNITY_DIR)
# it is not relevant, since that one defines far more.
set -u

here="$(cd "$(dirname "${BASH_SOURCE[0]}")" && pwd)"
tests="$(dirname "$here")"
unity="$tests/unity"
internal_ok=(TEST_PROTECT TEST_ABORT)

die() { echo "unity-subset: FAILED: $*" >&2; exit 1; }

for f in "$unity/unity.h" "$unity/unity_internals.h" "$unity/unity.c"; do
    [[ -r $f ]] || die "cannot read $f"
done
shopt -s nullglob
users=("$tests"/test_*.c "$tests"/fakes/*)
shopt -u nullglob
[[ ${#users[@]} -gt 0 ]] || die "no tests/test_*.c found under $tests"

pattern='TEST_[A-Z0-9_]*|UNITY_BEGIN|UNITY_END|RUN_TEST'

# Names the tests use.
mapfile -t used < <(grep -ohE "\\b($pattern)\\b" "${users[@]}" | sort -u)
[[ ${#used[@]} -gt 0 ]] || die "the tests use no Unity macro at all?"

# Names a file #defines (either branch of an #ifdef counts).
defines() {
    sed -nE 's/^[[:space:]]*#[[:space:]]*define[[:space:]]+([A-Za-z_][A-Za-z0-9_]*).*/\1/p' "$@" |
        grep -xE "$pattern" | sort -u
}
mapfile -t defined < <(defines "$unity/unity.h" "$unity/unity_internals.h")
mapfile -t engine_defs < <(defines "$unity/unity.c")

declare -A is_used=() is_defined=() is_internal_ok=()
for m in "${used[@]}"; do is_used[$m]=1; done
for m in "${defined[@]}"; do is_defined[$m]=1; done
for m in "${internal_ok[@]}"; do is_internal_ok[$m]=1; done

problems=0
for m in "${used[@]}"; do
    if [[ -z ${is_defined[$m]+x} ]]; then
        where=$(grep -lwE "$m" "${users[@]}" | sed "s|^$tests/|tests/|" | paste -sd ' ' -)
        echo "unity-subset: $m is used (in $where) but not defined by tests/unity/unity.h" >&2
        problems=$((problems + 1))
    fi
done
for m in "${defined[@]}" "${engine_defs[@]}"; do
    [[ -n ${is_used[$m]+x} || -n ${is_internal_ok[$m]+x} ]] && continue
    echo "unity-subset: $m is defined by tests/unity/ but no test uses it" \
         "(remove it; internal helpers must not be named TEST_*)" >&2
    problems=$((problems + 1))
done
(( problems == 0 )) || die "$problems macro(s) outside the subset the tests use"

echo "unity-subset: ok (${#used[@]} macros, exactly the subset the tests use)"
