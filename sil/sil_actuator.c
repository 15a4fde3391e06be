/*
 * sil_actuator.c - force limit and exactly discretized first-order lag.
 */
#include "sil_actuator.h"
#include "sil_util.h"

#include <math.h>
#include <stddef.h>

void sil_actuator_config_default(sil_actuator_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    cfg->force_max_n = 0.0;
    cfg->tau_s = 0.0;
}

int sil_actuator_config_validate(const sil_actuator_config_t *cfg, const char **bad_field)
{
    if (cfg == NULL) {
        return sil_reject(bad_field, "cfg");
    }
    if (!isfinite(cfg->force_max_n) || cfg->force_max_n < 0.0) {
        return sil_reject(bad_field, "force_max_n");
    }
    if (!isfinite(cfg->tau_s) || cfg->tau_s < 0.0) {
        return sil_reject(bad_field, "tau_s");
    }
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    return 0;
}

/* Symmetric saturation at force_max_n (when enabled). */
static double limit(const sil_actuator_t *a, double u_n)
{
    const double m = a->cfg.force_max_n;
    if (m > 0.0) {
        if (u_n > m) {
            return m;
        }
        if (u_n < -m) {
            return -m;
        }
    }
    return u_n;
}

int sil_actuator_init(sil_actuator_t *a, const sil_actuator_config_t *cfg,
                      const char **bad_field)
{
    if (a == NULL) {
        return sil_reject(bad_field, "a");
    }
    if (sil_actuator_config_validate(cfg, bad_field) != 0) {
        return -1;
    }
    a->cfg = *cfg;
    a->y_n = 0.0;
    return 0;
}

int sil_actuator_reset(sil_actuator_t *a, double y0_n)
{
    if (a == NULL || !isfinite(y0_n)) {
        return -1;
    }
    a->y_n = limit(a, y0_n);
    return 0;
}

double sil_actuator_apply(sil_actuator_t *a, double u_cmd_n, double h_s)
{
    if (a == NULL || !isfinite(u_cmd_n) || !isfinite(h_s) || h_s <= 0.0) {
        return (double)NAN;
    }
    const double u = limit(a, u_cmd_n);
    if (a->cfg.tau_s <= 0.0) {
        a->y_n = u;
        return u;
    }
    const double r = h_s / a->cfg.tau_s;
    const double one_minus_beta = -expm1(-r);   /* 1 - exp(-h/tau), accurate */
    const double y0 = a->y_n;
    const double mean = u + (y0 - u) * (one_minus_beta / r);
    a->y_n = y0 + (u - y0) * one_minus_beta;
    return mean;
}
