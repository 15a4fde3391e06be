/*
 * fuzz_scenario.c - libFuzzer target for the scenario-CSV parser
 * (sil/sil_scenario.c, what `--scenario file:PATH` reads).  The input is the
 * file's bytes.  A parse either fails with a message that names the file
 * (and the line, for a bad row) and leaves the scenario empty, or succeeds
 * with a trajectory whose samples are finite and strictly increasing in t,
 * whose bounds are finite, and whose every evaluation (inside, between and
 * outside the samples) is finite and within the bounds.  Anything else
 * aborts (a finding).
 */
#define _POSIX_C_SOURCE 200809L   /* fmemopen */
#include <math.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include "sil_scenario.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

static void fail(const char *why)
{
    fprintf(stderr, "fuzz_scenario: %s\n", why);
    abort();
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    if (size == 0u) {
        return 0;   /* fmemopen of 0 bytes is not portable */
    }
    FILE *fp = fmemopen((void *)(uintptr_t)data, size, "r");
    if (fp == NULL) {
        return 0;
    }
    sil_scenario_t sc = {0};
    char err[512];
    const int rc = sil_scenario_parse_stream(fp, "fuzz.csv", &sc, err, sizeof(err));
    fclose(fp);
    if (rc != 0) {
        if (sc.kind != SIL_SCENARIO_NONE || sc.n != 0u || sc.t_s != NULL) {
            fail("a failed parse left data behind");
        }
        if (strncmp(err, "fuzz.csv", 8) != 0) {
            fail("the message does not name the file");
        }
        return 0;
    }
    if (sc.kind != SIL_SCENARIO_FILE || sc.n == 0u) {
        fail("a successful parse without samples");
    }
    for (size_t i = 0; i < sc.n; i++) {
        if (!isfinite(sc.t_s[i]) || !isfinite(sc.vd_m_per_s[i]) ||
            (sc.vd_dot_m_per_s2 != NULL && !isfinite(sc.vd_dot_m_per_s2[i]))) {
            fail("a sample is not finite");
        }
        if (i > 0u && !(sc.t_s[i] > sc.t_s[i - 1u])) {
            fail("t is not strictly increasing");
        }
    }
    double vmax = 0.0;
    double amax = 0.0;
    sil_scenario_bounds(&sc, &vmax, &amax);
    if (!isfinite(vmax)) {
        fail("the velocity bound is not finite");
    }
    /* amax may be inf for two samples a denormal apart; then nothing may
     * exceed it anyway */
    const double span = sc.t_s[sc.n - 1u] - sc.t_s[0];
    for (int k = -2; k <= 34; k++) {
        const double t = sc.t_s[0] + span * (double)k / 32.0;
        double vd = 0.0;
        double vd_dot = 0.0;
        sil_scenario_eval(&sc, t, &vd, &vd_dot);
        if (!isfinite(vd) || !(fabs(vd) <= vmax * (1.0 + 1e-12))) {
            fail("an evaluation is not finite or beyond the bound");
        }
        if (isnan(vd_dot) || (isfinite(amax) && !(fabs(vd_dot) <= amax * (1.0 + 1e-12)))) {
            fail("an evaluated slope is beyond the bound");
        }
    }
    sil_scenario_free(&sc);
    return 0;
}
