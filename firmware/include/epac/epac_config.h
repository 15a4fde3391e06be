/*
 * epac_config.h - build-time configuration of the firmware (TinyUSB style).
 *
 * A project overrides any of these by defining it before this header is seen,
 * for example with -DEPAC_CTRL_RATE_HZ_DEFAULT=2000 or from a header named by
 * EPAC_USER_CONFIG.  Runtime tuning lives in epac_params.h, not here.
 */
#ifndef EPAC_CONFIG_H
#define EPAC_CONFIG_H

#ifdef EPAC_USER_CONFIG
#include EPAC_USER_CONFIG
#endif

/** Default control rate in Hz (project choice: 1 kHz, see docs/model.md). */
#ifndef EPAC_CTRL_RATE_HZ_DEFAULT
#define EPAC_CTRL_RATE_HZ_DEFAULT 1000
#endif
#if (EPAC_CTRL_RATE_HZ_DEFAULT < 10) || (EPAC_CTRL_RATE_HZ_DEFAULT > 100000)
#error "EPAC_CTRL_RATE_HZ_DEFAULT must lie in [10, 100000] Hz"
#endif

/** Longest period a step accepts, as a multiple of the nominal period.  With
 *  k*dt <= 1 enforced at validation, 2x keeps k*dt < 2, the limit of the
 *  sampled velocity loop (see epac_compensator_step_f32). */
#ifndef EPAC_DT_MAX_FACTOR
#define EPAC_DT_MAX_FACTOR 2.0f
#endif

/** The speed the stability bounds of validation assume when the velocity
 *  limit is off (v_max = 0), m/s: the largest set-point the protocol can
 *  carry (SetVelocity's Vd range in firmware/protocol/epac.dbc; a test holds
 *  the two equal). */
#ifndef EPAC_V_UNLIMITED_M_PER_S
#define EPAC_V_UNLIMITED_M_PER_S 80.0f
#endif

/** An atomic parameter set (epac_param_stage.h) untouched this long is
 *  discarded as stale, ms: a master that began one and went away must not
 *  block the drive's parameter writes for long, and a master on a loaded
 *  host must have time between its frames. */
#ifndef EPAC_PARAM_STAGE_TIMEOUT_MS
#define EPAC_PARAM_STAGE_TIMEOUT_MS 5000u
#endif
#if (EPAC_PARAM_STAGE_TIMEOUT_MS < 100u) || (EPAC_PARAM_STAGE_TIMEOUT_MS > 600000u)
#error "EPAC_PARAM_STAGE_TIMEOUT_MS must lie in [100, 600000] ms"
#endif

/** Assertions for programmer bugs.  Define EPAC_ASSERT_DISABLE to compile them
 *  out (not recommended: they cost a compare and a branch). */
/** Implemented by the port (epac/epac_hal.h): put the actuator in its safe
 *  state (force off) and stop; must not return.  Callable from any context. */
_Noreturn void epac_hal_assert_failed(const char *file, int line);
#ifdef EPAC_ASSERT_DISABLE
#define EPAC_ASSERT(cond) ((void)0)
#else
#define EPAC_ASSERT(cond) \
    do { if (!(cond)) { epac_hal_assert_failed(__FILE__, __LINE__); } } while (0)
#endif

/** Keep a function out of its caller: a rarely taken path inlined into a hot
 *  one costs the hot one registers and instructions (the robust mode's step
 *  inlined into the paper mode's cost that mode 7 instructions a step on the
 *  Cortex-M4F, make bench-mcu).  Empty for a compiler without the GNU
 *  attribute. */
/** The opposite, for a small helper written once and used several times in
 *  a hot step, which -Os would otherwise keep as a function of its own. */
#if defined(__GNUC__)
#define EPAC_NOINLINE __attribute__((noinline))
#define EPAC_ALWAYS_INLINE inline __attribute__((always_inline))
#else
#define EPAC_NOINLINE
#define EPAC_ALWAYS_INLINE inline
#endif

#endif /* EPAC_CONFIG_H */
