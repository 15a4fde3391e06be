/*
 * test_plant.c - the SIL plant (sil/sil_plant.c) against hand-derived values
 * of eqs. (2)-(7), (23), (24) and against the properties the elastoplastic
 * model is meant to have (docs/model.md): steady sliding friction, exact elastic
 * pre-sliding, no creep below break-away, passivity over a cycle, and
 * fourth-order convergence of the RK4 step.  Then the effects beyond the
 * paper's model: the Stribeck exponent (hand values; 2 is the paper's curve
 * bit for bit), the position ripple, the load and the end stops (in the
 * plant, and a hit failing a SIL run with the count in summary.json).
 */
#include "unity.h"

#include <float.h>
#include <math.h>
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sil_plant.h"
#include "sil_rng.h"
#include "sil_run.h"
#include "sil_scenario.h"
#include "sil_summary.h"

/* Tolerances, named by what they cover. */
#define TOL_EXACT_N      1e-12  /* closed-form force values, N */
#define TOL_EXACT_M      1e-14  /* closed-form deflections, m */
#define TOL_ALPHA        1e-12  /* closed-form alpha values */
#define TOL_CONT_ALPHA   1e-6   /* alpha 1e-9 m inside either edge */
#define TOL_STEADY_N     1e-6   /* settled friction vs f_ss + sigma2 v, N */
#define TOL_STEADY_M     1e-8   /* settled z vs z_ss, m */
#define TOL_CREEP_M      1e-6   /* x after cycle 50 vs after cycle 5, m */
#define TOL_PLASTIC_M    1e-12  /* drift of w = x - z during pre-sliding, m */
#define TOL_RIPPLE_HELD  1e-6   /* |v - v0| with the ripple fed forward, m/s */
#define TOL_RIPPLE_PHASE 0.01   /* velocity minimum vs the ripple's hill top, periods */
#define TOL_SETTLED_M    1e-4   /* pre-sliding deflection settled vs -load/sigma0, m */

static const double PI = 3.14159265358979323846;

static sil_plant_params_t P;

void setUp(void)
{
    sil_plant_params_default(&P);
}

void tearDown(void)
{
}

/* ---- parameters ------------------------------------------------------------ */

static void test_defaults_are_table1(void)
{
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 10.0, P.mass_kg);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 100.0, P.sigma0_n_per_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 10.0, P.sigma1_ns_per_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.4, P.sigma2_ns_per_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0, P.fc_n);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 200.0, P.fs_n);
    TEST_ASSERT_DOUBLE_WITHIN(1e-15, 1e-3, P.vs_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.7169, P.k_ba);
    /* beyond the paper: its exponent, and every added effect off */
    TEST_ASSERT_TRUE(P.delta == 2.0);
    TEST_ASSERT_TRUE(P.ripple_n == 0.0);
    TEST_ASSERT_TRUE(P.ripple_period_m == SIL_PLANT_RIPPLE_PERIOD_DEFAULT_M);
    TEST_ASSERT_TRUE(P.ripple_period_m > 0.0);
    TEST_ASSERT_TRUE(P.load_n == 0.0);
    TEST_ASSERT_TRUE(P.travel_m == 0.0);
    const char *bad = "unset";
    TEST_ASSERT_EQUAL_INT(0, sil_plant_params_validate(&P, &bad));
    TEST_ASSERT_TRUE(bad == NULL);
}

/* Set one field to a bad value and check it is rejected by name. */
static void expect_bad(double *field, double value, const char *name)
{
    sil_plant_params_t saved = P;
    const char *bad = NULL;
    *field = value;
    TEST_ASSERT_EQUAL_INT_MESSAGE(-1, sil_plant_params_validate(&P, &bad), name);
    TEST_ASSERT_NOT_NULL(bad);
    TEST_ASSERT_EQUAL_STRING(name, bad);
    P = saved;
}

static void test_validate_rejects_each_bad_field(void)
{
    expect_bad(&P.mass_kg, 0.0, "mass_kg");
    expect_bad(&P.mass_kg, -1.0, "mass_kg");
    expect_bad(&P.mass_kg, NAN, "mass_kg");
    expect_bad(&P.sigma0_n_per_m, 0.0, "sigma0_n_per_m");
    expect_bad(&P.sigma0_n_per_m, INFINITY, "sigma0_n_per_m");
    expect_bad(&P.sigma1_ns_per_m, 0.0, "sigma1_ns_per_m");
    expect_bad(&P.sigma1_ns_per_m, NAN, "sigma1_ns_per_m");
    expect_bad(&P.sigma2_ns_per_m, -0.1, "sigma2_ns_per_m");
    expect_bad(&P.sigma2_ns_per_m, -INFINITY, "sigma2_ns_per_m");
    expect_bad(&P.fc_n, 0.0, "fc_n");
    expect_bad(&P.fc_n, NAN, "fc_n");
    expect_bad(&P.fs_n, 49.0, "fs_n");
    expect_bad(&P.fs_n, INFINITY, "fs_n");
    expect_bad(&P.vs_m_per_s, 0.0, "vs_m_per_s");
    expect_bad(&P.vs_m_per_s, NAN, "vs_m_per_s");
    expect_bad(&P.k_ba, 0.0, "k_ba");
    expect_bad(&P.k_ba, 1.0, "k_ba");
    expect_bad(&P.k_ba, NAN, "k_ba");
    expect_bad(&P.delta, 0.0, "delta");
    expect_bad(&P.delta, -2.0, "delta");
    expect_bad(&P.delta, 10.000001, "delta");
    expect_bad(&P.delta, NAN, "delta");
    expect_bad(&P.delta, INFINITY, "delta");
    expect_bad(&P.ripple_n, -1e-9, "ripple_n");
    expect_bad(&P.ripple_n, NAN, "ripple_n");
    expect_bad(&P.ripple_period_m, 0.0, "ripple_period_m");
    expect_bad(&P.ripple_period_m, -0.01, "ripple_period_m");
    expect_bad(&P.ripple_period_m, INFINITY, "ripple_period_m");
    expect_bad(&P.load_n, NAN, "load_n");
    expect_bad(&P.load_n, -INFINITY, "load_n");
    expect_bad(&P.travel_m, -1e-3, "travel_m");
    expect_bad(&P.travel_m, NAN, "travel_m");
    const char *bad = NULL;
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_params_validate(NULL, &bad));
    TEST_ASSERT_EQUAL_STRING("p", bad);
    /* allowed edge values */
    P.sigma2_ns_per_m = 0.0;
    P.fs_n = P.fc_n;
    P.delta = SIL_PLANT_DELTA_MAX;
    P.load_n = -1e6;   /* any finite load, either sign */
    TEST_ASSERT_EQUAL_INT(0, sil_plant_params_validate(&P, NULL));
    P.delta = 1e-3;
    P.ripple_n = 5.0;
    P.ripple_period_m = 1e-6;
    P.travel_m = 0.0;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_params_validate(&P, NULL));
}

/* ---- eq. (23), (4), (24) ----------------------------------------------------- */

static void test_fss_hand_values(void)
{
    /* v = v_s: 50 + 150 e^-1 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 105.18191617571635, sil_fss(&P, 1e-3));
    /* v = -2 v_s: -(50 + 150 e^-4) */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -52.747345833310127, sil_fss(&P, -2e-3));
    /* far from zero: Coulomb level, signed */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0, sil_fss(&P, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -50.0, sil_fss(&P, -10.0));
    /* v = 0: sgn(0) = 0 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.0, sil_fss(&P, 0.0));
    /* just off zero: static level */
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 200.0, sil_fss(&P, 1e-9));
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, -200.0, sil_fss(&P, -1e-9));
}

static void test_zss_hand_values_limit_and_sign(void)
{
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 2.0, sil_zss(&P, 0.0));      /* f_M / sigma0 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 2.0, sil_zss(&P, -0.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 1.0518191617571635, sil_zss(&P, 1e-3));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, -1.0518191617571635, sil_zss(&P, -1e-3));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.5, sil_zss(&P, 3.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, -0.5, sil_zss(&P, -3.0));
    /* continuity of the v = 0 limit from the right */
    TEST_ASSERT_DOUBLE_WITHIN(1e-8, 2.0, sil_zss(&P, 1e-9));
    /* |z_ss| >= f_m / sigma0 everywhere */
    for (int i = -60; i <= 60; i++) {
        const double v = 1e-4 * (double)i * (double)(i < 0 ? -i : i);
        TEST_ASSERT_TRUE(fabs(sil_zss(&P, v)) >= P.fc_n / P.sigma0_n_per_m);
    }
}

