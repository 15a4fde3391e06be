/*
 * test_sensor.c - the SIL velocity sensor (sil/sil_sensor.c), its noise
 * generator (sil/sil_rng.c) and sil_world_measure: ideal pass-through,
 * encoder quantization and differencing, first read after init, noise
 * determinism and statistics, bad input.
 */
#include "unity.h"

#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>

#include "sil_rng.h"
#include "sil_sensor.h"
#include "sil_world.h"

#define TOL_EXACT_V     1e-12   /* velocities computed from exact binary counts, m/s */
#define TOL_NOISE_MEAN  0.005   /* |mean| of 20000 draws of std 0.1: 5 sigma/sqrt(n) = 0.0035 */
#define TOL_NOISE_STD   0.003   /* std of 20000 draws of std 0.1: 3% */
#define N_DRAWS         20000

static sil_sensor_config_t cfg;
static sil_sensor_t sen;

void setUp(void)
{
    sil_sensor_config_default(&cfg);
    memset(&sen, 0, sizeof(sen));
}

void tearDown(void)
{
}

static void test_config_validate(void)
{
    const char *bad = "unset";
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_config_validate(&cfg, &bad));
    TEST_ASSERT_TRUE(bad == NULL);
    cfg.resolution_m = -1e-6;
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("resolution_m", bad);
    cfg.resolution_m = NAN;
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("resolution_m", bad);
    cfg.resolution_m = 1e-6;
    cfg.noise_std_m_per_s = -0.1;
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("noise_std_m_per_s", bad);
    cfg.noise_std_m_per_s = INFINITY;
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_config_validate(&cfg, &bad));
    TEST_ASSERT_EQUAL_STRING("noise_std_m_per_s", bad);
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_config_validate(NULL, &bad));
    TEST_ASSERT_EQUAL_STRING("cfg", bad);
    cfg.noise_std_m_per_s = 0.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_init(&sen, &cfg, NAN, 0.0, &bad));
    TEST_ASSERT_EQUAL_STRING("x0_m", bad);
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_init(&sen, &cfg, 0.0, INFINITY, &bad));
    TEST_ASSERT_EQUAL_STRING("v0_m_per_s", bad);
}

static void test_ideal_returns_plant_velocity(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&sen, &cfg, 0.0, 0.0, NULL));
    TEST_ASSERT_FALSE(sil_sensor_is_encoder(&sen));
    const double vv[] = { 0.0, 1.25, -7.5, 1e-9 };
    for (size_t i = 0; i < sizeof(vv) / sizeof(vv[0]); i++) {
        double v = 0.0;
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 3.0 * (double)i, vv[i], 1e-3, &v));
        TEST_ASSERT_TRUE(v == vv[i]);
    }
    double v = 0.0;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 0.0, 2.0, 0.0, &v)); /* dt = 0 is fine */
    TEST_ASSERT_TRUE(v == 2.0);
}

static void test_encoder_quantizes_and_differences(void)
{
    cfg.resolution_m = 0.25;                      /* exact in binary */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&sen, &cfg, 0.3, 0.0, NULL));
    TEST_ASSERT_TRUE(sil_sensor_is_encoder(&sen));
    TEST_ASSERT_EQUAL_INT(1, (int)sen.counts);    /* floor(0.3 / 0.25) */
    double v = 0.0;
    /* x = 1.1 -> count 4: 3 counts in 10 ms = 75 m/s */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 1.1, 123.0, 0.01, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 75.0, v);
    /* within the same count: zero, whatever the true velocity */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 1.2, 9.0, 0.01, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 0.0, v);
    /* floor for negative x: -0.1 -> count -1, 5 counts back */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, -0.1, 0.0, 0.01, &v));
    TEST_ASSERT_EQUAL_INT(-1, (int)sen.counts);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, -125.0, v);
    /* dt = 0 repeats the previous estimate */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, -0.1, 0.0, 0.0, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, -125.0, v);
}

