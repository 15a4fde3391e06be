/*
 * epac_mathf.h - the few float32 functions the control tick needs, without a
 * C library call: a bounded-error exponential for the Stribeck curve
 * (eq. (23): f_ss = f_m + (f_M - f_m) exp(-(v/v_s)^2)), fminf / roundf, and
 * the slew step both set-point ramps take (epac_towardf).
 *
 * Why: on the Cortex-M4F newlib's expf costs about as much as the rest of a
 * compensator step, and linking it brings newlib's errno and its reentrancy
 * structure (about 1 KiB of .data).  These versions are plain float
 * arithmetic (no FMA contraction under -std=c11), so the host and the MCU
 * compute bit-identical results and the SIL stays a faithful twin of the
 * target.  tests/test_mathf.c holds each function to its stated bound.
 */
#ifndef EPAC_MATHF_H
#define EPAC_MATHF_H

/**
 * exp(x) for float x, without libm.
 *
 * Method: x = n ln2 + r with n = nearest integer to x/ln2 and |r| <= ln2/2
 * (Cody-Waite: ln2 split in a 16-bit head, exact for |n| <= 256, and a
 * tail); e^r by its Taylor polynomial of degree 7 in Horner form; 2^n put
 * into the exponent bits.
 *
 * Error bound (tests/test_mathf.c checks it against double exp on a dense
 * grid and at the edges): relative error <= EPAC_EXPF_REL_ERR for
 * x in [EPAC_EXPF_X_MIN, EPAC_EXPF_X_MAX].  Below EPAC_EXPF_X_MIN (results
 * under the smallest normal float, 1.18e-38) it returns 0 (absolute error
 * < 1.2e-38); above EPAC_EXPF_X_MAX +INFINITY; NaN gives NaN; exp(0) = 1
 * exactly.
 */
float epac_expf(float x);

#define EPAC_EXPF_X_MIN (-87.33654f)   /**< ln(2^-126): smallest normal result */
#define EPAC_EXPF_X_MAX (88.72283f)    /**< ln(FLT_MAX) */
#define EPAC_EXPF_REL_ERR 2.0e-7f      /**< 1.7 x 2^-23; measured worst 1.02e-7 (20e6-point grid) */

/** fminf(a, b) without libm: the smaller one; if one is NaN, the other
 *  (C11 7.12.12.3).  The sign of a zero result is unspecified, as in C. */
float epac_fminf(float a, float b);

/** roundf(x) without libm: nearest integer, halfway cases away from zero
 *  (C11 7.12.9.6); integers, +-INFINITY and NaN are returned as they are;
 *  the sign of x is kept (roundf(-0.3f) = -0.0f). */
float epac_roundf(float x);

/** x moved toward target by at most step (>= 0): target itself when it is
 *  within step (the acceleration limit of epac_setpoint.h, the force mode's
 *  ramp of epac_app.h). */
float epac_towardf(float x, float target, float step);

#endif /* EPAC_MATHF_H */
