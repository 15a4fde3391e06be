/*
 * f405_dac.h - force [N] to the 12-bit DAC code of the torque-mode
 * amplifier's command input.  Pure logic; the port writes the code to
 * DAC_DHR12R1 (PA4).
 *
 * The DAC drives 0..vref_v; the amplifier's ±10 V command input sits behind
 * a level shifter whose zero is zero_v (typically vref/2), so
 *
 *   V_dac = zero_v + force_n * v_per_n,   code = round(V_dac / vref_v * 4095),
 *
 * with |force| clipped to force_limit_n first.  Validation requires the
 * whole ±force_limit_n range to map inside [0, vref_v]: the clip is then
 * always the force limit, never a silent DAC rail.  v_per_n may be negative
 * (an inverting stage).  The zero-force code is precomputed: the fault
 * handlers write it without any arithmetic.
 */
#ifndef F405_DAC_H
#define F405_DAC_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_status.h"

#define F405_DAC_CODE_MAX 4095u

typedef struct {
    float vref_v;           /**< DAC reference voltage [V] (VDDA, 3.3 V) */
    float zero_v;           /**< DAC voltage that means 0 N [V] */
    float v_per_n;          /**< DAC volts per newton [V/N] (non-zero) */
    float force_limit_n;    /**< largest |force| the port commands [N] */
} f405_dac_config_t;

typedef struct {
    float code_per_n;       /**< DAC codes per newton */
    float zero_code_f;      /**< zero-force code, unrounded */
    float force_limit_n;    /**< from the config */
    uint16_t zero_code;     /**< zero-force code */
} f405_dac_t;

/** EPAC_ERR_RANGE when a field is not finite, vref <= 0, v_per_n = 0,
 *  force_limit_n <= 0, or ±force_limit_n leaves [0, vref]. */
epac_status_t f405_dac_init(f405_dac_t *S, const f405_dac_config_t *cfg);

/** The DAC config for the board settings amp_n_per_v [N/V] (> 0, the force
 *  per volt of the DAC's output) and amp_offset_v [V] (the output for 0 N),
 *  on base's reference: v_per_n = 1 / amp_n_per_v, zero_v = amp_offset_v,
 *  and the force limit the smaller of base's and what the output range
 *  reaches on both sides of zero.  EPAC_ERR_RANGE when the offset leaves
 *  no room on one side (outside (0, vref)) or the result does not validate
 *  (f405_dac_init). */
epac_status_t f405_dac_config_for_board(const f405_dac_config_t *base, float amp_n_per_v,
                                        float amp_offset_v, f405_dac_config_t *out);

/** The code for force_n, clipped to ±force_limit_n (*clipped tells);
 *  a non-finite force gives the zero-force code and EPAC_ERR_ACTUATOR. */
epac_status_t f405_dac_code(const f405_dac_t *S, float force_n, uint16_t *code,
                            bool *clipped);

/** The force [N] a code stands for (for telemetry of what was applied). */
float f405_dac_force_of_code(const f405_dac_t *S, uint16_t code);

#endif /* F405_DAC_H */
