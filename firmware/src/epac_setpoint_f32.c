/*
 * epac_setpoint_f32.c - the set-point in use: hold, velocity and
 * acceleration limits, stop ramps (see epac_setpoint.h).
 */
#include <math.h>
#include <stddef.h>
#include "epac/epac_config.h"
#include "epac/epac_setpoint.h"
#include "epac/epac_mathf.h"

void epac_setpoint_configure_f32(epac_setpoint_f32_t *S, const epac_setpoint_config_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL && cfg->dt_s > 0.0f && cfg->v_max_m_per_s >= 0.0f &&
                cfg->a_max_m_per_s2 >= 0.0f);
    S->cfg = *cfg;
}

void epac_setpoint_init_f32(epac_setpoint_f32_t *S, const epac_setpoint_config_t *cfg)
{
    epac_setpoint_configure_f32(S, cfg);
    epac_setpoint_start_f32(S, 0.0f);
}

void epac_setpoint_start_f32(epac_setpoint_f32_t *S, float v_m_per_s)
{
    EPAC_ASSERT(S != NULL);
    float v = isfinite(v_m_per_s) ? v_m_per_s : 0.0f;
    const float vm = S->cfg.v_max_m_per_s;
    if (vm > 0.0f && fabsf(v) > vm) {
        v = (v > 0.0f) ? vm : -vm;   /* beyond v_max the drive faults anyway */
    }
    S->cmd_vd_m_per_s = v;
    S->cmd_ad_m_per_s2 = 0.0f;
    S->age = 0u;
    S->vd_m_per_s = v;
    S->ad_m_per_s2 = 0.0f;
    S->ramp = false;
    S->ramp_a_m_per_s2 = 0.0f;
    S->limited = 0u;
}

void epac_setpoint_set_f32(epac_setpoint_f32_t *S, float vd_m_per_s, float vd_dot_m_per_s2)
{
    EPAC_ASSERT(S != NULL);
    if (S->ramp) {
        return;
    }
    S->cmd_vd_m_per_s = vd_m_per_s;
    S->cmd_ad_m_per_s2 = vd_dot_m_per_s2;
    S->age = 0u;
}

void epac_setpoint_stop_f32(epac_setpoint_f32_t *S, float v_from_m_per_s, float a_m_per_s2)
{
    EPAC_ASSERT(S != NULL && a_m_per_s2 > 0.0f);
    if (S->ramp) {
        return;   /* a ramp runs already: it goes on from where it is */
    }
    S->ramp = true;
    S->ramp_a_m_per_s2 = a_m_per_s2;
    float v = isfinite(v_from_m_per_s) ? v_from_m_per_s : S->vd_m_per_s;
    const float vm = S->cfg.v_max_m_per_s;
    if (vm > 0.0f && fabsf(v) > vm) {
        v = (v > 0.0f) ? vm : -vm;   /* the set-point in use stays within v_max */
    }
    S->vd_m_per_s = v;
}

void epac_setpoint_step_f32(epac_setpoint_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    const float dt = S->cfg.dt_s;
    uint8_t why = 0u;
    if (S->ramp) {
        const float prev = S->vd_m_per_s;
        const float vd = epac_towardf(prev, 0.0f, S->ramp_a_m_per_s2 * dt);
        S->ad_m_per_s2 = (vd - prev) / dt;
        S->vd_m_per_s = vd;
        S->limited = EPAC_SP_RAMP;
        return;
    }
    /* 1. first-order hold, for at most EPAC_SETPOINT_HOLD_MAX_S */
    const float age_s = (float)S->age * dt;
    float vd;
    float ad;
    if (age_s <= EPAC_SETPOINT_HOLD_MAX_S) {
        vd = S->cmd_vd_m_per_s + S->cmd_ad_m_per_s2 * age_s;
        ad = S->cmd_ad_m_per_s2;
    } else {
        vd = S->cmd_vd_m_per_s + S->cmd_ad_m_per_s2 * EPAC_SETPOINT_HOLD_MAX_S;
        ad = 0.0f;
        why |= EPAC_SP_HOLD_ENDED;
    }
    if (!isfinite(vd) || !isfinite(ad)) {
        vd = S->cmd_vd_m_per_s;   /* finite: the caller checked the command */
        ad = 0.0f;
    }
    if (S->age < UINT32_MAX) {
        S->age++;
    }
    /* 2. the velocity limit; no feed-forward further out */
    const float vm = S->cfg.v_max_m_per_s;
    if (vm > 0.0f && fabsf(vd) >= vm) {
        if (fabsf(vd) > vm) {
            why |= EPAC_SP_LIMITED_V;
        }
        vd = (vd > 0.0f) ? vm : -vm;
        if (ad * vd > 0.0f) {
            ad = 0.0f;
        }
    }
    /* 3. the acceleration limit: a slew of at most a_max dt per period */
    const float am = S->cfg.a_max_m_per_s2;
    if (am > 0.0f) {
        const float prev = S->vd_m_per_s;
        const float slewed = epac_towardf(prev, vd, am * dt);
        if (slewed != vd) {
            why |= EPAC_SP_LIMITED_A;
            /* the slew's own rate, not (slewed - prev) / dt: that difference
             * of two floats of a large |v_d| is off by their rounding (at
             * 1574 m/s by 0.1 % of a_max dt) */
            ad = (vd > prev) ? am : -am;
            vd = slewed;
        } else if (fabsf(ad) > am) {
            why |= EPAC_SP_LIMITED_A;
            ad = (ad > 0.0f) ? am : -am;
        }
    }
    S->vd_m_per_s = vd;
    S->ad_m_per_s2 = ad;
    S->limited = why;
}

bool epac_setpoint_ramp_done(const epac_setpoint_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    return S->ramp && S->vd_m_per_s == 0.0f;
}