static void test_zba_is_kba_times_zss(void)
{
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.35845, sil_zba(&P, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, -0.35845, sil_zba(&P, -1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 1.4338, sil_zba(&P, 0.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.7169 * 1.0518191617571635, sil_zba(&P, 1e-3));
}

/* ---- eqs. (6)-(7) -------------------------------------------------------------- */

static void test_alpha_zero_cases(void)
{
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, 0.0, 1.0));   /* z = 0 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, 0.0, -1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, 1.0, 0.0));   /* v = 0 */
    /* signs disagree, even far beyond z_ss */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, -0.6, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, 0.6, -1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, -5.0, 1e-3));
    /* inside pre-sliding, both signs */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, 0.2, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, -0.2, -1.0));
}

static void test_alpha_edges_and_midpoint(void)
{
    /* at v = +-1: |z_ss| = 0.5, |z_ba| = 0.35845 */
    const double ass = 0.5;
    const double aba = 0.35845;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, aba, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.0, sil_alpha(&P, -aba, -1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 1.0, sil_alpha(&P, ass, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 1.0, sil_alpha(&P, -ass, -1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 1.0, sil_alpha(&P, 0.9, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.5, sil_alpha(&P, 0.5 * (ass + aba), 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.5, sil_alpha(&P, -0.5 * (ass + aba), -1.0));
    /* quarter point: 1/2 - sin(pi/4)/2 */
    const double q = aba + 0.25 * (ass - aba);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_ALPHA, 0.5 - 0.5 * sqrt(0.5), sil_alpha(&P, q, 1.0));
    /* the v = 0+ side: |z_ss| = 1.0518..., midpoint again 0.5 */
    const double ass3 = 1.0518191617571635;
    const double mid3 = 0.5 * (ass3 + 0.7169 * ass3);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 0.5, sil_alpha(&P, mid3, 1e-3));
}

static void test_alpha_continuous_and_monotone(void)
{
    const double eps = 1e-9;
    const double vv[] = { 1e-3, 0.5, -0.5, -2e-3 };
    for (size_t k = 0; k < sizeof(vv) / sizeof(vv[0]); k++) {
        const double v = vv[k];
        const double ass = fabs(sil_zss(&P, v));
        const double aba = fabs(sil_zba(&P, v));
        const double sg = v > 0.0 ? 1.0 : -1.0;
        TEST_ASSERT_DOUBLE_WITHIN(TOL_CONT_ALPHA, 0.0, sil_alpha(&P, sg * (aba + eps), v));
        TEST_ASSERT_DOUBLE_WITHIN(TOL_CONT_ALPHA, 0.0, sil_alpha(&P, sg * (aba - eps), v));
        TEST_ASSERT_DOUBLE_WITHIN(TOL_CONT_ALPHA, 1.0, sil_alpha(&P, sg * (ass - eps), v));
        TEST_ASSERT_DOUBLE_WITHIN(TOL_CONT_ALPHA, 1.0, sil_alpha(&P, sg * (ass + eps), v));
        double prev = -1.0;
        for (int i = 0; i <= 200; i++) {
            const double az = aba + (ass - aba) * (double)i / 200.0;
            const double a = sil_alpha(&P, sg * az, v);
            TEST_ASSERT_TRUE(a >= 0.0 && a <= 1.0);
            TEST_ASSERT_TRUE(a >= prev);
            prev = a;
        }
    }
}

/* ---- eqs. (3), (2) ------------------------------------------------------------ */

static void test_zdot_presliding_equals_v_exactly(void)
{
    const double vv[] = { 1e-6, 1e-3, 0.37, 5.0, -1e-6, -1e-3, -0.37, -5.0, 0.0 };
    for (size_t k = 0; k < sizeof(vv) / sizeof(vv[0]); k++) {
        const double v = vv[k];
        const double aba = fabs(sil_zba(&P, v));
        for (int i = -100; i <= 100; i++) {
            const double z = aba * (double)i / 100.0;   /* includes |z| = z_ba */
            TEST_ASSERT_TRUE_MESSAGE(sil_zdot(&P, z, v) == v, "z' != v in pre-sliding");
        }
        /* sign disagreement beyond z_ss: alpha = 0, so z' = v too */
        const double sg = v > 0.0 ? 1.0 : -1.0;
        TEST_ASSERT_TRUE(sil_zdot(&P, -sg * 3.0, v) == v);
    }
}

static void test_zdot_and_friction_sliding_values(void)
{
    /* z = z_ss: z' = 0, f = f_ss + sigma2 v */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, sil_zdot(&P, 0.5, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.4, sil_friction_n(&P, 0.5, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -50.4, sil_friction_n(&P, -0.5, -1.0));
    /* z beyond z_ss, alpha = 1: z' = v (1 - z/z_ss) = 1 - 1.2 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, -0.2, sil_zdot(&P, 0.6, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 60.0 - 2.0 + 0.4, sil_friction_n(&P, 0.6, 1.0));
    /* midpoint, alpha = 0.5: z' = 2 (1 - 0.5 zm / 0.5) */
    const double zm = 0.5 * (0.5 + 0.35845);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 2.0 * (1.0 - zm), sil_zdot(&P, zm, 2.0));
    /* pre-sliding: f = sigma0 z + (sigma1 + sigma2) v */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 20.0 + 10.4 * 0.3, sil_friction_n(&P, 0.2, 0.3));
    /* at rest: spring only */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -70.0, sil_friction_n(&P, -0.7, 0.0));
}

/* ---- plant object ------------------------------------------------------------- */

static void test_init_set_state_and_bad_steps(void)
{
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.x_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.v_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.z_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.work_j);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.t_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.x0_m);
    TEST_ASSERT_EQUAL_INT(0, pl.contact);
    TEST_ASSERT_EQUAL_UINT64(0u, pl.end_stop_hits);
    TEST_ASSERT_TRUE(isnan(pl.first_hit_t_s));

    const sil_plant_state_t s = { 1.0, 2.0, 0.1, 3.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &s));
    TEST_ASSERT_EQUAL_MEMORY(&s, &pl.s, sizeof(s));
    sil_plant_state_t bad = s;
    bad.z_m = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_set_state(&pl, &bad));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_set_state(&pl, NULL));
    TEST_ASSERT_EQUAL_MEMORY(&s, &pl.s, sizeof(s));

    TEST_ASSERT_EQUAL_INT(-1, sil_plant_rk4_step(&pl, NAN, 1e-3));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_rk4_step(&pl, INFINITY, 1e-3));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_rk4_step(&pl, 1.0, 0.0));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_rk4_step(&pl, 1.0, -1e-3));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_rk4_step(&pl, 1.0, NAN));
    TEST_ASSERT_EQUAL_MEMORY(&s, &pl.s, sizeof(s));
    TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 1.0, 1e-3));
    TEST_ASSERT_DOUBLE_WITHIN(1e-15, 1e-3, pl.t_s);

    sil_plant_params_t badp = P;
    badp.k_ba = 2.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_init(&pl, &badp));
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_init(&pl, NULL));
}

static void test_at_rest_with_no_force_stays_at_rest(void)
{
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    for (int i = 0; i < 1000; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 0.0, 1e-3));
    }
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.x_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.v_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.0, pl.s.z_m);
}

/* (a) at a constant sliding velocity the friction settles to f_ss(v) + sigma2 v.
 * A huge mass holds v (the force imbalance moves it by < 1e-9 m/s), so the
 * real plant step is tested, not a separate integrator. */
