/*
 * test_lib.c - the SIL library for Python (sil/sil_lib.c) and the session's
 * in-memory trace sink it uses (sil_run_config_t.trace_sink): the sink gets
 * exactly the rows trace.csv gets, with its decimation, and stops the run
 * when it fails; sil_lib_run gives the summary and trace of the same run
 * made through sil_run directly; bad arguments are refused with epac-sil's
 * message, which names the parameter; faults are results, not errors.
 */
#define _POSIX_C_SOURCE 200809L
#include "unity.h"

#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include "sil_cli.h"
#include "sil_lib.h"
#include "sil_run.h"
#include "sil_summary.h"

#define MAX_ROWS 20000u
#define LINE_LEN 400

/* the rows the sink received */
static double rows[MAX_ROWS][SIL_TRACE_COLUMNS];
static unsigned n_rows;
static unsigned fail_at;   /* the sink fails on this row (0 = never) */

static int sink(void *ctx, const double row[SIL_TRACE_COLUMNS])
{
    TEST_ASSERT_TRUE(ctx == (void *)&n_rows);
    if (fail_at != 0u && n_rows + 1u == fail_at) {
        return -1;
    }
    TEST_ASSERT_TRUE(n_rows < MAX_ROWS);
    memcpy(rows[n_rows], row, sizeof(rows[0]));
    n_rows++;
    return 0;
}

static sil_run_config_t rc;
static sil_scenario_t sc;
static sil_run_result_t res;
static char err[8192];

void setUp(void)
{
    sil_run_config_default(&rc);
    sil_run_config_paper(&rc);
    rc.trace_sink = sink;
    rc.trace_sink_ctx = &n_rows;
    memset(&sc, 0, sizeof(sc));
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine", &sc, err, sizeof(err)));
    n_rows = 0u;
    fail_at = 0u;
    err[0] = '\0';
}

void tearDown(void)
{
    sil_scenario_free(&sc);
    sil_lib_release();
}

/* A row as trace.csv prints it. */
static void format_row(const double r[SIL_TRACE_COLUMNS], char *line, size_t len)
{
    snprintf(line, len, "%.6f,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g,%.9g\n", r[0], r[1],
             r[2], r[3], r[4], r[5], r[6], r[7], r[8], r[9], r[10]);
}

/* Run rc with a trace file and the sink at once; every line of the file must
 * be the sink's row printed. */
static void check_sink_matches_file(unsigned expect_rows)
{
    FILE *f = tmpfile();
    TEST_ASSERT_NOT_NULL(f);
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_run(&rc, &sc, f, &res, err, sizeof(err)));
    TEST_ASSERT_EQUAL_UINT64(expect_rows, res.trace_rows);
    TEST_ASSERT_EQUAL_INT((int)expect_rows, (int)n_rows);
    rewind(f);
    char line[LINE_LEN];
    char want[LINE_LEN];
    TEST_ASSERT_NOT_NULL(fgets(line, sizeof(line), f));
    snprintf(want, sizeof(want), "%s\n", sil_trace_header);
    TEST_ASSERT_EQUAL_STRING(want, line);
    for (unsigned i = 0; i < n_rows; i++) {
        TEST_ASSERT_NOT_NULL(fgets(line, sizeof(line), f));
        format_row(rows[i], want, sizeof(want));
        TEST_ASSERT_EQUAL_STRING(want, line);
    }
    TEST_ASSERT_NULL(fgets(line, sizeof(line), f));
    fclose(f);
}

static void test_sink_gets_every_row_of_the_trace_file(void)
{
    rc.duration_s = 2.0;
    check_sink_matches_file(2000u);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.999, rows[1999][0]);
}

