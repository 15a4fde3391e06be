/*
 * epac_mathf.c - exp, fminf and roundf for float32 without libm (see
 * epac_mathf.h for the methods and the error bounds).
 */
#include <math.h>
#include <stdint.h>
#include <string.h>
#include "epac/epac_mathf.h"

#define LOG2E_F   1.44269504088896341f
/* ln 2 = LN2_HI + LN2_LO; LN2_HI has 16 significant bits, so n * LN2_HI is
 * exact in float for |n| <= 256 and x - n LN2_HI loses nothing. */
#define LN2_HI_F  0.693145751953125f
#define LN2_LO_F  1.428606820309417e-6f
/* 1.5 * 2^23: adding and subtracting it rounds a float of magnitude
 * < 2^22 to the nearest integer (ties to even) under round-to-nearest. */
#define ROUND_MAGIC_F 12582912.0f

float epac_expf(float x)
{
    if (!(x >= EPAC_EXPF_X_MIN)) {
        return (x != x) ? x : 0.0f;   /* NaN stays NaN; underflow flushes to 0 */
    }
    if (x > EPAC_EXPF_X_MAX) {
        return INFINITY;
    }
    const float nf = (x * LOG2E_F + ROUND_MAGIC_F) - ROUND_MAGIC_F;
    const float r = (x - nf * LN2_HI_F) - nf * LN2_LO_F;   /* |r| <= ~0.3466 */
    /* e^r, Taylor to degree 7: truncation <= 0.3466^8 / 8! < 5e-9 */
    float p = 1.0f / 5040.0f;
    p = p * r + 1.0f / 720.0f;
    p = p * r + 1.0f / 120.0f;
    p = p * r + 1.0f / 24.0f;
    p = p * r + 1.0f / 6.0f;
    p = p * r + 0.5f;
    p = p * r + 1.0f;
    p = p * r + 1.0f;
    /* times 2^n.  n lies in [-126, 128]; 2^128 is not a float, so the top
     * end is split into two factors. */
    int32_t n = (int32_t)nf;
    float scale2 = 1.0f;
    if (n > 127) {
        n -= 1;
        scale2 = 2.0f;
    }
    const uint32_t bits = (uint32_t)(n + 127) << 23;
    float scale;
    memcpy(&scale, &bits, sizeof(scale));
    return p * scale * scale2;
}

float epac_fminf(float a, float b)
{
    return (b < a || a != a) ? b : a;
}

float epac_towardf(float x, float target, float step)
{
    const float d = target - x;
    if (d > step) {
        return x + step;
    }
    if (d < -step) {
        return x - step;
    }
    return target;
}

float epac_roundf(float x)
{
    const float ax = fabsf(x);
    if (!(ax < 8388608.0f)) {
        return x;     /* |x| >= 2^23 is already an integer; also Inf and NaN */
    }
    const float t = (float)(int32_t)ax;     /* trunc(|x|), exact */
    const float r = (ax - t >= 0.5f) ? t + 1.0f : t;   /* ax - t is exact */
    return signbit(x) ? -r : r;
}
