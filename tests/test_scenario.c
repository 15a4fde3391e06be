/*
 * test_scenario.c - desired trajectories (sil/sil_scenario.c): built-in sine,
 * square and step with and without parameters, their edges, CSV files
 * (written to /tmp by the test) including every error the parser reports.
 */
#define _POSIX_C_SOURCE 200809L  /* getpid(): unique temp names per process */

#include "unity.h"

#include <math.h>
#include <stddef.h>
#include <stdio.h>
#include <string.h>
#include <unistd.h>

#include "sil_scenario.h"

#define TOL_V     1e-12   /* trajectory values, m/s and m/s^2 */
#define ERR_LEN   256
#define MAX_TMP   32      /* temp files one test may write */

static sil_scenario_t sc;
static char err[ERR_LEN];
static char tmp_paths[MAX_TMP][256];
static int n_tmp;

void setUp(void)
{
    memset(&sc, 0, sizeof(sc));
    err[0] = '\0';
}

void tearDown(void)
{
    sil_scenario_free(&sc);
    for (int i = 0; i < n_tmp; i++) {
        (void)remove(tmp_paths[i]);
    }
    n_tmp = 0;
}

/* A per-process path under /tmp for `name`, removed again in tearDown. */
static const char *tmp_path(const char *name)
{
    TEST_ASSERT_LESS_THAN_INT(MAX_TMP, n_tmp);
    char *path = tmp_paths[n_tmp++];
    (void)snprintf(path, sizeof(tmp_paths[0]), "/tmp/epac_test_scenario_%ld_%s.csv",
                   (long)getpid(), name);
    return path;
}

static void eval(double t, double *vd, double *vd_dot)
{
    sil_scenario_eval(&sc, t, vd, vd_dot);
}

/* Write text to a temp file and return its path. */
static const char *write_tmp(const char *name, const char *text)
{
    const char *path = tmp_path(name);
    FILE *fp = fopen(path, "w");
    TEST_ASSERT_NOT_NULL(fp);
    TEST_ASSERT_TRUE(fputs(text, fp) >= 0);
    TEST_ASSERT_EQUAL_INT(0, fclose(fp));
    return path;
}

static int parse_file(const char *path)
{
    char spec[300];
    (void)snprintf(spec, sizeof(spec), "file:%s", path);
    return sil_scenario_parse(spec, &sc, err, sizeof(err));
}

static void expect_err_contains(const char *needle)
{
    TEST_ASSERT_TRUE_MESSAGE(strstr(err, needle) != NULL, err);
    TEST_ASSERT_TRUE(sc.kind == SIL_SCENARIO_NONE);
    TEST_ASSERT_TRUE(sc.t_s == NULL);
}

/* ---- built-ins --------------------------------------------------------------- */

static void test_sine_default_is_paper(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine", &sc, err, sizeof(err)));
    double vd = 0.0;
    double vdd = 0.0;
    eval(0.1, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 10.0 * sin(1.0), vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 100.0 * cos(1.0), vdd);
    eval(0.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 100.0, vdd);
    TEST_ASSERT_TRUE(isinf(sil_scenario_time_since_edge(&sc, 3.0)));
}

static void test_sine_parameters(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine:2:3", &sc, err, sizeof(err)));
    double vd = 0.0;
    double vdd = 0.0;
    eval(0.7, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.0 * sin(2.1), vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 6.0 * cos(2.1), vdd);
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine:0.5", &sc, err, sizeof(err)));
    eval(0.1, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.5 * sin(1.0), vd);   /* default omega 10 */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 5.0 * cos(1.0), vdd);
}

static void test_square_default_values_and_edges(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("square", &sc, err, sizeof(err)));
    const double t[] = { 0.0, 0.5, 0.999, 1.0, 1.5, 2.0, 2.5, 3.25 };
    const double v[] = { 10.0, 10.0, 10.0, -10.0, -10.0, 10.0, 10.0, -10.0 };
    for (size_t i = 0; i < sizeof(t) / sizeof(t[0]); i++) {
        double vd = 0.0;
        double vdd = 1.0;
        eval(t[i], &vd, &vdd);
        TEST_ASSERT_DOUBLE_WITHIN(TOL_V, v[i], vd);
        TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
    }
    /* edges at every half period, t = 0 included */
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.1, sil_scenario_time_since_edge(&sc, 0.1));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.3, sil_scenario_time_since_edge(&sc, 1.3));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.05, sil_scenario_time_since_edge(&sc, 2.05));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.0, sil_scenario_time_since_edge(&sc, 3.0));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.9, sil_scenario_time_since_edge(&sc, 3.9));
}

static void test_square_parameters(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("square:5:4", &sc, err, sizeof(err)));
    double vd = 0.0;
    eval(1.9, &vd, NULL);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 5.0, vd);
    eval(2.1, &vd, NULL);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, -5.0, vd);
    eval(4.1, &vd, NULL);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 5.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.5, sil_scenario_time_since_edge(&sc, 3.5));
}