static void test_constant_velocity_friction_settles_to_fss(void)
{
    const double vv[] = { 2e-3, 0.05, 0.5, 5.0, -2e-3, -0.05, -0.5, -5.0 };
    sil_plant_params_t pb = P;
    pb.mass_kg = 1e15;
    for (size_t k = 0; k < sizeof(vv) / sizeof(vv[0]); k++) {
        const double v0 = vv[k];
        sil_plant_t pl;
        TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &pb));
        const sil_plant_state_t s0 = { 0.0, v0, 0.0, 0.0 };
        TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &s0));
        /* 30 time constants z_ss / |v| of the final approach */
        const double t_end = 30.0 * fabs(sil_zss(&pb, v0)) / fabs(v0);
        const int n = 6000;
        const double h = t_end / (double)n;
        const double u = sil_fss(&pb, v0) + pb.sigma2_ns_per_m * v0;
        for (int i = 0; i < n; i++) {
            TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, u, h));
        }
        const double v = pl.s.v_m_per_s;
        TEST_ASSERT_DOUBLE_WITHIN(1e-9, v0, v);
        TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(TOL_STEADY_N,
                                          sil_fss(&pb, v) + pb.sigma2_ns_per_m * v,
                                          sil_plant_friction_n(&pl), "f != f_ss + sigma2 v");
        TEST_ASSERT_DOUBLE_WITHIN(TOL_STEADY_M, sil_zss(&pb, v), pl.s.z_m);
    }
}

/* Run a sinusoidal force u = bias + amp sin(w t) for `cycles` periods at
 * `steps` RK4 steps per period, from rest; report x at the end of cycle
 * `mark`, the final x, max |z| and the largest change of w = x - z. */
typedef struct {
    double x_mark_m;
    double x_end_m;
    double max_abs_z_m;
    double max_dw_m;
} osc_result_t;

static osc_result_t run_oscillation(double bias_n, double amp_n, double w_rad_per_s,
                                    int cycles, int steps, int mark)
{
    sil_plant_t pl;
    osc_result_t r = { 0.0, 0.0, 0.0, 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const double period = 2.0 * PI / w_rad_per_s;
    const double h = period / (double)steps;
    const double w0 = sil_plant_plastic_m(&pl);
    for (int c = 1; c <= cycles; c++) {
        for (int i = 0; i < steps; i++) {
            /* u at the step's midpoint time, held over the step */
            const double t = ((double)(c - 1) * (double)steps + (double)i + 0.5) * h;
            TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, bias_n + amp_n * sin(w_rad_per_s * t), h));
            r.max_abs_z_m = fmax(r.max_abs_z_m, fabs(pl.s.z_m));
            r.max_dw_m = fmax(r.max_dw_m, fabs(sil_plant_plastic_m(&pl) - w0));
        }
        if (c == mark) {
            r.x_mark_m = pl.s.x_m;
        }
    }
    r.x_end_m = pl.s.x_m;
    return r;
}

/* (b) + (c): a biased force oscillating below break-away keeps |z| <= z_ba,
 * so w = x - z never changes, and x is periodic: no creep over 50 cycles. */
static void test_no_creep_below_breakaway(void)
{
    /* pre-sliding is linear: m x'' + (s1+s2) x' + s0 x = u; at w = 1 rad/s the
     * gain is 1/|90 + 10.4 j|, so |z| <~ 10/100 + 15/90.6 + transient */
    const osc_result_t r = run_oscillation(10.0, 15.0, 1.0, 50, 2000, 5);
    const double zba_min = P.k_ba * P.fc_n / P.sigma0_n_per_m;  /* smallest |z_ba| */
    TEST_ASSERT_TRUE_MESSAGE(r.max_abs_z_m < zba_min, "left pre-sliding: test setup wrong");
    TEST_ASSERT_TRUE_MESSAGE(r.max_abs_z_m > 0.1, "barely moved: test setup wrong");
    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(TOL_PLASTIC_M, 0.0, r.max_dw_m, "plastic motion in pre-sliding");
    printf("no creep: max|z| = %.4f m (z_ba >= %.4f), |dw| = %.2e m, x50 - x5 = %.2e m\n",
           r.max_abs_z_m, zba_min, r.max_dw_m, r.x_end_m - r.x_mark_m);
    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(TOL_CREEP_M, r.x_mark_m, r.x_end_m, "creep below break-away");
}

/* Contrast for the test above (it can fail): a force whose bias is below the
 * Coulomb level but whose peaks exceed break-away ratchets the mass forward. */
static void test_drift_above_breakaway(void)
{
    const osc_result_t r = run_oscillation(30.0, 150.0, 1.0, 20, 2000, 5);
    printf("above break-away: x20 - x5 = %.3g m\n", r.x_end_m - r.x_mark_m);
    TEST_ASSERT_TRUE(r.max_dw_m > 1.0);
    TEST_ASSERT_TRUE(r.x_end_m - r.x_mark_m > 1.0);
}

/* (d) friction work over closed z-cycles (between successive upward zero
 * crossings of z, where the stored spring energy is ~0) is >= 0 for every
 * cycle, > 0 when sliding; reports the smallest cycle's work. */
static double min_cycle_work(double amp_n, double w_rad_per_s, int skip_cycles,
                             int cycles, double *max_dw_m)
{
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const int steps = 4000;
    const double h = 2.0 * PI / w_rad_per_s / (double)steps;
    const long total = (long)(skip_cycles + cycles) * steps;
    double w_at_cross = 0.0;
    double wp_at_cross = 0.0;
    int crossings = 0;
    double min_work = INFINITY;
    *max_dw_m = 0.0;
    for (long i = 0; i < total; i++) {
        const double t = ((double)i + 0.5) * h;
        const double z_prev = pl.s.z_m;
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, amp_n * sin(w_rad_per_s * t), h));
        if (i < (long)skip_cycles * steps) {
            continue;
        }
        if (crossings > 0) {
            /* plastic excursion within the current cycle */
            *max_dw_m = fmax(*max_dw_m, fabs(sil_plant_plastic_m(&pl) - wp_at_cross));
        }
        if (z_prev < 0.0 && pl.s.z_m >= 0.0) {
            if (crossings > 0) {
                /* spring energy at both ends <= sigma0 (dz)^2 / 2, negligible */
                const double work = pl.s.work_j - w_at_cross;
                min_work = fmin(min_work, work);
            }
            w_at_cross = pl.s.work_j;
            wp_at_cross = sil_plant_plastic_m(&pl);
            crossings++;
        }
    }
    TEST_ASSERT_GREATER_OR_EQUAL_INT(cycles - 1, crossings);
    return min_work;
}

static void test_friction_is_passive_over_closed_cycles(void)
{
    double dw = 0.0;
    /* pre-sliding: only the dampers dissipate, still strictly positive */
    const double w_elastic = min_cycle_work(15.0, 1.0, 10, 20, &dw);
    TEST_ASSERT_TRUE_MESSAGE(w_elastic > 0.0, "elastic cycle returned energy");
    TEST_ASSERT_DOUBLE_WITHIN(TOL_PLASTIC_M, 0.0, dw);
    /* sliding both ways: plastic slip each cycle and much more dissipation */
    const double w_sliding = min_cycle_work(400.0, 2.0, 10, 20, &dw);
    TEST_ASSERT_TRUE_MESSAGE(dw > 0.1, "sliding case did not slide: setup wrong");
    TEST_ASSERT_TRUE_MESSAGE(w_sliding > 0.0, "sliding cycle returned energy");
    printf("cycle work: elastic >= %.4g J, sliding >= %.4g J (slip %.3g m)\n",
           w_elastic, w_sliding, dw);
    TEST_ASSERT_TRUE(w_sliding > 10.0 * w_elastic);
}

/* RK4 convergence: final-state error vs a fine reference shrinks ~16x per
 * halving of h. Sliding region (|z| > z_ss, alpha = 1 throughout, v > 0) so
 * the right-hand side is smooth along the whole trajectory. */
static double rk4_error(double h, const sil_plant_state_t *ref, sil_plant_state_t *out)
{
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const sil_plant_state_t s0 = { 0.0, 1.0, 0.6, 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &s0));
    const long n = lround(2.0 / h);
    for (long i = 0; i < n; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 80.0, h));
    }
    if (out != NULL) {
        *out = pl.s;
    }
    if (ref == NULL) {
        return 0.0;
    }
    const double ex = fabs(pl.s.x_m - ref->x_m);
    const double ev = fabs(pl.s.v_m_per_s - ref->v_m_per_s);
    const double ez = fabs(pl.s.z_m - ref->z_m);
    return fmax(ex, fmax(ev, ez));
}

