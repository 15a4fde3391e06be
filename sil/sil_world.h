/*
 * sil_world.h - the SIL "world": actuator -> plant -> sensor.
 *
 * Per control period dt_s the command u_cmd is held; the period is split into
 * `substeps` RK4 steps of the plant (eqs. (2), (3), (8)), and the command
 * passes through the actuator on every substep. The controller only sees
 * sil_world_measure().
 */
#ifndef SIL_WORLD_H
#define SIL_WORLD_H

#include <stdbool.h>

#include "sil_actuator.h"
#include "sil_plant.h"
#include "sil_sensor.h"

/* Default number of RK4 substeps per control period. */
#define SIL_WORLD_SUBSTEPS_DEFAULT 10u

/* World configuration. */
typedef struct {
    sil_plant_params_t plant;        /* plant parameters (units inside) */
    sil_actuator_config_t actuator;  /* force limit and lag (units inside) */
    sil_sensor_config_t sensor;      /* velocity sensor (units inside) */
    unsigned substeps;               /* RK4 substeps per control period, count, >= 1 */
} sil_world_config_t;

/* World instance (caller-owned). */
typedef struct {
    sil_world_config_t cfg;   /* validated configuration */
    sil_plant_t plant;        /* plant state and time */
    sil_actuator_t act;       /* actuator state */
    sil_sensor_t sensor;      /* sensor state */
    double applied_force_n;   /* force the plant saw over the last substep, N */
    double t_last_read_s;     /* plant time of the last sensor read, s */
    double v_meas_m_per_s;    /* value returned by the last read, m/s */
    bool read_fresh;          /* true when v_meas is from the current time */
} sil_world_t;

/* Paper Table 1 plant, ideal actuator, ideal noiseless sensor, 10 substeps. */
void sil_world_config_default(sil_world_config_t *cfg);

/* 0 if usable, else -1 and *bad_field names the bad member (the plant's,
 * actuator's or sensor's own field name, or "substeps"; "cfg" if NULL). */
int sil_world_config_validate(const sil_world_config_t *cfg, const char **bad_field);

/* Validate and copy cfg, start at rest at the origin (all state zero, t = 0).
 * Returns 0 or -1 (see sil_world_config_validate). */
int sil_world_init(sil_world_t *w, const sil_world_config_t *cfg, const char **bad_field);

/* Restart from state s0 at t = 0 (sil_plant_start: the end stops centred
 * on s0->x_m, no hits): actuator output 0, sensor counts from s0->x_m,
 * sensor estimate s0->v_m_per_s, noise reseeded. Returns 0 or -1 (s0 NULL
 * or not finite; the world is then unchanged). */
int sil_world_reset(sil_world_t *w, const sil_plant_state_t *s0);

/* Advance one control period of dt_s (s) with the command u_cmd_n (N) held.
 * Returns 0, or -1 and leaves the world unchanged when u_cmd_n is not finite
 * or dt_s is not finite and > 0. */
int sil_world_advance(sil_world_t *w, double u_cmd_n, double dt_s);

/* The sensor's velocity (m/s), read over the time since the previous read.
 * Calling it again without an advance returns the same value (no new noise
 * draw). NaN if the plant state has become non-finite. */
double sil_world_measure(sil_world_t *w);

/* Force the plant saw over the last substep (N); 0 before the first advance. */
double sil_world_applied_force_n(const sil_world_t *w);

/* Plant time, s. */
double sil_world_time_s(const sil_world_t *w);

/* Current plant state (read-only view). */
const sil_plant_state_t *sil_world_state(const sil_world_t *w);

/* The plant itself (read-only view): its end-stop hits and their time. */
const sil_plant_t *sil_world_plant(const sil_world_t *w);

#endif /* SIL_WORLD_H */
