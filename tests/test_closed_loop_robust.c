/*
 * test_closed_loop_robust.c - the robust mode (EPAC_MODE_ROBUST) in the
 * whole loop over the protocol (in-process master, drive, SIL port, the
 * double-precision plant), the paper's scenarios at 1 kHz: the robust mode's
 * goals as bounds, with the measured figures (docs/robust-mode.md) far
 * inside them; the encoder with noise; force limits, anti-windup included;
 * low speed no worse than the paper's mode; plants that are not the model.
 *
 * Measured (make sil, epac-sil): sine RMS 5.7e-5, max 2.1e-4 m/s; square
 * settled RMS 1.6e-6 m/s; sine with the encoder and noise (rob_vel_avg auto,
 * from the SIL's port) RMS 2.4e-4 m/s (seed 7).
 */
#define _POSIX_C_SOURCE 200809L
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <unistd.h>
#include "unity.h"
#include "closed_loop_run.h"
#include "sil_run.h"

/* the goals for the robust mode */
#define GOAL_SINE_RMS_M_PER_S 0.0015
#define GOAL_SINE_MAX_M_PER_S 0.005
#define GOAL_SQUARE_RMS_M_PER_S 0.0005
#define GOAL_NOISY_SINE_RMS_M_PER_S 0.012

void test_sine_meets_the_goal(void);
void test_square_settles_within_the_goal(void);
void test_encoder_and_noise_sine_meets_the_goal(void);
void test_wrong_sensor_setting_costs_the_half_period_lag(void);
void test_force_limit_that_clips_the_sine(void);
void test_force_limit_on_the_square_edges(void);
void test_feasible_force_limit_changes_nothing(void);
void test_low_speed_no_worse_than_the_paper_mode(void);
void test_plants_that_are_not_the_model(void);
void test_same_seed_same_trace_bytes(void);
void test_integral_rescues_a_model_three_times_off(void);
void test_integral_stays_out_where_the_model_fits(void);
void test_integral_removes_a_constant_load(void);
void test_stiff_bristles_through_an_encoder(void);
void test_a_model_sigma1_off_where_the_bristles_damp_more_than_the_loop(void);
void test_a_light_axis_with_much_friction_reverses_on_every_noise_seed(void);
void test_a_light_axis_with_a_model_k_ba_near_1(void);

static sil_run_config_t rc;

void setUp(void)
{
    cl_config_paper(&rc, EPAC_MODE_ROBUST);
}

void tearDown(void)
{
}

static void run(const char *scenario, sil_run_result_t *res)
{
    cl_run(&rc, scenario, res);
    TEST_ASSERT_EQUAL_UINT32(0u, res->drive.app.comp_faults);
    TEST_ASSERT_EQUAL_INT(EPAC_STATE_OPERATION_ENABLED, res->drive.state);
    if (rc.fw.mode == EPAC_MODE_ROBUST) {
        /* α(ẑ, v) lies in [0, 1] by construction */
        TEST_ASSERT_TRUE(res->metrics.alpha_min >= 0.0 && res->metrics.alpha_max <= 1.0);
    }
}

static void print_metrics(const char *what, const sil_run_result_t *r)
{
    printf("  %-34s rms %.3g  max %.3g  rms z~ %.3g  max|u| %.1f N  clipped %u  held %u\n",
           what, r->metrics.rms_err_m_per_s, r->metrics.max_abs_err_m_per_s,
           r->metrics.rms_zerr_m, r->metrics.max_abs_u_n, r->drive.comp.saturations,
           r->drive.adapt_frozen);
}

void test_sine_meets_the_goal(void)
{
    sil_run_result_t r;
    run("sine", &r);
    print_metrics("sine", &r);
    TEST_ASSERT_EQUAL_UINT64(9000u, r.metrics.n_window);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= GOAL_SINE_RMS_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= GOAL_SINE_MAX_M_PER_S);
    /* ẑ follows the plant's z (the certainty-equivalence model is the plant) */
    TEST_ASSERT_TRUE(r.metrics.rms_zerr_m <= 1.0e-3);
}

