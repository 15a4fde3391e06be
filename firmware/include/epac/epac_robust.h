/*
 * epac_robust.h - the robust compensator (mode EPAC_MODE_ROBUST): a second
 * control law beside the paper's adaptive one (section 3, eqs. 14, 16, 17),
 * built from the same friction model (section 2, eqs. 2-7, 23, 24) but
 *
 *  1. certainty equivalence instead of one adapted scalar α̂: the friction
 *     state is the model's own bristle dynamics, eq. (3), driven by the
 *     measured velocity, with α(ẑ, v) of eqs. (6)-(7) evaluated on the
 *     estimate (project reading, docs/robust-mode.md);
 *  2. on-line estimates of the plant parameters that matter: m, σ0, f_m,
 *     σ1, σ2, by a normalized gradient law on the error e_o of a velocity
 *     predictor, each kept inside a box around the configured model
 *     (projection), frozen while the force was clipped or |v| < v_on;
 *  3. a feed-forward that accounts for the zero-order hold: the force is held
 *     over the period, so it is computed for the period's mean acceleration
 *     and mean friction, not for their values at the sample instant;
 *  4. an optional correction for an encoder whose velocity is the mean over
 *     the last period (count difference), which lags the sample by dt/2.
 *
 * The feedback gain is the paper's k, applied as m̂ k (v - v_d): the gain in
 * 1/s is k whatever the mass.  The force limit is the compensator's
 * (epac_compensator_step_f32 clips); this module is told the force that was
 * applied and whether it was clipped.
 *
 * Notation (all SI): v the velocity at the sample instant, v_d, v̇_d the
 * set-point, ṽ = v - v_d; s = σ0 z the bristle force [N] (the state, so that
 * an update of σ̂0 never makes the friction force jump); F(v) = f̂_m +
 * (f_M - f_m) exp(-(v/v_s)^2) = |f_ss(v)| with the adapted level f̂_m (the
 * Stribeck bump f_M - f_m, v_s and k_ba are the configured model's); r = s/F
 * = z/z_ss(v) the signed phase ratio; G(r) = α r; q = α |v| / F, so that
 * eq. (3) reads ż = v - q s and ṡ = σ̂0 ż.
 *
 * ---- Equations, continuous time --------------------------------------------
 *
 *   bristle force      ṡ = σ̂0 (v - q(s, v) s)                  eq. (3) × σ0
 *   friction           f̂ = s + σ̂1 ż + σ̂2 v                     eq. (2)
 *   velocity predictor dv̂/dt = (u_applied - f̂) / m̂ + l_o (v - v̂),  e_o = v - v̂
 *   control            u = m̂ (a_ff - k ṽ) + f̄ - D̂ ṽ,            cf. eq. (16)
 *                      D̂ = σ̂1 (1 - α |r|) + σ̂2 >= 0 (below, "Control")
 *   adaptation         dθ̂_i/dt = -γ_i θ_i0^2 e_o s_i / (1 + N),  projected to
 *                      [p_min θ_i0, p_max θ_i0],
 *                      N = Σ_j γ_j θ_j0^2 s_j^2 / (m̂ l_o^2)
 *
 * with θ = (m, σ0, f_m, σ1, σ2), θ_i0 the configured model, γ_i the relative
 * gains (d(θ̂_i/θ_i0)/dt = -γ_i e_o φ_i with φ_i = θ_i0 s_i in N, so γ is in
 * 1/(N m)), and s_i = ∂(m v̇ + f)/∂θ_i, the sensitivity of the force the model
 * needs: s_m = â = (u_applied - f̄)/m̂, the mean acceleration the predictor
 * integrated, s_σ1 = ż, s_σ2 = v, and for the two parameters inside
 * the bristle dynamics the model's sensitivities ψ_σ = ∂s/∂σ0 [m] and ψ_F =
 * ∂s/∂f_m [-], which obey
 *
 *   dψ_σ/dt = ż - λ ψ_σ,   dψ_F/dt = -λ (ψ_F - r),   λ = σ̂0 |v| G'(r) / F,
 *   s_σ0 = ψ_σ (1 - c),    s_fm = ψ_F - c (ψ_F - r),   c = σ̂1 λ / σ̂0,
 *
 * G'(r) = α + |r| dα/d|r| >= 0 (the α_m blend of eq. (7) differentiated; at
 * most 5.37 for k_ba = 0.7169).  In pure sliding λ = ρ(v) = σ0|v|/F and
 * ψ_F -> sgn(v); in pre-sliding λ = 0 and ψ_σ integrates ż = v (the
 * displacement since the reversal).  The c terms are the σ1 ż part of the
 * force: a change of σ0 or f_m moves the end of pre-sliding, where σ1 ż
 * falls from σ1 v to 0.
 *
 * ---- Control: the axis's own damping left to it ------------------------------
 *
 * f̄ is the model's friction at the measured v.  Its part that grows with v
 * at fixed s, D̂ ṽ with D̂ = σ̂1 ∂ż/∂v + σ̂2 and ∂ż/∂v = 1 - α |r| (ż = v -
 * α |v| r: 1 in pre-sliding, 0 in steady sliding), is the bristles' and the
 * viscous damping of the tracking error.  Cancelled, it would make the
 * control's own velocity feedback m̂ k - σ̂1 - σ̂2 in
 * pre-sliding: positive wherever σ̂1 > m̂ k (the sweep's plants reach ten
 * times m k), with only the axis's σ1 to hold the loop.  Left to the axis,
 * the force is the model's friction at the set-point to first order; the
 * loop's m̂ k adds to the axis's damping instead of replacing it (m dṽ/dt
 * = -(m̂ k + D) ṽ + δ on the model's own plant), and an error of σ̂1 is an
 * error of the feed-forward σ̂1 ż_d, no longer of a feedback gain.
 * Measured on the seeded plants 2026, 2034, 2040 and 2044 of
 * tools/epac_tools/ident_sweep.py (σ1 1.2-8.8 m k; sine:0.5:3 through the
 * encoder with noise), each with the σ1 its identification gave (13-40 %
 * off), against the same mode with the plant's own model: 4.6-12.7x its
 * RMS with the damping cancelled, 3.1-6.2x left to the axis, 1.04-1.48x
 * left to the axis with rob_gsigma1 200 (what epac-ident apply writes, so
 * that σ̂1 moves to the axis's; at the default 0.6 it barely moves).  The
 * paper's sine is unchanged (5.67e-5 m/s), its square 1.98e-5 -> 1.45e-5
 * m/s; tests/test_robust.c
 * (test_the_axis_keeps_its_own_damping) and tests/test_closed_loop_robust.c
 * (test_a_model_sigma1_off_where_the_bristles_damp_more_than_the_loop).
 * α |r| comes from α's own evaluation (at most 1: α = 1 past the steady
 * state), so D̂ >= σ̂2 >= 0.
 *
 * ---- Integral action scheduled by the model monitor -------------------------
 *
 * A model that is wrong (a plant 3x heavier than the model, a k_ba of 0.3
 * against 0.7169, a constant load) leaves a force error δ that the bounded
 * adaptation cannot remove, and the proportional loop alone then tracks
 * with ṽ ≈ δ / (m k).  A PI velocity loop removes it with its integral; a
 * fixed integral here, though, amplifies the sensor's noise on an axis the
 * model fits (the noisy nominal sine: 0.00026 -> 0.00073 m/s at k_i = 8e4).
 * So the integral follows the evidence that the model is wrong:
 *
 *   monitor   ē = LP(e_o), ē2 = LP(e_o^2)   (first order, τ_e = 20 ms)
 *             evidence while ē^2 > ρ ē2 (ρ = 1/2): the prediction error is
 *             mostly a bias over τ_e, not noise (white noise gives
 *             ē^2 / ē2 ≈ dt / (2 τ_e) = 0.025 at 1 kHz)
 *   weight    ẇ = +w_up with evidence, -w_dn without, w in [0, 1]
 *             (w_up = 2 1/s, w_dn = 1 1/s: a burst at a set-point edge
 *             raises w a little, a bias for 0.5 s fully)
 *   integral  J̇ = w k_i sat(ṽ, c |ē|) - (1 - w) λ_J J,   |m0 J| <= force_max
 *   law       a_cmd = a_ff - k ṽ - J
 *
 * with k_i the PI mode's gain (parameter ki: a drive tuned as a PI keeps
 * that tuning here), c = 1 and λ_J = 5 1/s.  The clamp of the integrated
 * error to c |ē| keeps a set-point edge (ṽ of metres per second while e_o,
 * which knows the force applied, stays small) from winding J up: the error
 * a model error causes is ṽ ≈ (l_o / k) ē.  J is a known part of the
 * applied force, so the predictor, the adaptation and the monitor still see
 * the model's own error: J never hides the evidence, and a J that is no
 * longer needed leaks away.  The flag the bus reports (ModelBad) is w >= 1/2
 * with a force error m0 l_o |ē| above 5 % of f_m.
 *
 * Measured (make compare, docs/benchmarks.md): with k_i swept like the
 * PI's, this mode is below the best PI in every row (0.04-0.88x its RMS);
 * at the PI's default k_i it loses only where the best PI's own k_i is far
 * higher.
 *
 * ---- Why it is stable (sketch), and where the argument ends ----------------
 *
 * (a) Tracking, whatever the estimates do.  With v̇_d = a_ff and the force
 *     not clipped, the plant m v̇ = u - f gives
 *         m dṽ/dt = -(m̂ k + D̂) ṽ + δ,   δ = (m̂ - m) a_ff + (f̄ - f),
 *     and D̂ >= 0 only adds to the decay (below, m̂ k stands for the
 *     smaller m̂ k that holds without it).
 *     V = ½ m ṽ² has dV/dt <= -m̂ k ṽ² + ṽ δ <= -(m̂ k/2) ṽ² + δ²/(2 m̂ k): the
 *     loop is input-to-state stable from the force error δ, with decay rate
 *     m̂ k / m > 0 because projection keeps m̂ >= p_min m0 > 0.  Projection
 *     also bounds δ: |s| <= F_max = f̂_m + f_M - f_m (projected; the plant's
 *     |σ0 z| <= f_M), |ż| <= |v| (1 + f_M/f_m) for model and plant alike
 *     (α in [0, 1] and those bounds on |z|), so |δ| <= C0 + C1 |ṽ| with
 *     C1 = (1 + f_M/f_m)(σ1 + σ̂1) + σ2 + σ̂2, about 5 (13 + 20) + 1 = 166
 *     N s/m at the ends of the default box, against m̂ k >= 500 N s/m.
 *     Small gain: every signal is bounded and |ṽ| ends within
 *     C0 / (m̂ k - C1), for ANY bounded parameter history.  Bounded
 *     estimates, not converged ones, are what (a) needs: this is why every
 *     estimate is projected and α = α(ẑ, v) lies in [0, 1] by construction.
 * (b) The bristle estimate cannot diverge: for fixed v, s -> q(s, v) s is
 *     non-decreasing in s (α is non-decreasing in |r| and vanishes when the
 *     signs differ), so two solutions of ṡ = σ̂0 (v - q s) driven by the same
 *     v never move apart: d/dt (s1 - s2)^2 <= 0 (incremental stability).
 *     With the model's parameters equal to the plant's, the estimate
 *     converges to the plant's σ0 z whenever the motion slides (α > 0), and
 *     from the rest state it is exact from the start; the projection
 *     |s| <= F_max only ever removes a numerical overshoot.
 * (c) Adaptation.  Where the force the model needs is linear in θ (m, σ1,
 *     σ2 for a given s, and every θ to first order), m̂ de_o/dt = -m̂ l_o e_o
 *     + Σ s_i (θ̂_i - θ_i), and with N = 0, W = ½ m̂ e_o² + Σ (θ̂_i - θ_i)² /
 *     (2 γ_i θ_i0²) has dW/dt = -m̂ l_o e_o² (projection only lowers W): the
 *     classical identifier.  The normalization 1/(1 + N) is the classical
 *     normalized gradient: it keeps every |dθ̂_i/dt| below γ_i θ_i0² |s_i|
 *     |e_o| and the adaptation's rate below l_o, however large the excitation
 *     (an edge of the square wave asks for 2000 m/s²), and when one parameter
 *     is excited far more than the others (the mass at such an edge) it takes
 *     the prediction error instead of them.  The estimates move only when
 *     the prediction is wrong — across the square wave's edges on the
 *     model's own plant they stay put, because the predictor knows the force
 *     that was applied — and the force limit cannot wind them up (the
 *     predictor uses the applied force, and adaptation is held while the
 *     force is clipped).  σ0 and f_m enter through the nonlinear bristle
 *     dynamics: for them this is a sensitivity (gradient-descent) law,
 *     convergent only locally and under persistent excitation.
 *
 * (d) The integral.  With w = 1 and |ṽ| within the clamp, the loop is the
 *     PI mode's, m dṽ/dt = -m̂ (k ṽ + J) + δ, J̇ = k_i ṽ, stable under the
 *     PI's condition (epac_pi.h: k_i dt^2 < 4 - 2 k dt with m̂ = m) and its
 *     residual is the PI's response to δ, the model's error, instead of to
 *     the whole friction; the clamp and w only slow J down (a sector
 *     nonlinearity of an integrator: they never add phase lag), and the
 *     leak makes J a bounded, first-order-stable state whenever w < 1.
 *     |m0 J| <= force_max bounds it like the PI's anti-windup, and J is
 *     held while the force is clipped.
 *
 * Where it ends: (a) needs the force unclipped (with a limit the demand must
 * be feasible; while clipped, ṽ is bounded only by the plant's own damping);
 * it bounds the error, it does not make it vanish: a plant outside the model
 * structure leaves a residual δ; (c) proves no convergence of σ̂0, f̂_m, and
 * none at all without excitation (a constant velocity gives no mass
 * information: m̂ then simply stays).  Without the normalization
 * (measured, docs/robust-mode.md), the predictor and the mass
 * adaptation form a second-order loop with ω² = γ_m m0² â² / m̂ that a
 * hundred times the default gain drives into oscillation, the edges of a
 * square wave kick the friction estimates far off whenever the mass is
 * wrong (the p95 of the square's settled error over ±30 % plants was 0.022
 * m/s against 0.0015 m/s with it), and σ̂0 and f̂_m can settle into a slow
 * limit cycle between them in some ±30 % plants.
 *
 * ---- Discretization (dt = the elapsed period, force held over it) ----------
 *
 * - velocity at the sample (vel_avg from rob_vel_avg; its default, 2,
 *   asks the port, epac_hal_encoder_velocity_is_mean): v = y (vel_avg = 0)
 *   or v = y + dt/2 â with â the predicted mean acceleration of the last
 *   period (vel_avg = 1: y is the mean over the period, i.e. v half a
 *   period ago);
 * - mean velocity over the last period v̄ = (v_prev + v)/2, or y itself when
 *   y is that mean (vel_avg = 1: then ∫ v dt is exactly the encoder's count);
 * - bristle force and the two sensitivities: their linear forms
 *   (ṡ = σ̂0 (v - q s), dψ/dt = forcing - λ ψ), q and λ the means of both
 *   ends, q1 and λ1 from α at a predictor's end value, the implicit Euler
 *   step s0 + σ̂0 dt (v̄ - q0 s0) / (1 + σ̂0 dt q0); then the L-stable
 *   rational step R(x) = 1 / (1 + x + x²/2) ~ e^-x, x = σ̂0 q̄ dt:
 *       s1 = s0 + σ̂0 dt (v̄ - q̄ s0) g(x),  g(x) = (1 + x/2) / (1 + x (1 + x/2)),
 *       ψ1 = (ψ0 + dt f̄ (1 + y/2)) / (1 + y (1 + y/2)),  y = λ̄ dt,
 *   s summed with compensation (a long pre-sliding is a long sum of small
 *   increments that nothing in the dynamics corrects).  Through an encoder
 *   (vel_avg = 1) the ends' v are extrapolations with the predicted â and
 *   the mean speed is measured, so s's step takes q̄ = |y| (α0/F0 + α1/F1)/2
 *   instead: with the ends' |v| a brake the axis does not follow lets the
 *   bristle force rise past the axis's friction and hold it sliding against
 *   the brake (the sweep's plant 2035, 1.09 kg with f_m 74 N, its own model:
 *   0.09-0.18 m/s on 5 of 6 noise seeds with the ends' |v|, 6e-4 with the
 *   mean speed; tests/test_closed_loop_robust.c).  Without the encoder the ends' v are
 *   measured and the trapezoid of q stands (the |v̄| form cost the paper's
 *   ideal square 1.4e-5 -> 4.5e-5 m/s).  Second order, as
 *   the trapezoidal rule, and for a bristle stiff against the period
 *   (x >> 1: σ̂0 |v| dt above F, the bristle saturating within one period;
 *   x reaches 10 on the sweep's seeded plant 2028 at 0.5 m/s) it lands on
 *   the steady state, where the trapezoidal factor tends to -1 and rings,
 *   and an explicit predictor would overshoot past 0 and flip α
 *   (tests/test_closed_loop_robust.c runs that plant);
 * - velocity predictor: explicit Euler, v̂(n) = v̂(n-1) + dt (â + l_o e_o(n-1)),
 *   stable for l_o dt < 2 (validation: l_o dt <= 1);
 * - adaptation: explicit Euler with e_o(n) and the sensitivities of sample
 *   n-1 (the period over which e_o built up; the mass's is â of that
 *   period); the normalization keeps the per-step gain of the predictor and
 *   adaptation loop, dt² Σ γθ0² s² / (m̂ (1 + N)), below dt² l_o² = 0.0025,
 *   far inside its stability limit (about 2);
 * - feed-forward: a_ff = v̇_d + minmod(Δv̇_d(n), Δv̇_d(n-1)) / 2 = v̇_d +
 *   dt/2 v̈_d, the mean acceleration over the coming period (the held force
 *   otherwise leaves ṽ ≈ v̈_d dt/(2k), 0.0035 m/s RMS on the paper's sine at
 *   1 kHz); minmod drops the correction at a corner of v_d and for a
 *   set-point stream slower than the loop, where one of the two changes is 0;
 *   friction f̄ = f̂ + dt/2 (σ̂0 ż + σ̂2 a_cmd) + σ̂1 (ż - ż_prev)/2, its value
 *   at the middle of the coming period (first order, a backward difference
 *   for z̈), with the bristle force's part s + dt/2 σ̂0 ż held within
 *   ±(f̂_m + f_M - f_m), the bound every s keeps: a stiff bristle reaches
 *   its end within the period, and the straight extrapolation would ask for
 *   many times f_M (σ̂0 = 1e7 N/m at 0.5 m/s: 2500 N);
 * - the sampled velocity loop is ṽ(n+1) = (1 - (m̂/m) k dt) ṽ(n) + dt δ/m:
 *   stable while (m̂/m) k dt < 2, i.e. for any m̂ <= p_max m0 with the
 *   validated k dt <= 1 as long as the plant's mass exceeds p_max m0 k dt/2.
 *
 * Cost per step: one exponential (epac_expf, epac_mathf.h; skipped where it
 * cannot change the float result), four divisions (three while the
 * adaptation is held, a fifth while the force is clipped), polynomials for
 * the sine blend of eq. (7) and its derivative; no double, no libm call
 * (fabsf is inline), no loop: the adaptation is written out for the five
 * parameters, and the projection is integer compares of the bit patterns.
 * On the Cortex-M4F (make bench-mcu, 2026-12-24) 404 instructions against
 * the paper mode's 203 in closed loop on the model's plant, 394 on a plant
 * 3x the model and 415 on the open-loop stress, where the monitor and the
 * integral run throughout (docs/robust-mode.md "Cost"); while w = 0 the
 * integral is one leak.
 */