static void test_rk4_fourth_order_convergence(void)
{
    sil_plant_state_t ref;
    (void)rk4_error(2.0 / 64000.0, NULL, &ref);
    sil_plant_state_t chk;
    (void)rk4_error(0.01, NULL, &chk);
    TEST_ASSERT_TRUE_MESSAGE(chk.z_m > 0.5 && chk.v_m_per_s > 1.0,
                             "left the sliding region: test setup wrong");
    const double e1 = rk4_error(0.1, &ref, NULL);
    const double e2 = rk4_error(0.05, &ref, NULL);
    const double e3 = rk4_error(0.025, &ref, NULL);
    const double r1 = e1 / e2;
    const double r2 = e2 / e3;
    printf("RK4 errors h=0.1/0.05/0.025: %.3e %.3e %.3e, ratios %.2f %.2f\n",
           e1, e2, e3, r1, r2);
    TEST_ASSERT_TRUE(e3 > 1e-13); /* still above the reference's own error */
    TEST_ASSERT_DOUBLE_WITHIN(4.0, 16.0, r1);
    TEST_ASSERT_DOUBLE_WITHIN(4.0, 16.0, r2);
}

/* ---- the Stribeck exponent, eq. (23) with delta ------------------------------ */

/* f_ss at v = 2 v_s, by hand: |2|^delta in the exponent.
 *   delta = 2:   50 + 150 e^-4            = 52.747345833310127
 *   delta = 1.5: 50 + 150 e^-(2 sqrt 2)   = 50 + 150 * 0.0591057465619562
 *                                         = 58.865861984293430
 *   delta = 1:   50 + 150 e^-2            = 70.300292485491910 */
static void test_fss_stribeck_exponent_hand_values(void)
{
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 52.747345833310127, sil_fss(&P, 2e-3));
    P.delta = 1.5;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 58.865861984293430, sil_fss(&P, 2e-3));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -58.865861984293430, sil_fss(&P, -2e-3));
    /* at v = v_s every exponent gives e^-1 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 105.18191617571635, sil_fss(&P, 1e-3));
    /* the Coulomb level far out, the static level near 0, sgn(0) = 0 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0, sil_fss(&P, 1.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-3, 200.0, sil_fss(&P, 1e-9));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.0, sil_fss(&P, 0.0));
    /* and z_ss follows it, eq. (4) */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_M, 0.58865861984293430, sil_zss(&P, 2e-3));
    P.delta = 1.0;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 70.300292485491910, sil_fss(&P, 2e-3));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -70.300292485491910, sil_fss(&P, -2e-3));
}

/* eq. (23) exactly as the plant computed it before the exponent existed. */
static double fss_paper(const sil_plant_params_t *p, double v)
{
    const double r = v / p->vs_m_per_s;
    const double mag = p->fc_n + (p->fs_n - p->fc_n) * exp(-(r * r));
    return (v > 0.0) ? mag : ((v < 0.0) ? -mag : 0.0);
}

/* delta = 2 is the paper's curve to the bit, over 12 decades of v and both
 * signs (and so are z_ss, alpha, z' and f, built on it). */
static void test_delta_two_is_the_paper_curve_bit_for_bit(void)
{
    TEST_ASSERT_TRUE(P.delta == 2.0);
    for (int e = -90; e <= 30; e++) {
        for (int m = 1; m <= 9; m += 2) {
            const double v = (double)m * pow(10.0, (double)e / 10.0);
            const double want_pos = fss_paper(&P, v);
            const double want_neg = fss_paper(&P, -v);
            const double got_pos = sil_fss(&P, v);
            const double got_neg = sil_fss(&P, -v);
            TEST_ASSERT_EQUAL_MEMORY(&want_pos, &got_pos, sizeof(double));
            TEST_ASSERT_EQUAL_MEMORY(&want_neg, &got_neg, sizeof(double));
        }
    }
}

/* ---- the position ripple and the load in eq. (8) ------------------------------ */

static void test_ripple_force_balance_at_positions(void)
{
    P.ripple_n = 5.0;
    P.ripple_period_m = 0.01;
    const double q = 0.25 * P.ripple_period_m;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.0, sil_ripple_n(&P, 0.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 5.0, sil_ripple_n(&P, q));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 0.0, sil_ripple_n(&P, 2.0 * q));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -5.0, sil_ripple_n(&P, 3.0 * q));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, -5.0, sil_ripple_n(&P, -q));
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 5.0, sil_ripple_n(&P, 7.0 * P.ripple_period_m + q));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 5.0 * sqrt(0.5), sil_ripple_n(&P, 0.5 * q));
    /* m v' = u - f - F_r(x): at rest with z = 0.1 (f = sigma0 z = 10 N), u = 30 N */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 30.0 - 10.0 - 5.0, sil_net_force_n(&P, q, 0.1, 0.0, 30.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 30.0 - 10.0 + 5.0,
                              sil_net_force_n(&P, 3.0 * q, 0.1, 0.0, 30.0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 30.0 - 10.0, sil_net_force_n(&P, 0.0, 0.1, 0.0, 30.0));
    /* sliding at v = 1 with z = z_ss = 0.5: f = 50.4 N */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 100.0 - 50.4 - 5.0,
                              sil_net_force_n(&P, q, 0.5, 1.0, 100.0));
    /* the plant's own step sees it: from rest at the hill (x = q, z = 0) with
     * u = 5 N the ripple balances the force and nothing moves */
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const sil_plant_state_t s0 = { q, 0.0, 0.0, 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &s0));
    for (int i = 0; i < 100; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 5.0, 1e-3));
    }
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, q, pl.s.x_m);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.0, pl.s.v_m_per_s);
    /* without ripple there is no such term at all */
    P.ripple_n = 0.0;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 30.0 - 10.0, sil_net_force_n(&P, q, 0.1, 0.0, 30.0));
}

/* Slide at v0 = 0.1 m/s (z = z_ss) for 0.5 s, about 5 ripple periods, with
 * the steady friction f_ss(v0) + sigma2 v0 as the force, plus (feed_forward)
 * the ripple at the step's midpoint position.  Reports max |v - v0|, the
 * number of velocity minima, and the largest distance (in periods) of a
 * minimum from a hill top x = (k + 1/2) period. */
typedef struct {
    double max_dev_m_per_s;
    int minima;
    double max_phase_err;
    double x_end_m;
} ripple_run_t;

static ripple_run_t slide_over_ripple(bool feed_forward)
{
    const double v0 = 0.1;
    const double h = 1e-4;
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const sil_plant_state_t s0 = { 0.0, v0, sil_zss(&P, v0), 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &s0));
    const double u_steady = sil_fss(&P, v0) + P.sigma2_ns_per_m * v0;
    ripple_run_t r = { 0.0, 0, 0.0, 0.0 };
    double dv_prev = 0.0;
    for (int i = 0; i < 5000; i++) {
        const double x_mid = pl.s.x_m + 0.5 * h * pl.s.v_m_per_s;
        const double u = u_steady + (feed_forward ? sil_ripple_n(&P, x_mid) : 0.0);
        const double v_before = pl.s.v_m_per_s;
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, u, h));
        const double dv = pl.s.v_m_per_s - v_before;
        if (i > 0 && dv_prev < 0.0 && dv >= 0.0) {
            const double phase = fmod(pl.s.x_m, P.ripple_period_m) / P.ripple_period_m;
            r.max_phase_err = fmax(r.max_phase_err, fabs(phase - 0.5));
            r.minima++;
        }
        dv_prev = dv;
        r.max_dev_m_per_s = fmax(r.max_dev_m_per_s, fabs(pl.s.v_m_per_s - v0));
    }
    r.x_end_m = pl.s.x_m;
    return r;
}

/* At constant velocity the force needed is the steady friction plus F_r(x):
 * fed forward, it holds v; without it, v dips once per ripple period, at
 * the top of each hill of F_r (where F_r, opposing the motion, turns). */
static void test_ripple_at_constant_velocity_has_the_ripple_period(void)
{
    P.ripple_n = 2.0;
    P.ripple_period_m = 0.01;
    const ripple_run_t held = slide_over_ripple(true);
    const ripple_run_t free_run = slide_over_ripple(false);
    printf("ripple: fed forward max|v - v0| = %.2e m/s; without: %.2e m/s, %d minima "
           "over %.4f m, phase error <= %.4f\n", held.max_dev_m_per_s,
           free_run.max_dev_m_per_s, free_run.minima, free_run.x_end_m,
           free_run.max_phase_err);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_RIPPLE_HELD, 0.0, held.max_dev_m_per_s);
    TEST_ASSERT_TRUE(free_run.max_dev_m_per_s > 5e-3);
    /* hill tops at 0.005, 0.015, ... below x_end: one minimum at each */
    const int tops = (int)floor(free_run.x_end_m / P.ripple_period_m - 0.5) + 1;
    TEST_ASSERT_EQUAL_INT(5, tops);
    TEST_ASSERT_EQUAL_INT(tops, free_run.minima);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_RIPPLE_PHASE, 0.0, free_run.max_phase_err);
}

