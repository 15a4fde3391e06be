/*
 * test_mc.c - the Monte Carlo module (sil/sil_mc.c): draws (deterministic per
 * (seed, index), inside the spread, centred), the drawn plant, bad settings,
 * a run equal to the SIL loop of epac-sil --bus none, and the CI subset of
 * the robust mode's Monte Carlo: 50 plants within ±30 % (seed 1, plants 0-49, the
 * paper's sine, encoder 1e-6 m with 1e-3 m/s noise) where the robust mode
 * keeps every estimate inside its physical bounds, never faults or
 * diverges, and tracks within SUBSET_RMS_MAX_M_PER_S in every run.
 *
 * Margins: over the 1000 plants of `tools/mc-robust` (docs/robust-mode.md, "The robust
 * mode") the robust RMS was at most 0.0059 m/s and its p95 0.0032 m/s (over
 * these 50: 0.0042 and 0.0032); the bounds below are 1.7x and 1.6x the
 * 1000-plant figures.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "unity.h"
#include "sil_mc.h"
#include "sil_run.h"

#define SUBSET_RUNS 50u
#define SUBSET_RMS_MAX_M_PER_S 0.01
#define SUBSET_P95_MAX_M_PER_S 0.005
#define PAPER_SUBSET_RUNS 10u

void test_draws_deterministic_inside_the_spread_centred(void);
void test_plant_of_a_draw(void);
void test_bad_settings_are_refused(void);
void test_run_equals_the_sil_loop(void);
void test_robust_subset_stays_in_bounds_and_tracks(void);
void test_robust_beats_the_paper_mode_on_the_same_plants(void);

static sil_mc_config_t mc;
static epac_config_f32_t fw;
static sil_scenario_t sc;
static char err[256];

void setUp(void)
{
    sil_mc_config_default(&mc);
    epac_config_default_f32(&fw);
    fw.force_max_n = 0.0f;      /* the paper's idealised drive, as epac-mc's */
    fw.v_max_m_per_s = 0.0f;
    memset(&sc, 0, sizeof(sc));
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_scenario_parse("sine", &sc, err, sizeof(err)), err);
    err[0] = '\0';
}

void tearDown(void)
{
    sil_scenario_free(&sc);
}

void test_draws_deterministic_inside_the_spread_centred(void)
{
    double sum[SIL_MC_NPARAM] = {0};
    double lo = 2.0;
    double hi = 0.0;
    for (uint64_t i = 0; i < 2000u; i++) {
        sil_mc_draw_t a;
        sil_mc_draw_t b;
        sil_mc_draw(7u, i, 0.3, &a);
        sil_mc_draw(7u, i, 0.3, &b);
        TEST_ASSERT_EQUAL_MEMORY(&a, &b, sizeof(a));
        for (int k = 0; k < SIL_MC_NPARAM; k++) {
            TEST_ASSERT_TRUE(a.factor[k] >= 0.7 && a.factor[k] <= 1.3);
            sum[k] += a.factor[k];
            lo = fmin(lo, a.factor[k]);
            hi = fmax(hi, a.factor[k]);
        }
    }
    /* uniform on [0.7, 1.3]: mean 1 with a standard error of 0.17/sqrt(2000)
     * = 0.004, and the ends are reached */
    for (int k = 0; k < SIL_MC_NPARAM; k++) {
        TEST_ASSERT_DOUBLE_WITHIN(0.02, 1.0, sum[k] / 2000.0);
    }
    TEST_ASSERT_TRUE(lo < 0.702 && hi > 1.298);
    /* another seed, another index: other draws; noise seeds per index differ */
    sil_mc_draw_t a;
    sil_mc_draw_t b;
    sil_mc_draw(7u, 3u, 0.3, &a);
    sil_mc_draw(8u, 3u, 0.3, &b);
    TEST_ASSERT_TRUE(memcmp(&a, &b, sizeof(a)) != 0);
    TEST_ASSERT_TRUE(sil_mc_sensor_seed(7u, 3u) != sil_mc_sensor_seed(7u, 4u));
    TEST_ASSERT_TRUE(sil_mc_sensor_seed(7u, 3u) == sil_mc_sensor_seed(7u, 3u));
    /* spread 0: the base plant itself */
    sil_mc_draw(7u, 3u, 0.0, &a);
    for (int k = 0; k < SIL_MC_NPARAM; k++) {
        TEST_ASSERT_DOUBLE_WITHIN(0.0, 1.0, a.factor[k]);
    }
}

