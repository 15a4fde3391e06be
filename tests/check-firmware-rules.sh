#!/usr/bin/env bash
# check-firmware-rules.sh - the portable firmware's house rules, checked on
# the source: only <stdint.h> <stdbool.h> <stddef.h> <string.h> <math.h> from
# the C library, no vendor or SIL header, no heap, no mutable file-scope state.
set -uo pipefail
cd "$(dirname "$0")/.."
bad=0
allowed='stdint.h|stdbool.h|stddef.h|string.h|math.h'
while IFS= read -r line; do
    echo "firmware-rules: system header not allowed: $line"
    bad=1
done < <(grep -n -H -E '^\s*#\s*include\s*<' firmware/ -r | grep -v -E "<($allowed)>")
while IFS= read -r line; do
    echo "firmware-rules: only epac/ and the generated codec headers may be included: $line"
    bad=1
done < <(grep -n -H -E '^\s*#\s*include\s*"' firmware/ -r | grep -v -E '"(epac/[a-z_]+\.h|epac_can\.h|epac_can_limits\.h)"|EPAC_USER_CONFIG')
while IFS= read -r line; do
    echo "firmware-rules: heap use: $line"
    bad=1
done < <(grep -n -H -E '\b(malloc|calloc|realloc|free)[[:space:]]*\(' firmware/src/*.c)
# file-scope variables that are not const (static or not) in firmware/src
while IFS= read -r line; do
    echo "firmware-rules: mutable file-scope variable: $line"
    bad=1
done < <(grep -n -H -E '^(static\s+)?(volatile\s+)?(float|double|int|unsigned|uint[0-9]+_t|int[0-9]+_t|bool|epac_[a-z0-9_]+_t)\s+[a-z_][a-z0-9_]*\s*(\[[^]]*\])?\s*(=|;)' firmware/src/*.c)
if (( bad )); then
    exit 1
fi
echo "firmware-rules: ok ($(ls firmware/src/*.c | wc -l) sources: allowed headers only, no heap, no mutable globals)"