/* Run the plant from rest with the force u for n steps of h; report the
 * largest |z| and the largest change of w = x - z. */
static void run_from_rest(sil_plant_t *pl, double u_n, int n, double h_s, double *max_abs_z_m,
                          double *max_dw_m)
{
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(pl, &P));
    const double w0 = sil_plant_plastic_m(pl);
    *max_abs_z_m = 0.0;
    *max_dw_m = 0.0;
    for (int i = 0; i < n; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(pl, u_n, h_s));
        *max_abs_z_m = fmax(*max_abs_z_m, fabs(pl->s.z_m));
        *max_dw_m = fmax(*max_dw_m, fabs(sil_plant_plastic_m(pl) - w0));
    }
}

static void test_load_in_the_force_balance(void)
{
    P.load_n = 30.0;
    /* m v' = u - f - load: at rest, z = 0.1 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0 - 10.0 - 30.0, sil_net_force_n(&P, 0.0, 0.1, 0.0, 50.0));
    P.load_n = -30.0;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0 - 10.0 + 30.0, sil_net_force_n(&P, 0.0, 0.1, 0.0, 50.0));
    /* with the ripple: both terms */
    P.ripple_n = 5.0;
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_N, 50.0 - 10.0 - 5.0 + 30.0,
                              sil_net_force_n(&P, 0.25 * P.ripple_period_m, 0.1, 0.0, 50.0));
}

/* A load beyond break-away: u = load holds the mass exactly (friction need
 * not act); u = 0 lets it break away and slide in the load's direction. */
static void test_load_above_breakaway(void)
{
    sil_plant_t pl;
    double max_z = 0.0;
    double dw = 0.0;
    P.load_n = 300.0;
    run_from_rest(&pl, 300.0, 2000, 1e-3, &max_z, &dw);
    TEST_ASSERT_TRUE(pl.s.x_m == 0.0 && pl.s.v_m_per_s == 0.0 && pl.s.z_m == 0.0);
    P.load_n = 250.0;
    run_from_rest(&pl, 0.0, 1000, 1e-3, &max_z, &dw);
    printf("load 250 N, u = 0: after 1 s x = %.4f m, v = %.4f m/s, slip %.4f m\n", pl.s.x_m,
           pl.s.v_m_per_s, dw);
    TEST_ASSERT_TRUE(pl.s.x_m < -1.0);
    TEST_ASSERT_TRUE(pl.s.v_m_per_s < -1.0);
    TEST_ASSERT_TRUE(dw > 1.0);   /* it slides: plastic motion */
    /* and mirrored */
    const sil_plant_state_t down = pl.s;
    P.load_n = -250.0;
    run_from_rest(&pl, 0.0, 1000, 1e-3, &max_z, &dw);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, -down.x_m, pl.s.x_m);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, -down.v_m_per_s, pl.s.v_m_per_s);
}

/* A load below break-away stays on the bristles: from rest, 20 N (a step)
 * deflects them in pure pre-sliding (w = x - z never changes) and the mass
 * settles at z = x = -load/sigma0; a load above the Coulomb level, 150 N,
 * is held at rest at z = -1.5 m (the static level f_M = 200 N is not
 * reached).  (A step of 100-199 N from rest is not held: its overshoot
 * takes |z| past z_ba at a velocity where f_ss has dropped to f_m.) */
static void test_load_below_breakaway_stays_presliding(void)
{
    sil_plant_t pl;
    double max_z = 0.0;
    double dw = 0.0;
    P.load_n = 20.0;
    run_from_rest(&pl, 0.0, 30000, 1e-3, &max_z, &dw);
    const double zba_min = P.k_ba * P.fc_n / P.sigma0_n_per_m;  /* smallest |z_ba| */
    TEST_ASSERT_TRUE_MESSAGE(max_z < zba_min, "left pre-sliding: test setup wrong");
    TEST_ASSERT_DOUBLE_WITHIN(TOL_PLASTIC_M, 0.0, dw);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_SETTLED_M, -0.2, pl.s.x_m);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_SETTLED_M, -0.2, pl.s.z_m);
    TEST_ASSERT_TRUE(pl.s.x_m < 0.0);   /* toward -x */

    P.load_n = 150.0;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const sil_plant_state_t held = { -1.5, 0.0, -1.5, 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &held));
    for (int i = 0; i < 10000; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 0.0, 1e-3));
    }
    TEST_ASSERT_EQUAL_MEMORY(&held, &pl.s, sizeof(held));
}

/* ---- the end stops -------------------------------------------------------------- */

/* Push into the upper stop, hold there, pull back into the lower one. */
static void test_end_stops_hit_hold_and_release(void)
{
    P.travel_m = 0.05;
    const double h = 1e-4;
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    double x_max = -INFINITY;
    double t_hit = NAN;
    double z_hit = NAN;
    for (int i = 0; i < 20000; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 300.0, h));
        x_max = fmax(x_max, pl.s.x_m);
        if (pl.end_stop_hits > 0u && isnan(t_hit)) {
            t_hit = pl.t_s;
            z_hit = pl.s.z_m;
            TEST_ASSERT_TRUE(pl.s.v_m_per_s == 0.0);   /* inelastic */
        }
    }
    /* one hit, x never past the stop, and 2 s later still on it, at rest,
     * the bristles as they were at the hit */
    TEST_ASSERT_EQUAL_UINT64(1u, pl.end_stop_hits);
    TEST_ASSERT_TRUE(t_hit > 0.0 && t_hit < 0.2);
    TEST_ASSERT_TRUE(pl.first_hit_t_s == t_hit);
    TEST_ASSERT_TRUE(x_max == 0.05);
    TEST_ASSERT_TRUE(pl.s.x_m == 0.05);
    TEST_ASSERT_TRUE(pl.s.v_m_per_s == 0.0);
    TEST_ASSERT_TRUE(pl.s.z_m == z_hit);
    TEST_ASSERT_EQUAL_INT(1, pl.contact);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 2.0, pl.t_s);

    /* the boundary: a net force at v = 0 (u - sigma0 z) 1 N outward holds it,
     * 1 N inward moves it off the stop */
    const double f_spring = P.sigma0_n_per_m * pl.s.z_m;
    const sil_plant_state_t on_stop = pl.s;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, f_spring + 1.0, h));
    TEST_ASSERT_EQUAL_MEMORY(&on_stop, &pl.s, sizeof(on_stop));
    TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, f_spring - 1.0, h));
    TEST_ASSERT_TRUE(pl.s.x_m < 0.05 && pl.s.v_m_per_s < 0.0);
    TEST_ASSERT_EQUAL_INT(0, pl.contact);
    TEST_ASSERT_EQUAL_UINT64(1u, pl.end_stop_hits);

    /* pull back: off the upper stop, across, onto the lower one: a second hit */
    double x_min = INFINITY;
    for (int i = 0; i < 40000; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, -300.0, h));
        x_min = fmin(x_min, pl.s.x_m);
        TEST_ASSERT_TRUE(pl.s.x_m <= 0.05);
    }
    TEST_ASSERT_EQUAL_UINT64(2u, pl.end_stop_hits);
    TEST_ASSERT_TRUE(x_min == -0.05);
    TEST_ASSERT_TRUE(pl.s.x_m == -0.05 && pl.s.v_m_per_s == 0.0);
    TEST_ASSERT_EQUAL_INT(-1, pl.contact);
    TEST_ASSERT_TRUE(pl.first_hit_t_s == t_hit);
}

/* No stops (travel 0): the same push goes straight through; a restart
 * (sil_plant_start) centres the stops on the new start position. */