static void test_sink_follows_the_decimation_without_a_file(void)
{
    rc.duration_s = 1.0;
    rc.decimate = 7u;
    check_sink_matches_file(143u);   /* ticks 0, 7, ..., 994 */
    /* and without a trace file the sink gets the same rows */
    static double first[143][SIL_TRACE_COLUMNS];
    memcpy(first, rows, sizeof(first));
    n_rows = 0u;
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_run(&rc, &sc, NULL, &res, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(143, (int)n_rows);
    TEST_ASSERT_EQUAL_MEMORY(first, rows, sizeof(first));
}

static void test_a_failing_sink_stops_the_run_with_an_io_error(void)
{
    fail_at = 5u;
    TEST_ASSERT_EQUAL_INT(SIL_ERR_IO, sil_run(&rc, &sc, NULL, &res, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(4, (int)n_rows);
    TEST_ASSERT_TRUE(strstr(err, "trace") != NULL);
}

/* The summary text of a direct run of rc, as epac-sil writes it. */
static char *direct_summary(const char *scenario, uint64_t seed)
{
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_run(&rc, &sc, NULL, &res, err, sizeof(err)));
    char *text = NULL;
    size_t len = 0u;
    FILE *f = open_memstream(&text, &len);
    TEST_ASSERT_NOT_NULL(f);
    const sil_summary_t sum = {scenario, &rc, seed, &res, NULL};
    TEST_ASSERT_EQUAL_INT(0, sil_summary_write(f, &sum));
    TEST_ASSERT_EQUAL_INT(0, fclose(f));
    return text;
}

static void test_lib_run_is_the_direct_run(void)
{
    rc.duration_s = 2.0;
    rc.bus_spec = NULL;
    rc.world.sensor.noise_std_m_per_s = 1e-3;
    rc.world.sensor.seed = 7u;
    char *want = direct_summary("sine", 7u);
    const unsigned want_rows = n_rows;
    static double want_rows_v[2000][SIL_TRACE_COLUMNS];
    memcpy(want_rows_v, rows, sizeof(want_rows_v));

    const char *argv[] = {"epac-sil", "--paper", "--duration", "2", "--bus", "none",
                          "--set", "sensor.noise=1e-3", "--seed", "7"};
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_lib_run(10, argv, 1, err, sizeof(err)));
    TEST_ASSERT_NOT_NULL(sil_lib_summary());
    TEST_ASSERT_EQUAL_STRING(want, sil_lib_summary());
    uint64_t n = 0u;
    const double *t = sil_lib_trace(&n);
    TEST_ASSERT_NOT_NULL(t);
    TEST_ASSERT_EQUAL_UINT64(want_rows, n);
    TEST_ASSERT_EQUAL_MEMORY(want_rows_v, t, sizeof(want_rows_v));
    free(want);

    /* without the trace: the same summary, no rows */
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_lib_run(10, argv, 0, err, sizeof(err)));
    TEST_ASSERT_NOT_NULL(sil_lib_summary());
    TEST_ASSERT_NULL(sil_lib_trace(&n));
    TEST_ASSERT_EQUAL_UINT64(0u, n);
    sil_lib_release();
    TEST_ASSERT_NULL(sil_lib_summary());
}

static void test_lib_refuses_bad_arguments_naming_them(void)
{
    const char *bad_set[] = {"epac-sil", "--paper", "--set", "plant.sigma0=-1"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_run(4, bad_set, 1, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "plant") != NULL);
    TEST_ASSERT_NULL(sil_lib_summary());
    const char *unknown[] = {"epac-sil", "--set", "sigmaO=1"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_check(3, unknown, err, sizeof(err)));
    TEST_ASSERT_EQUAL_STRING("unknown parameter 'sigmaO' (epac-sil --help lists them)", err);
    const char *no_paper[] = {"epac-sil", "--scenario", "sine"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_check(3, no_paper, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "--paper") != NULL);
    const char *live[] = {"epac-sil", "--live", "--bus", "socketcand:0"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_run(4, live, 1, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "--live") != NULL);
    const char *out[] = {"epac-sil", "--paper", "--out", "x"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_check(4, out, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "--out") != NULL);
    const char *help[] = {"epac-sil", "--help"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_check(2, help, err, sizeof(err)));
    const char *holes[] = {"epac-sil", NULL};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_check(2, holes, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_lib_check(0, NULL, err, sizeof(err)));
    const char *ok[] = {"epac-sil", "--paper", "--mode", "viscous"};
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_lib_check(4, ok, err, sizeof(err)));
}

static void test_lib_fault_is_a_result(void)
{
    /* a plant far lighter than the model: the state goes non-finite */
    const char *argv[] = {"epac-sil", "--paper", "--set", "k=900", "--set", "plant.m=2",
                          "--duration", "3", "--bus", "none"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_FAULT, sil_lib_run(10, argv, 1, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "non-finite") != NULL);
    TEST_ASSERT_NOT_NULL(sil_lib_summary());
    TEST_ASSERT_TRUE(strstr(sil_lib_summary(), "\"status\": \"fault\"") != NULL);
    uint64_t n = 0u;
    TEST_ASSERT_NOT_NULL(sil_lib_trace(&n));
    TEST_ASSERT_TRUE(n > 0u && n < 3000u);
}