void test_square_settles_within_the_goal(void)
{
    sil_run_result_t r;
    run("square", &r);
    print_metrics("square", &r);
    TEST_ASSERT_EQUAL_UINT64(7200u, r.metrics.n_window);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= GOAL_SQUARE_RMS_M_PER_S);
    TEST_ASSERT_TRUE(r.metrics.max_abs_err_m_per_s <= 2.0 * GOAL_SQUARE_RMS_M_PER_S);
    /* in steady sliding α = 1, not above (the paper's α̂ drifts to 1.25) */
    TEST_ASSERT_TRUE(r.metrics.alpha_final > 0.999 && r.metrics.alpha_final <= 1.0);
}

/* The noisy case: 1 um encoder (the velocity is a count difference,
 * the mean over the period) and 1 mm/s noise, with the default rob_vel_avg
 * 2 (auto): the SIL's port says its velocity is a mean
 * (epac_hal_encoder_velocity_is_mean), and the drive corrects the lag. */
void test_encoder_and_noise_sine_meets_the_goal(void)
{
    rc.world.sensor.resolution_m = 1.0e-6;
    rc.world.sensor.noise_std_m_per_s = 1.0e-3;
    rc.world.sensor.seed = 7u;
    TEST_ASSERT_TRUE(rc.fw.robust.vel_avg == EPAC_ROB_VEL_AVG_AUTO);
    sil_run_result_t r;
    run("sine", &r);
    print_metrics("sine, encoder + noise", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= GOAL_NOISY_SINE_RMS_M_PER_S);
    /* the noise floor: measured 2.4e-4 m/s, about ten times that as a bound */
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= 3.0e-3);
}

/* The same encoder with the robust mode told that v is a sample: the
 * half-period lag of the count difference, dt/2 v̇ = 0.05 m/s at the sine's
 * 100 m/s^2, shows up as ~0.035 m/s RMS (as in the paper's mode, which
 * never corrects it).  Documents why rob_vel_avg must match the sensor. */
void test_wrong_sensor_setting_costs_the_half_period_lag(void)
{
    rc.world.sensor.resolution_m = 1.0e-6;
    rc.world.sensor.noise_std_m_per_s = 1.0e-3;
    rc.world.sensor.seed = 7u;
    rc.fw.robust.vel_avg = 0.0f;
    sil_run_result_t r;
    run("sine", &r);
    print_metrics("sine, encoder, rob_vel_avg 0", &r);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s > 0.02 && r.metrics.rms_err_m_per_s < 0.05);
}

/* The sine needs about 1000 N; an actuator limited to 800 N clips it.  The
 * loop stays bounded, the adaptation is held while clipped (counted), every
 * estimate stays in its box, and the error is no worse than the paper
 * mode's with the same limit (measured 0.635 against 0.667 m/s RMS). */
void test_force_limit_that_clips_the_sine(void)
{
    rc.world.actuator.force_max_n = 800.0;
    sil_run_result_t robust;
    run("sine", &robust);
    print_metrics("sine, 800 N limit", &robust);
    TEST_ASSERT_TRUE(robust.drive.comp.saturations > 1000u);
    TEST_ASSERT_TRUE(robust.drive.adapt_frozen > 1000u);
    TEST_ASSERT_TRUE(robust.metrics.max_abs_u_n <= 800.0 + 1e-3);
    rc.fw.mode = EPAC_MODE_ADAPTIVE;
    sil_run_result_t paper;
    cl_run(&rc, "sine", &paper);
    print_metrics("sine, 800 N limit, adaptive", &paper);
    TEST_ASSERT_TRUE(robust.metrics.rms_err_m_per_s <= paper.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(robust.metrics.rms_err_m_per_s < 1.0);
}

/* A firmware limit of 2000 N clips every square edge (the step asks for
 * ~20 kN): between the edges the loop settles as without a limit. */
void test_force_limit_on_the_square_edges(void)
{
    rc.fw.force_max_n = 2000.0f;
    sil_run_result_t r;
    run("square", &r);
    print_metrics("square, 2000 N limit", &r);
    TEST_ASSERT_TRUE(r.drive.comp.saturations > 100u);
    TEST_ASSERT_TRUE(r.drive.adapt_frozen > 100u);
    TEST_ASSERT_TRUE(r.metrics.max_abs_u_n <= 2000.0 + 1e-3);
    TEST_ASSERT_TRUE(r.metrics.rms_err_m_per_s <= GOAL_SQUARE_RMS_M_PER_S);
}

/* A limit above what the sine needs (1100 N > 1006 N) never clips: the run
 * is the run without a limit, to the bit. */
void test_feasible_force_limit_changes_nothing(void)
{
    sil_run_result_t free_run;
    run("sine", &free_run);
    rc.fw.force_max_n = 1100.0f;
    sil_run_result_t limited;
    run("sine", &limited);
    TEST_ASSERT_EQUAL_UINT32(0u, limited.drive.comp.saturations);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, free_run.metrics.rms_err_m_per_s,
                              limited.metrics.rms_err_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, free_run.metrics.max_abs_err_m_per_s,
                              limited.metrics.max_abs_err_m_per_s);
}

