/*
 * test_observer.c - the adaptive observer of eq. (14), advanced by the
 * trapezoidal rule on the linear form documented in epac_observer.h
 * (firmware/src/epac_observer_f32.c):
 *
 *   dx̂/dt = M(q) x̂ + w(v, u),  x̂ = (v̂, ẑ),
 *   M(q) = [[-(σ1+σ2)/m - l1 + k_o σ1/m,  -σ0/m + q σ1/m],
 *           [1 - l2 - k_o,                 -q          ]],
 *   w    = ((l1 - k_o σ1/m) v + u/m,  (l2 + k_o) v),
 *   (I - dt/2 M1) x̂1 = (I + dt/2 M0) x̂0 + dt/2 (w0 + w1).
 *
 * Expected values are computed here in double from the documented M and w.
 * With the paper's gains: m11 = -1.04 - 13.96 + 10 = -5, m12 = -10 + q,
 * m21 = 1 - 0.6667 - 10 = -9.6667, w1 = 3.96 v + 0.1 u, w2 = 10.6667 v.
 *
 * Note on the stability runs: trace M(q) = -5 - q < 0, but
 * det M(q) = 5 q - (q - 10)(-9.6667) = 14.6667 q - 96.667, which is > 0 only
 * for q > 6.591 1/s.  For 0 <= q < 6.591 the documented M has a positive real
 * eigenvalue (q = 0: +7.645 1/s), so the continuous observer itself is
 * unstable there and no integrator can keep it bounded; the boundedness and
 * A-stability tests therefore use q in {8, 10, 20, 40}.  (Reported as a
 * model issue: the sign of the k_o term of eq. (14).)
 */
#include "unity.h"
#include "expect_assert.h"

#include <math.h>
#include <stdbool.h>

#include "epac/epac_params.h"
#include "epac/epac_observer.h"
#include "epac/epac_status.h"

/* Tolerances, named by what they cover. */
#define TOL_COEF       1e-5f   /* coefficients of M and w from init */
#define TOL_STEP       2e-6    /* one float step vs the double formula, O(1) state */
#define TOL_STEADY     1e-4    /* long float run vs x* = -M^-1 w (relative to 1) */
#define TOL_IDENTICAL  0.0f    /* same operations in the same order */
#define TOL_DET        1e-6    /* det(I - dt/2 M1) the test aims a step at, O(1) terms */
#define BOUND_STATE    10.0f   /* |x̂| bound in the stability runs (x* < 1, x0 = 2) */

void setUp(void);
void tearDown(void);
void test_init_coefficients(void);
void test_first_step_only_primes(void);
void test_one_step_q0_closed_form(void);
void test_one_step_q_constant_large_dt(void);
void test_one_step_inputs_varying(void);
void test_long_run_converges_to_steady_state(void);
void test_bounded_and_converges_paper_gains_1ms(void);
void test_bounded_and_converges_paper_gains_50ms(void);
void test_non_finite_input_diverged_state_unchanged(void);
void test_printed_sign_diverges_below_q_bound(void);
void test_lyapunov_sign_stable_for_all_q(void);
void test_reset_zeroes_and_unprimes(void);
void test_two_halves_equal_one_run(void);
void test_programmer_bugs_assert(void);
void test_one_step_non_unit_sigma1_over_m(void);
void test_near_singular_implicit_step_refused(void);

static epac_config_f32_t cfg;
static epac_observer_f32_t O;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    epac_observer_init_f32(&O, &cfg);
}

void tearDown(void)
{
}

/* ---- double reference from the documented linear form -------------------- */

typedef struct {
    double m[2][2];
    double w[2];
} lin_t;

static lin_t lin_form(const epac_config_f32_t *c, double v, double q, double u)
{
    const double m = (double)c->model.mass_kg;
    const double s0 = (double)c->model.sigma0_n_per_m;
    const double s1 = (double)c->model.sigma1_ns_per_m;
    const double s2 = (double)c->model.sigma2_ns_per_m;
    const double l1 = (double)c->gains.l1_per_s;
    const double l2 = (double)c->gains.l2;
    /* sk = ko_sign k_o: -k_o for eq. (14) as printed */
    const double sk = (double)c->gains.ko_sign * (double)c->gains.ko;
    lin_t r;
    r.m[0][0] = -(s1 + s2) / m - l1 - sk * s1 / m;
    r.m[0][1] = -s0 / m + q * s1 / m;
    r.m[1][0] = 1.0 - l2 + sk;
    r.m[1][1] = -q;
    r.w[0] = (l1 + sk * s1 / m) * v + u / m;
    r.w[1] = (l2 - sk) * v;
    return r;
}

