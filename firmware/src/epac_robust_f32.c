/*
 * epac_robust_f32.c - the robust compensator: certainty-equivalence bristle
 * model, projected parameter adaptation on a velocity-prediction error,
 * hold-aware feed-forward (see epac_robust.h for the equations, the
 * discretization and the stability sketch).
 */
#include <math.h>
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_mathf.h"
#include "epac/epac_robust.h"

#define ROB_PI_F 3.14159265358979f

/* the adaptation is written out for the five parameters */
_Static_assert(EPAC_ROB_NPAR == 5, "epac_robust_step_f32 adapts five parameters");

/* exp(-x) for x >= this cannot change f_m + (f_M - f_m) exp(-x) in float32
 * (epac_expf, epac_mathf.h: the Stribeck curve's exponential without libm,
 * bit-identical on the host and the MCU)
 * for any (f_M - f_m) / f_m below 1e4: (f_M - f_m) e^-30 < 1e-9 f_m, far
 * under half an ulp (6e-8 f_m).  Skipping expf there is exact. */
#define ROB_EXP_SKIP 30.0f

/* Odd polynomial for sin(x) on [-π/2, π/2] (least squares on a fine grid,
 * scaled so that p(π/2) = 1 exactly, so α_m meets 0 and 1 at the ends of the
 * blend): max error 1.4e-8.  Even polynomial for cos(x) on the same range,
 * max error 1.3e-7 (at the ends, where it is 1.3e-7 instead of 0). */
static const float SIN_C1 = 0.99999997290f;
static const float SIN_C3 = -0.16666651350f;
static const float SIN_C5 = 0.0083329638267f;
static const float SIN_C7 = -0.00019804747939f;
static const float SIN_C9 = 2.5980950869e-06f;
static const float COS_C0 = 0.99999996725f;
static const float COS_C2 = -0.49999926870f;
static const float COS_C4 = 0.041664090612f;
static const float COS_C6 = -0.0013857415779f;
static const float COS_C8 = 2.3237497011e-05f;

/* The argument of smaller magnitude when both have the same sign, else 0
 * (also for a NaN) */
static float minmodf(float a, float b)
{
    if (!(a * b > 0.0f)) {
        return 0.0f;
    }
    return (fabsf(a) < fabsf(b)) ? a : b;
}

static float clampf(float x, float lo, float hi)
{
    return (x < lo) ? lo : ((x > hi) ? hi : x);
}

/* θ_i <- θ_i - step, projected onto [lo_i, hi_i].  Every bound is > 0
 * (validation gives every model value a positive floor, and p_min > 0),
 * and a float >= +0 orders against any
 * other float as their bit patterns read as signed 32-bit integers do (a
 * negative float, -0 included, reads negative).  So two integer compares
 * decide the clamp exactly, an estimate inside its box or on a bound alike,
 * without the FPU's compare and status transfer.  *hit is set when the
 * clamp moved t.  A NaN t (only from a NaN e_o, which the step's
 * finiteness check faults) lands on a bound. */
static EPAC_ALWAYS_INLINE void project_step(epac_robust_f32_t *S, int i, float step,
                                            bool *hit)
{
    const float t = S->theta[i] - step;
    int32_t bits;
    memcpy(&bits, &t, sizeof(bits));
    /* lo <= t <= hi in one unsigned compare: bits - lo_bits wraps to a
     * large value below lo */
    const int32_t lo_bits = S->box[i].lo_bits;
    if ((uint32_t)bits - (uint32_t)lo_bits <= S->box[i].span_bits) {
        S->theta[i] = t;
    } else {
        /* the bound, chosen and stored as its bit pattern: lo_bits is at
         * hand, hi only loaded when it is the one */
        int32_t bound_bits = lo_bits;
        if (bits >= lo_bits) {
            memcpy(&bound_bits, &S->hi_bound[i], sizeof(bound_bits));
        }
        memcpy(&S->theta[i], &bound_bits, sizeof(bound_bits));
        *hit = true;
    }
}

