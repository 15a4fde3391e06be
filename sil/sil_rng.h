/*
 * sil_rng.h - deterministic seeded pseudo-random numbers for the SIL.
 *
 * xoshiro256** (Blackman and Vigna) with its 256-bit state filled from a
 * 64-bit seed by splitmix64. The same seed always gives the same sequence on
 * every host; nothing here reads the clock or any global state.
 */
#ifndef SIL_RNG_H
#define SIL_RNG_H

#include <stdbool.h>
#include <stdint.h>

/* Generator instance (caller-owned). */
typedef struct {
    uint64_t s[4];        /* xoshiro256** state, never all zero */
    double spare;         /* second normal deviate of the last polar pair */
    bool has_spare;       /* true when spare is still unused */
} sil_rng_t;

/* Seed the generator: state from splitmix64(seed), no cached deviate. */
void sil_rng_seed(sil_rng_t *r, uint64_t seed);

/* Next raw 64-bit output of xoshiro256**. */
uint64_t sil_rng_next_u64(sil_rng_t *r);

/* Uniform double in [0, 1) with 53 random bits. */
double sil_rng_uniform(sil_rng_t *r);

/* Standard normal deviate N(0, 1) by Marsaglia's polar method (pairs are
 * produced together; the second is kept for the next call). */
double sil_rng_gaussian(sil_rng_t *r);

#endif /* SIL_RNG_H */
