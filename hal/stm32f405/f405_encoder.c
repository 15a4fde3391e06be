/*
 * f405_encoder.c - counts to velocity and the sensor checks (f405_encoder.h).
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "f405_encoder.h"

#define MAX_COUNTS_PER_PERIOD 1073741824.0f   /* 2^30: far from the 2^31 wrap limit */

epac_status_t f405_enc_init(f405_enc_t *S, const f405_enc_config_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL);
    if (!(cfg->resolution_m > 0.0f) || !isfinite(cfg->resolution_m) ||
        !(cfg->dt_s > 0.0f) || !isfinite(cfg->dt_s) ||
        !(cfg->v_max_m_per_s > 0.0f) || !isfinite(cfg->v_max_m_per_s) ||
        !(cfg->push_force_n >= 0.0f) || !isfinite(cfg->push_force_n) ||
        cfg->stall_periods < 1u) {
        return EPAC_ERR_RANGE;
    }
    const float max_counts = cfg->v_max_m_per_s * cfg->dt_s / cfg->resolution_m;
    if (!(max_counts >= 1.0f) || max_counts > MAX_COUNTS_PER_PERIOD) {
        return EPAC_ERR_RANGE;
    }
    S->v_per_count = cfg->resolution_m / cfg->dt_s;
    S->max_counts = (int32_t)max_counts + 1;   /* rounded up */
    S->push_force_n = cfg->push_force_n;
    S->stall_periods = cfg->stall_periods;
    S->jumps = 0u;
    S->stall_errors = 0u;
    f405_enc_reset(S);
    return EPAC_OK;
}

void f405_enc_reset(f405_enc_t *S)
{
    EPAC_ASSERT(S != NULL);
    S->count_prev = 0u;
    S->primed = false;
    S->stall_run = 0u;
    S->stall_latched = false;
}

epac_status_t f405_enc_step(f405_enc_t *S, uint32_t count, float force_applied_n,
                            bool amp_enabled, float *v_m_per_s)
{
    EPAC_ASSERT(S != NULL && v_m_per_s != NULL);
    *v_m_per_s = 0.0f;
    if (!S->primed) {
        S->count_prev = count;
        S->primed = true;
        return EPAC_OK;
    }
    /* modulo-2^32 difference read as signed: wrap-safe */
    const uint32_t du = count - S->count_prev;
    const int32_t delta = (du <= 0x7FFFFFFFu) ? (int32_t)du : -(int32_t)(~du) - 1;
    S->count_prev = count;
    if (delta > S->max_counts || delta < -S->max_counts) {
        S->jumps++;
        return EPAC_ERR_SENSOR;
    }
    if (delta != 0 || !amp_enabled || S->push_force_n <= 0.0f) {
        S->stall_run = 0u;
        S->stall_latched = false;
    } else if (S->stall_latched) {
        S->stall_errors++;
        return EPAC_ERR_SENSOR;
    } else if (fabsf(force_applied_n) >= S->push_force_n) {
        if (++S->stall_run > S->stall_periods) {
            S->stall_latched = true;
            S->stall_errors++;
            return EPAC_ERR_SENSOR;
        }
    } else {
        S->stall_run = 0u;
    }
    *v_m_per_s = (float)delta * S->v_per_count;
    return EPAC_OK;
}