void epac_robust_init_f32(epac_robust_f32_t *S, const epac_config_f32_t *cfg)
{
    EPAC_ASSERT(S != NULL && cfg != NULL);
    const epac_model_f32_t *m = &cfg->model;
    const epac_robust_gains_f32_t *g = &cfg->robust;
    EPAC_ASSERT(m->mass_kg > 0.0f && m->vs_m_per_s > 0.0f && m->k_ba < 1.0f);
    memset(S, 0, sizeof(*S));
    S->theta0[EPAC_ROB_MASS] = m->mass_kg;
    S->theta0[EPAC_ROB_SIGMA0] = m->sigma0_n_per_m;
    S->theta0[EPAC_ROB_FC] = m->fc_n;
    S->theta0[EPAC_ROB_SIGMA1] = m->sigma1_ns_per_m;
    S->theta0[EPAC_ROB_SIGMA2] = m->sigma2_ns_per_m;
    const float rel_gain[EPAC_ROB_NPAR] = {g->g_mass, g->g_sigma0, g->g_fc,
                                           g->g_sigma1, g->g_sigma2};
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        const float t0 = S->theta0[i];
        /* d(θ/θ0)/dt = -γ e_o θ0 s  <=>  dθ/dt = -(γ θ0^2) e_o s (before the
         * normalization, epac_robust.h) */
        S->gain[i] = rel_gain[i] * t0 * t0;
        S->lo_bound[i] = g->p_min * t0;
        S->hi_bound[i] = g->p_max * t0;
        /* project_step compares bit patterns (>= +0: see there) */
        int32_t hi_bits;
        memcpy(&S->box[i].lo_bits, &S->lo_bound[i], sizeof(S->box[i].lo_bits));
        memcpy(&hi_bits, &S->hi_bound[i], sizeof(hi_bits));
        S->box[i].span_bits = (uint32_t)hi_bits - (uint32_t)S->box[i].lo_bits;
    }
    S->dfs_n = m->fs_n - m->fc_n;
    S->inv_vs_s_per_m = 1.0f / m->vs_m_per_s;
    S->k_ba = m->k_ba;
    S->inv_1m_kba = 1.0f / (1.0f - m->k_ba);
    S->blend_a = ROB_PI_F * S->inv_1m_kba;
    S->blend_b = -ROB_PI_F * (m->k_ba * S->inv_1m_kba + 0.5f);
    S->blend_g = 0.5f * ROB_PI_F * S->inv_1m_kba;
    S->k_per_s = cfg->gains.k_per_s;
    S->lo_per_s = g->lo_per_s;
    S->lo2_per_s2 = g->lo_per_s * g->lo_per_s;
    S->v_on_m_per_s = g->v_on_m_per_s;
    S->vel_avg = (g->vel_avg == 1.0f);   /* 2 (auto) unresolved: a sample */
    S->ki_per_s2 = cfg->gains.ki_per_s2;
    const float ev_c = cfg->dt_s / EPAC_ROB_EV_TAU_S;
    S->ev_c = (ev_c < 1.0f) ? ev_c : 1.0f;
    /* no force limit: no bound but the float range's */
    S->j_max_m_per_s2 = (cfg->force_max_n > 0.0f) ? cfg->force_max_n / m->mass_kg : 3.0e38f;
    /* m0 l_o |ē| > 0.05 f_m: the predictor's steady error for a force
     * error δ is δ / (m l_o) */
    S->bad_eo_m_per_s = EPAC_ROB_BAD_FC * m->fc_n / (m->mass_kg * g->lo_per_s);
    epac_robust_reset_f32(S);
}

void epac_robust_reset_f32(epac_robust_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        S->theta[i] = S->theta0[i];
        S->phi_prev[i] = 0.0f;
    }
    S->s_n = 0.0f;
    S->s_comp_n = 0.0f;
    S->psi_sigma0_m = 0.0f;
    S->psi_fc = 0.0f;
    S->vhat_m_per_s = 0.0f;
    S->e_o_prev = 0.0f;
    S->q_prev = 0.0f;
    S->lam_prev = 0.0f;
    S->lam_r_prev = 0.0f;
    S->aof_prev = 0.0f;
    S->fbar_prev_n = 0.0f;
    S->a_cmd_prev = 0.0f;
    S->u_cmd_prev_n = 0.0f;
    S->vd_dot_prev = 0.0f;
    S->dvd_prev = 0.0f;
    S->j_m_per_s2 = 0.0f;
    S->eo_lp = 0.0f;
    S->eo2_lp = 0.0f;
    S->w_int = 0.0f;
    S->primed = false;
}

