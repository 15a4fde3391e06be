/*
 * sil_sensor.c - ideal / incremental-encoder velocity sensor with noise.
 */
#include "sil_sensor.h"
#include "sil_util.h"

#include <math.h>
#include <stddef.h>

/* Largest |count| accepted: well inside int64_t and exactly a double. */
static const double COUNT_LIMIT = 0x1.0p62;

void sil_sensor_config_default(sil_sensor_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    cfg->resolution_m = 0.0;
    cfg->noise_std_m_per_s = 0.0;
    cfg->seed = 1u;
}

int sil_sensor_config_validate(const sil_sensor_config_t *cfg, const char **bad_field)
{
    if (cfg == NULL) {
        return sil_reject(bad_field, "cfg");
    }
    if (!isfinite(cfg->resolution_m) || cfg->resolution_m < 0.0) {
        return sil_reject(bad_field, "resolution_m");
    }
    if (!isfinite(cfg->noise_std_m_per_s) || cfg->noise_std_m_per_s < 0.0) {
        return sil_reject(bad_field, "noise_std_m_per_s");
    }
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    return 0;
}

bool sil_sensor_is_encoder(const sil_sensor_t *s)
{
    return s->cfg.resolution_m > 0.0;
}

/* counts = floor(x / res); -1 if x is not finite or the count is too big. */
static int count_of(const sil_sensor_t *s, double x_m, int64_t *counts)
{
    if (!sil_sensor_is_encoder(s)) {
        *counts = 0;
        return isfinite(x_m) ? 0 : -1;
    }
    const double c = floor(x_m / s->cfg.resolution_m);
    if (!isfinite(c) || fabs(c) > COUNT_LIMIT) {
        return -1;
    }
    *counts = (int64_t)c;
    return 0;
}

int sil_sensor_reset(sil_sensor_t *s, double x0_m, double v0_m_per_s)
{
    if (s == NULL || !isfinite(v0_m_per_s)) {
        return -1;
    }
    int64_t c;
    if (count_of(s, x0_m, &c) != 0) {
        return -1;
    }
    s->counts = c;
    s->v_est_m_per_s = v0_m_per_s;
    sil_rng_seed(&s->rng, s->cfg.seed);
    return 0;
}

int sil_sensor_init(sil_sensor_t *s, const sil_sensor_config_t *cfg,
                    double x0_m, double v0_m_per_s, const char **bad_field)
{
    if (s == NULL) {
        return sil_reject(bad_field, "s");
    }
    if (sil_sensor_config_validate(cfg, bad_field) != 0) {
        return -1;
    }
    s->cfg = *cfg;
    s->counts = 0;
    s->v_est_m_per_s = 0.0;
    sil_rng_seed(&s->rng, cfg->seed);
    if (!isfinite(x0_m)) {
        return sil_reject(bad_field, "x0_m");
    }
    if (!isfinite(v0_m_per_s)) {
        return sil_reject(bad_field, "v0_m_per_s");
    }
    if (sil_sensor_reset(s, x0_m, v0_m_per_s) != 0) {
        return sil_reject(bad_field, "x0_m");
    }
    return 0;
}

int sil_sensor_read(sil_sensor_t *s, double x_m, double v_m_per_s, double dt_s,
                    double *v_meas_m_per_s)
{
    if (v_meas_m_per_s != NULL) {
        *v_meas_m_per_s = (double)NAN;
    }
    if (s == NULL || v_meas_m_per_s == NULL || !isfinite(v_m_per_s) ||
        !isfinite(dt_s) || dt_s < 0.0) {
        return -1;
    }
    int64_t c;
    if (count_of(s, x_m, &c) != 0) {
        return -1;
    }
    double v;
    if (!sil_sensor_is_encoder(s)) {
        v = v_m_per_s;
    } else if (dt_s > 0.0) {
        /* difference of two counts below 2^62 each fits int64_t */
        v = (double)(c - s->counts) * s->cfg.resolution_m / dt_s;
    } else {
        v = s->v_est_m_per_s;
    }
    s->counts = c;
    s->v_est_m_per_s = v;
    if (s->cfg.noise_std_m_per_s > 0.0) {
        v += s->cfg.noise_std_m_per_s * sil_rng_gaussian(&s->rng);
    }
    *v_meas_m_per_s = v;
    return 0;
}
