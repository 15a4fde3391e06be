/*
 * epac_observer.h - the adaptive observer of eq. (14):
 *
 *   d/dt (v̂, ẑ)ᵀ = A (v̂, ẑ)ᵀ + (s k_o e_o + α̂ ẑ v / z_ss(v)) b + b_c u + L e_o,
 *   e_o = v - v̂,   A = [[-(σ1+σ2)/m, -σ0/m], [1, 0]],  b = (σ1/m, -1)ᵀ,
 *   b_c = (1/m, 0)ᵀ,  L = (l1, l2)ᵀ,  z_ss at the measured v (docs/model.md),
 *
 * with s = ko_sign.  s = -1 is eq. (14) as printed and as docs/model.md records it.
 * s = +1, the default, is the sign that the paper's own error equation
 * ("(16)": ė = (A - Lc) e + (... - k_o e_o) b) and its Lyapunov term
 * -2 k_o e_o^2 require.  With s = -1 the error dynamics in pre-sliding
 * (α = 0, q = 0) are ė = (A - Lc + k_o b c) e, which for the paper's gains is
 * [[-5, -10], [-9.667, 0]] with eigenvalues +7.65 and -12.65 1/s: the
 * estimate diverges whenever q = α̂ ρ < 6.59 1/s (slow motion).  See docs/firmware.md,
 * "The k_o sign", for the measurements.
 *
 * With ρ = v / z_ss(v) (epac_rho_f32), q = α̂ ρ and sk = s k_o, and with v, u,
 * q given, eq. (14) is linear in x̂ = (v̂, ẑ):
 *
 *   dx̂/dt = M(q) x̂ + w(v, u),
 *   M(q) = [[-(σ1+σ2)/m - l1 - sk σ1/m,  -σ0/m + q σ1/m],
 *           [1 - l2 + sk,                 -q          ]],
 *   w    = ((l1 + sk σ1/m) v + u/m,  (l2 - sk) v)ᵀ.
 *
 * The observer is advanced from one sample to the next with that form; see
 * epac_observer_step_f32 for the method and its limits.
 */
#ifndef EPAC_OBSERVER_H
#define EPAC_OBSERVER_H

#include <stdbool.h>
#include "epac/epac_params.h"
#include "epac/epac_status.h"

typedef struct {
    /* coefficients (init) */
    float m11_per_s;        /**< -(σ1+σ2)/m - l1 - sk σ1/m [1/s] */
    float a12_n_per_m_kg;   /**< -σ0/m [1/s^2] */
    float b1_per_s;         /**< σ1/m [1/s] */
    float m21;              /**< 1 - l2 + sk [-] */
    float w1_per_s;         /**< l1 + sk σ1/m [1/s], gain of v into v̂' */
    float w2;               /**< l2 - sk [-], gain of v into ẑ' */
    float inv_mass_per_kg;  /**< 1/m [1/kg] */
    /* state (reset) */
    float vhat_m_per_s;     /**< v̂ [m/s] */
    float zhat_m;           /**< ẑ [m] */
    float v_prev_m_per_s;   /**< measured v at the previous sample [m/s] */
    float q_prev_per_s;     /**< α̂ ρ at the previous sample [1/s] */
    bool primed;            /**< a previous sample exists */
} epac_observer_f32_t;

/** Turn a validated config into coefficients, then reset. */
void epac_observer_init_f32(epac_observer_f32_t *S, const epac_config_f32_t *cfg);

/** v̂ = ẑ = 0 (project choice, docs/model.md) and forget the previous sample;
 *  coefficients are kept. */
void epac_observer_reset_f32(epac_observer_f32_t *S);

/**
 * Advance eq. (14) from the previous sample to this one.
 *
 * Inputs: the measured v at this sample, q = α̂ ρ(v) at this sample, the force
 * u_n that was applied (held, zero-order hold) since the previous sample, and
 * the elapsed period dt_s.  The first call after reset only records the
 * sample (there is no interval to integrate yet).
 *
 * Method: trapezoidal rule (Tustin) on the linear form above, with v and q
 * taken linear between the two samples and u held:
 *
 *   (I - dt/2 M1) x̂1 = (I + dt/2 M0) x̂0 + dt/2 (w0 + w1).
 *
 * Why: it is second-order accurate, uses the newest measurement in the
 * estimate that the controller uses at once (no extra sample of delay), and
 * it is A-stable: for any dt the discrete observer is stable exactly when the
 * continuous one is (|(1 + λ dt/2) / (1 - λ dt/2)| < 1 iff Re λ < 0), so
 * there is no step-size limit from the gains L, k_o or a large α̂ ρ.  The cost
 * is one 2x2 solve (one division).
 *
 * Limit: accuracy, not stability.  For a real eigenvalue λ of M the discrete
 * pole (1 + λ dt/2)/(1 - λ dt/2) turns negative (sign-alternating ringing)
 * when |λ| dt > 2; keep dt < 2/|λ_max|.  |λ_max| is at most the row-sum norm
 * of M: max(|m11| + |m12|, |m21| + q) with m11 = -(σ1+σ2)/m - l1 - sk σ1/m,
 * m12 = -σ0/m + q σ1/m, m21 = 1 - l2 + sk, and q = α̂ ρ <= α̂ σ0 |v| / f_m.
 * Paper gains, |v| <= 10 m/s, α̂ <= 2 (q <= 40 1/s): |λ_max| < 50 1/s with
 * s = -1 and < 60 1/s with s = +1, so dt < 33 ms; 1 kHz is far inside.
 *
 * Returns EPAC_ERR_DIVERGED (state left unchanged) when the 2x2 system is
 * singular or the result is not finite; the caller resets.
 */
epac_status_t epac_observer_step_f32(epac_observer_f32_t *S, float v_m_per_s,
                                     float q_per_s, float u_n, float dt_s);

#endif /* EPAC_OBSERVER_H */