/* (I - h M1) x1 = (I + h M0) x0 + h (w0 + w1), h = dt/2 */
static void trap_ref(const epac_config_f32_t *c, const double x0[2], double v0,
                     double q0, double v1, double q1, double u, double dt,
                     double x1[2])
{
    const lin_t L0 = lin_form(c, v0, q0, u);
    const lin_t L1 = lin_form(c, v1, q1, u);
    const double h = 0.5 * dt;
    const double r0 = x0[0] + h * (L0.m[0][0] * x0[0] + L0.m[0][1] * x0[1])
                      + h * (L0.w[0] + L1.w[0]);
    const double r1 = x0[1] + h * (L0.m[1][0] * x0[0] + L0.m[1][1] * x0[1])
                      + h * (L0.w[1] + L1.w[1]);
    const double a = 1.0 - h * L1.m[0][0];
    const double b = -h * L1.m[0][1];
    const double cc = -h * L1.m[1][0];
    const double d = 1.0 - h * L1.m[1][1];
    const double det = a * d - b * cc;
    x1[0] = (d * r0 - b * r1) / det;
    x1[1] = (a * r1 - cc * r0) / det;
}

/* x* = -M^-1 w */
static void steady_ref(const epac_config_f32_t *c, double v, double q, double u,
                       double xs[2])
{
    const lin_t L = lin_form(c, v, q, u);
    const double det = L.m[0][0] * L.m[1][1] - L.m[0][1] * L.m[1][0];
    xs[0] = -(L.m[1][1] * L.w[0] - L.m[0][1] * L.w[1]) / det;
    xs[1] = -(-L.m[1][0] * L.w[0] + L.m[0][0] * L.w[1]) / det;
}

/* Prime the observer at (v0, q0) and then set the state to x0. */
static void prime_with_state(float v0, float q0, float vhat, float zhat)
{
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, v0, q0, 0.0f, cfg.dt_s));
    O.vhat_m_per_s = vhat;
    O.zhat_m = zhat;
}

/* ---- tests ---------------------------------------------------------------- */

void test_init_coefficients(void)
{
    /* default ko_sign = +1: sk = +10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, -25.0f, O.m11_per_s);     /* -1.04 - 13.96 - 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, -10.0f, O.a12_n_per_m_kg); /* -100/10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 1.0f, O.b1_per_s);         /* 10/10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 10.3333f, O.m21);          /* 1 - 0.6667 + 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 23.96f, O.w1_per_s);       /* 13.96 + 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, -9.3333f, O.w2);           /* 0.6667 - 10 */
    /* as printed, ko_sign = -1: sk = -10 */
    cfg.gains.ko_sign = -1.0f;
    epac_observer_init_f32(&O, &cfg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, -5.0f, O.m11_per_s);      /* -1.04 - 13.96 + 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, -9.6667f, O.m21);          /* 1 - 0.6667 - 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 3.96f, O.w1_per_s);        /* 13.96 - 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 10.6667f, O.w2);           /* 0.6667 + 10 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_COEF, 0.1f, O.inv_mass_per_kg);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, O.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, O.zhat_m);
    TEST_ASSERT_FALSE(O.primed);
}

void test_first_step_only_primes(void)
{
    O.vhat_m_per_s = 0.25f;   /* a state that a real step would change */
    O.zhat_m = -0.125f;
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 1.0f, 5.0f, 10.0f, 1.0e-3f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.25f, O.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, -0.125f, O.zhat_m);
    TEST_ASSERT_TRUE(O.primed);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 1.0f, O.v_prev_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 5.0f, O.q_prev_per_s);
    /* the second step integrates */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 1.0f, 5.0f, 10.0f, 1.0e-3f));
    TEST_ASSERT_TRUE(fabsf(O.vhat_m_per_s - 0.25f) > 1.0e-6f);
}

