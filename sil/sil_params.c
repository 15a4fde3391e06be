/*
 * sil_params.c - the names --set takes (see sil_params.h).
 */
#include <float.h>
#include <math.h>
#include <string.h>
#include "sil_params.h"

#define AT(member) offsetof(sil_run_config_t, member)

const sil_param_t sil_params[] = {
    {"plant.m", "mass_kg", "kg", "plant mass", AT(world.plant.mass_kg)},
    {"plant.sigma0", "sigma0_n_per_m", "N/m", "plant bristle stiffness", AT(world.plant.sigma0_n_per_m)},
    {"plant.sigma1", "sigma1_ns_per_m", "N*s/m", "plant bristle damping", AT(world.plant.sigma1_ns_per_m)},
    {"plant.sigma2", "sigma2_ns_per_m", "N*s/m", "plant viscous coefficient", AT(world.plant.sigma2_ns_per_m)},
    {"plant.fc", "fc_n", "N", "plant Coulomb level f_m", AT(world.plant.fc_n)},
    {"plant.fs", "fs_n", "N", "plant static level f_M", AT(world.plant.fs_n)},
    {"plant.vs", "vs_m_per_s", "m/s", "plant Stribeck velocity", AT(world.plant.vs_m_per_s)},
    {"plant.kba", "k_ba", "-", "plant z_ba/z_ss", AT(world.plant.k_ba)},
    {"plant.delta", "delta", "-", "plant Stribeck exponent, exp(-|v/v_s|^delta); (0, 10], model: 2",
     AT(world.plant.delta)},
    {"plant.ripple", "ripple_n", "N", "plant ripple F_r = ripple sin(2 pi x/ripple_period); >= 0, 0 = off",
     AT(world.plant.ripple_n)},
    {"plant.ripple_period", "ripple_period_m", "m", "plant ripple period in x; > 0",
     AT(world.plant.ripple_period_m)},
    {"plant.load", "load_n", "N", "plant constant load, m v' = u - f - F_r - load; > 0 pushes to -x",
     AT(world.plant.load_n)},
    {"plant.travel", "travel_m", "m", "plant end stops at x0 -+ travel (a hit fails the run); 0 = none",
     AT(world.plant.travel_m)},
    {"sensor.res", "resolution_m", "m/count", "encoder resolution, 0 = ideal velocity",
     AT(world.sensor.resolution_m)},
    {"sensor.noise", "noise_std_m_per_s", "m/s", "std of Gaussian velocity noise, 0 = off",
     AT(world.sensor.noise_std_m_per_s)},
    {"act.force_max", "force_max_n", "N", "actuator force limit, 0 = none",
     AT(world.actuator.force_max_n)},
    {"act.tau", "tau_s", "s", "actuator first-order lag, 0 = none", AT(world.actuator.tau_s)},
    {"metrics.t_start", "t_start_s", "s", "metrics window start", AT(metrics.t_start_s)},
    {"metrics.edge_window", "exclude_after_edge_s", "s", "time left out after each square edge",
     AT(metrics.exclude_after_edge_s)},
};
const size_t sil_params_count = sizeof(sil_params) / sizeof(sil_params[0]);

#undef AT

const sil_param_t *sil_param_find(const char *name)
{
    for (size_t i = 0; i < sil_params_count; i++) {
        if (strcmp(sil_params[i].name, name) == 0) {
            return &sil_params[i];
        }
    }
    return NULL;
}

const sil_param_t *sil_param_by_field(const char *prefix, const char *field)
{
    const size_t n = strlen(prefix);
    for (size_t i = 0; field != NULL && i < sil_params_count; i++) {
        if (strncmp(sil_params[i].name, prefix, n) == 0 &&
            strcmp(sil_params[i].field, field) == 0) {
            return &sil_params[i];
        }
    }
    return NULL;
}

static double *param_ref(sil_run_config_t *rc, const sil_param_t *p)
{
    return (double *)(void *)((char *)rc + p->offset);
}

double sil_param_get(const sil_run_config_t *rc, const sil_param_t *p)
{
    double v = 0.0;
    memcpy(&v, (const char *)rc + p->offset, sizeof(v));
    return v;
}

/* The range of a firmware parameter as text: "(0, 1e+09]", "0 (off) or
 * [0.001, 1e+07]", "-1 or +1", with "whole numbers in" where it applies. */
static void range_text(const epac_param_info_t *info, char *buf, size_t len)
{
    if ((info->flags & EPAC_PF_SIGN) != 0u) {
        snprintf(buf, len, "-1 or +1");
        return;
    }
    snprintf(buf, len, "%s%s%c%g, %g%c", (info->flags & EPAC_PF_ZERO_OFF) ? "0 (off) or " : "",
             (info->flags & EPAC_PF_INTEGER) ? "whole numbers in " : "",
             (info->flags & EPAC_PF_MIN_EXCL) ? '(' : '[', (double)info->min, (double)info->max,
             (info->flags & EPAC_PF_MAX_EXCL) ? ')' : ']');
}

sil_status_t sil_params_set(sil_run_config_t *rc, const char *name, double value,
                            char *err, size_t err_len)
{
    if (!isfinite(value)) {
        snprintf(err, err_len, "--set %s: not a finite number", name);
        return SIL_ERR_CONFIG;
    }
    const sil_param_t *sp = sil_param_find(name);
    if (sp != NULL) {
        *param_ref(rc, sp) = value;
        return SIL_OK;
    }
    const epac_param_id_t id = epac_param_find(name);
    const epac_param_info_t *info = epac_param_info(id);
    if (info == NULL) {
        snprintf(err, err_len, "unknown parameter '%s' (epac-sil --help lists them)", name);
        return SIL_ERR_CONFIG;
    }
    if (fabs(value) > (double)FLT_MAX) {
        snprintf(err, err_len, "--set %s: %g does not fit a float32", name, value);
        return SIL_ERR_CONFIG;
    }
    if (value != 0.0 && (float)value == 0.0f) {
        snprintf(err, err_len, "--set %s: %g underflows to 0 in float32 (which means %s)", name,
                 value, (info->flags & EPAC_PF_ZERO_OFF) ? "off" : "zero");
        return SIL_ERR_CONFIG;
    }
    epac_settings_t s = {.comp = rc->fw, .drive = rc->drive};
    const epac_status_t st = epac_settings_set(&s, id, (float)value);
    if (st != EPAC_OK) {
        char range[96];
        range_text(info, range, sizeof(range));
        snprintf(err, err_len, "--set %s: %g is outside the range of %s, %s [%s]", name, value,
                 name, range, info->unit);
        return SIL_ERR_CONFIG;
    }
    rc->fw = s.comp;
    rc->drive = s.drive;
    if (id == EPAC_PARAM_DT) {
        rc->rate_hz = 1.0 / value;   /* dt and --rate are one setting */
    }
    /* a bare model name keeps the firmware's model and the plant matched */
    char plant_name[32];
    snprintf(plant_name, sizeof(plant_name), "plant.%s", name);
    const sil_param_t *pp = (id < EPAC_PARAM_L1) ? sil_param_find(plant_name) : NULL;
    if (pp != NULL) {
        *param_ref(rc, pp) = value;
    }
    return SIL_OK;
}