void epac_robust_unprime_f32(epac_robust_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    S->primed = false;
}

/* eqs. (6)-(7) on r = s/F: α_m = 1/2 + 1/2 sin(π (w - 1/2)) with
 * w = (|r| - k_ba) / (1 - k_ba) in (0, 1) (the reading on magnitudes of the
 * equation table of docs/firmware.md: |z| - (|z_ss| + |z_ba|)/2 over |z_ss| - |z_ba|,
 * divided through by |z_ss|). */
static EPAC_ALWAYS_INLINE float alpha_of(const epac_robust_f32_t *S, float s_n, float v_m_per_s,
                             float inv_f_per_n, float *gprime, float *g_abs)
{
    *gprime = 0.0f;
    *g_abs = 0.0f;
    /* s and v of the same sign, in one compare.  The product underflows to
     * 0 only for |s| |v| < 1e-45: |v| < 1e-45 m/s for any |s| above 1 N,
     * where the α this returns enters the step only through q = α |v| / F
     * and λ ∝ |v|, both 0 to float precision anyway.  A NaN compares false. */
    if (!(s_n * v_m_per_s > 0.0f)) {
        return 0.0f;
    }
    const float ar = fabsf(s_n) * inv_f_per_n;
    if (ar <= S->k_ba) {
        return 0.0f;
    }
    if (ar >= 1.0f) {
        *gprime = 1.0f;
        *g_abs = 1.0f;   /* α |r| held at 1 past the steady state (s clipped to f_max) */
        return 1.0f;
    }
    /* x = π (w - 1/2), w = (|r| - k_ba) / (1 - k_ba): one multiply-add */
    const float x = ar * S->blend_a + S->blend_b;
    const float x2 = x * x;
    const float sin_x = x * (SIN_C1 + x2 * (SIN_C3 + x2 * (SIN_C5 + x2 * (SIN_C7 + x2 * SIN_C9))));
    const float cos_x = COS_C0 + x2 * (COS_C2 + x2 * (COS_C4 + x2 * (COS_C6 + x2 * COS_C8)));
    /* the clamp only removes float32 rounding at the ends of the blend */
    const float alpha = clampf(0.5f + 0.5f * sin_x, 0.0f, 1.0f);
    /* dα/d|r| = (π/2) cos(x) / (1 - k_ba) */
    *gprime = alpha + ar * cos_x * S->blend_g;
    *g_abs = alpha * ar;
    return alpha;
}

float epac_robust_alpha_f32(const epac_robust_f32_t *S, float s_n, float v_m_per_s,
                            float inv_f_per_n, float *gprime)
{
    EPAC_ASSERT(S != NULL && gprime != NULL);
    float g_abs;
    return alpha_of(S, s_n, v_m_per_s, inv_f_per_n, gprime, &g_abs);
}

/* 2. adaptation, normalized gradient (explicit Euler) with the
 *    sensitivities of the previous sample, the mass's being the mean
 *    acceleration a_last the predictor integrated; frozen while the force
 *    was clipped or the motion is slow */
static inline void adapt_step(epac_robust_f32_t *S, float e_o, float a_last, float abs_v,
                              float dt, bool clipped)
{
    float *th = S->theta;
    if (clipped) {
        S->counters.frozen_clip++;
    } else if (!(abs_v >= S->v_on_m_per_s)) {
        S->counters.frozen_slow++;
    } else {
        /* 1 / (1 + Σ γ_i θ_i0^2 s_i^2 / (m̂ l_o^2)): the adaptation's rate
         * never exceeds l_o, however large the excitation (a square
         * wave's edge asks for 2000 m/s^2) */
        const float m_lo2 = th[EPAC_ROB_MASS] * S->lo2_per_s2;
        /* γ_i θ_i0^2 s_i, then N; written out for the five parameters
         * (a loop costs the MCU a third more instructions per step); the
         * mass's s_i is a_last itself */
        const float *phi = S->phi_prev;
        const float *gain = S->gain;
        const float gp0 = gain[0] * a_last;
        const float gp1 = gain[1] * phi[1];
        const float gp2 = gain[2] * phi[2];
        const float gp3 = gain[3] * phi[3];
        const float gp4 = gain[4] * phi[4];
        const float excite = gp0 * a_last + gp1 * phi[1] + gp2 * phi[2] + gp3 * phi[3] +
                             gp4 * phi[4];
        const float step_gain = dt * e_o * m_lo2 / (m_lo2 + excite);
        bool hit = false;
        project_step(S, 0, step_gain * gp0, &hit);
        project_step(S, 1, step_gain * gp1, &hit);
        project_step(S, 2, step_gain * gp2, &hit);
        project_step(S, 3, step_gain * gp3, &hit);
        project_step(S, 4, step_gain * gp4, &hit);
        S->counters.adapt_steps++;
        /* added, not branched on: one instruction more when nothing hit,
         * two fewer when something did */
        S->counters.proj_hits += hit ? 1u : 0u;
    }
}

