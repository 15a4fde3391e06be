/*
 * sil_rng.c - splitmix64-seeded xoshiro256**, uniform and Gaussian draws.
 */
#include "sil_rng.h"

#include <math.h>
#include <stddef.h>

/* splitmix64 step: advances *x and returns one well-mixed 64-bit word. */
static uint64_t splitmix64(uint64_t *x)
{
    uint64_t z = (*x += 0x9E3779B97F4A7C15u);
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9u;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBu;
    return z ^ (z >> 31);
}

static uint64_t rotl(uint64_t x, unsigned k)
{
    return (x << k) | (x >> (64u - k));
}

void sil_rng_seed(sil_rng_t *r, uint64_t seed)
{
    if (r == NULL) {
        return;
    }
    uint64_t x = seed;
    for (size_t i = 0; i < 4; i++) {
        r->s[i] = splitmix64(&x);
    }
    /* splitmix64 is a bijection, four successive outputs cannot all be 0,
     * but keep the invariant explicit. */
    if ((r->s[0] | r->s[1] | r->s[2] | r->s[3]) == 0u) {
        r->s[0] = 1u;
    }
    r->spare = 0.0;
    r->has_spare = false;
}

uint64_t sil_rng_next_u64(sil_rng_t *r)
{
    const uint64_t result = rotl(r->s[1] * 5u, 7) * 9u;
    const uint64_t t = r->s[1] << 17;
    r->s[2] ^= r->s[0];
    r->s[3] ^= r->s[1];
    r->s[1] ^= r->s[2];
    r->s[0] ^= r->s[3];
    r->s[2] ^= t;
    r->s[3] = rotl(r->s[3], 45);
    return result;
}

double sil_rng_uniform(sil_rng_t *r)
{
    /* top 53 bits scaled by 2^-53: exactly representable, in [0, 1) */
    return (double)(sil_rng_next_u64(r) >> 11) * 0x1.0p-53;
}

double sil_rng_gaussian(sil_rng_t *r)
{
    if (r->has_spare) {
        r->has_spare = false;
        return r->spare;
    }
    double a;
    double b;
    double q;
    do {
        a = 2.0 * sil_rng_uniform(r) - 1.0;
        b = 2.0 * sil_rng_uniform(r) - 1.0;
        q = a * a + b * b;
    } while (q >= 1.0 || q == 0.0);
    const double k = sqrt(-2.0 * log(q) / q);
    r->spare = b * k;
    r->has_spare = true;
    return a * k;
}
