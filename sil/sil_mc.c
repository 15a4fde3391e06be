/*
 * sil_mc.c - one Monte Carlo run of the closed loop (see sil_mc.h).
 */
#include "sil_mc.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include "epac/epac_drive.h"
#include "sil_rng.h"
#include "sil_run.h"
#include "sil_session.h"
#include "sil_world.h"

const char *const sil_mc_param_names[SIL_MC_NPARAM] = {"m", "sigma0", "sigma1", "sigma2",
                                                       "fc", "fs"};

/* Streams of the per-run seeds: the draws and the sensor noise come from
 * different generators, so changing one never shifts the other. */
#define MC_STREAM_DRAW 0x6D632D64726177ull  /* "mc-draw" */
#define MC_STREAM_NOISE 0x6D632D6E6F6973ull /* "mc-nois" */

/* A well-mixed 64-bit word from (seed, index, stream): splitmix64's
 * finaliser over their combination.  Deterministic on every host. */
static uint64_t mix(uint64_t seed, uint64_t index, uint64_t stream)
{
    uint64_t z = seed * 0x9E3779B97F4A7C15ull + index * 0xD1B54A32D192ED03ull + stream;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    return z ^ (z >> 31);
}

void sil_mc_config_default(sil_mc_config_t *mc)
{
    memset(mc, 0, sizeof(*mc));
    mc->seed = 1u;
    mc->spread = 0.3;
    sil_plant_params_default(&mc->base);
    mc->sensor_res_m = 1.0e-6;
    mc->sensor_noise_m_per_s = 1.0e-3;
    mc->actuator_force_max_n = 0.0;
    mc->rate_hz = 1000.0;
    mc->duration_s = 10.0;
    sil_metrics_config_default(&mc->metrics);
}

void sil_mc_draw(uint64_t seed, uint64_t index, double spread, sil_mc_draw_t *d)
{
    sil_rng_t rng;
    sil_rng_seed(&rng, mix(seed, index, MC_STREAM_DRAW));
    for (int i = 0; i < SIL_MC_NPARAM; i++) {
        d->factor[i] = 1.0 + spread * (2.0 * sil_rng_uniform(&rng) - 1.0);
    }
}

uint64_t sil_mc_sensor_seed(uint64_t seed, uint64_t index)
{
    return mix(seed, index, MC_STREAM_NOISE);
}

void sil_mc_plant(const sil_plant_params_t *base, const sil_mc_draw_t *d, sil_plant_params_t *p)
{
    *p = *base;
    p->mass_kg *= d->factor[SIL_MC_M];
    p->sigma0_n_per_m *= d->factor[SIL_MC_SIGMA0];
    p->sigma1_ns_per_m *= d->factor[SIL_MC_SIGMA1];
    p->sigma2_ns_per_m *= d->factor[SIL_MC_SIGMA2];
    p->fc_n *= d->factor[SIL_MC_FC];
    p->fs_n *= d->factor[SIL_MC_FS];
    if (p->fs_n < p->fc_n) {
        p->fs_n = p->fc_n;   /* f_M >= f_m (only reachable for spreads > 0.6) */
    }
}

/* The estimates of this tick inside their physical bounds (sil_mc.h)?
 * Read from the drive's status snapshot and its read-only estimates
 * (epac_drive_estimates), as any caller outside the firmware reads them. */
static bool estimates_ok(const epac_drive_t *d, const epac_drive_status_t *st)
{
    if (!(st->alpha_hat >= 0.0f && st->alpha_hat <= 1.0f) || !isfinite(st->zhat_m) ||
        !isfinite(st->vhat_m_per_s)) {
        return false;
    }
    epac_robust_estimates_t e;
    if (!epac_drive_estimates(d, &e)) {
        return true;            /* no estimates but α̂ in the other modes */
    }
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        if (!(e.theta[i] > 0.0f && e.theta[i] >= e.lo[i] && e.theta[i] <= e.hi[i])) {
            return false;
        }
    }
    const double z_max = (double)e.f_max_n / (double)e.theta[EPAC_ROB_SIGMA0];
    return fabs((double)st->zhat_m) <= z_max * (1.0 + 1.0e-6);
}

/* The run's settings: epac-sil --bus none --paper on the drawn world (a
 * set-point per tick through the drive's API, used as it is: no a_max),
 * the firmware config fw at the Monte Carlo's rate. */
