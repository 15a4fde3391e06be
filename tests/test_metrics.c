/*
 * test_metrics.c - streaming run metrics (sil/sil_metrics.c): window start,
 * edge exclusion (fed from a real square-wave scenario), hand-computed RMS
 * and max, alpha_hat and |u| over the whole run, counts, rejected input.
 */
#include "unity.h"

#include <math.h>
#include <stddef.h>
#include <string.h>

#include "sil_metrics.h"
#include "sil_scenario.h"

#define TOL_STAT  1e-12   /* statistics of exactly known sequences */
#define DT_S      1e-3    /* tick, s */

static sil_metrics_config_t cfg;
static sil_metrics_t m;
static sil_metrics_result_t r;

void setUp(void)
{
    sil_metrics_config_default(&cfg);
    memset(&m, 0, sizeof(m));
    memset(&r, 0, sizeof(r));
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_init(&m, &cfg, NULL));
}

void tearDown(void)
{
}

static sil_metrics_sample_t sample(double t, double err_v, double err_z)
{
    sil_metrics_sample_t s;
    s.t_s = t;
    s.vd_m_per_s = 1.0;
    s.v_m_per_s = 1.0 + err_v;
    s.zhat_m = 0.2;
    s.z_m = 0.2 + err_z;
    s.alpha_hat = 0.0;
    s.u_n = 0.0;
    s.time_since_edge_s = INFINITY;
    return s;
}

static void test_config_defaults_and_validate(void)
{
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 1.0, cfg.t_start_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.2, cfg.exclude_after_edge_s);
    const char *bad = "unset";
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_config_validate(&cfg, &bad));
    TEST_ASSERT_TRUE(bad == NULL);
    cfg.t_start_s = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_init(&m, &cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("t_start_s", bad);
    cfg.t_start_s = 0.0;
    cfg.exclude_after_edge_s = -0.1;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("exclude_after_edge_s", bad);
    cfg.exclude_after_edge_s = INFINITY;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("exclude_after_edge_s", bad);
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_config_validate(NULL, &bad));
    TEST_ASSERT_EQUAL_STRING("cfg", bad);
}

static void test_window_starts_at_t_start(void)
{
    /* huge error before 1 s, alternating 0.3 / -0.4 after: RMS sqrt(0.125) */
    for (int k = 0; k < 3000; k++) {
        const double t = (double)k * DT_S;
        const double e = t < 1.0 ? 100.0 : ((k % 2) == 0 ? 0.3 : -0.4);
        const double ez = t < 1.0 ? 5.0 : 0.01;
        TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &(sil_metrics_sample_t){
            t, 1.0 + e, 1.0, 0.2 + ez, 0.2, 0.0, 0.0, INFINITY }));
    }
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_result(&m, &r));
    TEST_ASSERT_EQUAL_UINT64(3000u, r.n_total);
    TEST_ASSERT_EQUAL_UINT64(2000u, r.n_window);
    TEST_ASSERT_EQUAL_UINT64(0u, r.n_excluded);
    TEST_ASSERT_EQUAL_UINT64(0u, r.n_nonfinite);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, sqrt(0.125), r.rms_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.4, r.max_abs_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.01, r.rms_zerr_m);
}

static void test_edge_exclusion_with_square_scenario(void)
{
    sil_scenario_t sc;
    memset(&sc, 0, sizeof(sc));
    char err[128];
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("square", &sc, err, sizeof(err)));
    /* 5 s at 1 kHz; error 5 m/s for 0.2 s after each edge, 0.01 elsewhere.
     * Edges at 0, 1, 2, 3, 4 s; window from 1 s: edges 1, 2, 3, 4 each
     * exclude 200 ticks, 4000 - 800 = 3200 remain. */
    for (int k = 0; k < 5000; k++) {
        /* ticks half a period off the edges, so no tick sits on a boundary */
        const double t = ((double)k + 0.5) * DT_S;
        double vd = 0.0;
        double vdd = 0.0;
        sil_scenario_eval(&sc, t, &vd, &vdd);
        const double tse = sil_scenario_time_since_edge(&sc, t);
        const double e = tse < 0.2 ? 5.0 : 0.01;
        const sil_metrics_sample_t s = { t, vd + e, vd, 0.0, 0.0, 0.0, 0.0, tse };
        TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &s));
    }
    sil_scenario_free(&sc);
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_result(&m, &r));
    TEST_ASSERT_EQUAL_UINT64(5000u, r.n_total);
    TEST_ASSERT_EQUAL_UINT64(800u, r.n_excluded);
    TEST_ASSERT_EQUAL_UINT64(3200u, r.n_window);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 0.01, r.rms_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 0.01, r.max_abs_err_m_per_s);
}