#ifndef EPAC_ROBUST_H
#define EPAC_ROBUST_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_params.h"
#include "epac/epac_status.h"

/* The defaults of the tuning (epac_robust_gains_f32_t in epac_params.h) are
 * EPAC_DEFAULT_ROB_* in epac_defaults.h. */

/** Indices of the adapted parameters in theta[] and gain[]. */
enum {
    EPAC_ROB_MASS = 0,      /**< m [kg] */
    EPAC_ROB_SIGMA0 = 1,    /**< σ0 [N/m] */
    EPAC_ROB_FC = 2,        /**< f_m [N] */
    EPAC_ROB_SIGMA1 = 3,    /**< σ1 [N s/m] */
    EPAC_ROB_SIGMA2 = 4,    /**< σ2 [N s/m] */
    EPAC_ROB_NPAR = 5
};

/** One sample in. */
typedef struct {
    float y_m_per_s;        /**< measured velocity [m/s] (a sample, or the
                                 mean over the last period: vel_avg) */
    float vd_m_per_s;       /**< desired velocity v_d [m/s] */
    float vd_dot_m_per_s2;  /**< desired acceleration v̇_d [m/s^2] */
    float dt_s;             /**< time since the previous step [s], > 0 */
    float u_applied_n;      /**< force applied over that period [N] */
    bool clipped;           /**< that force was the clipped command */
} epac_robust_in_f32_t;