static void test_encoder_mean_velocity_is_exact_over_many_periods(void)
{
    /* constant 0.0123 m/s sampled at 1 kHz with 1 um counts: each read is a
     * multiple of 1 mm/s, but the sum telescopes to the total count change */
    cfg.resolution_m = 1e-6;
    const double v_true = 0.0123;
    const double dt = 1e-3;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&sen, &cfg, 0.0, 0.0, NULL));
    double sum_dx = 0.0;
    double max_dev = 0.0;
    for (int k = 1; k <= 1000; k++) {
        double v = 0.0;
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, v_true * (double)k * dt, v_true, dt, &v));
        sum_dx += v * dt;
        max_dev = fmax(max_dev, fabs(v - v_true));
    }
    TEST_ASSERT_TRUE(max_dev <= cfg.resolution_m / dt + 1e-9);  /* one count per period */
    TEST_ASSERT_DOUBLE_WITHIN(cfg.resolution_m + 1e-12, v_true * 1.0, sum_dx);
}

static void test_first_read_after_init_is_sensible(void)
{
    /* counts start from x0, so a mass at rest far from 0 reads 0, not x0/dt */
    cfg.resolution_m = 1e-6;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&sen, &cfg, 10.123456, 0.0, NULL));
    double v = 1.0;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 10.123456, 0.0, 0.0, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 0.0, v);
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 10.123456, 0.0, 1e-3, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 0.0, v);
    /* reset with an initial velocity: reported until a period has elapsed */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_reset(&sen, -3.0, 2.5));
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, -3.0, 2.5, 0.0, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 2.5, v);
}

static void test_world_measure_with_encoder(void)
{
    sil_world_config_t wc;
    sil_world_config_default(&wc);
    wc.sensor.resolution_m = 1e-6;
    sil_world_t w;
    TEST_ASSERT_EQUAL_INT(0, sil_world_init(&w, &wc, NULL));
    const sil_plant_state_t s0 = { 5.3, 0.0, 0.0, 0.0 };
    TEST_ASSERT_EQUAL_INT(0, sil_world_reset(&w, &s0));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 0.0, sil_world_measure(&w));
    TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, 0.0, 1e-3));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 0.0, sil_world_measure(&w));
    /* push hard, reading every period: the encoder velocity is the mean over
     * the last period, so it agrees with the plant's to a count per period
     * plus the change of v within one period (~0.1 m/s here) */
    double v_meas = 0.0;
    for (int k = 0; k < 100; k++) {
        TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, 1000.0, 1e-3));
        v_meas = sil_world_measure(&w);
    }
    const double v_true = sil_world_state(&w)->v_m_per_s;
    TEST_ASSERT_TRUE(v_true > 1.0);
    TEST_ASSERT_DOUBLE_WITHIN(1e-3 + 0.1, v_true, v_meas);
    /* reading only after 50 periods gives the mean velocity over them */
    const double x_before = sil_world_state(&w)->x_m;
    for (int k = 0; k < 50; k++) {
        TEST_ASSERT_EQUAL_INT(0, sil_world_advance(&w, 1000.0, 1e-3));
    }
    const double v_mean = (sil_world_state(&w)->x_m - x_before) / 0.05;
    TEST_ASSERT_DOUBLE_WITHIN(2.0 * 1e-6 / 0.05 + 1e-9, v_mean, sil_world_measure(&w));
    /* a second measure without an advance returns the same value */
    const double again = sil_world_measure(&w);
    TEST_ASSERT_TRUE(sil_world_measure(&w) == again);
}

static void test_noise_is_deterministic_by_seed(void)
{
    cfg.noise_std_m_per_s = 0.1;
    cfg.seed = 42u;
    sil_sensor_t a;
    sil_sensor_t b;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&a, &cfg, 0.0, 0.0, NULL));
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&b, &cfg, 0.0, 0.0, NULL));
    double va[64];
    double vb[64];
    for (int i = 0; i < 64; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&a, 0.0, 1.0, 1e-3, &va[i]));
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&b, 0.0, 1.0, 1e-3, &vb[i]));
    }
    TEST_ASSERT_EQUAL_MEMORY(va, vb, sizeof(va));
    /* reset replays the same noise */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_reset(&a, 0.0, 0.0));
    for (int i = 0; i < 64; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&a, 0.0, 1.0, 1e-3, &vb[i]));
    }
    TEST_ASSERT_EQUAL_MEMORY(va, vb, sizeof(va));
    /* another seed gives another sequence */
    cfg.seed = 43u;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&b, &cfg, 0.0, 0.0, NULL));
    int same = 0;
    for (int i = 0; i < 64; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&b, 0.0, 1.0, 1e-3, &vb[i]));
        same += (vb[i] == va[i]) ? 1 : 0;
    }
    TEST_ASSERT_LESS_THAN_INT(2, same);
}