static void test_lib_reports_the_interface(void)
{
    TEST_ASSERT_EQUAL_INT(SIL_LIB_ABI_VERSION, sil_lib_abi_version());
    TEST_ASSERT_EQUAL_STRING(sil_trace_header, sil_lib_trace_header());
}

/* sil_lib_validate is the drive's own validation: the defaults pass, each
 * coupled bound is refused naming the parameter the drive names, a value
 * out of its range is refused by its own check, and the figures are those
 * of the settings validated. */
static void test_lib_validate_is_the_drives_validation(void)
{
    char bad[32];
    char why[256];
    double fig[SIL_LIB_FIGURES];
    TEST_ASSERT_EQUAL_INT(EPAC_OK, sil_lib_validate(0, NULL, NULL, bad, sizeof bad, fig,
                                                    why, sizeof why));
    TEST_ASSERT_EQUAL_STRING("", bad);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 0.1, fig[SIL_LIB_FIG_K_DT]);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 2.0, fig[SIL_LIB_FIG_SPEED_BOUND]);

    const char *const k_names[] = {"k"};
    const double k_values[] = {2000.0};
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, sil_lib_validate(1, k_names, k_values, bad,
                                                              sizeof bad, fig, why, sizeof why));
    TEST_ASSERT_EQUAL_STRING("dt", bad);
    TEST_ASSERT_DOUBLE_WITHIN(1e-6, 2.0, fig[SIL_LIB_FIG_K_DT]);

    const char *const g_names[] = {"m", "gamma"};
    const double g_values[] = {2.0, 150.0};
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNSTABLE, sil_lib_validate(2, g_names, g_values, bad,
                                                              sizeof bad, fig, why, sizeof why));
    TEST_ASSERT_EQUAL_STRING("gamma", bad);
    TEST_ASSERT_DOUBLE_WITHIN(1e-4, 2.4, fig[SIL_LIB_FIG_ADAPT_LOOP]);

    const char *const r_names[] = {"kba"};
    const double r_values[] = {1.5};
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_RANGE, sil_lib_validate(1, r_names, r_values, bad, sizeof bad,
                                                           NULL, why, sizeof why));
    TEST_ASSERT_EQUAL_STRING("kba", bad);

    const char *const u_names[] = {"nonsense"};
    TEST_ASSERT_EQUAL_INT(EPAC_ERR_UNKNOWN_PARAM, sil_lib_validate(1, u_names, r_values, bad,
                                                                   sizeof bad, NULL, why,
                                                                   sizeof why));
    TEST_ASSERT_TRUE(strstr(why, "not a firmware parameter") != NULL);
}

static void test_lib_param_info_is_the_table(void)
{
    const char *unit = NULL;
    double lo = 0.0;
    double dflt = 0.0;
    TEST_ASSERT_EQUAL_INT(EPAC_PARAM_GAMMA, sil_lib_param_info("gamma", &unit, NULL, &lo, NULL,
                                                               NULL, &dflt));
    TEST_ASSERT_EQUAL_STRING("s/m^2", unit);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1e-9, lo);
    TEST_ASSERT_DOUBLE_WITHIN(1e-7, 0.1, dflt);
    TEST_ASSERT_EQUAL_INT(-1, sil_lib_param_info("nonsense", NULL, NULL, NULL, NULL, NULL, NULL));
    TEST_ASSERT_EQUAL_INT(-1, sil_lib_param_info(NULL, NULL, NULL, NULL, NULL, NULL, NULL));
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sink_gets_every_row_of_the_trace_file);
    RUN_TEST(test_sink_follows_the_decimation_without_a_file);
    RUN_TEST(test_a_failing_sink_stops_the_run_with_an_io_error);
    RUN_TEST(test_lib_run_is_the_direct_run);
    RUN_TEST(test_lib_refuses_bad_arguments_naming_them);
    RUN_TEST(test_lib_fault_is_a_result);
    RUN_TEST(test_lib_reports_the_interface);
    RUN_TEST(test_lib_validate_is_the_drives_validation);
    RUN_TEST(test_lib_param_info_is_the_table);
    return UNITY_END();
}