/** One sample out. */
typedef struct {
    float u_cmd_n;          /**< force for the coming period, before any limit [N] */
    float v_m_per_s;        /**< velocity at the sample the law used [m/s] */
    float vhat_m_per_s;     /**< predicted velocity v̂ [m/s] */
    float zhat_m;           /**< ẑ = s/σ̂0 [m] */
    float alpha;            /**< α(ẑ, v) of eqs. (6)-(7), in [0, 1] */
    float e_o_m_per_s;      /**< e_o = v - v̂ [m/s] */
    float vtilde_m_per_s;   /**< ṽ = v - v_d [m/s] */
} epac_robust_out_f32_t;

/* The model monitor and the integral's schedule (see above) */
#define EPAC_ROB_EV_TAU_S 0.02f     /**< τ_e, the monitor's filter [s] */
#define EPAC_ROB_EV_RATIO 0.5f      /**< ρ: evidence while ē^2 > ρ ē2 */
#define EPAC_ROB_EV_RATIO_INV (1.0f / EPAC_ROB_EV_RATIO) /**< 1 / ρ; ρ a power of 2 keeps the test's division exact */
#define EPAC_ROB_W_UP_PER_S 2.0f   /**< w's rise with evidence [1/s] */
#define EPAC_ROB_W_DOWN_PER_S 1.0f  /**< w's fall without [1/s] */
#define EPAC_ROB_J_LEAK_PER_S 5.0f  /**< λ_J, J's leak at w = 0 [1/s] */
#define EPAC_ROB_J_CLAMP 1.0f       /**< c: the integrated ṽ within c |ē| */
#define EPAC_ROB_BAD_FC 0.05f       /**< the flag: m0 l_o |ē| > this x f_m */

