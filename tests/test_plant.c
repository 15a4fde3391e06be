/*
 * test_plant.c - the SIL plant (sil/sil_plant.c) against hand-derived values
 * of eqs. (2)-(7), (23), (24) and against the properties the elastoplastic
 * model is meant to have (docs/model.md): steady sliding friction, exact elastic
 * pre-sliding, no creep below break-away, passivity over a cycle, and
 * fourth-order convergence of the RK4 step.
 */
#include "unity.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>

#include "sil_plant.h"

/* Tolerances, named by what they cover. */
#define TOL_EXACT_N      1e-12  /* closed-form force values, N */
#define TOL_EXACT_M      1e-14  /* closed-form deflections, m */
#define TOL_ALPHA        1e-12  /* closed-form alpha values */
#define TOL_CONT_ALPHA   1e-6   /* alpha 1e-9 m inside either edge */
#define TOL_STEADY_N     1e-6   /* settled friction vs f_ss + sigma2 v, N */
#define TOL_STEADY_M     1e-8   /* settled z vs z_ss, m */
#define TOL_CREEP_M      1e-6   /* x after cycle 50 vs after cycle 5, m */
#define TOL_PLASTIC_M    1e-12  /* drift of w = x - z during pre-sliding, m */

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
    const char *bad = NULL;
    TEST_ASSERT_EQUAL_INT(-1, sil_plant_params_validate(NULL, &bad));
    TEST_ASSERT_EQUAL_STRING("p", bad);
    /* allowed edge values */
    P.sigma2_ns_per_m = 0.0;
    P.fs_n = P.fc_n;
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
    return UNITY_END();
}
