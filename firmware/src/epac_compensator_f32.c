/*
 * epac_compensator_f32.c - observer (eq. 14), adaptation (eq. 17) and
 * controller (eq. 16) tied into one control step; see epac_compensator.h.
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_compensator.h"

#define COMP_MAGIC 0x45504143u /* "EPAC" */

/* The zero-force output of every error path. */
static void safe_output(epac_compensator_f32_t *S, epac_comp_out_f32_t *out)
{
    S->out.u_n = 0.0f;
    S->out.u_cmd_n = 0.0f;
    S->out.saturated = false;
    if (out != NULL) {
        *out = S->out;
    }
}

/* The estimator state is no longer finite: reset it, 0 N, counted. */
static epac_status_t diverged(epac_compensator_f32_t *S, epac_comp_out_f32_t *out)
{
    S->counters.diverged++;
    epac_compensator_reset_f32(S);
    safe_output(S, out);
    return EPAC_ERR_DIVERGED;
}

/* A sample is missing (refused input, failed sensor read): 0 N is applied
 * over the coming period and the interval cannot be integrated, so the next
 * good sample restarts the integration; v̂, ẑ and α̂ are kept. */
static void lose_sample(epac_compensator_f32_t *S)
{
    S->u_prev_n = 0.0f;
    S->primed = false;
    S->observer.primed = false;
    epac_robust_unprime_f32(&S->robust);
}

epac_status_t epac_compensator_init_f32(epac_compensator_f32_t *S,
                                        const epac_config_f32_t *cfg,
                                        epac_param_id_t *bad_param)
{
    EPAC_ASSERT(S != NULL && cfg != NULL);
    memset(S, 0, sizeof(*S));
    const epac_status_t st = epac_config_validate_f32(cfg, bad_param);
    if (st != EPAC_OK) {
        return st;          /* magic stays 0: steps output 0 N */
    }
    epac_friction_init_f32(&S->friction, &cfg->model);
    epac_observer_init_f32(&S->observer, cfg);
    epac_adapt_init_f32(&S->adapt, cfg);
    epac_controller_init_f32(&S->controller, cfg);
    epac_robust_init_f32(&S->robust, cfg);
    epac_pi_init_f32(&S->pi, cfg);
    S->force_max_n = cfg->force_max_n;
    S->limited = cfg->force_max_n > 0.0f;
    S->dt_nominal_s = cfg->dt_s;
    S->dt_max_s = EPAC_DT_MAX_FACTOR * cfg->dt_s;
    S->mode = cfg->mode;
    S->magic = COMP_MAGIC;
    epac_compensator_reset_f32(S);
    return EPAC_OK;
}

void epac_compensator_skip_f32(epac_compensator_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    lose_sample(S);
    safe_output(S, &S->out);
}

void epac_compensator_reset_f32(epac_compensator_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    epac_observer_reset_f32(&S->observer);
    epac_adapt_reset_f32(&S->adapt);
    epac_robust_reset_f32(&S->robust);
    epac_pi_reset_f32(&S->pi);
    memset(&S->pending, 0, sizeof(S->pending));
    S->u_prev_n = 0.0f;
    S->primed = false;
    memset(&S->out, 0, sizeof(S->out));
    S->out.alpha_hat = (S->mode == EPAC_MODE_ROBUST || S->mode == EPAC_MODE_PI ||
                        S->mode == EPAC_MODE_FORCE)
                           ? 0.0f : S->adapt.alpha_hat;
}

/* The force limit of the robust path: clip u to +/-force_max_n (0 = no
 * limit); *sat = +1/-1 when clipped at +/-limit, 0 otherwise. */
static EPAC_ALWAYS_INLINE float apply_limit(const epac_compensator_f32_t *S, float u,
                                            int8_t *sat)
{
    *sat = 0;
    if (S->limited) {
        if (u > S->force_max_n) {
            *sat = 1;
            return S->force_max_n;
        }
        if (u < -S->force_max_n) {
            *sat = -1;
            return -S->force_max_n;
        }
    }
    return u;
}

/* The robust and PI modes' common end: the force limit on u_cmd (finite),
 * its counters and side for the next step's anti-windup, the output's force
 * fields.  The caller sets the mode's own outputs, then publishes S->out. */
static EPAC_ALWAYS_INLINE void commit_force(epac_compensator_f32_t *S, float u_cmd)
{
    int8_t sat = 0;
    const float u = apply_limit(S, u_cmd, &sat);
    S->out.saturated = false;
    if (sat != 0) {
        S->counters.saturations++;
        S->out.saturated = true;
    }
    S->pending.sat_dir = sat;
    S->u_prev_n = u;
    S->primed = true;
    S->counters.steps++;
    S->out.u_n = u;
    S->out.u_cmd_n = u_cmd;
}

