/*
 * sil_sensor.h - velocity sensor of the SIL, read once per control period.
 *
 * Two kinds, chosen by resolution_m:
 *  - ideal (resolution_m = 0): returns the plant velocity;
 *  - incremental encoder (resolution_m > 0, m/count):
 *      counts = floor(x / resolution_m),
 *      v_meas = (counts - counts_prev) * resolution_m / dt_s.
 * Optional seeded Gaussian noise (noise_std_m_per_s > 0) is added on top of
 * either. The same seed gives the same noise sequence.
 */
#ifndef SIL_SENSOR_H
#define SIL_SENSOR_H

#include <stdbool.h>
#include <stdint.h>

#include "sil_rng.h"

/* Sensor configuration. */
typedef struct {
    double resolution_m;       /* encoder resolution, m/count; 0 = ideal */
    double noise_std_m_per_s;  /* std of additive Gaussian noise, m/s; 0 = off */
    uint64_t seed;             /* noise seed, dimensionless */
} sil_sensor_config_t;

/* Sensor instance (caller-owned). */
typedef struct {
    sil_sensor_config_t cfg;   /* validated configuration */
    sil_rng_t rng;             /* noise generator */
    int64_t counts;            /* encoder count at the last read, counts */
    double v_est_m_per_s;      /* last noise-free estimate, m/s */
} sil_sensor_t;

/* Ideal, noiseless, seed 1. */
void sil_sensor_config_default(sil_sensor_config_t *cfg);

/* 0 if usable, else -1 with *bad_field naming the member ("cfg" if NULL):
 * resolution_m and noise_std_m_per_s must be finite and >= 0. */
int sil_sensor_config_validate(const sil_sensor_config_t *cfg, const char **bad_field);

/* Validate cfg, copy it and reset the sensor at position x0_m with velocity
 * v0_m_per_s (see sil_sensor_reset). Returns 0 or -1 (bad config or bad
 * initial state; *bad_field names it, "x0_m" / "v0_m_per_s" for the state). */
int sil_sensor_init(sil_sensor_t *s, const sil_sensor_config_t *cfg,
                    double x0_m, double v0_m_per_s, const char **bad_field);

/* Restart at position x0_m and velocity v0_m_per_s, keeping the configuration:
 * the encoder count is taken from x0_m (so the first difference measures only
 * motion after the reset), the estimate returned until a period has elapsed
 * is v0_m_per_s, and the noise generator is reseeded from cfg.seed, so a reset
 * run repeats the same noise. Returns 0 or -1 (non-finite input, or x0_m too
 * large for a 64-bit count at this resolution). */
int sil_sensor_reset(sil_sensor_t *s, double x0_m, double v0_m_per_s);

/* One read at plant position x_m and velocity v_m_per_s, dt_s after the
 * previous read (or reset). Ideal: *v_meas = v_m_per_s + noise. Encoder:
 * *v_meas = delta counts * resolution / dt_s + noise; when dt_s == 0 the
 * previous estimate is repeated (the count is still updated). Returns 0, or
 * -1 with *v_meas = NaN and the sensor unchanged when an input is not finite,
 * dt_s < 0, or the count would overflow 64 bits. */
int sil_sensor_read(sil_sensor_t *s, double x_m, double v_m_per_s, double dt_s,
                    double *v_meas_m_per_s);

/* True when the sensor is an encoder (resolution_m > 0). */
bool sil_sensor_is_encoder(const sil_sensor_t *s);

#endif /* SIL_SENSOR_H */
