/*
 * test_closed_loop.c - the whole loop: firmware application (float32)
 * through the SIL port against the double-precision plant, the paper's
 * scenarios at 1 kHz with Tables 1 and 2 (section 4 of the paper).
 *
 * Bounds (issue #2): sine RMS |v - v_d| over 1-10 s <= 0.035 m/s, max <=
 * 0.10 m/s, α̂ in [-0.5, 2]; square settled error <= 0.01 m/s (0.2 s after
 * each edge left out) with α̂ bounded; adaptive beats none on the sine; the
 * same seed gives a byte-identical trace.
 */
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "unity.h"
#include "closed_loop_run.h"
#include "sil_run.h"

#define SINE_RMS_MAX_M_PER_S 0.035
#define SINE_MAX_MAX_M_PER_S 0.10
#define SQUARE_SETTLED_MAX_M_PER_S 0.01
#define ALPHA_HAT_LO (-0.5)
#define ALPHA_HAT_HI 2.0

void test_sine_adaptive_meets_the_paper_bounds(void);
void test_square_adaptive_settles(void);
void test_square_default_sign_bounded(void);
void test_sine_printed_sign_meets_the_paper_bounds(void);
void test_adaptive_beats_none_on_the_sine(void);
void test_same_seed_same_trace_bytes(void);
void test_force_limit_run_stays_bounded(void);
void test_encoder_and_noise_run_tracks(void);
void test_bad_firmware_parameter_is_refused(void);
void test_protocol_run_equals_direct_run(void);
void test_slow_motion_printed_sign_fails_lyapunov_sign_tracks(void);

static sil_run_config_t rc;

void setUp(void)
{
    cl_config_paper(&rc, EPAC_MODE_ADAPTIVE);
}

void tearDown(void)
{
}

static void run(const char *scenario, sil_run_result_t *res)
{
    cl_run(&rc, scenario, res);
}

static void print_metrics(const char *what, const sil_run_result_t *r)
{
    printf("  %-22s rms %.5f  max %.5f  alpha_hat [%.4f, %.4f] final %.4f  max|u| %.1f N\n",
           what, r->metrics.rms_err_m_per_s, r->metrics.max_abs_err_m_per_s,
           r->metrics.alpha_min, r->metrics.alpha_max, r->metrics.alpha_final,
           r->metrics.max_abs_u_n);
}

void test_sine_adaptive_meets_the_paper_bounds(void)
{
    sil_run_result_t r;
    run("sine", &r);
    print_metrics("sine adaptive", &r);
    TEST_ASSERT_EQUAL_UINT64(10000u, r.ticks);
    TEST_ASSERT_EQUAL_UINT64(9000u, r.metrics.n_window);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= SINE_RMS_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= SINE_MAX_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.alpha_min >= ALPHA_HAT_LO);
    TEST_ASSERT_TRUE(r.metrics.alpha_max <= ALPHA_HAT_HI);
}

/* The bound, with eq. (14) as printed (ko_sign = -1, docs/model.md). */
void test_square_adaptive_settles(void)
{
    sil_run_result_t r;
    rc.fw.gains.ko_sign = -1.0f;
    run("square", &r);
    print_metrics("square adaptive, -1", &r);
    /* 9 s of window minus 0.2 s after each of the 9 edges at 1, 2, ... 9 s */
    TEST_ASSERT_EQUAL_UINT64(7200u, r.metrics.n_window);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= SQUARE_SETTLED_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.alpha_min >= ALPHA_HAT_LO);
    TEST_ASSERT_TRUE(r.metrics.alpha_max <= ALPHA_HAT_HI);
}

/* The default sign (+1) on the same square: bounded, α̂ bounded and not
 * converging to α = 1 (the paper's lack of persistent excitation), and the
 * settled error it leaves, measured 0.0202 m/s at 10 s (docs/firmware.md, "The k_o
 * sign"): it must stay below SQUARE_DEFAULT_SIGN_MAX_M_PER_S. */