/* A slow triangle through zero, ±0.05 m/s with 0.02 m/s^2 ramps (t,vd rows
 * every 10 ms: v̇_d is the segment slope), written to a temporary file. */
static void write_reversals(char *path, size_t len)
{
    snprintf(path, len, "/tmp/epac-reversals-XXXXXX");
    const int fd = mkstemp(path);
    TEST_ASSERT_TRUE(fd >= 0);
    FILE *f = fdopen(fd, "w");
    TEST_ASSERT_NOT_NULL(f);
    fprintf(f, "t,vd\n");
    for (int i = 0; i <= 1000; i++) {
        const double t = 0.01 * (double)i;
        double v;
        if (t < 2.5) {
            v = 0.02 * t;
        } else if (t < 7.5) {
            v = 0.05 - 0.02 * (t - 2.5);
        } else {
            v = -0.05 + 0.02 * (t - 7.5);
        }
        fprintf(f, "%.3f,%.6f\n", t, v);
    }
    TEST_ASSERT_EQUAL_INT(0, fclose(f));
}

/* Low speed, the ideal sensor and the encoder with noise (the same noise in
 * both modes): 0.1 sin(t), a step to 0.01 m/s, a slow sine and a slow
 * triangle through zero; in each the robust mode's RMS and max are no worse
 * than the paper mode's (measured: 100x to 300x better with the ideal
 * sensor, 1 % to 8 % better on the noise floor). */
void test_low_speed_no_worse_than_the_paper_mode(void)
{
    char path[64];
    write_reversals(path, sizeof(path));
    char file_spec[80];
    snprintf(file_spec, sizeof(file_spec), "file:%s", path);
    const char *const scenarios[] = {"sine:0.1:1", "step:0.01:0.5", "sine:0.05:1", file_spec};
    for (size_t i = 0; i < sizeof(scenarios) / sizeof(scenarios[0]); i++) {
        for (int noisy = 0; noisy < 2; noisy++) {
            sil_run_result_t r[2];
            for (int m = 0; m < 2; m++) {
                sil_run_config_default(&rc);
                sil_run_config_paper(&rc);
                rc.fw.mode = (m == 0) ? EPAC_MODE_ADAPTIVE : EPAC_MODE_ROBUST;
                if (noisy) {
                    rc.world.sensor.resolution_m = 1.0e-6;
                    rc.world.sensor.noise_std_m_per_s = 1.0e-3;
                    rc.fw.robust.vel_avg = 1.0f;
                }
                run(scenarios[i], &r[m]);
            }
            char what[96];
            snprintf(what, sizeof(what), "%s%s", (i == 3) ? "triangle" : scenarios[i],
                     noisy ? ", noisy" : "");
            printf("  %-24s rms adaptive %.3g robust %.3g, max adaptive %.3g robust %.3g\n",
                   what, r[0].metrics.rms_err_m_per_s, r[1].metrics.rms_err_m_per_s,
                   r[0].metrics.max_abs_err_m_per_s, r[1].metrics.max_abs_err_m_per_s);
            TEST_ASSERT_TRUE_MESSAGE(r[1].metrics.rms_err_m_per_s <=
                                     r[0].metrics.rms_err_m_per_s, what);
            TEST_ASSERT_TRUE_MESSAGE(r[1].metrics.max_abs_err_m_per_s <=
                                     r[0].metrics.max_abs_err_m_per_s, what);
        }
    }
    TEST_ASSERT_EQUAL_INT(0, remove(path));
}