static void test_noise_statistics(void)
{
    cfg.noise_std_m_per_s = 0.1;
    cfg.seed = 7u;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&sen, &cfg, 0.0, 0.0, NULL));
    double sum = 0.0;
    double sum_sq = 0.0;
    int beyond_3sigma = 0;
    for (int i = 0; i < N_DRAWS; i++) {
        double v = 0.0;
        TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 0.0, 2.0, 1e-3, &v));
        const double e = v - 2.0;
        sum += e;
        sum_sq += e * e;
        beyond_3sigma += fabs(e) > 0.3 ? 1 : 0;
    }
    const double mean = sum / N_DRAWS;
    const double sd = sqrt(sum_sq / N_DRAWS - mean * mean);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_NOISE_MEAN, 0.0, mean);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_NOISE_STD, 0.1, sd);
    /* normal: 0.27% beyond 3 sigma, i.e. ~54 of 20000 */
    TEST_ASSERT_GREATER_THAN_INT(20, beyond_3sigma);
    TEST_ASSERT_LESS_THAN_INT(100, beyond_3sigma);
}

static void test_rng_uniform_range_and_repeatability(void)
{
    sil_rng_t r1;
    sil_rng_t r2;
    sil_rng_seed(&r1, 0u);
    sil_rng_seed(&r2, 0u);
    double sum = 0.0;
    for (int i = 0; i < N_DRAWS; i++) {
        const double u = sil_rng_uniform(&r1);
        TEST_ASSERT_TRUE(u >= 0.0 && u < 1.0);
        sum += u;
        TEST_ASSERT_TRUE(sil_rng_next_u64(&r2) >> 11 == (uint64_t)(u * 0x1.0p53));
    }
    /* mean of U(0,1): sd of the mean is 0.289 / sqrt(20000) = 0.002 */
    TEST_ASSERT_DOUBLE_WITHIN(0.01, 0.5, sum / N_DRAWS);
    /* the seed mixes: seeds 1 and 2 give different first outputs */
    sil_rng_seed(&r1, 1u);
    sil_rng_seed(&r2, 2u);
    TEST_ASSERT_TRUE(sil_rng_next_u64(&r1) != sil_rng_next_u64(&r2));
}

static void test_bad_reads_are_rejected(void)
{
    cfg.resolution_m = 0.5;
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_init(&sen, &cfg, 0.0, 0.0, NULL));
    double v = 0.0;
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_read(&sen, NAN, 0.0, 1e-3, &v));
    TEST_ASSERT_TRUE(isnan(v));
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_read(&sen, 1.0, NAN, 1e-3, &v));
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_read(&sen, 1.0, 0.0, -1e-3, &v));
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_read(&sen, 1.0, 0.0, INFINITY, &v));
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_read(&sen, 1e300, 0.0, 1e-3, &v)); /* count overflow */
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_read(&sen, 1.0, 0.0, 1e-3, NULL));
    /* nothing was consumed by the rejected reads: 2 counts in 1 s */
    TEST_ASSERT_EQUAL_INT(0, sil_sensor_read(&sen, 1.0, 0.0, 1.0, &v));
    TEST_ASSERT_DOUBLE_WITHIN(TOL_EXACT_V, 1.0, v);
    TEST_ASSERT_EQUAL_INT(-1, sil_sensor_reset(&sen, INFINITY, 0.0));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_config_validate);
    RUN_TEST(test_ideal_returns_plant_velocity);
    RUN_TEST(test_encoder_quantizes_and_differences);
    RUN_TEST(test_encoder_mean_velocity_is_exact_over_many_periods);
    RUN_TEST(test_first_read_after_init_is_sensible);
    RUN_TEST(test_world_measure_with_encoder);
    RUN_TEST(test_noise_is_deterministic_by_seed);
    RUN_TEST(test_noise_statistics);
    RUN_TEST(test_rng_uniform_range_and_repeatability);
    RUN_TEST(test_bad_reads_are_rejected);
    return UNITY_END();
}
