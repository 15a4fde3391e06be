/*
 * sil_validate.c - the firmware's own parameter validation for the tools
 * (sil_lib.h: sil_lib_param_info, sil_lib_validate): a tool that proposes
 * or checks gains asks the very code the drive runs (epac_settings_set for
 * each value, then epac_settings_validate on the whole), so tool and drive
 * cannot disagree.  No simulation runs; nothing here touches the HAL port.
 */
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "epac/epac_params.h"
#include "sil_lib.h"
#include "sil_run.h"

int sil_lib_param_info(const char *name, const char **unit, const char **doc, double *min,
                       double *max, unsigned *flags, double *value_default)
{
    if (name == NULL) {
        return -1;
    }
    const epac_param_id_t id = epac_param_find(name);
    const epac_param_info_t *info = epac_param_info(id);
    if (info == NULL) {
        return -1;
    }
    epac_settings_t s;
    epac_settings_default(&s);
    float v = 0.0f;
    (void)epac_settings_get(&s, id, &v);
    if (unit != NULL) {
        *unit = info->unit;
    }
    if (doc != NULL) {
        *doc = info->doc;
    }
    if (min != NULL) {
        *min = (double)info->min;
    }
    if (max != NULL) {
        *max = (double)info->max;
    }
    if (flags != NULL) {
        *flags = info->flags;
    }
    if (value_default != NULL) {
        *value_default = (double)v;
    }
    return (int)id;
}

/* The figures of the coupled bounds (sil_lib.h, SIL_LIB_FIG_*). */
static void figures_of(const epac_settings_t *s, double fig[SIL_LIB_FIGURES])
{
    const epac_config_f32_t *c = &s->comp;
    const double dt = (double)c->dt_s;
    fig[SIL_LIB_FIG_K_DT] = (double)c->gains.k_per_s * dt;
    fig[SIL_LIB_FIG_OBSERVER_STEP] = (double)epac_config_observer_step_number(c);
    fig[SIL_LIB_FIG_ADAPT_LOOP] = (double)epac_config_adapt_loop_number(c);
    fig[SIL_LIB_FIG_ROB_LO_DT] = (double)c->robust.lo_per_s * dt;
    fig[SIL_LIB_FIG_KI_DT2] = (double)c->gains.ki_per_s2 * dt * dt;
    fig[SIL_LIB_FIG_KI_BOUND] = 4.0 - 2.0 * (double)c->gains.k_per_s * dt;
    fig[SIL_LIB_FIG_SPEED_BOUND] = (double)epac_config_speed_bound(c);
    fig[SIL_LIB_FIG_DT] = dt;
}

int sil_lib_validate(int n, const char *const *names, const double *values, char *bad,
                     size_t bad_len, double figures[SIL_LIB_FIGURES], char *err, size_t err_len)
{
    epac_settings_t s;
    epac_settings_default(&s);
    if (bad != NULL && bad_len > 0u) {
        bad[0] = '\0';
    }
    if (err != NULL && err_len > 0u) {
        err[0] = '\0';
    }
    if (n < 0 || (n > 0 && (names == NULL || values == NULL))) {
        (void)snprintf(err, err_len, "no parameter list");
        return (int)EPAC_ERR_UNKNOWN_PARAM;
    }
    for (int i = 0; i < n; i++) {
        const epac_param_id_t id = names[i] != NULL ? epac_param_find(names[i]) : EPAC_PARAM_NONE;
        const epac_param_info_t *info = epac_param_info(id);
        if (info == NULL) {
            (void)snprintf(bad, bad_len, "%s", names[i] != NULL ? names[i] : "?");
            (void)snprintf(err, err_len, "'%s' is not a firmware parameter",
                           names[i] != NULL ? names[i] : "?");
            return (int)EPAC_ERR_UNKNOWN_PARAM;
        }
        const float v = (float)values[i];
        const epac_status_t st = epac_settings_set(&s, id, v);
        if (st != EPAC_OK) {
            (void)snprintf(bad, bad_len, "%s", info->name);
            (void)snprintf(err, err_len, "%s = %g [%s]: %s (%s)", info->name, values[i],
                           info->unit, epac_status_str(st), info->doc);
            return (int)st;
        }
    }
    if (figures != NULL) {
        figures_of(&s, figures);
    }
    epac_param_fault_t fault;
    const epac_status_t st = epac_settings_check(&s, &fault);
    if (st != EPAC_OK) {
        const epac_param_info_t *info = epac_param_info(fault.param);
        (void)snprintf(bad, bad_len, "%s", info != NULL ? info->name : "?");
        sil_param_fault_text(st, &fault, err, err_len);
    }
    return (int)st;
}