void test_one_step_q0_closed_form(void)
{
    /* q = 0, constant v = 0.5, u = 20, x0 = (0.3, -0.2), dt = 1 ms:
     * x1 = (I - h M)^-1 [(I + h M) x0 + dt w] */
    prime_with_state(0.5f, 0.0f, 0.3f, -0.2f);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 0.5f, 0.0f, 20.0f, 1.0e-3f));
    const double x0[2] = {0.3, -0.2};
    double x1[2];
    trap_ref(&cfg, x0, 0.5, 0.0, 0.5, 0.0, 20.0, 1.0e-3, x1);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[0], (double)O.vhat_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[1], (double)O.zhat_m);
    /* and the step really moved the state (Δv̂ ≈ dt (M x0 + w)_1 = 1e-3 * 4.48) */
    TEST_ASSERT_TRUE(fabs(x1[0] - x0[0]) > 1.0e-3);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.5f, O.v_prev_m_per_s);
}

void test_one_step_q_constant_large_dt(void)
{
    /* q = 10, v = -0.8, u = -35, x0 = (-0.6, 0.4), dt = 50 ms */
    prime_with_state(-0.8f, 10.0f, -0.6f, 0.4f);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, -0.8f, 10.0f, -35.0f, 0.05f));
    const double x0[2] = {-0.6, 0.4};
    double x1[2];
    trap_ref(&cfg, x0, -0.8, 10.0, -0.8, 10.0, -35.0, 0.05, x1);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[0], (double)O.vhat_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[1], (double)O.zhat_m);
}

void test_one_step_inputs_varying(void)
{
    /* v and q taken linear between the samples (M0 with q0, M1 with q1; w0
     * with v0, w1 with v1), u held: v 0.5 -> 0.7, q 2 -> 6, u = 15, dt = 10 ms */
    prime_with_state(0.5f, 2.0f, 0.1f, 0.05f);
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 0.7f, 6.0f, 15.0f, 0.01f));
    const double x0[2] = {0.1, 0.05};
    double x1[2];
    trap_ref(&cfg, x0, (double)0.5f, 2.0, (double)0.7f, 6.0, 15.0, (double)0.01f, x1);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[0], (double)O.vhat_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[1], (double)O.zhat_m);
    /* swapping the roles of the samples gives a different result: the test
     * can tell M0 from M1 */
    double xs[2];
    trap_ref(&cfg, x0, (double)0.7f, 6.0, (double)0.5f, 2.0, 15.0, (double)0.01f, xs);
    TEST_ASSERT_TRUE(fabs(xs[0] - x1[0]) > 10.0 * TOL_STEP ||
                     fabs(xs[1] - x1[1]) > 10.0 * TOL_STEP);
}

void test_long_run_converges_to_steady_state(void)
{
    /* constant v = 0.5, u = 30, q = 20 (Hurwitz: eigenvalues -12.5 ± 6.36j):
     * 5 s at 1 kHz decays the transient by e^-62 */
    const float v = 0.5f;
    const float q = 20.0f;
    const float u = 30.0f;
    for (int n = 0; n < 5000; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, v, q, u, 1.0e-3f));
    }
    double xs[2];
    steady_ref(&cfg, (double)v, (double)q, (double)u, xs);
    /* x* is a fixed point of the trapezoid too: (I - hM) x* = (I + hM) x* + dt w
     * <=> M x* + w = 0 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEADY, xs[0], (double)O.vhat_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STEADY, xs[1], (double)O.zhat_m);
    TEST_ASSERT_TRUE(fabs(xs[0]) > 0.1);   /* a non-trivial steady state */
}

/* Constant measured v = 1 m/s and u = 0 from x0 = (2, -2): bounded by
 * BOUND_STATE at every step and converging to x* = -M^-1 w. */
static void run_bounded(float q, float dt, int steps)
{
    prime_with_state(1.0f, q, 2.0f, -2.0f);
    float peak = 0.0f;
    for (int n = 0; n < steps; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 1.0f, q, 0.0f, dt));
        const float mag = fmaxf(fabsf(O.vhat_m_per_s), fabsf(O.zhat_m));
        peak = fmaxf(peak, mag);
    }
    TEST_ASSERT_TRUE(isfinite(peak));
    TEST_ASSERT_TRUE_MESSAGE(peak < BOUND_STATE, "observer state not bounded");
    double xs[2];
    steady_ref(&cfg, 1.0, (double)q, 0.0, xs);
    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(TOL_STEADY, xs[0], (double)O.vhat_m_per_s, "vhat");
    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(TOL_STEADY, xs[1], (double)O.zhat_m, "zhat");
}

