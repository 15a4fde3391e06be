/*
 * f405_dac.c - force to DAC code (f405_dac.h).
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "f405_dac.h"

static uint16_t to_code(float c)
{
    /* c lies in [0, 4095] by validation; +0.5 and truncation round it */
    const float r = c + 0.5f;
    return (uint16_t)((r >= (float)F405_DAC_CODE_MAX) ? F405_DAC_CODE_MAX
                                                      : (r <= 0.0f ? 0u : (uint32_t)r));
}

epac_status_t f405_dac_init(f405_dac_t *S, const f405_dac_config_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL);
    if (!isfinite(cfg->vref_v) || !isfinite(cfg->zero_v) || !isfinite(cfg->v_per_n) ||
        !isfinite(cfg->force_limit_n) || !(cfg->vref_v > 0.0f) || cfg->v_per_n == 0.0f ||
        !(cfg->force_limit_n > 0.0f)) {
        return EPAC_ERR_RANGE;
    }
    const float span_v = cfg->force_limit_n * fabsf(cfg->v_per_n);
    if (cfg->zero_v - span_v < 0.0f || cfg->zero_v + span_v > cfg->vref_v) {
        return EPAC_ERR_RANGE;
    }
    const float code_per_v = (float)F405_DAC_CODE_MAX / cfg->vref_v;
    S->code_per_n = cfg->v_per_n * code_per_v;
    S->zero_code_f = cfg->zero_v * code_per_v;
    S->force_limit_n = cfg->force_limit_n;
    S->zero_code = to_code(S->zero_code_f);
    return EPAC_OK;
}

epac_status_t f405_dac_code(const f405_dac_t *S, float force_n, uint16_t *code,
                            bool *clipped)
{
    EPAC_ASSERT(S != NULL && code != NULL && clipped != NULL);
    *clipped = false;
    if (!isfinite(force_n)) {
        *code = S->zero_code;
        return EPAC_ERR_ACTUATOR;
    }
    float f = force_n;
    if (f > S->force_limit_n) {
        f = S->force_limit_n;
        *clipped = true;
    } else if (f < -S->force_limit_n) {
        f = -S->force_limit_n;
        *clipped = true;
    }
    *code = to_code(S->zero_code_f + f * S->code_per_n);
    return EPAC_OK;
}

float f405_dac_force_of_code(const f405_dac_t *S, uint16_t code)
{
    EPAC_ASSERT(S != NULL);
    return ((float)code - S->zero_code_f) / S->code_per_n;
}

epac_status_t f405_dac_config_for_board(const f405_dac_config_t *base, float amp_n_per_v,
                                        float amp_offset_v, f405_dac_config_t *out)
{
    EPAC_ASSERT(base != NULL && out != NULL);
    if (!isfinite(amp_n_per_v) || !(amp_n_per_v > 0.0f) || !isfinite(amp_offset_v)) {
        return EPAC_ERR_RANGE;
    }
    const float room_v = fminf(amp_offset_v, base->vref_v - amp_offset_v);
    if (!(room_v > 0.0f)) {
        return EPAC_ERR_RANGE;
    }
    f405_dac_config_t c = *base;
    c.zero_v = amp_offset_v;
    c.v_per_n = 1.0f / amp_n_per_v;
    /* the range's reach, a millionth short so that its ends stay inside
     * [0, vref] after rounding */
    const float reach_n = room_v * amp_n_per_v * (1.0f - 1.0e-6f);
    c.force_limit_n = fminf(base->force_limit_n, reach_n);
    f405_dac_t probe;
    if (f405_dac_init(&probe, &c) != EPAC_OK) {
        return EPAC_ERR_RANGE;
    }
    *out = c;
    return EPAC_OK;
}