static void test_end_stops_off_and_centred_on_the_start(void)
{
    sil_plant_t pl;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    for (int i = 0; i < 5000; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 300.0, 1e-4));
    }
    TEST_ASSERT_TRUE(pl.s.x_m > 0.1);
    TEST_ASSERT_EQUAL_UINT64(0u, pl.end_stop_hits);
    TEST_ASSERT_EQUAL_INT(0, pl.contact);

    P.travel_m = 0.05;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    const sil_plant_state_t s0 = { 1.0, 0.0, 0.0, 0.0 };
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_start(&pl, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_plant_start(&pl, &s0));
    TEST_ASSERT_TRUE(pl.x0_m == 1.0 && pl.t_s == 0.0);
    for (int i = 0; i < 5000; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, -300.0, 1e-4));
    }
    TEST_ASSERT_EQUAL_UINT64(1u, pl.end_stop_hits);
    TEST_ASSERT_TRUE(pl.s.x_m == 1.0 - 0.05);
    /* a state put beyond a stop is brought onto it at the next step, a hit */
    const sil_plant_state_t beyond = { 2.0, 0.0, 0.0, 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &beyond));
    TEST_ASSERT_EQUAL_INT(0, pl.contact);
    TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, 0.0, 1e-4));
    TEST_ASSERT_TRUE(pl.s.x_m == 1.0 + 0.05 && pl.s.v_m_per_s == 0.0);
    TEST_ASSERT_EQUAL_UINT64(2u, pl.end_stop_hits);
}

/* ---- the plant against the model's equations, computed plainly ------------
 *
 * The plant computes eq. (7)'s sine with a polynomial (sil_plant_sinpi),
 * multiplies by reciprocals, and takes shorter paths through the RK4 step
 * where eq. (3) is simpler (elastic, or blending beyond the Stribeck dip).
 * Here are eqs. (2)-(4), (6)-(8), (23), (24), with the Stribeck exponent,
 * the ripple and the load, computed as they are written (divisions, libm's
 * sin and exp), and the classic RK4 step on them.  The plant must agree
 * with them to within a few units of rounding of each quantity's scale. */

static double ref_zss(const sil_plant_params_t *p, double v)   /* eqs. (4), (23) */
{
    if (v == 0.0) {
        return p->fs_n / p->sigma0_n_per_m;
    }
    const double x = pow(fabs(v / p->vs_m_per_s), p->delta);
    const double fss = p->fc_n + (p->fs_n - p->fc_n) * exp(-x);
    return (v > 0.0 ? fss : -fss) / p->sigma0_n_per_m;
}

static double ref_alpha(const sil_plant_params_t *p, double z, double v)   /* eqs. (6)-(7) */
{
    if (!((z > 0.0 && v > 0.0) || (z < 0.0 && v < 0.0))) {
        return 0.0;
    }
    const double zss = fabs(ref_zss(p, v));
    const double zba = p->k_ba * zss;   /* eq. (24) */
    const double az = fabs(z);
    if (az <= zba) {
        return 0.0;
    }
    if (az >= zss) {
        return 1.0;
    }
    return 0.5 * sin(PI * (az - 0.5 * (zss + zba)) / (zss - zba)) + 0.5;
}

static double ref_zdot(const sil_plant_params_t *p, double z, double v)   /* eq. (3) */
{
    return v * (1.0 - ref_alpha(p, z, v) * z / ref_zss(p, v));
}

/* (x', v', z', work') of eqs. (2), (3), (8) with F_r and F_l */
static sil_plant_state_t ref_rhs(const sil_plant_params_t *p, const sil_plant_state_t *s, double u)
{
    const double zd = ref_zdot(p, s->z_m, s->v_m_per_s);
    const double f = p->sigma0_n_per_m * s->z_m + p->sigma1_ns_per_m * zd +
                     p->sigma2_ns_per_m * s->v_m_per_s;
    const double fr = p->ripple_n * sin(2.0 * PI * s->x_m / p->ripple_period_m);
    const sil_plant_state_t d = { s->v_m_per_s, (u - f - fr - p->load_n) / p->mass_kg, zd,
                                  f * s->v_m_per_s };
    return d;
}

static sil_plant_state_t add_scaled(const sil_plant_state_t *s, double k, const sil_plant_state_t *d)
{
    const sil_plant_state_t r = { s->x_m + k * d->x_m, s->v_m_per_s + k * d->v_m_per_s,
                                  s->z_m + k * d->z_m, s->work_j + k * d->work_j };
    return r;
}

/* The scale of each derivative: the sum of the magnitudes of its terms. */
static sil_plant_state_t ref_rhs_scale(const sil_plant_params_t *p, const sil_plant_state_t *s,
                                       double u)
{
    const double zss = fabs(ref_zss(p, s->v_m_per_s));
    const double zd = fabs(s->v_m_per_s) * (1.0 + fabs(s->z_m) / zss);
    const double f = p->sigma0_n_per_m * fabs(s->z_m) + p->sigma1_ns_per_m * zd +
                     p->sigma2_ns_per_m * fabs(s->v_m_per_s);
    const sil_plant_state_t d = { fabs(s->v_m_per_s),
                                  (fabs(u) + f + p->ripple_n + fabs(p->load_n)) / p->mass_kg, zd,
                                  f * fabs(s->v_m_per_s) };
    return d;
}

/* The classic RK4 step of ref_rhs; *scale gets each component's scale,
 * |s0| + h (the derivatives' scales at the four stages). */
static sil_plant_state_t ref_rk4(const sil_plant_params_t *p, const sil_plant_state_t *s0, double u,
                                 double h, sil_plant_state_t *scale)
{
    const sil_plant_state_t k1 = ref_rhs(p, s0, u);
    const sil_plant_state_t s1 = add_scaled(s0, 0.5 * h, &k1);
    const sil_plant_state_t k2 = ref_rhs(p, &s1, u);
    const sil_plant_state_t s2 = add_scaled(s0, 0.5 * h, &k2);
    const sil_plant_state_t k3 = ref_rhs(p, &s2, u);
    const sil_plant_state_t s3 = add_scaled(s0, h, &k3);
    const sil_plant_state_t k4 = ref_rhs(p, &s3, u);
    const double w = h / 6.0;
    if (scale != NULL) {
        const sil_plant_state_t *st[4] = { s0, &s1, &s2, &s3 };
        sil_plant_state_t a = { fabs(s0->x_m), fabs(s0->v_m_per_s), fabs(s0->z_m), fabs(s0->work_j) };
        for (int i = 0; i < 4; i++) {
            const sil_plant_state_t sc = ref_rhs_scale(p, st[i], u);
            a = add_scaled(&a, h, &sc);
        }
        *scale = a;
    }
    const sil_plant_state_t r = {
        s0->x_m + w * (k1.x_m + 2.0 * k2.x_m + 2.0 * k3.x_m + k4.x_m),
        s0->v_m_per_s + w * (k1.v_m_per_s + 2.0 * k2.v_m_per_s + 2.0 * k3.v_m_per_s + k4.v_m_per_s),
        s0->z_m + w * (k1.z_m + 2.0 * k2.z_m + 2.0 * k3.z_m + k4.z_m),
        s0->work_j + w * (k1.work_j + 2.0 * k2.work_j + 2.0 * k3.work_j + k4.work_j)};
    return r;
}

#define DBL_ULP 2.220446049250313e-16   /* 2^-52, one unit in the last place at 1 */
/* the plant against the plain equations, in units of rounding of the scale */
#define TOL_RHS_ULPS  4.0   /* each derivative (measured: 1.44) */
#define TOL_STEP_ULPS 4.0   /* each component of one RK4 step (measured: 0.95) */
/* sil_plant_sinpi against libm's sin(pi u) (measured: 4 ulp, 4.44e-16, near
 * |u| = 0.47 where sin(pi u) is just below 1 and its ulp 1.1e-16) */
#define TOL_SINPI_ULPS 4.0
#define TOL_SINPI_ABS  5e-16

/* |a - b| / (DBL_ULP scale), the larger of it and worst */
static double ulps_worse(double worst, double a, double b, double scale)
{
    const double e = (scale > 0.0) ? fabs(a - b) / (DBL_ULP * scale) : ((a == b) ? 0.0 : (double)INFINITY);
    return (e > worst || isnan(e)) ? e : worst;
}

/* sin(pi u) accurately from libm: sin(a) + cos(a) e, with a = fl(pi u) and
 * e = pi u - a from pi in two parts (the error of pi u's rounding). */