/* q from just above the Hurwitz bound (6.591) up to the header's 40 1/s */
static const float Q_STABLE[] = {8.0f, 10.0f, 20.0f, 40.0f};

void test_bounded_and_converges_paper_gains_1ms(void)
{
    for (unsigned i = 0; i < sizeof(Q_STABLE) / sizeof(Q_STABLE[0]); i++) {
        epac_observer_reset_f32(&O);
        /* slowest eigenvalue at q = 8 is -1.85 1/s: 20 s decays by e^-37 */
        run_bounded(Q_STABLE[i], 1.0e-3f, 20000);
    }
}

void test_bounded_and_converges_paper_gains_50ms(void)
{
    /* dt = 50 ms is 50x the nominal period and beyond the header's accuracy
     * limit (40 ms): A-stability still keeps it bounded and convergent */
    for (unsigned i = 0; i < sizeof(Q_STABLE) / sizeof(Q_STABLE[0]); i++) {
        epac_observer_reset_f32(&O);
        run_bounded(Q_STABLE[i], 0.05f, 400);   /* 20 s */
    }
}

/* With ko_sign = -1 (eq. (14) as printed) det M(q) = 14.667 q - 96.667 for
 * the paper's gains, so below q = 6.591 1/s one eigenvalue is positive
 * (+7.645 1/s at q = 0): from x0 = (2, -2) the estimate leaves every bound
 * within a few seconds.  This is the finding behind the ko_sign parameter. */
void test_printed_sign_diverges_below_q_bound(void)
{
    cfg.gains.ko_sign = -1.0f;
    epac_observer_init_f32(&O, &cfg);
    prime_with_state(1.0f, 0.0f, 2.0f, -2.0f);
    float peak = 0.0f;
    for (int n = 0; n < 5000; n++) {   /* 5 s: e^(7.6 * 5) ~ 3e16 */
        if (epac_observer_step_f32(&O, 1.0f, 0.0f, 0.0f, 1.0e-3f) != EPAC_OK) {
            peak = INFINITY;
            break;
        }
        peak = fmaxf(peak, fmaxf(fabsf(O.vhat_m_per_s), fabsf(O.zhat_m)));
    }
    TEST_ASSERT_TRUE(peak > 1.0e6f);
}

/* With ko_sign = +1 (the paper's error equation) M(0) = [[-25, -10],
 * [10.333, 0]] is Hurwitz, and M(q) = [[-25, -10 + q], [10.333, -q]] stays
 * so for every q >= 0: trace -25 - q < 0, det 103.33 + 14.667 q > 0.
 * Bounded and convergent for q = 0 ... 40, at 1 ms and at 50 ms. */
void test_lyapunov_sign_stable_for_all_q(void)
{
    cfg.gains.ko_sign = 1.0f;
    epac_observer_init_f32(&O, &cfg);
    static const float q_all[] = {0.0f, 2.0f, 5.0f, 8.0f, 20.0f, 40.0f};
    for (unsigned i = 0; i < sizeof(q_all) / sizeof(q_all[0]); i++) {
        epac_observer_reset_f32(&O);
        run_bounded(q_all[i], 1.0e-3f, 20000);
        epac_observer_reset_f32(&O);
        run_bounded(q_all[i], 0.05f, 400);
    }
}

void test_non_finite_input_diverged_state_unchanged(void)
{
    typedef struct {
        float v, q, u, dt;
    } bad_t;
    const bad_t cases[] = {
        {0.5f, 10.0f, NAN, 1.0e-3f},
        {0.5f, 10.0f, INFINITY, 1.0e-3f},
        {NAN, 10.0f, 20.0f, 1.0e-3f},
        {-INFINITY, 10.0f, 20.0f, 1.0e-3f},
        {0.5f, NAN, 20.0f, 1.0e-3f},
        {0.5f, 10.0f, 20.0f, NAN},
    };
    for (unsigned i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        epac_observer_reset_f32(&O);
        prime_with_state(0.4f, 3.0f, 0.3f, -0.2f);
        TEST_ASSERT_EQUAL_INT(EPAC_ERR_DIVERGED,
                              epac_observer_step_f32(&O, cases[i].v, cases[i].q,
                                                     cases[i].u, cases[i].dt));
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.3f, O.vhat_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, -0.2f, O.zhat_m);
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.4f, O.v_prev_m_per_s);
        TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 3.0f, O.q_prev_per_s);
        TEST_ASSERT_TRUE(O.primed);
        /* a good sample afterwards still steps normally */
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 0.4f, 3.0f, 0.0f, 1.0e-3f));
        TEST_ASSERT_TRUE(isfinite(O.vhat_m_per_s) && isfinite(O.zhat_m));
    }
}