/* The mean acceleration the model predicts for a force u that was not the
 * command (clipped): out of line, so that the common step branches past
 * it instead of executing it predicated (-Os if-converts the division) */
static EPAC_NOINLINE float applied_accel(const epac_robust_f32_t *S, float u_applied_n)
{
    return (u_applied_n - S->fbar_prev_n) / S->theta[EPAC_ROB_MASS];
}

/* 4a. the model monitor, the integral's weight and the integral J
 *     (epac_robust.h, "Integral action scheduled by the model monitor");
 *     from the second sample on, when e_o is a prediction's error */
static inline void integral_step(epac_robust_f32_t *S, float e_o, float vtilde, float dt,
                                 bool clipped)
{
    const float c = S->ev_c;
    const float eo_lp = S->eo_lp + c * (e_o - S->eo_lp);
    const float eo2_lp = S->eo2_lp + c * (e_o * e_o - S->eo2_lp);
    S->eo_lp = eo_lp;
    S->eo2_lp = eo2_lp;
    const float abs_eo = fabsf(eo_lp);
    float w = S->w_int;
    /* evidence: ē^2 > ρ ē2, as ē^2 / ρ > ē2 (ρ = 1/2: a factor of 2, exact);
     * ē = 0 is none (ē2 >= 0).  No floor on |ē|: on an axis with an ideal
     * sensor a model error of a micrometre per second is still a bias the
     * integral removes (the paper's sine: 5.7e-5 -> 4.9e-5 m/s at the
     * largest k_i of make compare) */
    bool full;
    if (eo_lp * (eo_lp * EPAC_ROB_EV_RATIO_INV) > eo2_lp) {
        /* w = 1 (a model error that stays) is known here, without a
         * second compare below */
        full = !(w < 1.0f);
        if (!full) {
            w += EPAC_ROB_W_UP_PER_S * dt;
            if (w >= 1.0f) {
                w = 1.0f;
                full = true;
            }
            S->w_int = w;
        }
    } else if (w > 0.0f) {
        w -= EPAC_ROB_W_DOWN_PER_S * dt;
        if (w < 0.0f) {
            w = 0.0f;
        }
        S->w_int = w;
        full = false;
    } else {
        /* w = 0, the common case on an axis the model fits: nothing to
         * integrate, J only leaks (held while the force was clipped) */
        if (!clipped) {
            S->j_m_per_s2 -= dt * EPAC_ROB_J_LEAK_PER_S * S->j_m_per_s2;
        }
        return;
    }
    /* held while the force was clipped: anti-windup, as the adaptation */
    if (clipped) {
        return;
    }
    float vt = vtilde;
    if (fabsf(vt) > EPAC_ROB_J_CLAMP * abs_eo) {
        vt = (vt > 0.0f) ? EPAC_ROB_J_CLAMP * abs_eo : -EPAC_ROB_J_CLAMP * abs_eo;
    }
    const float j0 = S->j_m_per_s2;
    /* J̇ = w k_i ṽ - (1 - w) λ_J J; at w = 1, where a model error keeps w,
     * the leak is 0 */
    float j;
    if (full) {
        j = j0 + dt * S->ki_per_s2 * vt;
    } else {
        j = j0 + dt * (w * S->ki_per_s2 * vt - (1.0f - w) * EPAC_ROB_J_LEAK_PER_S * j0);
    }
    if (fabsf(j) > S->j_max_m_per_s2) {
        j = (j > 0.0f) ? S->j_max_m_per_s2 : -S->j_max_m_per_s2;
    }
    S->j_m_per_s2 = j;
}

