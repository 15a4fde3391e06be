#!/usr/bin/env bash
# check-firmware-rules.sh - the portable firmware's house rules, checked on
# the source: only <stdint.h> <stdbool.h> <stddef.h> <string.h> <math.h> from
# the C library, no vendor or SIL header, no heap, no mutable file-scope state;
# no include cycle between the modules, and the layers of the node kept
# apart (the drive includes neither the protocol, the transmit queue nor the
# node; only the node includes the node).
#
# The module graph: a module is a header firmware/include/epac/epac_X.h with
# its source firmware/src/epac_X.c or epac_X_f32.c; module A depends on B
# when a file of A includes "epac/B.h".  tsort names the modules of a cycle.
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
# the module include graph: "from to" per include, then tsort (it reports a loop)
module_edges() {
    local f b m h
    for f in firmware/include/epac/*.h firmware/src/*.c; do
        b=$(basename "$f")
        m=${b%.*}
        m=${m%_f32}
        while IFS= read -r h; do
            if [[ $h != "$m" ]]; then
                echo "$m $h"
            fi
        done < <(sed -n -E 's/^[[:space:]]*#[[:space:]]*include[[:space:]]*"epac\/([a-z_]+)\.h".*/\1/p' "$f")
    done
    return 0
}
if ! loop=$(module_edges | sort -u | tsort 2>&1 >/dev/null) || [[ -n $loop ]]; then
    echo "firmware-rules: include cycle between modules:"
    echo "$loop" | sed 's/^tsort: /  /'
    bad=1
fi
while IFS= read -r line; do
    echo "firmware-rules: the drive must not know the protocol, the queue or the node: $line"
    bad=1
done < <(grep -n -H -E '^\s*#\s*include\s*"epac/epac_(protocol|txq|node)\.h"' \
             firmware/include/epac/epac_drive.h firmware/src/epac_drive.c)
while IFS= read -r line; do
    echo "firmware-rules: only the node includes epac_node.h: $line"
    bad=1
done < <(grep -n -H -E '^\s*#\s*include\s*"epac/epac_node\.h"' firmware/ -r | grep -v '^firmware/src/epac_node\.c:')
if (( bad )); then
    exit 1
fi
echo "firmware-rules: ok ($(ls firmware/src/*.c | wc -l) sources: allowed headers only, no heap, no mutable globals, no include cycle, the drive apart from the protocol)"