void test_reset_zeroes_and_unprimes(void)
{
    const float m11 = O.m11_per_s;
    const float w2 = O.w2;
    for (int n = 0; n < 100; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 1.0f, 20.0f, 40.0f, 1.0e-3f));
    }
    TEST_ASSERT_TRUE(fabsf(O.vhat_m_per_s) > 1.0e-3f);
    TEST_ASSERT_TRUE(fabsf(O.zhat_m) > 1.0e-3f);
    epac_observer_reset_f32(&O);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, O.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, O.zhat_m);
    TEST_ASSERT_FALSE(O.primed);
    /* coefficients kept */
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, m11, O.m11_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, w2, O.w2);
    /* the next step only primes again */
    TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 1.0f, 20.0f, 40.0f, 1.0e-3f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, O.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.0f, O.zhat_m);
    TEST_ASSERT_TRUE(O.primed);
}

/* A deterministic input sample n: a sine velocity, q = α̂ ρ in [10, 30],
 * a force that changes every sample. */
static void seq_sample(int n, float *v, float *q, float *u)
{
    const float t = 1.0e-3f * (float)n;
    *v = 2.0f * sinf(10.0f * t);
    *q = 20.0f + 10.0f * cosf(3.0f * t);
    *u = 50.0f * cosf(10.0f * t) + 5.0f;
}

void test_two_halves_equal_one_run(void)
{
    enum { N = 600 };
    epac_observer_f32_t one;
    epac_observer_init_f32(&one, &cfg);
    for (int n = 0; n < N; n++) {
        float v, q, u;
        seq_sample(n, &v, &q, &u);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&one, v, q, u, 1.0e-3f));
    }
    /* the fixture in two halves, an unrelated instance stepped in between */
    for (int n = 0; n < N / 2; n++) {
        float v, q, u;
        seq_sample(n, &v, &q, &u);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, v, q, u, 1.0e-3f));
    }
    epac_observer_f32_t other;
    epac_observer_init_f32(&other, &cfg);
    for (int n = 0; n < 77; n++) {
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&other, -3.0f, 15.0f, 99.0f, 2.0e-3f));
    }
    for (int n = N / 2; n < N; n++) {
        float v, q, u;
        seq_sample(n, &v, &q, &u);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, v, q, u, 1.0e-3f));
    }
    TEST_ASSERT_TRUE(fabsf(one.vhat_m_per_s) > 1.0e-3f);   /* a non-trivial state */
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, one.vhat_m_per_s, O.vhat_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, one.zhat_m, O.zhat_m);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, one.v_prev_m_per_s, O.v_prev_m_per_s);
    TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, one.q_prev_per_s, O.q_prev_per_s);
}

/* The paper's m and σ1 make σ1/m = 1, where multiplying and dividing by it
 * agree; with m = 4 kg (σ1/m = 2.5 1/s) and m = 0.05 kg (200 1/s) one step
 * still matches the double formula of the header. */
void test_one_step_non_unit_sigma1_over_m(void)
{
    const float masses[2] = {4.0f, 0.05f};
    const float dts[2] = {0.01f, 1.0e-4f};
    for (int i = 0; i < 2; i++) {
        cfg.model.mass_kg = masses[i];
        epac_observer_init_f32(&O, &cfg);
        TEST_ASSERT_FLOAT_WITHIN(TOL_COEF * 200.0f, cfg.model.sigma1_ns_per_m / masses[i],
                                 O.b1_per_s);
        prime_with_state(0.5f, 2.0f, 0.1f, 0.05f);
        TEST_ASSERT_EQUAL_INT(EPAC_OK, epac_observer_step_f32(&O, 0.7f, 6.0f, 15.0f, dts[i]));
        const double x0[2] = {0.1, 0.05};
        double x1[2];
        trap_ref(&cfg, x0, (double)0.5f, 2.0, (double)0.7f, 6.0, 15.0, (double)dts[i], x1);
        TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[0], (double)O.vhat_m_per_s);
        TEST_ASSERT_DOUBLE_WITHIN(TOL_STEP, x1[1], (double)O.zhat_m);
    }
}