/** Diagnostics; kept by reset, cleared by init. */
typedef struct {
    uint32_t adapt_steps;   /**< steps whose adaptation ran */
    uint32_t frozen_clip;   /**< adaptation skipped: the force was clipped */
    uint32_t frozen_slow;   /**< adaptation skipped: |v| < v_on */
    uint32_t proj_hits;     /**< steps where a parameter met its box */
    uint32_t s_clips;       /**< steps where |s| met F_max */
} epac_robust_counters_t;

typedef struct {
    /* coefficients (init) */
    float theta0[EPAC_ROB_NPAR]; /**< configured model m, σ0, f_m, σ1, σ2 */
    float gain[EPAC_ROB_NPAR];   /**< γ_i θ_i0^2, the rate of θ̂_i per e_o s_i */
    float lo_bound[EPAC_ROB_NPAR]; /**< p_min θ_i0 */
    float hi_bound[EPAC_ROB_NPAR]; /**< p_max θ_i0 */
    struct {
        int32_t lo_bits;    /**< lo_bound's bit pattern (project_step) */
        uint32_t span_bits; /**< hi_bound's bit pattern less lo_bits */
    } box[EPAC_ROB_NPAR];   /**< the box as project_step compares it */
    float dfs_n;            /**< f_M - f_m of the model [N] */
    float inv_vs_s_per_m;   /**< 1 / v_s [s/m] */
    float k_ba;             /**< z_ba / z_ss [-] */
    float inv_1m_kba;       /**< 1 / (1 - k_ba) [-] */
    float blend_a;          /**< π / (1 - k_ba): x = blend_a |r| + blend_b [-] */
    float blend_b;          /**< -π (k_ba / (1 - k_ba) + 1/2) [-] */
    float blend_g;          /**< (π/2) / (1 - k_ba), dα/d|r| = blend_g cos x [-] */
    float k_per_s;          /**< k [1/s] */
    float lo_per_s;         /**< l_o [1/s] */
    float lo2_per_s2;       /**< l_o^2 [1/s^2] */
    float v_on_m_per_s;     /**< adaptation threshold [m/s] */
    bool vel_avg;           /**< y is the mean over the last period */
    /* state (reset) */
    float theta[EPAC_ROB_NPAR]; /**< estimates m̂, σ̂0, f̂_m, σ̂1, σ̂2 */
    float phi_prev[EPAC_ROB_NPAR]; /**< sensitivities s_i of the previous sample;
                                     *  [SIGMA1] = ż and [SIGMA2] = v of that sample,
                                     *  [MASS] unused (the step's own â is s_m) */
    float s_n;              /**< bristle force s = σ̂0 ẑ [N] */
    float s_comp_n;         /**< rounding left out of s_n (compensated sum) [N] */
    float psi_sigma0_m;     /**< ∂s/∂σ0 [m] */
    float psi_fc;           /**< ∂s/∂f_m [-] */
    float vhat_m_per_s;     /**< predicted velocity [m/s] */
    float e_o_prev;         /**< e_o of the previous sample [m/s] */
    float q_prev;           /**< q = α |v| / F at the previous sample [m/(N s)] */
    float lam_prev;         /**< λ at the previous sample [1/s] */
    float lam_r_prev;       /**< λ r, r = s/F, at the previous sample [1/s] */
    float aof_prev;         /**< α/F at the previous sample [1/N] */
    float fbar_prev_n;      /**< mean friction predicted for the last period [N] */
    float a_cmd_prev;       /**< acceleration commanded for the last period [m/s^2] */
    float u_cmd_prev_n;     /**< force commanded for the last period [N] */
    float vd_dot_prev;      /**< v̇_d at the previous sample [m/s^2] */
    float dvd_prev;         /**< change of v̇_d at the previous sample [m/s^2] */
    float ki_per_s2;        /**< k_i, the integral's gain [1/s^2] (0: none) */
    float ev_c;             /**< the monitor's filter coefficient dt / τ_e [-] */
    float j_max_m_per_s2;   /**< |J| limit: force_max / m0 (3e38: none) [m/s^2] */
    float bad_eo_m_per_s;   /**< |ē| above which the flag may show [m/s] */
    float j_m_per_s2;       /**< the integral J [m/s^2] */
    float eo_lp;            /**< ē, e_o low-passed [m/s] */
    float eo2_lp;           /**< ē2, e_o^2 low-passed [m^2/s^2] */
    float w_int;            /**< the integral's weight w [-], in [0, 1] */
    bool primed;            /**< the *_prev fields hold a real sample */
    epac_robust_counters_t counters; /**< diagnostics */
} epac_robust_f32_t;