/* Plants outside the model's structure or numbers, one at a time: the
 * Stribeck velocity and the break-away ratio (neither is adapted), an
 * actuator lag, the mass and the Coulomb level off by 30 %.  The robust
 * mode stays bounded and at least five times better than the paper mode
 * (measured: 12x to 600x). */
void test_plants_that_are_not_the_model(void)
{
    struct {
        const char *what;
        double vs, kba, tau, m, fc;
    } cases[] = {
        {"plant v_s 2e-3", 2.0e-3, 0.7169, 0.0, 10.0, 50.0},
        {"plant k_ba 0.5", 1.0e-3, 0.5, 0.0, 10.0, 50.0},
        {"plant k_ba 0.9", 1.0e-3, 0.9, 0.0, 10.0, 50.0},
        {"actuator lag 1 ms", 1.0e-3, 0.7169, 1.0e-3, 10.0, 50.0},
        {"plant m 13 kg, f_m 35 N", 1.0e-3, 0.7169, 0.0, 13.0, 35.0},
        {"plant m 7 kg, f_m 65 N", 1.0e-3, 0.7169, 0.0, 7.0, 65.0},
    };
    for (size_t i = 0; i < sizeof(cases) / sizeof(cases[0]); i++) {
        sil_run_result_t r[2];
        for (int m = 0; m < 2; m++) {
            sil_run_config_default(&rc);
            sil_run_config_paper(&rc);
            rc.fw.mode = (m == 0) ? EPAC_MODE_ADAPTIVE : EPAC_MODE_ROBUST;
            rc.world.plant.vs_m_per_s = cases[i].vs;
            rc.world.plant.k_ba = cases[i].kba;
            rc.world.actuator.tau_s = cases[i].tau;
            rc.world.plant.mass_kg = cases[i].m;
            rc.world.plant.fc_n = cases[i].fc;
            run("sine", &r[m]);
        }
        printf("  %-24s rms adaptive %.3g robust %.3g m/s\n", cases[i].what,
               r[0].metrics.rms_err_m_per_s, r[1].metrics.rms_err_m_per_s);
        TEST_ASSERT_TRUE_MESSAGE(5.0 * r[1].metrics.rms_err_m_per_s <=
                                 r[0].metrics.rms_err_m_per_s, cases[i].what);
        TEST_ASSERT_TRUE_MESSAGE(r[1].metrics.rms_err_m_per_s <= 0.01, cases[i].what);
    }
}

/* Determinism in this mode too: the same seed, the same trace bytes. */
static size_t trace_bytes(uint64_t seed, char **buf)
{
    cl_config_paper(&rc, EPAC_MODE_ROBUST);
    rc.world.sensor.resolution_m = 1.0e-6;
    rc.world.sensor.noise_std_m_per_s = 1.0e-3;
    rc.world.sensor.seed = seed;
    rc.duration_s = 1.0;
    return cl_trace_bytes(&rc, "sine", NULL, buf);
}

void test_same_seed_same_trace_bytes(void)
{
    char *a = NULL;
    char *b = NULL;
    char *c = NULL;
    const size_t la = trace_bytes(5u, &a);
    const size_t lb = trace_bytes(5u, &b);
    const size_t lc = trace_bytes(6u, &c);
    TEST_ASSERT_EQUAL_UINT64(la, lb);
    TEST_ASSERT_EQUAL_MEMORY(a, b, la);
    TEST_ASSERT_TRUE(la != lc || memcmp(a, c, la) != 0);
    free(a);
    free(b);
    free(c);
}