/* The implicit half solves (I - dt/2 M1) x1 = r.  A step whose determinant
 * is within 1e-3 of zero (the smallest accepted, epac_observer_f32.c) is
 * refused as diverged and leaves the state as it was; a small but clear one,
 * of either sign, is solved.  q1 is chosen to aim det at each value: det is
 * linear in q1, det = c0 + c1 q1. */
void test_near_singular_implicit_step_refused(void)
{
    static const struct {
        double det;
        epac_status_t want;
    } cases[] = {
        {5.0e-4, EPAC_ERR_DIVERGED}, {-5.0e-4, EPAC_ERR_DIVERGED},
        {0.95e-3, EPAC_ERR_DIVERGED}, {-0.95e-3, EPAC_ERR_DIVERGED},
        {1.05e-3, EPAC_OK}, {-1.05e-3, EPAC_OK},
        {0.05, EPAC_OK}, {-0.05, EPAC_OK}, {0.5, EPAC_OK},
    };
    const float dt = 1.0e-3f;
    const double h = 0.5 * (double)dt;
    const double a11 = 1.0 - h * (double)O.m11_per_s;
    const double a21 = -h * (double)O.m21;
    const double c0 = a11 + h * a21 * (double)O.a12_n_per_m_kg;
    const double c1 = a11 * h + h * a21 * (double)O.b1_per_s;
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        const float q1 = (float)((cases[i].det - c0) / c1);
        TEST_ASSERT_DOUBLE_WITHIN(TOL_DET, cases[i].det, c0 + c1 * (double)q1);
        epac_observer_reset_f32(&O);
        prime_with_state(0.5f, 0.0f, 0.1f, 0.05f);
        TEST_ASSERT_EQUAL_INT(cases[i].want, epac_observer_step_f32(&O, 0.5f, q1, 0.0f, dt));
        if (cases[i].want != EPAC_OK) {
            TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.1f, O.vhat_m_per_s);
            TEST_ASSERT_FLOAT_WITHIN(TOL_IDENTICAL, 0.05f, O.zhat_m);
        } else {
            TEST_ASSERT_TRUE(isfinite(O.vhat_m_per_s) && isfinite(O.zhat_m));
        }
    }
}

#define OBS_C "firmware/src/epac_observer_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL instance or config, a mass that is
 * not > 0. */
void test_programmer_bugs_assert(void)
{
    EXPECT_EPAC_ASSERT(OBS_C, epac_observer_init_f32(NULL, &cfg));
    EXPECT_EPAC_ASSERT(OBS_C, epac_observer_init_f32(&O, NULL));
    cfg.model.mass_kg = 0.0f;
    EXPECT_EPAC_ASSERT(OBS_C, epac_observer_init_f32(&O, &cfg));
    cfg.model.mass_kg = -1.0f;
    EXPECT_EPAC_ASSERT(OBS_C, epac_observer_init_f32(&O, &cfg));
    EXPECT_EPAC_ASSERT(OBS_C, epac_observer_reset_f32(NULL));
    EXPECT_EPAC_ASSERT(OBS_C, (void)epac_observer_step_f32(NULL, 0.0f, 0.0f, 0.0f, 1.0e-3f));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_init_coefficients);
    RUN_TEST(test_first_step_only_primes);
    RUN_TEST(test_one_step_q0_closed_form);
    RUN_TEST(test_one_step_q_constant_large_dt);
    RUN_TEST(test_one_step_inputs_varying);
    RUN_TEST(test_long_run_converges_to_steady_state);
    RUN_TEST(test_bounded_and_converges_paper_gains_1ms);
    RUN_TEST(test_bounded_and_converges_paper_gains_50ms);
    RUN_TEST(test_printed_sign_diverges_below_q_bound);
    RUN_TEST(test_lyapunov_sign_stable_for_all_q);
    RUN_TEST(test_non_finite_input_diverged_state_unchanged);
    RUN_TEST(test_reset_zeroes_and_unprimes);
    RUN_TEST(test_two_halves_equal_one_run);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_one_step_non_unit_sigma1_over_m);
    RUN_TEST(test_near_singular_implicit_step_refused);
    return UNITY_END();
}