static void test_zero_exclusion_keeps_everything(void)
{
    cfg.exclude_after_edge_s = 0.0;
    cfg.t_start_s = 0.0;
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_init(&m, &cfg, NULL));
    sil_metrics_sample_t s = sample(0.0, 2.0, 0.0);
    s.time_since_edge_s = 0.0;   /* right on an edge */
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &s));
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_result(&m, &r));
    TEST_ASSERT_EQUAL_UINT64(1u, r.n_window);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 2.0, r.rms_err_m_per_s);
}

static void test_alpha_and_u_over_whole_run(void)
{
    const double alpha[] = { 0.3, -0.2, 0.9, 0.5 };
    const double u[] = { 10.0, -250.0, 40.0, 5.0 };
    const double t[] = { 0.0, 0.5, 1.5, 2.0 };   /* two before t_start */
    for (size_t i = 0; i < 4; i++) {
        sil_metrics_sample_t s = sample(t[i], 0.0, 0.0);
        s.alpha_hat = alpha[i];
        s.u_n = u[i];
        TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &s));
    }
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_result(&m, &r));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, -0.2, r.alpha_min);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.9, r.alpha_max);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.5, r.alpha_final);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 250.0, r.max_abs_u_n);
    TEST_ASSERT_EQUAL_UINT64(2u, r.n_window);
}

static void test_alpha_min_max_start_from_first_sample(void)
{
    /* all alpha_hat positive: min must not stick at an initial 0 */
    for (int k = 0; k < 10; k++) {
        sil_metrics_sample_t s = sample(2.0 + (double)k, 0.0, 0.0);
        s.alpha_hat = 0.5 + 0.01 * (double)k;
        TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &s));
    }
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_result(&m, &r));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.5, r.alpha_min);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.59, r.alpha_max);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.59, r.alpha_final);
}

static void test_empty_window_is_reported(void)
{
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_result(&m, &r));
    TEST_ASSERT_TRUE(isnan(r.rms_err_m_per_s));
    TEST_ASSERT_TRUE(isnan(r.alpha_final));
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &(sil_metrics_sample_t){
        0.5, 1.0, 1.0, 0.0, 0.0, 0.1, 3.0, INFINITY }));
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_result(&m, &r));   /* only before t_start */
    TEST_ASSERT_TRUE(isnan(r.rms_err_m_per_s));
    TEST_ASSERT_TRUE(isnan(r.max_abs_err_m_per_s));
    TEST_ASSERT_TRUE(isnan(r.rms_zerr_m));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.1, r.alpha_final);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 3.0, r.max_abs_u_n);
    TEST_ASSERT_EQUAL_UINT64(1u, r.n_total);
}

static void test_nonfinite_samples_are_rejected_and_flagged(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_metrics_add(&m, &(sil_metrics_sample_t){
        1.5, 1.1, 1.0, 0.0, 0.0, 0.0, 0.0, INFINITY }));
    sil_metrics_sample_t s = sample(1.6, 0.0, 0.0);
    s.v_m_per_s = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_add(&m, &s));
    s = sample(1.7, 0.0, 0.0);
    s.u_n = INFINITY;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_add(&m, &s));
    s = sample(1.8, 0.0, 0.0);
    s.time_since_edge_s = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_add(&m, &s));
    s.time_since_edge_s = -1.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_add(&m, &s));
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_add(&m, NULL));
    TEST_ASSERT_EQUAL_INT(-1, sil_metrics_result(&m, &r));
    TEST_ASSERT_EQUAL_UINT64(5u, r.n_nonfinite);
    TEST_ASSERT_EQUAL_UINT64(1u, r.n_total);
    /* the finite sample still counted, the rejected ones did not pollute it */
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.1, r.rms_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_STAT, 0.0, r.max_abs_u_n);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_config_defaults_and_validate);
    RUN_TEST(test_window_starts_at_t_start);
    RUN_TEST(test_edge_exclusion_with_square_scenario);
    RUN_TEST(test_zero_exclusion_keeps_everything);
    RUN_TEST(test_alpha_and_u_over_whole_run);
    RUN_TEST(test_alpha_min_max_start_from_first_sample);
    RUN_TEST(test_empty_window_is_reported);
    RUN_TEST(test_nonfinite_samples_are_rejected_and_flagged);
    return UNITY_END();
}