#define SQUARE_DEFAULT_SIGN_MAX_M_PER_S 0.025
void test_square_default_sign_bounded(void)
{
    sil_run_result_t r;
    run("square", &r);
    print_metrics("square adaptive, +1", &r);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= SQUARE_DEFAULT_SIGN_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.alpha_min >= ALPHA_HAT_LO);
    TEST_ASSERT_TRUE(r.metrics.alpha_max <= ALPHA_HAT_HI);
    TEST_ASSERT_TRUE(fabs(r.metrics.alpha_final - 1.0) > 0.1);
}

/* The sine bounds hold for both signs. */
void test_sine_printed_sign_meets_the_paper_bounds(void)
{
    sil_run_result_t r;
    rc.fw.gains.ko_sign = -1.0f;
    run("sine", &r);
    print_metrics("sine adaptive, -1", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= SINE_RMS_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= SINE_MAX_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.alpha_min >= ALPHA_HAT_LO);
    TEST_ASSERT_TRUE(r.metrics.alpha_max <= ALPHA_HAT_HI);
}

void test_adaptive_beats_none_on_the_sine(void)
{
    sil_run_result_t adaptive;
    sil_run_result_t none;
    run("sine", &adaptive);
    rc.fw.mode = EPAC_MODE_NONE;
    run("sine", &none);
    print_metrics("sine none", &none);
    TEST_ASSERT_TRUE(adaptive.metrics.rms_err_m_per_s < none.metrics.rms_err_m_per_s);
}

/* A 2 s sine with noise of that seed: its trace's bytes (malloc'd). */
static char *trace_bytes(uint64_t seed, size_t *len)
{
    rc.world.sensor.noise_std_m_per_s = 0.01;
    rc.world.sensor.seed = seed;
    rc.duration_s = 2.0;
    char *buf = NULL;
    *len = cl_trace_bytes(&rc, "sine", NULL, &buf);
    return buf;
}

void test_same_seed_same_trace_bytes(void)
{
    size_t la = 0;
    size_t lb = 0;
    size_t lc = 0;
    char *a = trace_bytes(42u, &la);
    char *b = trace_bytes(42u, &lb);
    char *c = trace_bytes(43u, &lc);
    TEST_ASSERT_EQUAL_UINT64(la, lb);
    TEST_ASSERT_EQUAL_MEMORY(a, b, la);
    /* and the seed matters: another seed gives another trace */
    TEST_ASSERT_TRUE(la != lc || memcmp(a, c, la) != 0);
    /* the header is exactly the documented one */
    TEST_ASSERT_EQUAL_INT(0, strncmp(a, "t,vd,vd_dot,v,u,z,zhat,vhat,alpha,ahat,x_m\n", 43));
    free(a);
    free(b);
    free(c);
}

/* The sine needs about 1000 N; an actuator limited to 800 N clips, the
 * anti-windup rule fires and α̂ stays bounded. */
void test_force_limit_run_stays_bounded(void)
{
    rc.world.actuator.force_max_n = 800.0;
    sil_run_result_t r;
    run("sine", &r);
    print_metrics("sine, 800 N limit", &r);
    TEST_ASSERT_TRUE(r.drive.comp.saturations > 0u);
    TEST_ASSERT_TRUE(r.drive.adapt_frozen > 0u);
    TEST_ASSERT_TRUE(r.metrics.max_abs_u_n <= 800.0 + 1e-3);
    TEST_ASSERT_TRUE(isfinite(r.metrics.alpha_final));
    TEST_ASSERT_TRUE(r.metrics.alpha_min >= ALPHA_HAT_LO);
    TEST_ASSERT_TRUE(r.metrics.alpha_max <= ALPHA_HAT_HI);
}

/* A 1 um encoder and 1 mm/s noise: the loop still tracks the sine within a
 * few times the ideal-sensor figure (the noise floor alone is ~k m σ_n). */
void test_encoder_and_noise_run_tracks(void)
{
    rc.world.sensor.resolution_m = 1.0e-6;
    rc.world.sensor.noise_std_m_per_s = 1.0e-3;
    sil_run_result_t r;
    run("sine", &r);
    print_metrics("sine, encoder+noise", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 3.0 * SINE_RMS_MAX_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.alpha_max <= ALPHA_HAT_HI);
}

/* Slow motion keeps q = α̂ ρ below the 6.59 1/s bound of the printed sign
 * (see epac_observer.h): a 0.1 m/s sine.  As printed, the observer error
 * grows until tracking is lost (α̂ runs away); with ko_sign = +1 the loop
 * tracks to a few um/s.  Both facts are asserted, with margin. */