static EPAC_ALWAYS_INLINE void publish(const epac_compensator_f32_t *S,
                                       epac_comp_out_f32_t *out)
{
    if (out != NULL) {
        *out = S->out;
    }
}

/* EPAC_MODE_ROBUST: epac_robust_step_f32 (estimator and law), then the
 * limit.  Inputs are validated by the caller. */
static EPAC_NOINLINE epac_status_t robust_step(epac_compensator_f32_t *S,
                                               const epac_comp_in_f32_t *in,
                                               epac_comp_out_f32_t *out)
{
    const epac_robust_in_f32_t rin = {
        .y_m_per_s = in->v_m_per_s,
        .vd_m_per_s = in->vd_m_per_s,
        .vd_dot_m_per_s2 = in->vd_dot_m_per_s2,
        .dt_s = in->dt_s,
        .u_applied_n = S->u_prev_n,
        .clipped = (S->pending.sat_dir != 0),
    };
    epac_robust_out_f32_t rout;
    const epac_status_t st = epac_robust_step_f32(&S->robust, &rin, &rout);
    /* EPAC_OK promises a finite u_cmd (the step checks it), and the limit
     * keeps it finite */
    if (st != EPAC_OK) {
        return diverged(S, out);
    }
    commit_force(S, rout.u_cmd_n);
    S->out.vhat_m_per_s = rout.vhat_m_per_s;
    S->out.zhat_m = rout.zhat_m;
    S->out.alpha_hat = rout.alpha;
    S->out.e_o_m_per_s = rout.e_o_m_per_s;
    S->out.vtilde_m_per_s = rout.vtilde_m_per_s;
    publish(S, out);
    return EPAC_OK;
}

/* EPAC_MODE_PI: epac_pi_step_f32, then the limit.  Inputs are validated by
 * the caller. */
static EPAC_NOINLINE epac_status_t pi_step(epac_compensator_f32_t *S,
                                           const epac_comp_in_f32_t *in,
                                           epac_comp_out_f32_t *out)
{
    const epac_pi_in_f32_t pin = {
        .v_m_per_s = in->v_m_per_s,
        .vd_m_per_s = in->vd_m_per_s,
        .vd_dot_m_per_s2 = in->vd_dot_m_per_s2,
        .dt_s = in->dt_s,
        .clipped_dir = S->pending.sat_dir,
    };
    const float u_cmd = epac_pi_step_f32(&S->pi, &pin);
    /* the integral is bounded, so only an absurd finite input (v̇_d ~ 3e38)
     * overflows m v̇_d */
    if (!(u_cmd - u_cmd == 0.0f)) {
        return diverged(S, out);
    }
    commit_force(S, u_cmd);
    /* no observer in this mode */
    S->out.vhat_m_per_s = 0.0f;
    S->out.zhat_m = 0.0f;
    S->out.alpha_hat = 0.0f;
    S->out.e_o_m_per_s = 0.0f;
    S->out.vtilde_m_per_s = S->pi.vtilde_m_per_s;
    publish(S, out);
    return EPAC_OK;
}