void test_plant_of_a_draw(void)
{
    const sil_mc_draw_t d = {{1.1, 0.8, 1.2, 0.75, 1.3, 0.7}};
    sil_plant_params_t p;
    sil_mc_plant(&mc.base, &d, &p);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 11.0, p.mass_kg);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 80.0, p.sigma0_n_per_m);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 12.0, p.sigma1_ns_per_m);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.3, p.sigma2_ns_per_m);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 65.0, p.fc_n);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 140.0, p.fs_n);
    /* v_s and k_ba are not drawn */
    TEST_ASSERT_DOUBLE_WITHIN(0.0, mc.base.vs_m_per_s, p.vs_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, mc.base.k_ba, p.k_ba);
    /* f_M is kept >= f_m */
    const sil_mc_draw_t e = {{1.0, 1.0, 1.0, 1.0, 4.5, 1.0}};
    sil_mc_plant(&mc.base, &e, &p);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 225.0, p.fs_n);
}

void test_bad_settings_are_refused(void)
{
    sil_mc_result_t r;
    mc.spread = 0.95;
    TEST_ASSERT_EQUAL_INT(-1, sil_mc_run(&mc, &fw, &sc, 0u, &r, err, sizeof(err)));
    TEST_ASSERT_NOT_NULL(strstr(err, "spread"));
    sil_mc_config_default(&mc);
    mc.sensor_noise_m_per_s = -1.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_mc_run(&mc, &fw, &sc, 0u, &r, err, sizeof(err)));
    TEST_ASSERT_NOT_NULL(strstr(err, "noise"));
    sil_mc_config_default(&mc);
    fw.robust.p_min = 0.0f;
    TEST_ASSERT_EQUAL_INT(-1, sil_mc_run(&mc, &fw, &sc, 0u, &r, err, sizeof(err)));
    TEST_ASSERT_NOT_NULL(strstr(err, "rob_pmin"));
}

/* Plant 0 of seed 1 in the robust mode: the Monte Carlo run and sil_run
 * without a bus (the loop of epac-sil --bus none) on the same plant and
 * noise give the same figures, bit for bit. */
void test_run_equals_the_sil_loop(void)
{
    fw.mode = EPAC_MODE_ROBUST;
    fw.robust.vel_avg = 1.0f;
    mc.duration_s = 3.0;
    sil_mc_result_t r;
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_mc_run(&mc, &fw, &sc, 0u, &r, err, sizeof(err)), err);
    sil_run_config_t rc;
    sil_run_config_default(&rc);
    sil_run_config_paper(&rc);   /* the application alone shapes no set-point */
    rc.fw = fw;
    rc.bus_spec = NULL;
    rc.duration_s = 3.0;
    sil_mc_draw_t d;
    sil_mc_draw(mc.seed, 0u, mc.spread, &d);
    sil_mc_plant(&mc.base, &d, &rc.world.plant);
    rc.world.sensor.resolution_m = mc.sensor_res_m;
    rc.world.sensor.noise_std_m_per_s = mc.sensor_noise_m_per_s;
    rc.world.sensor.seed = sil_mc_sensor_seed(mc.seed, 0u);
    sil_run_result_t rr;
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_run(&rc, &sc, NULL, &rr, err, sizeof(err)), err);
    TEST_ASSERT_EQUAL_UINT64(rr.ticks, r.ticks);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, rr.metrics.rms_err_m_per_s, r.rms_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, rr.metrics.max_abs_err_m_per_s, r.max_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, rr.metrics.alpha_final, r.alpha_final);
}

static int cmp_double(const void *a, const void *b)
{
    const double x = *(const double *)a;
    const double y = *(const double *)b;
    return (x > y) - (x < y);
}