/** Coefficients from a validated config (epac_config_validate_f32), then
 *  reset.  Counters cleared. */
void epac_robust_init_f32(epac_robust_f32_t *S, const epac_config_f32_t *cfg);

/** Estimator back to its start: s = ψ = 0 (the rest state, ẑ = 0 as the
 *  paper mode starts), every parameter estimate back to the configured model, no
 *  previous sample, J = w = 0, the monitor cleared.  Coefficients and counters kept. */
void epac_robust_reset_f32(epac_robust_f32_t *S);

/** The next step has no previous sample to integrate from (a sample was
 *  lost): estimates kept, integration restarts from that step's sample. */
void epac_robust_unprime_f32(epac_robust_f32_t *S);

/**
 * One period (order chosen so that u uses the newest measurement):
 *  1. v at the sample (vel_avg), the predictor's v̂ from the applied force,
 *     e_o = v - v̂;
 *  2. adaptation with e_o and the previous sample's sensitivities, unless the
 *     force was clipped or |v| < v_on; projection;
 *  3. s, ψ_σ, ψ_F from the previous sample to this one (L-stable steps);
 *  4. α(ẑ, v), ż, f̂ and its mid-period value f̄; the monitor, w and J;
 *     u_cmd = m̂ (a_ff - k ṽ - J) + f̄;
 *  5. the sensitivities of this sample, kept for the next step.
 * The caller validated the inputs (finite, 0 < dt <= 2 dt_nominal).
 * Returns EPAC_OK, or EPAC_ERR_DIVERGED when a state became non-finite (S
 * unchanged is not promised: the caller resets).
 */