/* F(v) = |f_ss(v)| of eq. (23) with the adapted f_m: the Stribeck level
 * the bristle force is scaled by */
static EPAC_ALWAYS_INLINE float stribeck_level(const epac_robust_f32_t *S, float v)
{
    const float rv = v * S->inv_vs_s_per_m;
    const float rv2 = rv * rv;
    float f_level = S->theta[EPAC_ROB_FC];
    if (rv2 < ROB_EXP_SKIP) {
        f_level += S->dfs_n * epac_expf(-rv2);
    }
    return f_level;
}

/* 4.-5. of every step, the first included: the control for the coming
 * period (mean acceleration and mean friction over it: the force is held),
 * the sensitivities of this sample, the finiteness check and the state the
 * next step starts from.  s_n is the bristle force at this sample, q1,
 * lam1 and inv_f its terms, phi_prev[SIGMA1] still ż of the last sample. */
static EPAC_ALWAYS_INLINE epac_status_t finish_step(epac_robust_f32_t *S,
                                                    const epac_robust_in_f32_t *in,
                                                    epac_robust_out_f32_t *out, float v,
                                                    float e_o, float vtilde, float q1,
                                                    float lam1, float inv_f, float inv_sigma0,
                                                    float alpha, float g_abs)
{
    const float *th = S->theta;
    const float h = 0.5f * in->dt_s;
    const float sigma0 = th[EPAC_ROB_SIGMA0];
    const float sigma1 = th[EPAC_ROB_SIGMA1];
    const float sigma2 = th[EPAC_ROB_SIGMA2];
    const float s1 = S->s_n;
    const float zdot = v - q1 * s1;
    const float r1 = s1 * inv_f;

    /* mean acceleration over the coming period, v̇_d + dt/2 v̈_d, with v̈_d dt
     * the change of v̇_d since the last sample, limited by minmod against the
     * change before it: on a smooth trajectory the two agree (the
     * correction stands), at a corner of v_d or a set-point stream slower
     * than the loop one of them is 0 (no correction: the new slope is the
     * mean over the period) */
    const float dvd = in->vd_dot_m_per_s2 - S->vd_dot_prev;
    const float a_ff = in->vd_dot_m_per_s2 + 0.5f * minmodf(dvd, S->dvd_prev);
    /* the axis's own damping left to it: f̄ below is the model's friction
     * at the measured v, whose part (σ̂1 ∂ż/∂v + σ̂2) ṽ would cancel the
     * bristles' and the viscous damping of the tracking error; taken back
     * out here, so that the force is the friction at the set-point (to
     * first order) and the loop's m̂ k adds to that damping instead of
     * replacing it (epac_robust.h, "Control").  ∂ż/∂v = 1 - α |r| at fixed
     * s (ż = v - α |v| r), 1 in pre-sliding, 0 in steady sliding; g_abs is
     * α |r| of α's own evaluation, at most 1 */
    const float damp_ns_per_m = sigma1 * (1.0f - g_abs) + sigma2;
    const float a_cmd = a_ff - (S->k_per_s + damp_ns_per_m / th[EPAC_ROB_MASS]) * vtilde -
                        S->j_m_per_s2;
    const float zdot_change = zdot - S->phi_prev[EPAC_ROB_SIGMA1];
    /* the bristle force's mean over the period, s + dt/2 σ̂0 ż, within the
     * bound every s keeps (|s| <= f_max): a stiff bristle (σ̂0 |ż| dt far
     * above f_M) reaches its end within the period, and the straight
     * extrapolation would ask for forces many times f_M */
    const float f_max = th[EPAC_ROB_FC] + S->dfs_n;
    float s_mean = s1 + h * sigma0 * zdot;
    if (fabsf(s_mean) > f_max) {
        s_mean = (s_mean > 0.0f) ? f_max : -f_max;
    }
    const float f_bar = s_mean + sigma1 * zdot + sigma2 * v + h * sigma2 * a_cmd +
                        0.5f * sigma1 * zdot_change;
    const float u_cmd = th[EPAC_ROB_MASS] * a_cmd + f_bar;

    /* 5. sensitivities of this sample: ∂(m v̇ + f)/∂θ_i (epac_robust.h); the
     *    mass's is the next step's a_last */
    const float c = sigma1 * lam1 * inv_sigma0;
    S->phi_prev[EPAC_ROB_SIGMA0] = S->psi_sigma0_m * (1.0f - c);
    S->phi_prev[EPAC_ROB_FC] = S->psi_fc - c * (S->psi_fc - r1);
    S->phi_prev[EPAC_ROB_SIGMA1] = zdot;
    S->phi_prev[EPAC_ROB_SIGMA2] = v;

    const float zhat = s1 * inv_sigma0;
    /* The five are finite when their sum is: a NaN or an infinity among
     * them makes the sum NaN or infinite, and s - s is +0 exactly for a
     * finite s (NaN otherwise).  A sum that overflows with all five finite
     * (|u| near 3e38 N, an absurd command) is reported diverged too: the
     * safe side.  (v̂ is finite exactly when e_o = v - v̂ is: v is.) */
    const float sum = u_cmd + zhat + S->psi_sigma0_m + S->psi_fc + e_o;
    const float finite_probe = sum - sum;
    if (!(finite_probe == 0.0f)) {
        return EPAC_ERR_DIVERGED;
    }
    S->e_o_prev = e_o;
    S->q_prev = q1;
    S->lam_prev = lam1;
    S->lam_r_prev = lam1 * r1;
    S->fbar_prev_n = f_bar;
    S->a_cmd_prev = a_cmd;
    S->u_cmd_prev_n = u_cmd;
    S->vd_dot_prev = in->vd_dot_m_per_s2;
    S->dvd_prev = dvd;
    S->primed = true;

    out->u_cmd_n = u_cmd;
    out->v_m_per_s = v;
    out->vhat_m_per_s = S->vhat_m_per_s;
    out->zhat_m = zhat;
    out->alpha = alpha;
    out->e_o_m_per_s = e_o;
    out->vtilde_m_per_s = vtilde;
    return EPAC_OK;
}