static void run_config(const sil_mc_config_t *mc, const epac_config_f32_t *fw,
                       const sil_mc_draw_t *d, uint64_t index, sil_run_config_t *rc)
{
    sil_run_config_default(rc);
    sil_run_config_paper(rc);
    rc->fw = *fw;
    rc->bus_spec = NULL;
    rc->rate_hz = mc->rate_hz;
    rc->duration_s = mc->duration_s;
    rc->metrics = mc->metrics;
    sil_mc_plant(&mc->base, d, &rc->world.plant);
    rc->world.sensor.resolution_m = mc->sensor_res_m;
    rc->world.sensor.noise_std_m_per_s = mc->sensor_noise_m_per_s;
    rc->world.sensor.seed = sil_mc_sensor_seed(mc->seed, index);
    rc->world.actuator.force_max_n = mc->actuator_force_max_n;
}

int sil_mc_run(const sil_mc_config_t *mc, const epac_config_f32_t *fw, const sil_scenario_t *sc,
               uint64_t index, sil_mc_result_t *r, char *err, size_t err_len)
{
    memset(r, 0, sizeof(*r));
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        r->theta_final[i] = (double)NAN;
    }
    if (!(mc->rate_hz > 0.0) || !(mc->duration_s > 0.0) || !isfinite(mc->rate_hz) ||
        !isfinite(mc->duration_s) || !(mc->spread >= 0.0 && mc->spread <= 0.9)) {
        snprintf(err, err_len, "invalid Monte Carlo setting (rate, duration or spread)");
        return -1;
    }
    sil_mc_draw_t d;
    sil_mc_draw(mc->seed, index, mc->spread, &d);
    sil_run_config_t rc;
    run_config(mc, fw, &d, index, &rc);
    if (sil_run_check(&rc, err, err_len) != SIL_OK) {
        return -1;
    }
    /* the session of epac-sil --bus none: the drive, its port, the world,
     * the metrics (which count the ticks in OperationEnabled) */
    sil_session_t s;
    if (sil_session_open(&s, &rc, NULL, err, err_len) != SIL_OK) {
        return -1;
    }
    (void)epac_drive_command(&s.node.drive, EPAC_DRIVE_CMD_ENABLE);
    const uint64_t n_ticks = (uint64_t)llround(mc->duration_s * mc->rate_hz);
    double a_min = INFINITY;
    double a_max = -INFINITY;
    char step_err[160] = "";
    for (uint64_t n = 0; n < n_ticks; n++) {
        const double t = sil_session_time_s(&s);
        double vd = 0.0;
        double vd_dot = 0.0;
        sil_scenario_eval(sc, t, &vd, &vd_dot);
        (void)epac_drive_set_velocity(&s.node.drive, (float)vd, (float)vd_dot);
        const sil_status_t st = sil_session_step(&s, vd, vd_dot,
                                                 sil_scenario_time_since_edge(sc, t),
                                                 step_err, sizeof(step_err));
        const epac_drive_status_t *ds = &s.status;
        if (ds->state == EPAC_STATE_FAULT) {
            r->faults++;
            if (ds->fault == EPAC_FAULT_DIVERGED) {
                r->diverged = true;
            }
        }
        if (!estimates_ok(&s.node.drive, ds)) {
            r->ticks_out_of_bounds++;
        }
        a_min = fmin(a_min, (double)ds->alpha_hat);
        a_max = fmax(a_max, (double)ds->alpha_hat);
        r->ticks++;
        const sil_plant_state_t *ps = sil_world_state(&s.world);
        if (st != SIL_OK || !isfinite(ps->v_m_per_s) ||
            fabs(ps->v_m_per_s - vd) > SIL_MC_RUNAWAY_M_PER_S) {
            r->diverged = true;
            break;
        }
    }
    epac_robust_estimates_t est;
    if (epac_drive_estimates(&s.node.drive, &est)) {
        for (int i = 0; i < EPAC_ROB_NPAR; i++) {
            r->theta_final[i] = (double)est.theta[i];
        }
    }
    sil_run_result_t res;
    sil_session_close(&s, &res);
    r->rms_err_m_per_s = res.metrics.rms_err_m_per_s;
    r->max_err_m_per_s = res.metrics.max_abs_err_m_per_s;
    r->alpha_min = a_min;
    r->alpha_max = a_max;
    r->alpha_final = (double)res.drive.alpha_hat;
    r->saturations = res.drive.comp.saturations;
    if (r->diverged || !isfinite(r->rms_err_m_per_s)) {
        r->diverged = true;
    }
    return 0;
}
