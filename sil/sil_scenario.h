/*
 * sil_scenario.h - desired velocity trajectories v_d(t) and v_d'(t).
 *
 * Specs accepted by sil_scenario_parse:
 *   sine[:AMP[:OMEGA]]    v_d = AMP sin(OMEGA t), v_d' = AMP OMEGA cos(OMEGA t);
 *                         defaults 10 m/s, 10 rad/s (the paper's section 4)
 *   square[:AMP[:PERIOD]] +AMP for the first half of each period, -AMP for the
 *                         second, v_d' = 0 (edges are steps); defaults 10 m/s,
 *                         2 s (project choice, docs/model.md). t = 0 counts as an
 *                         edge (the plant starts at rest).
 *   step[:AMP[:T0]]       0 before T0, AMP from T0 on, v_d' = 0; defaults
 *                         1 m/s, 0.5 s
 *   file:PATH             CSV with a header line, then rows t,vd[,vd_dot]
 *                         (s, m/s, m/s^2), t strictly increasing; linear
 *                         interpolation; without vd_dot the segment slope is
 *                         used; before the first / after the last sample the
 *                         end value is held with v_d' = 0.
 *   force:PATH            a force set-point f_d(t) for the drive's force mode:
 *                         CSV with a header line, then rows t,f (s, N), t
 *                         strictly increasing; linear interpolation, the end
 *                         values held before the first / after the last
 *                         sample.  sil_scenario_eval gives f_d [N] as its
 *                         first value (and the slope as its second).
 */
#ifndef SIL_SCENARIO_H
#define SIL_SCENARIO_H

#include <stddef.h>
#include <stdio.h>

/* Kind of trajectory. */
typedef enum {
    SIL_SCENARIO_NONE = 0,  /* not parsed / freed */
    SIL_SCENARIO_SINE,
    SIL_SCENARIO_SQUARE,
    SIL_SCENARIO_STEP,
    SIL_SCENARIO_FILE,
    SIL_SCENARIO_FORCE      /* force:PATH, a force set-point f_d(t) */
} sil_scenario_kind_t;

/* A parsed trajectory. Zero-initialize before the first parse; release with
 * sil_scenario_free (the file kind owns heap arrays). */
typedef struct {
    sil_scenario_kind_t kind;  /* which trajectory */
    double amp_m_per_s;        /* sine/square/step amplitude, m/s */
    double omega_rad_per_s;    /* sine angular frequency, rad/s */
    double period_s;           /* square period, s */
    double t0_s;               /* step time, s */
    size_t n;                  /* file: number of samples, count */
    double *t_s;               /* file: sample times, s (n entries) */
    double *vd_m_per_s;        /* file: desired velocity, m/s (n entries);
                                  force: the desired force, N */
    double *vd_dot_m_per_s2;   /* file: desired acceleration, m/s^2, or NULL
                                  when the file has no vd_dot column */
} sil_scenario_t;

/* Parse spec into sc (any previous content of sc is freed first). Returns 0,
 * or -1 with a message in err (when err_len > 0) naming the spec, or the file
 * and line, and sc left empty (kind NONE, nothing allocated). */
int sil_scenario_parse(const char *spec, sil_scenario_t *sc, char *err, size_t err_len);

/* Parse the CSV rows (as file:PATH reads them) from an open stream; name
 * stands for the file in messages.  Returns as sil_scenario_parse. */
int sil_scenario_parse_stream(FILE *fp, const char *name, sil_scenario_t *sc, char *err,
                              size_t err_len);

/* A force scenario (force:PATH): its values are forces for SetForce. */
int sil_scenario_is_force(const sil_scenario_t *sc);

/* v_d (m/s) and v_d' (m/s^2) at t_s (s); for a force scenario f_d (N) and
 * its slope (N/s). Either output pointer may be NULL.
 * An empty scenario gives 0, 0. */
void sil_scenario_eval(const sil_scenario_t *sc, double t_s, double *vd, double *vd_dot);

/* Time (s) since the last step discontinuity of v_d at or before t_s, or
 * INFINITY when there is none (sine, file, step before T0). */
double sil_scenario_time_since_edge(const sil_scenario_t *sc, double t_s);

/* The largest |v_d| (m/s) and |v_d'| (m/s^2) the scenario ever gives (a
 * force scenario: |f_d| in N and |f_d'| in N/s). */
void sil_scenario_bounds(const sil_scenario_t *sc, double *vd_max, double *vd_dot_max);

/* Free what sc owns and leave it empty; safe on an empty scenario. */
void sil_scenario_free(sil_scenario_t *sc);

#endif /* SIL_SCENARIO_H */