static void test_step_default_and_parameters(void)
{
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("step", &sc, err, sizeof(err)));
    double vd = 1.0;
    double vdd = 1.0;
    eval(0.4999, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
    eval(0.5, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 1.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
    TEST_ASSERT_TRUE(isinf(sil_scenario_time_since_edge(&sc, 0.4)));
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 0.2, sil_scenario_time_since_edge(&sc, 0.7));
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("step:-3:2", &sc, err, sizeof(err)));
    eval(1.9, &vd, NULL);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vd);
    eval(2.0, &vd, NULL);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, -3.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(1e-12, 1.0, sil_scenario_time_since_edge(&sc, 3.0));
}

static void test_bad_specs_are_reported(void)
{
    const char *bad[] = { "sine:abc", "sine:1:2:3", "sine:1:0", "sine:1:nan",
                          "square:1:-2", "square:1:", "step:1:inf", "bogus",
                          "sinex", "", "sine:", "step::1" };
    for (size_t i = 0; i < sizeof(bad) / sizeof(bad[0]); i++) {
        err[0] = '\0';
        TEST_ASSERT_EQUAL_INT_MESSAGE(-1, sil_scenario_parse(bad[i], &sc, err, sizeof(err)), bad[i]);
        TEST_ASSERT_TRUE_MESSAGE(strlen(err) > 0, bad[i]);
        TEST_ASSERT_TRUE_MESSAGE(strstr(err, bad[i]) != NULL, err);  /* names the spec */
        TEST_ASSERT_TRUE(sc.kind == SIL_SCENARIO_NONE);
    }
    TEST_ASSERT_EQUAL_INT(-1, sil_scenario_parse(NULL, &sc, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(-1, sil_scenario_parse("sine", NULL, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(-1, sil_scenario_parse("bogus", &sc, NULL, 0)); /* no err buffer */
    /* an empty scenario evaluates to zero */
    double vd = 1.0;
    double vdd = 1.0;
    eval(1.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
}

/* ---- files ------------------------------------------------------------------- */

static void test_file_three_columns_interpolated(void)
{
    const char *p = write_tmp("three", "t,vd,vd_dot\n0,0,0\n1,2,4\n3,-2,0\n");
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, parse_file(p), err);
    TEST_ASSERT_TRUE(sc.kind == SIL_SCENARIO_FILE);
    TEST_ASSERT_EQUAL_UINT32(3u, (unsigned)sc.n);
    double vd = 0.0;
    double vdd = 0.0;
    eval(0.5, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 1.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.0, vdd);      /* vd_dot interpolated too */
    eval(2.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.0, vdd);
    eval(1.0, &vd, &vdd);                             /* exactly on a sample */
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 4.0, vdd);
    /* outside: end values held, zero slope */
    eval(-1.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
    eval(10.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, -2.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
    TEST_ASSERT_TRUE(isinf(sil_scenario_time_since_edge(&sc, 1.0)));
}

static void test_file_two_columns_uses_segment_slope(void)
{
    /* CRLF, spaces around fields and blank lines are accepted */
    const char *p = write_tmp("two", "time , v\r\n 0.5 , 1 \r\n\r\n1.5,3\r\n2.5, 2\r\n\r\n");
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, parse_file(p), err);
    TEST_ASSERT_EQUAL_UINT32(3u, (unsigned)sc.n);
    TEST_ASSERT_TRUE(sc.vd_dot_m_per_s2 == NULL);
    double vd = 0.0;
    double vdd = 0.0;
    eval(1.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.0, vdd);
    eval(2.25, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.25, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, -1.0, vdd);
    eval(0.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 1.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);
}

static void test_file_single_row_and_many_rows(void)
{
    const char *p = write_tmp("one", "t,vd\n2,7\n");
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, parse_file(p), err);
    double vd = 0.0;
    double vdd = 1.0;
    eval(2.0, &vd, &vdd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 7.0, vd);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 0.0, vdd);

    /* enough rows to grow the arrays several times; v_d = t^2 sampled */
    const char *big = tmp_path("big");
    FILE *fp = fopen(big, "w");
    TEST_ASSERT_NOT_NULL(fp);
    fprintf(fp, "t,vd\n");
    for (int i = 0; i <= 1000; i++) {
        const double t = 0.01 * (double)i;
        fprintf(fp, "%.17g,%.17g\n", t, t * t);
    }
    TEST_ASSERT_EQUAL_INT(0, fclose(fp));
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, parse_file(big), err);   /* re-parse frees the old one */
    TEST_ASSERT_EQUAL_UINT32(1001u, (unsigned)sc.n);
    eval(5.005, &vd, &vdd);
    /* chord of t^2 over [5.00, 5.01]: value 5.005^2 + 0.005^2, slope 10.01 */
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 5.005 * 5.005 + 0.000025, vd);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 10.01, vdd);
}