void test_slow_motion_printed_sign_fails_lyapunov_sign_tracks(void)
{
    sil_run_result_t printed;
    sil_run_result_t lyap;
    rc.fw.gains.ko_sign = -1.0f;
    run("sine:0.1:1", &printed);
    print_metrics("sine 0.1 m/s, ko_sign -1", &printed);
    rc.fw.gains.ko_sign = 1.0f;
    run("sine:0.1:1", &lyap);
    print_metrics("sine 0.1 m/s, ko_sign +1", &lyap);
    TEST_ASSERT_TRUE(printed.metrics.rms_err_m_per_s > 0.05);
    TEST_ASSERT_TRUE(printed.metrics.alpha_max > 5.0);
    TEST_ASSERT_TRUE(lyap.metrics.rms_err_m_per_s < 1.0e-4);
    TEST_ASSERT_TRUE(lyap.metrics.max_abs_err_m_per_s < 1.0e-4);
    TEST_ASSERT_TRUE(lyap.metrics.rms_zerr_m < 1.0e-4);
}

/* The default runs go over the protocol: the in-process master sends
 * Enable and SetVelocity frames on the inproc bus, the drive takes them.
 * The trace is byte-identical to calling the application directly, and the
 * bus carried what it should: 1 Enable + 2000 SetVelocity, 200 telemetry
 * samples of 3 frames (100 Hz) and 20 heartbeats (100 ms) in 2 s. */
void test_protocol_run_equals_direct_run(void)
{
    rc.duration_s = 2.0;
    char *bytes[2];
    long len[2];
    sil_run_result_t r[2];
    for (int k = 0; k < 2; k++) {
        rc.bus_spec = (k == 0) ? "inproc" : NULL;
        len[k] = (long)cl_trace_bytes(&rc, "sine", &r[k], &bytes[k]);
    }
    TEST_ASSERT_EQUAL_INT((int)len[1], (int)len[0]);
    TEST_ASSERT_EQUAL_MEMORY(bytes[1], bytes[0], (size_t)len[0]);
    free(bytes[0]);
    free(bytes[1]);
    TEST_ASSERT_EQUAL_UINT64(2001u, r[0].master_sent);
    TEST_ASSERT_EQUAL_UINT32(2001u, r[0].drive.rx.rx_accepted);
    TEST_ASSERT_EQUAL_UINT32(0u, r[0].drive.rx.rx_rejected);
    TEST_ASSERT_EQUAL_UINT32(200u, r[0].drive.drive.telemetry_samples);
    TEST_ASSERT_EQUAL_UINT32(800u + 20u, r[0].drive.tx_sent);   /* 4 frames a sample */
    TEST_ASSERT_EQUAL_UINT64(820u, r[0].master_received);
    TEST_ASSERT_EQUAL_UINT64(2821u, r[0].bus.tx_frames);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, r[0].drive.state);
}

void test_bad_firmware_parameter_is_refused(void)
{
    rc.fw.gains.gamma = -1.0f;
    sil_run_result_t r;
    sil_scenario_t sc = {0};
    char err[256] = "";
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine", &sc, err, sizeof(err)));
    const sil_status_t st = sil_run(&rc, &sc, NULL, &r, err, sizeof(err));
    sil_scenario_free(&sc);
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, st);
    TEST_ASSERT_NOT_NULL(strstr(err, "gamma"));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sine_adaptive_meets_the_paper_bounds);
    RUN_TEST(test_square_adaptive_settles);
    RUN_TEST(test_square_default_sign_bounded);
    RUN_TEST(test_sine_printed_sign_meets_the_paper_bounds);
    RUN_TEST(test_adaptive_beats_none_on_the_sine);
    RUN_TEST(test_same_seed_same_trace_bytes);
    RUN_TEST(test_force_limit_run_stays_bounded);
    RUN_TEST(test_encoder_and_noise_run_tracks);
    RUN_TEST(test_bad_firmware_parameter_is_refused);
    RUN_TEST(test_protocol_run_equals_direct_run);
    RUN_TEST(test_slow_motion_printed_sign_fails_lyapunov_sign_tracks);
    return UNITY_END();
}