epac_status_t epac_compensator_step_f32(epac_compensator_f32_t *S,
                                        const epac_comp_in_f32_t *in,
                                        epac_comp_out_f32_t *out)
{
    EPAC_ASSERT(S != NULL && in != NULL);
    const float v = in->v_m_per_s;
    const float dt = in->dt_s;
    /* x - x is +0 for every finite x and NaN for +-Inf and NaN, so the sum
     * is 0 exactly when v, v_d and v̇_d are all finite (one compare instead
     * of three); 0 < dt <= dt_max is false for a NaN and for +Inf dt */
    const float finite_probe = (v - v) + (in->vd_m_per_s - in->vd_m_per_s) +
                               (in->vd_dot_m_per_s2 - in->vd_dot_m_per_s2);
    if (!(finite_probe == 0.0f) || !(dt > 0.0f && dt <= S->dt_max_s)) {
        /* before a successful init dt_max is 0 (init clears S first), so a
         * compensator that was never built lands here too, off the path
         * of every good step */
        if (S->magic != COMP_MAGIC) {
            if (out != NULL) {
                *out = (epac_comp_out_f32_t){0};
            }
            return EPAC_ERR_STATE;
        }
        S->counters.input_rejects++;
        lose_sample(S);
        safe_output(S, out);
        return EPAC_ERR_INPUT;
    }
    if (S->mode == EPAC_MODE_ROBUST) {
        return robust_step(S, in, out);
    }
    /* the PI mode, and the force mode's stop ramps (epac_compensator.h) */
    if (S->mode >= EPAC_MODE_PI) {
        return pi_step(S, in, out);
    }

    const float rho = epac_rho_f32(&S->friction, v);

    /* 1. eq. (17) over the elapsed period, from the previous sample */
    if (S->primed) {
        epac_adapt_step_f32(&S->adapt, &S->pending, dt);
    }
    const float alpha_hat = S->adapt.alpha_hat;

    /* 2. eq. (14) from the previous sample to now, with the applied force */
    if (epac_observer_step_f32(&S->observer, v, alpha_hat * rho, S->u_prev_n, dt) != EPAC_OK) {
        return diverged(S, out);
    }
    const float vhat = S->observer.vhat_m_per_s;
    const float zhat = S->observer.zhat_m;

    /* 3. eq. (16), then the optional limit */
    const float u_cmd = epac_controller_step_f32(&S->controller, v, in->vd_m_per_s,
                                                 in->vd_dot_m_per_s2, zhat,
                                                 alpha_hat, rho);
    float u = u_cmd;
    int8_t sat = 0;
    if (S->limited) {
        if (u > S->force_max_n) {
            u = S->force_max_n;
            sat = 1;
        } else if (u < -S->force_max_n) {
            u = -S->force_max_n;
            sat = -1;
        }
    }
    /* α̂ and u finite (the x - x probe as for the inputs): α̂ diverges only
     * when γ is far beyond the adaptation bound, u only for an absurd
     * finite input (v̇_d ~ 3e38 overflows m v̇_d); α̂ is checked even where
     * the mode leaves it out of u */
    if (!((alpha_hat - alpha_hat) + (u - u) == 0.0f)) {
        return diverged(S, out);
    }
    if (sat != 0) {
        S->counters.saturations++;
    }

    const float vtilde = v - in->vd_m_per_s;
    const float e_o = v - vhat;
    /* signals of this sample for the next eq. (17) update; the limit only
     * couples with α̂ when α̂ is in the control law */
    S->pending.e_o_m_per_s = e_o;
    S->pending.vtilde_m_per_s = vtilde;
    S->pending.zhat_m = zhat;
    S->pending.rho_per_s = rho;
    S->pending.sat_dir = (S->mode == EPAC_MODE_ADAPTIVE) ? sat : 0;
    S->u_prev_n = u;
    S->primed = true;
    S->counters.steps++;

    S->out.u_n = u;
    S->out.u_cmd_n = u_cmd;
    S->out.vhat_m_per_s = vhat;
    S->out.zhat_m = zhat;
    S->out.alpha_hat = alpha_hat;
    S->out.e_o_m_per_s = e_o;
    S->out.vtilde_m_per_s = vtilde;
    S->out.saturated = (sat != 0);
    if (out != NULL) {
        *out = S->out;
    }
    return EPAC_OK;
}

epac_status_t epac_compensator_force_step_f32(epac_compensator_f32_t *S, float v_m_per_s,
                                              float f_d_n, float dt_s,
                                              epac_comp_out_f32_t *out)
{
    EPAC_ASSERT(S != NULL);
    if (S->magic != COMP_MAGIC) {
        if (out != NULL) {
            *out = (epac_comp_out_f32_t){0};
        }
        return EPAC_ERR_STATE;
    }
    if (!isfinite(v_m_per_s) || !isfinite(f_d_n) || !(dt_s > 0.0f && dt_s <= S->dt_max_s)) {
        S->counters.input_rejects++;
        lose_sample(S);
        safe_output(S, out);
        return EPAC_ERR_INPUT;
    }
    commit_force(S, f_d_n);
    /* no estimator, no velocity set-point: the force is the set-point */
    S->out.vhat_m_per_s = 0.0f;
    S->out.zhat_m = 0.0f;
    S->out.alpha_hat = 0.0f;
    S->out.e_o_m_per_s = 0.0f;
    S->out.vtilde_m_per_s = 0.0f;
    publish(S, out);
    return EPAC_OK;
}

bool epac_compensator_model_bad(const epac_compensator_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    return S->mode == EPAC_MODE_ROBUST && epac_robust_model_bad_f32(&S->robust);
}

const epac_comp_out_f32_t *epac_compensator_output(const epac_compensator_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    return &S->out;
}

bool epac_compensator_estimates(const epac_compensator_f32_t *S, epac_robust_estimates_t *e)
{
    EPAC_ASSERT(S != NULL && e != NULL);
    if (S->mode != EPAC_MODE_ROBUST) {
        return false;
    }
    epac_robust_estimates_f32(&S->robust, e);
    return true;
}

uint32_t epac_compensator_frozen_count(const epac_compensator_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    /* each mode counts its own holds, and only the active mode steps
     * between two inits (which clear all three): the sum is the active
     * mode's count, kept out of the steps */
    return S->adapt.frozen_count + S->robust.counters.frozen_clip + S->pi.counters.held;
}