static double ref_sinpi(double u)
{
    static const double PI_HI = 3.141592653589793116;   /* fl(pi) */
    static const double PI_LO = 1.2246467991473532e-16; /* pi - fl(pi) */
    const double a = PI_HI * u;
    const double e = fma(PI_HI, u, -a) + PI_LO * u;
    return sin(a) + cos(a) * e;
}

/* sil_plant_sinpi against libm over a dense grid of [-1/2, 1/2] (2 000 001
 * points, the ends and 0 included): within TOL_SINPI_ULPS units in the last
 * place of sin(pi u) and within TOL_SINPI_ABS (so alpha = 1/2 + sin / 2 of
 * eq. (7) within 2.2e-16); odd; 0, +-1 at 0, +-1/2. */
static void test_sinpi_within_4_ulp_of_libm_on_a_dense_grid(void)
{
    const int n = 1000000;
    double worst_ulps = 0.0;
    double worst_abs = 0.0;
    for (int i = -n; i <= n; i++) {
        const double u = 0.5 * (double)i / (double)n;
        const double ref = ref_sinpi(u);
        const double got = sil_plant_sinpi(u);
        const double ulp = (ref == 0.0) ? DBL_MIN : nextafter(fabs(ref), INFINITY) - fabs(ref);
        const double e_ulps = fabs(got - ref) / ulp;
        if (e_ulps > worst_ulps) {
            worst_ulps = e_ulps;
        }
        if (fabs(got - ref) > worst_abs) {
            worst_abs = fabs(got - ref);
        }
        TEST_ASSERT_TRUE(sil_plant_sinpi(-u) == -got);
    }
    printf("sil_plant_sinpi vs libm on [-1/2, 1/2]: max %.3g ulp, max |error| %.3g\n", worst_ulps,
           worst_abs);
    TEST_ASSERT_TRUE(worst_ulps <= TOL_SINPI_ULPS);
    TEST_ASSERT_TRUE(worst_abs <= TOL_SINPI_ABS);
    TEST_ASSERT_TRUE(sil_plant_sinpi(0.0) == 0.0);
    TEST_ASSERT_DOUBLE_WITHIN(2.0 * DBL_ULP, 1.0, sil_plant_sinpi(0.5));
    TEST_ASSERT_DOUBLE_WITHIN(2.0 * DBL_ULP, -1.0, sil_plant_sinpi(-0.5));
}

/* Parameter sets for the comparisons: the paper's; a Stribeck exponent,
 * ripple and load; untidy f_m / sigma0 and k_ba with a wide dip; and
 * end stops (the plant clamps after the step: the states stay inside). */
static void comparison_sets(sil_plant_params_t sets[4])
{
    sil_plant_params_default(&sets[0]);
    sets[1] = sets[0];
    sets[1].delta = 1.5;
    sets[1].ripple_n = 5.0;
    sets[1].load_n = 20.0;
    sets[2] = sets[0];
    sets[2].fc_n = 37.3;
    sets[2].fs_n = 123.4;
    sets[2].sigma0_n_per_m = 98.7;
    sets[2].vs_m_per_s = 0.013;
    sets[2].k_ba = 0.31;
    sets[2].load_n = -7.5;
    sets[3] = sets[0];
    sets[3].delta = 3.0;
    sets[3].travel_m = 10.0;
}

#define RANDOM_STATES 20000
#define RANDOM_SEED 20261223u

/* A random state of every regime: z and v of either sign or 0, |v| from
 * 1e-6 (deep in the Stribeck dip) to 10 m/s (far beyond it), |z| up to
 * 1.2 |z_ss(0)| (elastic, blending, fully sliding); u in +-1000 N. */
static sil_plant_state_t random_state(sil_rng_t *r, const sil_plant_params_t *p, int i, double *u)
{
    const double zss_max_m = p->fs_n / p->sigma0_n_per_m;
    const double sz = (sil_rng_uniform(r) < 0.5) ? -1.0 : 1.0;
    const double sv = (sil_rng_uniform(r) < 0.5) ? -1.0 : 1.0;
    const double v = (i % 50 == 0) ? 0.0 : sv * pow(10.0, -6.0 + 7.0 * sil_rng_uniform(r));
    const double z = (i % 50 == 1) ? 0.0 : sz * 1.2 * zss_max_m * sil_rng_uniform(r);
    *u = 2000.0 * (sil_rng_uniform(r) - 0.5);
    const sil_plant_state_t s0 = {sil_rng_uniform(r), v, z, 10.0 * sil_rng_uniform(r)};
    return s0;
}

/* The regimes of ref_alpha at s: 0 opposite signs or a zero, 1 elastic,
 * 2 blending, 3 fully sliding; +4 inside the Stribeck dip. */
static int regime_of(const sil_plant_params_t *p, const sil_plant_state_t *s)
{
    const double z = s->z_m;
    const double v = s->v_m_per_s;
    const int dip = (pow(fabs(v / p->vs_m_per_s), p->delta) < 746.0) ? 4 : 0;
    if (!((z > 0.0 && v > 0.0) || (z < 0.0 && v < 0.0))) {
        return dip;
    }
    const double zss = fabs(ref_zss(p, v));
    const double az = fabs(z);
    return dip + ((az <= p->k_ba * zss) ? 1 : (az >= zss) ? 3 : 2);
}

/* sil_alpha, sil_zdot and sil_plant_rhs against the plain equations, at
 * 80 000 random states of every regime (each of the 8 seen often) and four
 * parameter sets: each derivative within TOL_RHS_ULPS of its scale, alpha
 * within TOL_RHS_ULPS of 1. */
static void test_rhs_agrees_with_the_plain_equations_in_every_regime(void)
{
    sil_plant_params_t sets[4];
    comparison_sets(sets);
    sil_rng_t r;
    sil_rng_seed(&r, RANDOM_SEED);
    double worst = 0.0;
    long seen[8] = {0};
    for (size_t k = 0; k < 4u; k++) {
        const sil_plant_params_t *p = &sets[k];
        for (int i = 0; i < RANDOM_STATES; i++) {
            double u = 0.0;
            const sil_plant_state_t s = random_state(&r, p, i, &u);
            seen[regime_of(p, &s)]++;
            const sil_plant_state_t want = ref_rhs(p, &s, u);
            const sil_plant_state_t sc = ref_rhs_scale(p, &s, u);
            const sil_plant_state_t got = sil_plant_rhs(p, &s, u);
            worst = ulps_worse(worst, got.x_m, want.x_m, sc.x_m);
            worst = ulps_worse(worst, got.v_m_per_s, want.v_m_per_s, sc.v_m_per_s);
            worst = ulps_worse(worst, got.z_m, want.z_m, sc.z_m);
            worst = ulps_worse(worst, got.work_j, want.work_j, sc.work_j);
            worst = ulps_worse(worst, sil_zdot(p, s.z_m, s.v_m_per_s), want.z_m, sc.z_m);
            worst = ulps_worse(worst, sil_alpha(p, s.z_m, s.v_m_per_s),
                               ref_alpha(p, s.z_m, s.v_m_per_s), 1.0);
        }
    }
    printf("sil_plant_rhs vs the plain equations: max %.3g ulp of the scale\n", worst);
    TEST_ASSERT_TRUE(worst <= TOL_RHS_ULPS);
    for (int g = 0; g < 8; g++) {
        TEST_ASSERT_TRUE_MESSAGE(seen[g] > 500, "a regime is not covered");
    }
}

/* One step from each of the random states: the plant's RK4 step (on the
 * blend, elastic or general path) against the classic RK4 step of the
 * plain equations, each component within TOL_STEP_ULPS of its scale. */