void test_robust_subset_stays_in_bounds_and_tracks(void)
{
    fw.mode = EPAC_MODE_ROBUST;
    fw.robust.vel_avg = 1.0f;   /* the encoder's velocity is a period mean */
    double rms[SUBSET_RUNS];
    for (uint64_t i = 0; i < SUBSET_RUNS; i++) {
        sil_mc_result_t r;
        TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_mc_run(&mc, &fw, &sc, i, &r, err, sizeof(err)), err);
        char what[64];
        snprintf(what, sizeof(what), "plant %u", (unsigned)i);
        TEST_ASSERT_EQUAL_UINT64(10000u, r.ticks);
        TEST_ASSERT_TRUE_MESSAGE(r.ticks_out_of_bounds == 0u, what);
        TEST_ASSERT_EQUAL_UINT32_MESSAGE(0u, r.faults, what);
        TEST_ASSERT_FALSE_MESSAGE(r.diverged, what);
        TEST_ASSERT_TRUE_MESSAGE(r.rms_err_m_per_s <= SUBSET_RMS_MAX_M_PER_S, what);
        TEST_ASSERT_TRUE_MESSAGE(r.alpha_min >= 0.0 && r.alpha_max <= 1.0, what);
        for (int k = 0; k < EPAC_ROB_NPAR; k++) {
            TEST_ASSERT_TRUE_MESSAGE(r.theta_final[k] > 0.0, what);
        }
        rms[i] = r.rms_err_m_per_s;
    }
    qsort(rms, SUBSET_RUNS, sizeof(rms[0]), cmp_double);
    const double p95 = rms[(size_t)ceil(0.95 * SUBSET_RUNS) - 1u];
    printf("  robust, %u plants: rms median %.5f p95 %.5f max %.5f m/s\n", SUBSET_RUNS,
           rms[SUBSET_RUNS / 2u - 1u], p95, rms[SUBSET_RUNS - 1u]);
    TEST_ASSERT_TRUE(p95 <= SUBSET_P95_MAX_M_PER_S);
}

/* The "twenty times" on plants that are not the model: over the
 * first 10 plants the robust mode's median RMS is below a twentieth of the
 * paper mode's median, plant by plant on the same draws and noise. */
void test_robust_beats_the_paper_mode_on_the_same_plants(void)
{
    double robust[PAPER_SUBSET_RUNS];
    double paper[PAPER_SUBSET_RUNS];
    for (uint64_t i = 0; i < PAPER_SUBSET_RUNS; i++) {
        sil_mc_result_t r;
        fw.mode = EPAC_MODE_ROBUST;
        fw.robust.vel_avg = 1.0f;
        TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_mc_run(&mc, &fw, &sc, i, &r, err, sizeof(err)), err);
        robust[i] = r.rms_err_m_per_s;
        fw.mode = EPAC_MODE_ADAPTIVE;
        TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_mc_run(&mc, &fw, &sc, i, &r, err, sizeof(err)), err);
        TEST_ASSERT_FALSE(r.diverged);
        paper[i] = r.rms_err_m_per_s;
        TEST_ASSERT_TRUE(robust[i] < paper[i]);
    }
    qsort(robust, PAPER_SUBSET_RUNS, sizeof(double), cmp_double);
    qsort(paper, PAPER_SUBSET_RUNS, sizeof(double), cmp_double);
    const double med_r = robust[PAPER_SUBSET_RUNS / 2u - 1u];
    const double med_p = paper[PAPER_SUBSET_RUNS / 2u - 1u];
    printf("  %u plants: median rms robust %.5f, adaptive %.5f m/s\n", PAPER_SUBSET_RUNS,
           med_r, med_p);
    TEST_ASSERT_TRUE(20.0 * med_r < med_p);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_draws_deterministic_inside_the_spread_centred);
    RUN_TEST(test_plant_of_a_draw);
    RUN_TEST(test_bad_settings_are_refused);
    RUN_TEST(test_run_equals_the_sil_loop);
    RUN_TEST(test_robust_subset_stays_in_bounds_and_tracks);
    RUN_TEST(test_robust_beats_the_paper_mode_on_the_same_plants);
    return UNITY_END();
}