static void test_file_errors_name_file_and_line(void)
{
    TEST_ASSERT_EQUAL_INT(-1, parse_file("/tmp/epac_no_such_dir/none.csv"));
    expect_err_contains("/tmp/epac_no_such_dir/none.csv");
    expect_err_contains("cannot open");

    TEST_ASSERT_EQUAL_INT(-1, sil_scenario_parse("file:", &sc, err, sizeof(err)));
    expect_err_contains("missing path");

    const char *p = write_tmp("badnum", "t,vd\n0,1\n1,x2\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(p);
    expect_err_contains(":3:");
    expect_err_contains("bad number in column 2");

    p = write_tmp("nonincr", "t,vd\n0,1\n1,2\n1,3\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":4:");
    expect_err_contains("not greater");

    p = write_tmp("decr", "t,vd\n0,1\n2,2\n1.5,3\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":4:");

    p = write_tmp("nan", "t,vd,vd_dot\n0,1,0\n1,nan,0\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":3:");

    p = write_tmp("inf", "t,vd\n0,1\ninf,2\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":3:");
    expect_err_contains("column 1");

    p = write_tmp("noheader", "0,1\n1,2\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":1:");
    expect_err_contains("header");

    p = write_tmp("empty", "");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains("empty");

    p = write_tmp("nodata", "t,vd\n\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains("no data");

    p = write_tmp("cols1", "t,vd\n0\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":2:");
    expect_err_contains("columns");

    p = write_tmp("cols4", "t,vd\n0,1,2,3\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":2:");

    p = write_tmp("mixed", "t,vd\n0,1,0\n1,2\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":3:");

    p = write_tmp("trailing", "t,vd\n0,1\n1,2abc\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":3:");

    p = write_tmp("emptyfield", "t,vd\n0,\n");
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":2:");
}

static void test_file_overlong_line_is_an_error(void)
{
    static char text[3000];
    strcpy(text, "t,vd\n0,1\n1,");
    size_t n = strlen(text);
    while (n < 2000) {
        text[n++] = '0';
    }
    text[n++] = '2';
    text[n++] = '\n';
    text[n] = '\0';
    const char *p = write_tmp("long", text);
    TEST_ASSERT_EQUAL_INT(-1, parse_file(p));
    expect_err_contains(":3:");
    expect_err_contains("longer");
}

/* force:PATH: a force set-point, t,f, interpolated as a file; a third
 * column or a velocity file's header error is refused by name. */
static void test_force_file_two_columns_only(void)
{
    char spec[300];
    const char *p = write_tmp("force", "t,f\n0,0\n2,10\n");
    (void)snprintf(spec, sizeof(spec), "force:%s", p);
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_scenario_parse(spec, &sc, err, sizeof(err)), err);
    TEST_ASSERT_TRUE(sc.kind == SIL_SCENARIO_FORCE);
    TEST_ASSERT_TRUE(sil_scenario_is_force(&sc));
    double f = 0.0;
    double fdot = 0.0;
    eval(0.5, &f, &fdot);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 2.5, f);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 5.0, fdot);
    eval(3.0, &f, &fdot);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 10.0, f);
    double fmax = 0.0;
    double fdmax = 0.0;
    sil_scenario_bounds(&sc, &fmax, &fdmax);
    TEST_ASSERT_DOUBLE_WITHIN(TOL_V, 10.0, fmax);
    p = write_tmp("force3", "t,f\n0,0,1\n");
    (void)snprintf(spec, sizeof(spec), "force:%s", p);
    TEST_ASSERT_EQUAL_INT(-1, sil_scenario_parse(spec, &sc, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, ":2: expected 2 columns (t,f), found 3") != NULL);
    TEST_ASSERT_FALSE(sil_scenario_is_force(&sc));
    TEST_ASSERT_EQUAL_INT(-1, sil_scenario_parse("force:", &sc, err, sizeof(err)));
    TEST_ASSERT_EQUAL_STRING("scenario 'force:': missing path", err);
    TEST_ASSERT_EQUAL_INT(0, sil_scenario_parse("sine", &sc, err, sizeof(err)));
    TEST_ASSERT_FALSE(sil_scenario_is_force(&sc));
}

static void test_free_is_idempotent(void)
{
    const char *p = write_tmp("free", "t,vd\n0,1\n1,2\n");
    TEST_ASSERT_EQUAL_INT(0, parse_file(p));
    sil_scenario_free(&sc);
    sil_scenario_free(&sc);
    sil_scenario_free(NULL);
    TEST_ASSERT_TRUE(sc.kind == SIL_SCENARIO_NONE && sc.t_s == NULL && sc.n == 0u);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_sine_default_is_paper);
    RUN_TEST(test_sine_parameters);
    RUN_TEST(test_square_default_values_and_edges);
    RUN_TEST(test_square_parameters);
    RUN_TEST(test_step_default_and_parameters);
    RUN_TEST(test_bad_specs_are_reported);
    RUN_TEST(test_file_three_columns_interpolated);
    RUN_TEST(test_file_two_columns_uses_segment_slope);
    RUN_TEST(test_file_single_row_and_many_rows);
    RUN_TEST(test_file_errors_name_file_and_line);
    RUN_TEST(test_file_overlong_line_is_an_error);
    RUN_TEST(test_force_file_two_columns_only);
    RUN_TEST(test_free_is_idempotent);
    return UNITY_END();
}
