#!/usr/bin/env bash
# run-paper.sh EPAC_SIL OUTDIR - the paper's two simulations (section 4) in all
# controller modes; one comparison table from the summaries.
set -euo pipefail
sil=$1
out=$2
mkdir -p "$out"

# value of a numeric key in a summary.json written by epac-sil (one key a line)
num() { sed -n "s/^ *\"$2\": \([^,]*\),\{0,1\}$/\1/p" "$1" | head -n 1; }

printf '%-8s %-9s %12s %12s %12s %9s %9s %9s %10s\n' \
    scenario mode 'rms|e| m/s' 'max|e| m/s' 'rms z~ m' 'ahat min' 'ahat max' 'ahat end' 'max|u| N'
# "printed": the adaptive mode with eq. (14)'s k_o sign as printed
# (ko_sign = -1, docs/firmware.md "The k_o sign"), for comparison with the default
for scenario in sine square; do
    for mode in adaptive viscous none printed robust pi; do
        dir="$out/$scenario-$mode"
        args=(--mode "$mode")
        [ "$mode" = printed ] && args=(--mode adaptive --set ko_sign=-1)
        # --paper: the paper's idealised drive, no force or velocity limit
        if ! "$sil" --paper --scenario "$scenario" "${args[@]}" --out "$dir" > "$dir.txt" 2>&1; then
            cat "$dir.txt" >&2
            echo "run-paper: $scenario/$mode failed" >&2
            exit 1
        fi
        s="$dir/summary.json"
        printf '%-8s %-9s %12.6f %12.6f %12.6f %9.4f %9.4f %9.4f %10.1f\n' "$scenario" "$mode" \
            "$(num "$s" rms_err_m_per_s)" "$(num "$s" max_err_m_per_s)" "$(num "$s" rms_z_err_m)" \
            "$(num "$s" alpha_hat_min)" "$(num "$s" alpha_hat_max)" "$(num "$s" alpha_hat_final)" \
            "$(num "$s" max_abs_u_n)"
    done
done
echo "errors e = v - v_d over t >= 1 s (square: 0.2 s after each edge left out);"
echo "printed = adaptive with the k_o sign of eq. (14) as printed (ko_sign=-1);"
echo "traces and summaries in $out/<scenario>-<mode>/"
