/*
 * sil_mc.c - one Monte Carlo run of the closed loop (see sil_mc.h).
 */
#include "sil_mc.h"

#include <math.h>
#include <stdio.h>
#include <string.h>
#include "epac/epac_app.h"
#include "epac/epac_hal.h"
#include "sil_port.h"
#include "sil_rng.h"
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
 * Read through the firmware's read-only API (epac_compensator.h). */
static bool estimates_ok(const epac_compensator_f32_t *c)
{
    const epac_comp_out_f32_t *o = epac_compensator_output(c);
    if (!(o->alpha_hat >= 0.0f && o->alpha_hat <= 1.0f) || !isfinite(o->zhat_m) ||
        !isfinite(o->vhat_m_per_s)) {
        return false;
    }
    epac_robust_estimates_t e;
    if (!epac_compensator_estimates(c, &e)) {
        return true;            /* no estimates but α̂ in the other modes */
    }
    for (int i = 0; i < EPAC_ROB_NPAR; i++) {
        if (!(e.theta[i] > 0.0f && e.theta[i] >= e.lo[i] && e.theta[i] <= e.hi[i])) {
            return false;
        }
    }
    const double z_max = (double)e.f_max_n / (double)e.theta[EPAC_ROB_SIGMA0];
    return fabs((double)o->zhat_m) <= z_max * (1.0 + 1.0e-6);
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
    sil_world_config_t wc;
    sil_world_config_default(&wc);
    sil_mc_plant(&mc->base, &d, &wc.plant);
    wc.sensor.resolution_m = mc->sensor_res_m;
    wc.sensor.noise_std_m_per_s = mc->sensor_noise_m_per_s;
    wc.sensor.seed = sil_mc_sensor_seed(mc->seed, index);
    wc.actuator.force_max_n = mc->actuator_force_max_n;
    sil_world_t world;
    const char *bad = NULL;
    if (sil_world_init(&world, &wc, &bad) != 0) {
        snprintf(err, err_len, "invalid world parameter '%s'", bad ? bad : "?");
        return -1;
    }
    sil_metrics_t metrics;
    if (sil_metrics_init(&metrics, &mc->metrics, &bad) != 0) {
        snprintf(err, err_len, "invalid metrics parameter '%s'", bad ? bad : "?");
        return -1;
    }
    const double dt = 1.0 / mc->rate_hz;
    epac_config_f32_t cfg = *fw;
    cfg.dt_s = (float)dt;
    /* the application alone, as epac-sil --bus none runs it inside the
     * drive: the drive would switch the power stage on at Enable; here it
     * is on from the start, so that the port hands the force to the world */
    sil_port_t port;
    sil_port_init(&port, &world);
    port.motor_enabled = true;
    sil_port_bind(&port);
    epac_app_t app;
    epac_param_id_t bad_param = EPAC_PARAM_NONE;
    epac_status_t st = epac_app_init(&app, &cfg, &bad_param);
    if (st != EPAC_OK) {
        const epac_param_info_t *info = epac_param_info(bad_param);
        snprintf(err, err_len, "invalid firmware parameter '%s': %s",
                 info ? info->name : "?", epac_status_str(st));
        sil_port_bind(NULL);
        return -1;
    }
    epac_app_enable(&app, true);

    const uint64_t n_ticks = (uint64_t)llround(mc->duration_s / dt);
    double a_min = INFINITY;
    double a_max = -INFINITY;
    for (uint64_t n = 0; n < n_ticks; n++) {
        const double t = (double)n * dt;
        double vd = 0.0;
        double vd_dot = 0.0;
        sil_scenario_eval(sc, t, &vd, &vd_dot);
        (void)epac_app_set_setpoint(&app, (float)vd, (float)vd_dot);
        st = epac_app_tick(&app);
        if (st != EPAC_OK) {
            r->faults++;
            if (st == EPAC_ERR_DIVERGED) {
                r->diverged = true;
            }
        }
        const epac_compensator_f32_t *c = epac_app_compensator(&app);
        if (!estimates_ok(c)) {
            r->ticks_out_of_bounds++;
        }
        a_min = fmin(a_min, (double)c->out.alpha_hat);
        a_max = fmax(a_max, (double)c->out.alpha_hat);
        const sil_plant_state_t *ps = sil_world_state(&world);
        const sil_metrics_sample_t ms = {
            .t_s = t,
            .v_m_per_s = ps->v_m_per_s,
            .vd_m_per_s = vd,
            .z_m = ps->z_m,
            .zhat_m = (double)c->out.zhat_m,
            .alpha_hat = (double)c->out.alpha_hat,
            .u_n = port.u_cmd_n,
            .time_since_edge_s = sil_scenario_time_since_edge(sc, t),
        };
        (void)sil_metrics_add(&metrics, &ms);
        r->ticks++;
        if (!isfinite(ps->v_m_per_s) || fabs(ps->v_m_per_s - vd) > SIL_MC_RUNAWAY_M_PER_S ||
            sil_port_advance(&port, dt) != 0) {
            r->diverged = true;
            break;
        }
    }
    sil_metrics_result_t mr;
    (void)sil_metrics_result(&metrics, &mr);
    r->rms_err_m_per_s = mr.rms_err_m_per_s;
    r->max_err_m_per_s = mr.max_abs_err_m_per_s;
    r->alpha_min = a_min;
    r->alpha_max = a_max;
    const epac_compensator_f32_t *comp = epac_app_compensator(&app);
    r->alpha_final = (double)epac_compensator_output(comp)->alpha_hat;
    r->saturations = comp->counters.saturations;
    epac_robust_estimates_t est;
    if (epac_compensator_estimates(comp, &est)) {
        for (int i = 0; i < EPAC_ROB_NPAR; i++) {
            r->theta_final[i] = (double)est.theta[i];
        }
    }
    if (r->diverged || !isfinite(r->rms_err_m_per_s)) {
        r->diverged = true;
    }
    sil_port_bind(NULL);
    return 0;
}
