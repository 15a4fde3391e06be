/*
 * f405_encoder.h - quadrature counts to velocity, with the sensor checks of
 * the board port.  Pure logic (no registers): the port reads TIM2->CNT once
 * per control tick and hands the count here; tests/test_f405_encoder.c runs
 * it on the host.
 *
 *   v = (count - count_prev) * resolution / dt     [m/s]
 *
 * - Wrap: the difference is taken modulo 2^32 as a signed 32-bit number, so
 *   a 32-bit timer (TIM2/TIM5) wrapping between two reads is harmless as long
 *   as fewer than 2^31 counts pass in one period.
 * - Implausible jump: |Δcount| above what v_max_m_per_s can produce in one
 *   period (a glitch, a noise burst on the A/B lines, a counter reset) is
 *   EPAC_ERR_SENSOR; the count is re-based so one glitch costs one period.
 * - Stall: the encoder does not count while the amplifier pushes with at
 *   least push_force_n.  One such period can be a velocity reversal (the
 *   displacement over a period of constant force can be 0 when v crosses 0
 *   mid-period); more than stall_periods in a row cannot, if push_force_n
 *   accelerates the mass by more than 2 counts per period^2 beyond
 *   break-away.  Then every period returns EPAC_ERR_SENSOR until the count
 *   moves or the amplifier is disabled.  The 0 N the drive commands after a
 *   sensor error does not clear the suspicion (it is the drive's reaction,
 *   not evidence), so the drive's rule of EPAC_SENSOR_FAULT_TICKS
 *   consecutive sensor errors faults it.
 */
#ifndef F405_ENCODER_H
#define F405_ENCODER_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_status.h"

typedef struct {
    float resolution_m;     /**< travel per count [m/count] (x4 decoding included) */
    float dt_s;             /**< control period [s] */
    float v_max_m_per_s;    /**< fastest plausible speed [m/s] */
    float push_force_n;     /**< |force| that must move the mass [N]; 0 = no stall check */
    uint32_t stall_periods; /**< zero-count pushing periods tolerated (reversals), >= 1 */
} f405_enc_config_t;

typedef struct {
    float v_per_count;      /**< resolution / dt [m/s per count] */
    int32_t max_counts;     /**< largest plausible |Δcount| per period */
    float push_force_n;     /**< from the config */
    uint32_t stall_periods; /**< from the config */
    uint32_t count_prev;    /**< count at the previous read */
    bool primed;            /**< count_prev is valid */
    uint32_t stall_run;     /**< consecutive zero-count periods while pushing */
    bool stall_latched;     /**< a stall was declared; cleared by motion or disable */
    uint32_t jumps;         /**< implausible jumps seen [count] */
    uint32_t stall_errors;  /**< periods reported as stalled [count] */
} f405_enc_t;

/** Check cfg (finite, positive resolution/dt/v_max; push >= 0; stall_periods
 *  >= 1; at most 2^30 counts per period): EPAC_ERR_RANGE if bad. */
epac_status_t f405_enc_init(f405_enc_t *S, const f405_enc_config_t *cfg);

/** Forget the count (the next read only takes a base) and the stall state. */
void f405_enc_reset(f405_enc_t *S);

/**
 * One read per control period.  count: the timer's counter now;
 * force_applied_n: the force applied over the period that just ended;
 * amp_enabled: the amplifier enable during that period.
 * EPAC_OK with *v_m_per_s, or EPAC_ERR_SENSOR (jump or stall; *v = 0).
 * The first read after init/reset takes the base and returns 0 m/s.
 */
epac_status_t f405_enc_step(f405_enc_t *S, uint32_t count, float force_applied_n,
                            bool amp_enabled, float *v_m_per_s);

#endif /* F405_ENCODER_H */
