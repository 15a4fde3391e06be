/* closed_loop_run.c - see closed_loop_run.h. */
#include "closed_loop_run.h"

#include <stdio.h>
#include <stdlib.h>
#include "unity.h"

void cl_config_paper(sil_run_config_t *rc, epac_mode_t mode)
{
    sil_run_config_default(rc);
    sil_run_config_paper(rc);
    rc->fw.mode = mode;
}

/* sil_scenario_parse and sil_run on a scenario of its own, freed before
 * any assertion can leave */
static int run_to(const sil_run_config_t *rc, const char *scenario, FILE *trace,
                  sil_run_result_t *res, char *err, size_t err_len)
{
    sil_scenario_t sc = {0};
    if (sil_scenario_parse(scenario, &sc, err, err_len) != 0) {
        return -1;
    }
    const int rv = (int)sil_run(rc, &sc, trace, res, err, err_len);
    sil_scenario_free(&sc);
    return rv;
}

void cl_run(const sil_run_config_t *rc, const char *scenario, sil_run_result_t *res)
{
    char err[256] = "";
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, run_to(rc, scenario, NULL, res, err, sizeof(err)), err);
    TEST_ASSERT_EQUAL_UINT32(0u, res->drive.comp.diverged);
    TEST_ASSERT_EQUAL_UINT32(0u, res->drive.app.sensor_faults);
}

size_t cl_trace_bytes(const sil_run_config_t *rc, const char *scenario, sil_run_result_t *res,
                      char **buf)
{
    char err[256] = "";
    FILE *f = tmpfile();
    TEST_ASSERT_NOT_NULL(f);
    sil_run_result_t r;
    const int rv = run_to(rc, scenario, f, (res != NULL) ? res : &r, err, sizeof(err));
    if (rv != 0) {
        fclose(f);
    }
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, rv, err);
    const long n = ftell(f);
    if (n <= 0) {
        fclose(f);
    }
    TEST_ASSERT_TRUE(n > 0);
    *buf = malloc((size_t)n);
    TEST_ASSERT_NOT_NULL(*buf);
    rewind(f);
    const size_t got = fread(*buf, 1, (size_t)n, f);
    fclose(f);
    TEST_ASSERT_EQUAL_UINT64((uint64_t)n, (uint64_t)got);
    return (size_t)n;
}