epac_status_t epac_robust_step_f32(epac_robust_f32_t *S, const epac_robust_in_f32_t *in,
                                   epac_robust_out_f32_t *out);

/** The model monitor: true while the integral's weight is at least 1/2
 *  and the model's force error is above 5 % of f_m (see above). */
bool epac_robust_model_bad_f32(const epac_robust_f32_t *S);

/** A read-only copy of the estimates, for a caller outside the firmware
 *  (a Monte Carlo, a status tool): θ̂ in the order of EPAC_ROB_MASS ..
 *  EPAC_ROB_SIGMA2, its projection box, and the bound of the bristle force
 *  |s| <= f̂_m + (f_M - f_m). */
typedef struct {
    float theta[EPAC_ROB_NPAR];     /**< θ̂: m [kg], σ0 [N/m], f_m [N], σ1, σ2 [N s/m] */
    float lo[EPAC_ROB_NPAR];        /**< the box's lower ends p_min θ0 */
    float hi[EPAC_ROB_NPAR];        /**< the box's upper ends p_max θ0 */
    float f_max_n;                  /**< f̂_m + f_M - f_m, |s| <= it [N] */
} epac_robust_estimates_t;

/** Copy the estimates of S into *e. */
void epac_robust_estimates_f32(const epac_robust_f32_t *S, epac_robust_estimates_t *e);

/** α(z, v) of eqs. (6)-(7) as the robust mode evaluates it, from the
 *  bristle force s = σ0 z and F = |f_ss(v)|: 0 when the signs differ or
 *  |s| <= k_ba F, 1 when |s| >= F, the sine blend between (polynomial, error
 *  below 1e-7).  *gprime = G'(r) = α + |r| dα/d|r| with r = s/F (>= 0). */
float epac_robust_alpha_f32(const epac_robust_f32_t *S, float s_n, float v_m_per_s,
                            float inv_f_per_n, float *gprime);

#endif /* EPAC_ROBUST_H */