/* The first sample after a reset or a lost one: no prediction to compare
 * with (e_o = 0, v̂ = v), nothing to adapt or integrate, the bristle force
 * kept, and the changes of v̇_d and ż taken as 0.  Its own path, so that
 * every other step, the primed one, tests primed once. */
static EPAC_ALWAYS_INLINE epac_status_t first_step(epac_robust_f32_t *S,
                                              const epac_robust_in_f32_t *in,
                                              epac_robust_out_f32_t *out)
{
    const float v = in->y_m_per_s;
    const float sigma0 = S->theta[EPAC_ROB_SIGMA0];
    S->vhat_m_per_s = v;
    const float inv_f = 1.0f / stribeck_level(S, v);   /* F >= p_min f_m0 > 0 */
    const float abs_v = fabsf(v);
    float gp = 0.0f;
    float g_abs = 0.0f;
    const float alpha = alpha_of(S, S->s_n, v, inv_f, &gp, &g_abs);
    const float q1 = alpha * abs_v * inv_f;
    const float lam1 = sigma0 * abs_v * gp * inv_f;
    S->vd_dot_prev = in->vd_dot_m_per_s2;
    S->phi_prev[EPAC_ROB_SIGMA1] = v - q1 * S->s_n;
    S->aof_prev = alpha * inv_f;
    return finish_step(S, in, out, v, 0.0f, v - in->vd_m_per_s, q1, lam1, inv_f,
                       1.0f / sigma0, alpha, g_abs);
}