/* The scheduled integral (epac_robust.h, "Integral action scheduled by the
 * model monitor") on a plant 3x heavier than the model with 3x its
 * friction, sine:1:5: without the integral the bounded adaptation leaves
 * 0.026 m/s RMS (measured), with it the mode must do at least as well as
 * the PI mode at the same k and k_i (measured 9.5e-5 against 2.3e-4). */
static void heavy_plant(sil_run_config_t *c, epac_mode_t mode, float ki)
{
    sil_run_config_default(c);
    sil_run_config_paper(c);
    c->fw.mode = mode;
    c->fw.gains.ki_per_s2 = ki;
    c->world.plant.mass_kg *= 3.0;
    c->world.plant.sigma0_n_per_m *= 3.0;
    c->world.plant.sigma1_ns_per_m *= 3.0;
    c->world.plant.sigma2_ns_per_m *= 3.0;
    c->world.plant.fc_n *= 3.0;
    c->world.plant.fs_n *= 3.0;
}

void test_integral_rescues_a_model_three_times_off(void)
{
    sil_run_result_t none, rob, pi;
    heavy_plant(&rc, EPAC_MODE_ROBUST, 0.0f);
    run("sine:1:5", &none);
    heavy_plant(&rc, EPAC_MODE_ROBUST, 8.0e4f);
    run("sine:1:5", &rob);
    heavy_plant(&rc, EPAC_MODE_PI, 8.0e4f);
    run("sine:1:5", &pi);
    printf("  plant 3x: robust k_i 0 %.3g, robust k_i 8e4 %.3g, PI k_i 8e4 %.3g m/s\n",
           none.metrics.rms_err_m_per_s, rob.metrics.rms_err_m_per_s,
           pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(rob.metrics.rms_err_m_per_s <= pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(rob.metrics.rms_err_m_per_s * 20.0 <= none.metrics.rms_err_m_per_s);
    /* the monitor said so on the bus's flag: it was set for most ticks */
    TEST_ASSERT_TRUE(rob.model_bad_ticks > rob.ticks / 2u);
}

/* On a plant the model fits, seen through a noisy encoder, the integral
 * must stay out: a fixed integral of 8e4 1/s^2 raises the RMS from 2.6e-4
 * to 7.3e-4 m/s (measured), the scheduled one by less than 5 %. */
void test_integral_stays_out_where_the_model_fits(void)
{
    sil_run_result_t r[2];
    for (int i = 0; i < 2; i++) {
        cl_config_paper(&rc, EPAC_MODE_ROBUST);
        rc.fw.gains.ki_per_s2 = (i == 0) ? 0.0f : 8.0e4f;
        rc.world.sensor.resolution_m = 1.0e-6;
        rc.world.sensor.noise_std_m_per_s = 1.0e-3;
        rc.world.sensor.seed = 7u;
        run("sine", &r[i]);
    }
    printf("  noisy nominal sine: k_i 0 %.3g, k_i 8e4 %.3g m/s\n",
           r[0].metrics.rms_err_m_per_s, r[1].metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(r[1].metrics.rms_err_m_per_s <= 1.05 * r[0].metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(r[1].model_bad_ticks < r[1].ticks / 100u);
}

/* A constant load of 20 N (plant.load) that no friction parameter can
 * represent: the integral takes it, the robust mode at k_i = 1.6e5 beats
 * the PI mode at the same gain (measured 2.0e-3 against 3.5e-3 m/s) and
 * itself without the integral (1.0e-2 at the default k_i, 2.1e-2 at 0). */
void test_integral_removes_a_constant_load(void)
{
    sil_run_result_t r[3];
    const epac_mode_t mode[3] = {EPAC_MODE_ROBUST, EPAC_MODE_ROBUST, EPAC_MODE_PI};
    const float ki[3] = {0.0f, 1.6e5f, 1.6e5f};
    for (int i = 0; i < 3; i++) {
        cl_config_paper(&rc, mode[i]);
        rc.fw.gains.ki_per_s2 = ki[i];
        rc.world.plant.load_n = 20.0;
        rc.world.sensor.resolution_m = 1.0e-6;
        rc.world.sensor.noise_std_m_per_s = 1.0e-3;
        rc.world.sensor.seed = 7u;
        run("sine", &r[i]);
    }
    printf("  load 20 N: robust k_i 0 %.3g, robust 1.6e5 %.3g, PI 1.6e5 %.3g m/s\n",
           r[0].metrics.rms_err_m_per_s, r[1].metrics.rms_err_m_per_s,
           r[2].metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(r[1].metrics.rms_err_m_per_s <= r[2].metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(r[1].metrics.rms_err_m_per_s * 4.0 <= r[0].metrics.rms_err_m_per_s);
}

/* Three of the sweep's seeded plants (tools/epac_tools/ident_sweep.py), each
 * through the 1 um encoder with 1 mm/s noise, the model the plant's own
 * (sweep_plant, its σ̂1 scaled by sigma1_rel). */
typedef struct {
    double mass_kg, fc_n, fs_n, vs_m_per_s, sigma2_ns_per_m, sigma0_n_per_m,
        sigma1_ns_per_m, k_ba;
} sweep_plant_t;

/* 2028: bristles stiff for the 1 ms period (σ̂0 |v| dt / F reaches 10 on
 * sine:0.5:3) */
static const sweep_plant_t PLANT_2028 = {2.96807339, 23.0935552, 75.3894827, 0.00932937299,
                                         18.758393, 477055.917, 2014.24121, 0.587063058};
/* 2044: bristles that damp more than the loop (σ1 2.8 m k) */
static const sweep_plant_t PLANT_2044 = {4.04553751, 104.345437, 177.352998, 0.00120974579,
                                         26.6108052, 181884.148, 1121.2084, 0.338306015};
/* 2035: a light axis with much friction (f_m / m 68 m/s^2, f_M / m 213) */
static const sweep_plant_t PLANT_2035 = {1.09438292, 74.0014931, 232.729791, 0.000127948666,
                                         6.79949537, 841625.641, 1125.65923, 0.627977459};

static void sweep_plant(sil_run_config_t *c, const sweep_plant_t *p, epac_mode_t mode,
                        float ki, float sigma1_rel, uint64_t seed)
{
    cl_config_paper(c, mode);
    c->fw.gains.ki_per_s2 = ki;
    c->world.plant.mass_kg = p->mass_kg;
    c->world.plant.fc_n = p->fc_n;
    c->world.plant.fs_n = p->fs_n;
    c->world.plant.vs_m_per_s = p->vs_m_per_s;
    c->world.plant.sigma2_ns_per_m = p->sigma2_ns_per_m;
    c->world.plant.sigma0_n_per_m = p->sigma0_n_per_m;
    c->world.plant.sigma1_ns_per_m = p->sigma1_ns_per_m;
    c->world.plant.k_ba = p->k_ba;
    c->fw.model.mass_kg = (float)p->mass_kg;
    c->fw.model.fc_n = (float)p->fc_n;
    c->fw.model.fs_n = (float)p->fs_n;
    c->fw.model.vs_m_per_s = (float)p->vs_m_per_s;
    c->fw.model.sigma2_ns_per_m = (float)p->sigma2_ns_per_m;
    c->fw.model.sigma0_n_per_m = (float)p->sigma0_n_per_m;
    c->fw.model.sigma1_ns_per_m = (float)p->sigma1_ns_per_m * sigma1_rel;
    c->fw.model.k_ba = (float)p->k_ba;
    c->world.sensor.resolution_m = 1.0e-6;
    c->world.sensor.noise_std_m_per_s = 1.0e-3;
    c->world.sensor.seed = seed;
}

/* Plant 2028: with the L-stable bristle steps (epac_robust.h) the mode must
 * beat the PI mode at the k_i of make compare's best on this plant (8e4
 * 1/s^2) by 3x, and the paper's observer modes refuse the model
 * (epac_mode_runs_observer). */
void test_stiff_bristles_through_an_encoder(void)
{
    sil_run_result_t rob, pi;
    sweep_plant(&rc, &PLANT_2028, EPAC_MODE_ADAPTIVE, 9794.0f, 1.0f, 7u);
    epac_param_id_t bad = EPAC_PARAM_NONE;
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, epac_config_validate_f32(&rc.fw, &bad));
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_DT, bad);
    sweep_plant(&rc, &PLANT_2028, EPAC_MODE_ROBUST, 9794.0f, 1.0f, 7u);
    run("sine:0.5:3", &rob);
    sweep_plant(&rc, &PLANT_2028, EPAC_MODE_PI, 8.0e4f, 1.0f, 7u);
    run("sine:0.5:3", &pi);
    printf("  stiff bristles, encoder + noise: robust %.3g, PI k_i 8e4 %.3g m/s\n",
           rob.metrics.rms_err_m_per_s, pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(rob.metrics.rms_err_m_per_s * 3.0 <= pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(rob.metrics.rms_err_m_per_s <= 2.0e-3);
}

/* Plant 2044, its model's σ̂1 off by 1.4x and 0.7x.  In pre-sliding the
 * model's friction at the measured velocity holds σ̂1 ṽ; cancelled whole,
 * the control's own velocity feedback would be m̂ k - σ̂1 < 0 here and an
 * error of σ̂1 an error of a feedback gain.  With the damping left to the
 * axis (epac_robust.h, "Control") the mode must stay below the PI at the
 * k_i of make compare's best on this plant (1.6e5 1/s^2) either way. */
void test_a_model_sigma1_off_where_the_bristles_damp_more_than_the_loop(void)
{
    sil_run_result_t own, high, low, pi;
    sweep_plant(&rc, &PLANT_2044, EPAC_MODE_ROBUST, 9794.0f, 1.0f, 7u);
    run("sine:0.5:3", &own);
    sweep_plant(&rc, &PLANT_2044, EPAC_MODE_ROBUST, 9794.0f, 1.4f, 7u);
    run("sine:0.5:3", &high);
    sweep_plant(&rc, &PLANT_2044, EPAC_MODE_ROBUST, 9794.0f, 0.7f, 7u);
    run("sine:0.5:3", &low);
    sweep_plant(&rc, &PLANT_2044, EPAC_MODE_PI, 1.6e5f, 1.0f, 7u);
    run("sine:0.5:3", &pi);
    printf("  damped bristles, encoder + noise: robust with the plant's sigma1 %.3g, 1.4x %.3g, "
           "0.7x %.3g; PI k_i 1.6e5 %.3g m/s\n", own.metrics.rms_err_m_per_s,
           high.metrics.rms_err_m_per_s, low.metrics.rms_err_m_per_s, pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(own.metrics.rms_err_m_per_s * 5.0 <= pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(high.metrics.rms_err_m_per_s <= 0.7 * pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(low.metrics.rms_err_m_per_s <= 0.7 * pi.metrics.rms_err_m_per_s);
}

/* Plant 2035 on six noise seeds.  At a reversal the loop brakes at a_cmd;
 * the encoder's velocity is the period's mean.  Were the bristles relaxed
 * at the period's ends' speeds, extrapolated with that acceleration, a
 * brake the axis does not follow would relax them too slowly: their force
 * would rise past the axis's friction and hold it sliding against the
 * brake (epac_robust_f32.c relaxes them at the measured mean speed).  On
 * every seed the mode must stay 5x below the PI at the k_i of make
 * compare's best on this plant (1.6e5 1/s^2). */
void test_a_light_axis_with_much_friction_reverses_on_every_noise_seed(void)
{
    sil_run_result_t pi;
    sweep_plant(&rc, &PLANT_2035, EPAC_MODE_PI, 1.6e5f, 1.0f, 7u);
    run("sine:0.5:3", &pi);
    double worst = 0.0;
    for (uint64_t seed = 1u; seed <= 6u; seed++) {
        sil_run_result_t rob;
        sweep_plant(&rc, &PLANT_2035, EPAC_MODE_ROBUST, 9794.0f, 1.0f, seed);
        run("sine:0.5:3", &rob);
        if (rob.metrics.rms_err_m_per_s > worst) {
            worst = rob.metrics.rms_err_m_per_s;
        }
    }
    printf("  light axis, much friction, encoder + noise: robust worst of 6 seeds %.3g, "
           "PI k_i 1.6e5 %.3g m/s\n", worst, pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(worst * 5.0 <= pi.metrics.rms_err_m_per_s);
}

/* Plant 2035 with the model's k_ba near 1 (a narrow blend: α from 0 to 1
 * within 10 % of F), as identifications gave it: 0.898 against the plant's
 * 0.628, and 0.80 with σ̂1 twice the plant's.  The bristle is stiff for the
 * period (σ̂0 |v| dt / F = 1.7 at 0.15 m/s).  Were the bristle predictor's
 * rate the last sample's at its extrapolated speed, a sliding bristle's
 * prediction would fall short of its steady state where the axis does not
 * follow the command, α would fall in the narrow blend, the bristle step
 * overshoot to 2 F / (α0 + α1) and the force swing every few periods (0.26
 * and 0.20 m/s RMS).  With the measured mean speed in the predictor
 * (epac_robust_f32.c) both must stay below half the PI's RMS at the k_i of
 * make compare's best on this plant (1.6e5 1/s^2); measured 1.5e-3 and
 * 2.7e-3 against 8.1e-3. */
void test_a_light_axis_with_a_model_k_ba_near_1(void)
{
    sil_run_result_t pi, narrow, both;
    sweep_plant(&rc, &PLANT_2035, EPAC_MODE_PI, 1.6e5f, 1.0f, 7u);
    run("sine:0.5:3", &pi);
    sweep_plant(&rc, &PLANT_2035, EPAC_MODE_ROBUST, 9794.0f, 1.0f, 7u);
    rc.fw.model.k_ba = 0.898f;
    run("sine:0.5:3", &narrow);
    sweep_plant(&rc, &PLANT_2035, EPAC_MODE_ROBUST, 9794.0f, 2.0f, 7u);
    rc.fw.model.k_ba = 0.80f;
    run("sine:0.5:3", &both);
    printf("  light axis, model k_ba 0.898: robust %.3g; k_ba 0.80, sigma1 2x: %.3g; "
           "PI k_i 1.6e5 %.3g m/s\n", narrow.metrics.rms_err_m_per_s,
           both.metrics.rms_err_m_per_s, pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(narrow.metrics.rms_err_m_per_s * 2.0 <= pi.metrics.rms_err_m_per_s);
    TEST_ASSERT_TRUE(both.metrics.rms_err_m_per_s * 2.0 <= pi.metrics.rms_err_m_per_s);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sine_meets_the_goal);
    RUN_TEST(test_square_settles_within_the_goal);
    RUN_TEST(test_encoder_and_noise_sine_meets_the_goal);
    RUN_TEST(test_wrong_sensor_setting_costs_the_half_period_lag);
    RUN_TEST(test_force_limit_that_clips_the_sine);
    RUN_TEST(test_force_limit_on_the_square_edges);
    RUN_TEST(test_feasible_force_limit_changes_nothing);
    RUN_TEST(test_low_speed_no_worse_than_the_paper_mode);
    RUN_TEST(test_plants_that_are_not_the_model);
    RUN_TEST(test_same_seed_same_trace_bytes);
    RUN_TEST(test_integral_rescues_a_model_three_times_off);
    RUN_TEST(test_integral_stays_out_where_the_model_fits);
    RUN_TEST(test_integral_removes_a_constant_load);
    RUN_TEST(test_stiff_bristles_through_an_encoder);
    RUN_TEST(test_a_model_sigma1_off_where_the_bristles_damp_more_than_the_loop);
    RUN_TEST(test_a_light_axis_with_much_friction_reverses_on_every_noise_seed);
    RUN_TEST(test_a_light_axis_with_a_model_k_ba_near_1);
    return UNITY_END();
}
