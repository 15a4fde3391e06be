/*
 * sil_metrics.c - streaming tracking / estimation metrics.
 */
#include "sil_metrics.h"
#include "sil_util.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

#define METRICS_TIME_SLACK_S 1.0e-9

void sil_metrics_config_default(sil_metrics_config_t *cfg)
{
    if (cfg == NULL) {
        return;
    }
    cfg->t_start_s = 1.0;
    cfg->exclude_after_edge_s = 0.2;
}

int sil_metrics_config_validate(const sil_metrics_config_t *cfg, const char **bad_field)
{
    if (cfg == NULL) {
        return sil_reject(bad_field, "cfg");
    }
    if (!isfinite(cfg->t_start_s)) {
        return sil_reject(bad_field, "t_start_s");
    }
    if (!isfinite(cfg->exclude_after_edge_s) || cfg->exclude_after_edge_s < 0.0) {
        return sil_reject(bad_field, "exclude_after_edge_s");
    }
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    return 0;
}

int sil_metrics_init(sil_metrics_t *m, const sil_metrics_config_t *cfg,
                     const char **bad_field)
{
    if (m == NULL) {
        return sil_reject(bad_field, "m");
    }
    if (sil_metrics_config_validate(cfg, bad_field) != 0) {
        return -1;
    }
    m->cfg = *cfg;
    m->sum_sq_err = 0.0;
    m->max_abs_err = 0.0;
    m->sum_sq_zerr = 0.0;
    m->alpha_min = 0.0;
    m->alpha_max = 0.0;
    m->alpha_final = 0.0;
    m->max_abs_u_n = 0.0;
    m->n_total = 0;
    m->n_window = 0;
    m->n_excluded = 0;
    m->n_nonfinite = 0;
    return 0;
}

static bool sample_ok(const sil_metrics_sample_t *s)
{
    return isfinite(s->t_s) && isfinite(s->v_m_per_s) && isfinite(s->vd_m_per_s) &&
           isfinite(s->z_m) && isfinite(s->zhat_m) && isfinite(s->alpha_hat) &&
           isfinite(s->u_n) && !isnan(s->time_since_edge_s) &&
           s->time_since_edge_s >= 0.0;
}

int sil_metrics_add(sil_metrics_t *m, const sil_metrics_sample_t *s)
{
    if (m == NULL) {
        return -1;
    }
    if (s == NULL || !sample_ok(s)) {
        m->n_nonfinite++;
        return -1;
    }
    if (m->n_total == 0) {
        m->alpha_min = s->alpha_hat;
        m->alpha_max = s->alpha_hat;
    } else {
        m->alpha_min = fmin(m->alpha_min, s->alpha_hat);
        m->alpha_max = fmax(m->alpha_max, s->alpha_hat);
    }
    m->alpha_final = s->alpha_hat;
    m->max_abs_u_n = fmax(m->max_abs_u_n, fabs(s->u_n));
    m->n_total++;

    /* Window edges are compared with a 1 ns slack: tick times are n dt in
     * double, so t = 1.2 s may come out as 1.19999999999999996 s, and the
     * boundary sample must not depend on that last bit. */
    if (s->t_s < m->cfg.t_start_s - METRICS_TIME_SLACK_S) {
        return 0;
    }
    if (s->time_since_edge_s < m->cfg.exclude_after_edge_s - METRICS_TIME_SLACK_S) {
        m->n_excluded++;
        return 0;
    }
    const double e = s->v_m_per_s - s->vd_m_per_s;
    const double ez = s->z_m - s->zhat_m;
    m->sum_sq_err += e * e;
    m->max_abs_err = fmax(m->max_abs_err, fabs(e));
    m->sum_sq_zerr += ez * ez;
    m->n_window++;
    return 0;
}

int sil_metrics_result(const sil_metrics_t *m, sil_metrics_result_t *r)
{
    if (m == NULL || r == NULL) {
        return -1;
    }
    const double nan = (double)NAN;
    if (m->n_window > 0) {
        const double n = (double)m->n_window;
        r->rms_err_m_per_s = sqrt(m->sum_sq_err / n);
        r->max_abs_err_m_per_s = m->max_abs_err;
        r->rms_zerr_m = sqrt(m->sum_sq_zerr / n);
    } else {
        r->rms_err_m_per_s = nan;
        r->max_abs_err_m_per_s = nan;
        r->rms_zerr_m = nan;
    }
    if (m->n_total > 0) {
        r->alpha_min = m->alpha_min;
        r->alpha_max = m->alpha_max;
        r->alpha_final = m->alpha_final;
        r->max_abs_u_n = m->max_abs_u_n;
    } else {
        r->alpha_min = nan;
        r->alpha_max = nan;
        r->alpha_final = nan;
        r->max_abs_u_n = nan;
    }
    r->n_total = m->n_total;
    r->n_window = m->n_window;
    r->n_excluded = m->n_excluded;
    r->n_nonfinite = m->n_nonfinite;
    return (m->n_nonfinite == 0 && m->n_window > 0) ? 0 : -1;
}