epac_status_t epac_robust_step_f32(epac_robust_f32_t *S, const epac_robust_in_f32_t *in,
                                   epac_robust_out_f32_t *out)
{
    EPAC_ASSERT(S != NULL && in != NULL && out != NULL);
    if (!S->primed) {
        return first_step(S, in, out);
    }
    const float dt = in->dt_s;
    const float h = 0.5f * dt;
    const float y = in->y_m_per_s;

    /* 1. the mean acceleration the model predicts for the last period (the
     *    force applied, the mean friction predicted for it), the velocity at
     *    the sample, the predictor's v̂ and e_o.  a_last is the commanded
     *    acceleration, unless the force applied differed from the command
     *    (clipped): only then a division.  "Differed" bit for bit, in the
     *    core's registers: -0 against +0 takes the division too, whose
     *    result is then the same model of the same force */
    float a_last = S->a_cmd_prev;
    uint32_t u_bits;
    uint32_t cmd_bits;
    memcpy(&u_bits, &in->u_applied_n, sizeof(u_bits));
    memcpy(&cmd_bits, &S->u_cmd_prev_n, sizeof(cmd_bits));
    if (u_bits != cmd_bits) {
        a_last = applied_accel(S, in->u_applied_n);
    }
    /* v̄, the mean velocity over the last period: the measurement itself
     * when it is a mean, then v at the sample is extrapolated from it; else
     * the mean of the two samples */
    float v = y;
    float vbar;
    if (S->vel_avg) {
        v = y + h * a_last;
        vbar = y;
    } else {
        vbar = 0.5f * (S->phi_prev[EPAC_ROB_SIGMA2] + v);   /* v of the last sample */
    }
    S->vhat_m_per_s += dt * (a_last + S->lo_per_s * S->e_o_prev);
    const float e_o = v - S->vhat_m_per_s;
    const float abs_v = fabsf(v);
    adapt_step(S, e_o, a_last, abs_v, dt, in->clipped);    /* 2. */

    const float *th = S->theta;
    const float sigma0 = th[EPAC_ROB_SIGMA0];
    const float f_max = th[EPAC_ROB_FC] + S->dfs_n;

    /* 3. s, ψ_σ, ψ_F over the last period: a predictor of s for α at the
     *    new end (implicit Euler with the last sample's q: L-stable, so a
     *    stiff bristle's prediction lands near its steady state instead of
     *    overshooting past 0 and flipping α), then an L-stable second-order
     *    step on the linear forms.  Two divisions: 1/F with the
     *    predictor's 1/(1 + x0) (α needs both first), and one for the two
     *    steps' denominators and 1/σ̂0 together.  Through an encoder the
     *    predictor's rate is the period's measured mean speed times the last
     *    sample's α/F, as in the bristle step below, not the last sample's
     *    q (α |v| / F at its extrapolated |v|): where the axis does not
     *    follow the command that q is large against σ̂0 |v̄| dt / F, the
     *    prediction of a sliding bristle falls short of its steady state, in
     *    a narrow blend (a model k_ba near 1) α falls with it, and the step
     *    then lands at 2 F / (α0 + α1), above F: the force swings every few
     *    periods and grows (tests/test_closed_loop_robust.c,
     *    test_a_light_axis_with_a_model_k_ba_near_1) */
    const float f_level = stribeck_level(S, v);   /* F >= p_min f_m0 > 0 */
    const float sd = sigma0 * dt;
    const float x0 = S->vel_avg ? sd * fabsf(vbar) * S->aof_prev : sd * S->q_prev;
    const float s_push = sd * vbar - x0 * S->s_n;   /* σ̂0 dt (v̄ - q0 s0) */
    const float den_pred = 1.0f + x0;
    const float inv_fp = 1.0f / (f_level * den_pred);
    const float inv_f = den_pred * inv_fp;
    const float s_arg = S->s_n + s_push * (f_level * inv_fp);
    float gp = 0.0f;
    float g_abs = 0.0f;
    const float alpha = alpha_of(S, s_arg, v, inv_f, &gp, &g_abs);
    const float q1 = alpha * abs_v * inv_f;
    const float lam1 = sigma0 * abs_v * gp * inv_f;
    /* x = σ̂0 q̄ dt and y = λ̄ dt, the two linear forms' rates over the
     * period (trapezoidal means of the ends); their steps use
     * g(x) = (1 + x/2) / (1 + x (1 + x/2)), the increment's factor of the
     * L-stable rational step 1 - x g(x) = 1 / (1 + x + x^2/2) ~ e^-x: exact
     * to second order, as the trapezoidal rule, and for a stiff bristle
     * (x >> 1: σ̂0 |v| dt above F, the bristle saturating within the
     * period) it lands on the steady state instead of ringing about it.
     * Through an encoder (vel_avg) the ends' velocities are extrapolated
     * with the acceleration the model predicted, the period's mean speed is
     * measured: q̄ = |v̄| (α/F at both ends)/2.  With the ends' own |v| a
     * command the axis does not follow (the braking of a reversal on a
     * light axis with much friction) would relax the bristles too slowly:
     * their force would rise past the axis's friction and hold it sliding
     * against the brake (plant 2035 of tools/epac_tools/ident_sweep.py,
     * tests/test_closed_loop_robust.c) */
    float x_s;
    if (S->vel_avg) {
        const float aof1 = alpha * inv_f;
        x_s = 0.5f * sd * fabsf(vbar) * (S->aof_prev + aof1);
        S->aof_prev = aof1;
    } else {
        x_s = 0.5f * (x0 + sd * q1);   /* aof_prev unused: vel_avg is fixed at init */
    }
    const float x_psi = h * (S->lam_prev + lam1);
    const float dx = 1.0f + 0.5f * x_s;
    const float dy = 1.0f + 0.5f * x_psi;
    const float den_x = 1.0f + x_s * dx;
    const float den_y = 1.0f + x_psi * dy;
    /* one division for 1/den_x, 1/den_y and 1/σ̂0 */
    const float inv_dd = 1.0f / (den_x * den_y * sigma0);
    const float inv_s0_dd = sigma0 * inv_dd;
    const float inv_den_x = den_y * inv_s0_dd;
    const float inv_den_y = den_x * inv_s0_dd;
    /* s1 - s0 = σ̂0 dt (v̄ - q̄ s0) g(x) = (σ̂0 dt v̄ - x s0) dx / den_x, added
     * with compensated (Kahan) summation: in pre-sliding s is a long sum of
     * small increments (1e-3 N per step against |s| ~ 10 N at 0.01 m/s),
     * and float32 rounding would otherwise drift it by ~1e-3 N over 10 s
     * with nothing in the dynamics to pull it back (q = 0) */
    const float ds = (sd * vbar - x_s * S->s_n) * dx * inv_den_x;
    const float ds_c = ds - S->s_comp_n;
    float s1 = S->s_n + ds_c;
    S->s_comp_n = (s1 - S->s_n) - ds_c;
    if (fabsf(s1) > f_max) {
        s1 = clampf(s1, -f_max, f_max);
        S->s_comp_n = 0.0f;
        S->counters.s_clips++;
    }
    const float zdot1 = v - q1 * s1;
    const float r1 = s1 * inv_f;
    const float zdot_prev = S->phi_prev[EPAC_ROB_SIGMA1];   /* ż of the last sample */
    /* ψ1 = ψ0 + dt (f̄ - λ̄ ψ0) g(y) = (ψ0 + dt f̄ dy) / den_y (as
     * 1 - y g(y) = 1 / den_y), f the forcing (ż for ∂s/∂σ0, λ r for
     * ∂s/∂f_m), the same step as s's */
    const float h_dy = h * dy;
    S->psi_sigma0_m = (S->psi_sigma0_m + h_dy * (zdot_prev + zdot1)) * inv_den_y;
    S->psi_fc = (S->psi_fc + h_dy * (S->lam_r_prev + lam1 * r1)) * inv_den_y;
    S->s_n = s1;

    /* 4a. the model monitor and the integral, before the control uses J */
    const float vtilde = v - in->vd_m_per_s;
    integral_step(S, e_o, vtilde, dt, in->clipped);
    return finish_step(S, in, out, v, e_o, vtilde, q1, lam1, inv_f, den_x * den_y * inv_dd,
                       alpha, g_abs);
}

bool epac_robust_model_bad_f32(const epac_robust_f32_t *S)
{
    EPAC_ASSERT(S != NULL);
    /* decided here, not in every step: the drive asks for it once per tick
     * at most (status, telemetry) */
    return S->w_int >= 0.5f && fabsf(S->eo_lp) > S->bad_eo_m_per_s;
}

void epac_robust_estimates_f32(const epac_robust_f32_t *S, epac_robust_estimates_t *e)
{
    EPAC_ASSERT(S != NULL && e != NULL);
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        e->theta[i] = S->theta[i];
        e->lo[i] = S->lo_bound[i];
        e->hi[i] = S->hi_bound[i];
    }
    e->f_max_n = S->theta[EPAC_ROB_FC] + S->dfs_n;
}