static void test_step_agrees_with_rk4_of_the_plain_equations_in_every_regime(void)
{
    sil_plant_params_t sets[4];
    comparison_sets(sets);
    sil_rng_t r;
    sil_rng_seed(&r, RANDOM_SEED);
    const double h = 1e-4;
    double worst = 0.0;
    for (size_t k = 0; k < 4u; k++) {
        const sil_plant_params_t *p = &sets[k];
        for (int i = 0; i < RANDOM_STATES; i++) {
            double u = 0.0;
            const sil_plant_state_t s0 = random_state(&r, p, i, &u);
            sil_plant_state_t sc;
            const sil_plant_state_t want = ref_rk4(p, &s0, u, h, &sc);
            sil_plant_t pl;
            TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, p));
            TEST_ASSERT_EQUAL_INT(0, sil_plant_set_state(&pl, &s0));
            TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, u, h));
            TEST_ASSERT_EQUAL_INT(0, pl.contact);
            worst = ulps_worse(worst, pl.s.x_m, want.x_m, sc.x_m);
            worst = ulps_worse(worst, pl.s.v_m_per_s, want.v_m_per_s, sc.v_m_per_s);
            worst = ulps_worse(worst, pl.s.z_m, want.z_m, sc.z_m);
            worst = ulps_worse(worst, pl.s.work_j, want.work_j, sc.work_j);
        }
    }
    printf("sil_plant_rk4_step vs RK4 of the plain equations: max %.3g ulp of the scale\n", worst);
    TEST_ASSERT_TRUE(worst <= TOL_STEP_ULPS);
}

/* The paper's plant driven both ways through every regime for 4 s
 * (40 000 steps of 1e-4 s), against RK4 of the plain equations from the
 * same start: the trajectories stay within TOL_TRAJ of each other
 * (relative to the largest |x|, |v|, |z| of the run), and sil_plant_rk4_steps
 * is n calls of sil_plant_rk4_step to the bit. */
#define TOL_TRAJ 1e-14   /* measured: 2e-16 */
static void test_trajectory_agrees_with_rk4_of_the_plain_equations(void)
{
    sil_plant_t pl;
    sil_plant_t pl_n;
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl, &P));
    TEST_ASSERT_EQUAL_INT(0, sil_plant_init(&pl_n, &P));
    sil_plant_state_t ref = pl.s;
    const double h = 1e-4;
    double dx = 0.0;
    double dv = 0.0;
    double dz = 0.0;
    double mx = 0.0;
    double mv = 0.0;
    double mz = 0.0;
    for (int i = 0; i < 4000; i++) {
        const double u = 300.0 * sin(2.0 * (double)i * 1e-3);   /* slides both ways */
        for (int j = 0; j < 10; j++) {
            ref = ref_rk4(&P, &ref, u, h, NULL);
            TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_step(&pl, u, h));
        }
        TEST_ASSERT_EQUAL_INT(0, sil_plant_rk4_steps(&pl_n, u, h, 10u));
        TEST_ASSERT_EQUAL_MEMORY(&pl.s, &pl_n.s, sizeof(pl.s));
        TEST_ASSERT_TRUE(pl.t_s == pl_n.t_s);
        dx = fmax(dx, fabs(pl.s.x_m - ref.x_m));
        dv = fmax(dv, fabs(pl.s.v_m_per_s - ref.v_m_per_s));
        dz = fmax(dz, fabs(pl.s.z_m - ref.z_m));
        mx = fmax(mx, fabs(ref.x_m));
        mv = fmax(mv, fabs(ref.v_m_per_s));
        mz = fmax(mz, fabs(ref.z_m));
    }
    printf("paper plant, 4 s both ways: max |dx| %.3g m, |dv| %.3g m/s, |dz| %.3g m\n", dx, dv, dz);
    TEST_ASSERT_TRUE(fabs(pl.s.x_m) > 1.0);   /* it did slide */
    TEST_ASSERT_TRUE(dx <= TOL_TRAJ * mx && dv <= TOL_TRAJ * mv && dz <= TOL_TRAJ * mz);
}

/* ---- an end-stop hit fails a SIL run ----------------------------------------- */

/* The paper's sine moves x = 1 - cos(10 t) in [0, 2]: a stop at +-0.5 m is
 * hit at t = pi/30 s.  The run ends, fails with the reason and exit status 3,
 * and summary.json counts the hits. */
static void test_end_stop_hit_fails_the_run(void)
{
    static sil_run_config_t rc;
    static sil_run_result_t res;
    static char err[512];
    sil_scenario_t sc;
    memset(&sc, 0, sizeof(sc));
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine", &sc, err, sizeof(err)));
    sil_run_config_default(&rc);
    sil_run_config_paper(&rc);
    rc.duration_s = 0.5;
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_run(&rc, &sc, NULL, &res, err, sizeof(err)));
    TEST_ASSERT_EQUAL_UINT64(0u, res.end_stop_hits);
    TEST_ASSERT_TRUE(isnan(res.first_end_stop_t_s));

    rc.world.plant.travel_m = 0.5;
    TEST_ASSERT_EQUAL_INT(3, (int)SIL_ERR_FAULT);   /* epac-sil's exit status */
    TEST_ASSERT_EQUAL_INT(SIL_ERR_FAULT, sil_run(&rc, &sc, NULL, &res, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(SIL_ERR_FAULT, res.status);
    TEST_ASSERT_NOT_NULL(strstr(res.reason, "end stop hit"));
    TEST_ASSERT_NOT_NULL(strstr(err, "end stop hit"));
    TEST_ASSERT_TRUE(res.end_stop_hits >= 1u);
    TEST_ASSERT_DOUBLE_WITHIN(2e-3, 3.14159265358979323846 / 30.0, res.first_end_stop_t_s);
    TEST_ASSERT_EQUAL_UINT64(500u, res.ticks);   /* the run ran to its end */
    TEST_ASSERT_TRUE(res.x_final_m <= 0.5 && res.x_final_m >= -0.5);

    FILE *f = tmpfile();
    TEST_ASSERT_NOT_NULL(f);
    const sil_summary_t sum = {"sine", &rc, 0u, &res, NULL};
    TEST_ASSERT_EQUAL_INT(0, sil_summary_write(f, &sum));
    static char text[1 << 16];
    rewind(f);
    const size_t n = fread(text, 1, sizeof(text) - 1u, f);
    text[n] = '\0';
    fclose(f);
    char want[96];
    snprintf(want, sizeof(want), "\"plant\": {\n    \"end_stop_hits\": %llu,",
             (unsigned long long)res.end_stop_hits);
    TEST_ASSERT_NOT_NULL(strstr(text, want));
    TEST_ASSERT_NOT_NULL(strstr(text, "\"status\": \"fault\""));
    TEST_ASSERT_NOT_NULL(strstr(text, "\"plant.travel\": 0.5"));
    sil_scenario_free(&sc);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_defaults_are_table1);
    RUN_TEST(test_validate_rejects_each_bad_field);
    RUN_TEST(test_fss_hand_values);
    RUN_TEST(test_zss_hand_values_limit_and_sign);
    RUN_TEST(test_zba_is_kba_times_zss);
    RUN_TEST(test_alpha_zero_cases);
    RUN_TEST(test_alpha_edges_and_midpoint);
    RUN_TEST(test_alpha_continuous_and_monotone);
    RUN_TEST(test_zdot_presliding_equals_v_exactly);
    RUN_TEST(test_zdot_and_friction_sliding_values);
    RUN_TEST(test_init_set_state_and_bad_steps);
    RUN_TEST(test_at_rest_with_no_force_stays_at_rest);
    RUN_TEST(test_constant_velocity_friction_settles_to_fss);
    RUN_TEST(test_no_creep_below_breakaway);
    RUN_TEST(test_drift_above_breakaway);
    RUN_TEST(test_friction_is_passive_over_closed_cycles);
    RUN_TEST(test_rk4_fourth_order_convergence);
    RUN_TEST(test_fss_stribeck_exponent_hand_values);
    RUN_TEST(test_delta_two_is_the_paper_curve_bit_for_bit);
    RUN_TEST(test_ripple_force_balance_at_positions);
    RUN_TEST(test_ripple_at_constant_velocity_has_the_ripple_period);
    RUN_TEST(test_load_in_the_force_balance);
    RUN_TEST(test_load_above_breakaway);
    RUN_TEST(test_load_below_breakaway_stays_presliding);
    RUN_TEST(test_end_stops_hit_hold_and_release);
    RUN_TEST(test_end_stops_off_and_centred_on_the_start);
    RUN_TEST(test_sinpi_within_4_ulp_of_libm_on_a_dense_grid);
    RUN_TEST(test_rhs_agrees_with_the_plain_equations_in_every_regime);
    RUN_TEST(test_step_agrees_with_rk4_of_the_plain_equations_in_every_regime);
    RUN_TEST(test_trajectory_agrees_with_rk4_of_the_plain_equations);
    RUN_TEST(test_end_stop_hit_fails_the_run);
    return UNITY_END();
}
