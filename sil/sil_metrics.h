/*
 * sil_metrics.h - figures of merit of one SIL run, accumulated per control tick.
 *
 * Window statistics (tracking error v - v_d and observer error z - zhat) use
 * only ticks with t >= t_start_s that are not within exclude_after_edge_s
 * after a step edge of v_d. Run statistics (alpha_hat range and final value,
 * max |u|) use every tick. Streaming: O(1) storage, no heap.
 */
#ifndef SIL_METRICS_H
#define SIL_METRICS_H

#include <stdint.h>

/* Metrics configuration. */
typedef struct {
    double t_start_s;             /* start of the window, s (default 1) */
    double exclude_after_edge_s;  /* ticks this soon after an edge are left out, s (default 0.2) */
} sil_metrics_config_t;

/* One control tick's sample. */
typedef struct {
    double t_s;                /* time, s */
    double v_m_per_s;          /* plant velocity v, m/s */
    double vd_m_per_s;         /* desired velocity v_d, m/s */
    double z_m;                /* plant bristle deflection z, m */
    double zhat_m;             /* observer estimate zhat, m */
    double alpha_hat;          /* adapted alpha estimate, dimensionless */
    double u_n;                /* commanded force, N */
    double time_since_edge_s;  /* time since the last v_d edge, s (INFINITY if none) */
} sil_metrics_sample_t;

/* Accumulator (caller-owned). */
typedef struct {
    sil_metrics_config_t cfg;  /* validated configuration */
    double sum_sq_err;         /* sum of (v - v_d)^2 in the window, m^2/s^2 */
    double max_abs_err;        /* max |v - v_d| in the window, m/s */
    double sum_sq_zerr;        /* sum of (z - zhat)^2 in the window, m^2 */
    double alpha_min;          /* min alpha_hat over the run, dimensionless */
    double alpha_max;          /* max alpha_hat over the run, dimensionless */
    double alpha_final;        /* alpha_hat of the last tick, dimensionless */
    double max_abs_u_n;        /* max |u| over the run, N */
    uint64_t n_total;          /* ticks offered (finite ones), count */
    uint64_t n_window;         /* ticks used by the window statistics, count */
    uint64_t n_excluded;       /* ticks after t_start left out near edges, count */
    uint64_t n_nonfinite;      /* ticks rejected for a NaN/Inf value, count */
} sil_metrics_t;

/* Final figures. */
typedef struct {
    double rms_err_m_per_s;    /* RMS(v - v_d) over the window, m/s (NaN if empty) */
    double max_abs_err_m_per_s;/* max |v - v_d| over the window, m/s (NaN if empty) */
    double rms_zerr_m;         /* RMS(z - zhat) over the window, m (NaN if empty) */
    double alpha_min;          /* min alpha_hat, dimensionless (NaN if no ticks) */
    double alpha_max;          /* max alpha_hat, dimensionless (NaN if no ticks) */
    double alpha_final;        /* last alpha_hat, dimensionless (NaN if no ticks) */
    double max_abs_u_n;        /* max |u|, N (NaN if no ticks) */
    uint64_t n_total;          /* finite ticks, count */
    uint64_t n_window;         /* window ticks, count */
    uint64_t n_excluded;       /* edge-excluded ticks, count */
    uint64_t n_nonfinite;      /* rejected non-finite ticks, count */
} sil_metrics_result_t;

/* t_start 1 s, edge exclusion 0.2 s. */
void sil_metrics_config_default(sil_metrics_config_t *cfg);

/* 0 if usable, else -1 with *bad_field naming the member ("cfg" if NULL):
 * t_start_s finite; exclude_after_edge_s finite and >= 0. */
int sil_metrics_config_validate(const sil_metrics_config_t *cfg, const char **bad_field);

/* Validate and copy cfg, clear all sums and counts. Returns 0 or -1. */
int sil_metrics_init(sil_metrics_t *m, const sil_metrics_config_t *cfg,
                     const char **bad_field);

/* Accumulate one tick. Returns 0, or -1 when any field except
 * time_since_edge_s is NaN/Inf or time_since_edge_s is NaN or negative: the
 * tick is then counted in n_nonfinite and not accumulated, and
 * sil_metrics_result reports the run as failed. */
int sil_metrics_add(sil_metrics_t *m, const sil_metrics_sample_t *s);

/* Fill r. Returns 0, or -1 when any tick was rejected or the window is empty
 * (r is still filled; empty statistics are NaN). */
int sil_metrics_result(const sil_metrics_t *m, sil_metrics_result_t *r);

#endif /* SIL_METRICS_H */
