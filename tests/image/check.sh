#!/usr/bin/env bash
# check.sh OUT_DIR STARTUP_OBJ - tools/image-check must fail each bad image
# of tests/image/bad_image.c on the rule it breaks, and pass the good one.
set -uo pipefail
out=$1
startup=$2
cc=${ARM_CC:-arm-none-eabi-gcc}
flags=(-std=c11 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard -Os
       -ffunction-sections -fdata-sections -fstack-usage)
ld=(-nostartfiles -T hal/stm32f405/f405.ld -Wl,--gc-sections -Wl,--no-warn-rwx-segments)
mkdir -p "$out"
passed=0 failed=0
expect() {   # variant, expected status, pattern the output must contain
    local v=$1 want=$2 pat=$3 dir="$out/$1"
    mkdir -p "$dir"
    if ! "$cc" "${flags[@]}" -DVARIANT_"$v" -c tests/image/bad_image.c -o "$dir/bad.o" ||
       ! "$cc" "${flags[@]}" "${ld[@]}" "$dir/bad.o" "$startup" \
             -Wl,--start-group -lc -lm -lgcc -Wl,--end-group -o "$dir/bad.elf"; then
        echo "  FAIL $v: did not build"; failed=$((failed + 1)); return
    fi
    cp "${startup%.o}.su" "$dir/" 2>/dev/null
    local text rc
    text=$(tools/image-check "$dir/bad.elf" --su-dir "$dir" --isr TIM3_IRQHandler 2>&1)
    rc=$?
    if [[ $rc -eq $want ]] && grep -q -- "$pat" <<< "$text"; then
        echo "  ok   $v: exit $rc, says: $(grep -m1 -- "$pat" <<< "$text" | sed 's/^ *//')"
        passed=$((passed + 1))
    else
        echo "  FAIL $v: exit $rc (want $want), no line matching '$pat':"; echo "$text"
        failed=$((failed + 1))
    fi
}
expect GOOD 0 "all checks passed"
expect DOUBLE 1 "FAIL soft double: linked: __aeabi_d"
expect HEAP 1 "FAIL heap: linked:.*malloc"
expect RAM 1 "FAIL static RAM"
expect STACK 1 "FAIL stack TIM3_IRQHandler: [0-9]* bytes"
expect RECURSION 1 "FAIL stack TIM3_IRQHandler: recursion"
echo "image-check-selftest: $passed passed, $failed failed"
[[ $failed -eq 0 ]]
