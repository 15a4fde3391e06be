/*
 * test_cli.c - epac-sil's options as functions (sil/sil_cli.c): the
 * defaults, options applied in order (--paper before a --set that
 * overrides it), both --opt VALUE and --opt=VALUE, --help, the checks before
 * a run, and the messages of bad options (the Python tests run the same
 * cases through the binary, tests/python/test_sil_cli.py).
 */
#include "unity.h"

#include <math.h>
#include <string.h>

#include "sil_cli.h"

static sil_cli_t cli;
static sil_scenario_t sc;
static char err[8192];

void setUp(void)
{
    memset(&sc, 0, sizeof(sc));
    err[0] = '\0';
}

void tearDown(void)
{
    sil_scenario_free(&sc);
}

#define PARSE(...)                                                                         \
    do {                                                                                   \
        const char *argv_[] = {"epac-sil", __VA_ARGS__};                                   \
        TEST_ASSERT_EQUAL_INT_MESSAGE(SIL_OK, sil_cli_parse(&cli, (int)(sizeof(argv_) /    \
                                      sizeof(argv_[0])), argv_, err, sizeof(err)), err);   \
    } while (0)

static sil_status_t parse_bad(int argc, const char *const *argv)
{
    return sil_cli_parse(&cli, argc, argv, err, sizeof(err));
}

static void test_defaults(void)
{
    const char *argv[] = {"epac-sil"};
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_cli_parse(&cli, 1, argv, err, sizeof(err)));
    TEST_ASSERT_EQUAL_STRING("sine", cli.scenario);
    TEST_ASSERT_EQUAL_STRING("epac-sil-out", cli.out_dir);
    TEST_ASSERT_EQUAL_UINT64(1u, cli.seed);
    TEST_ASSERT_FALSE(cli.live);
    TEST_ASSERT_FALSE(cli.help);
    TEST_ASSERT_FALSE(cli.out_given);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, 1000.0, cli.rc.rate_hz);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, 10.0, cli.rc.duration_s);
    TEST_ASSERT_EQUAL_STRING("inproc", cli.rc.bus_spec);
    TEST_ASSERT_TRUE(cli.rc.trace_sink == NULL);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 500.0f, cli.rc.fw.force_max_n);   /* a flashed drive's */
}

static void test_options_apply_in_order(void)
{
    PARSE("--paper", "--set", "force_max=800", "--rate=2000", "--mode", "viscous", "--seed",
          "9", "--bus", "none", "--set", "plant.sigma0=120", "--out", "d");
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 800.0f, cli.rc.fw.force_max_n);   /* after --paper's 0 */
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, cli.rc.fw.v_max_m_per_s);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, 2000.0, cli.rc.rate_hz);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, (float)(1.0 / 2000.0), cli.rc.fw.dt_s);
    TEST_ASSERT_EQUAL_INT(EPAC_MODE_VISCOUS, (int)cli.rc.fw.mode);
    TEST_ASSERT_EQUAL_UINT64(9u, cli.seed);
    TEST_ASSERT_EQUAL_UINT64(9u, cli.rc.world.sensor.seed);
    TEST_ASSERT_TRUE(cli.rc.bus_spec == NULL);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, 120.0, cli.rc.world.plant.sigma0_n_per_m);
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 100.0f, cli.rc.fw.model.sigma0_n_per_m);   /* plant only */
    TEST_ASSERT_TRUE(cli.out_given);
    TEST_ASSERT_EQUAL_STRING("d", cli.out_dir);
    /* a later --paper wins over an earlier --set */
    PARSE("--set", "force_max=800", "--paper");
    TEST_ASSERT_FLOAT_WITHIN(0.0f, 0.0f, cli.rc.fw.force_max_n);
    PARSE("--help", "--bogus");
    TEST_ASSERT_TRUE(cli.help);
}

static void test_bad_options_name_themselves(void)
{
    const char *a[] = {"epac-sil", "--set", "nope=1"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, parse_bad(3, a));
    TEST_ASSERT_EQUAL_STRING("unknown parameter 'nope' (epac-sil --help lists them)", err);
    const char *b[] = {"epac-sil", "--duration"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, parse_bad(2, b));
    TEST_ASSERT_EQUAL_STRING("option --duration needs a value", err);
    const char *c[] = {"epac-sil", "--mode", "fast"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, parse_bad(3, c));
    TEST_ASSERT_EQUAL_STRING("--mode: 'fast' is not adaptive, viscous, none, robust, pi or force", err);
    const char *d[] = {"epac-sil", "--set", "sigma0=abc"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, parse_bad(3, d));
    TEST_ASSERT_EQUAL_STRING("--set sigma0: 'abc' is not a finite number", err);
    const char *e[] = {"epac-sil", "stray"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, parse_bad(2, e));
    TEST_ASSERT_EQUAL_STRING("unexpected argument 'stray'", err);
    const char *f[] = {"epac-sil", "--seed", "-3"};
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, parse_bad(3, f));
    TEST_ASSERT_EQUAL_STRING("--seed: '-3' is not a whole number in the range (see --help)", err);
}

static void test_prepare_checks_config_and_scenario(void)
{
    PARSE("--scenario", "sine");   /* 10 m/s: beyond a flashed drive's 2 m/s */
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_cli_prepare(&cli, &sc, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "--scenario: |v_d| reaches 10 m/s") != NULL);
    TEST_ASSERT_EQUAL_INT(SIL_SCENARIO_NONE, (int)sc.kind);
    PARSE("--scenario", "triangle");
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_cli_prepare(&cli, &sc, err, sizeof(err)));
    TEST_ASSERT_TRUE(strncmp(err, "--scenario: ", 12) == 0);
    PARSE("--paper", "--rate", "50");   /* k dt = 2 > 1 */
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_cli_prepare(&cli, &sc, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "'dt'") != NULL);
    PARSE("--live", "--bus", "inproc");
    TEST_ASSERT_EQUAL_INT(SIL_ERR_CONFIG, sil_cli_prepare(&cli, &sc, err, sizeof(err)));
    TEST_ASSERT_TRUE(strstr(err, "--live needs") != NULL);
    PARSE("--paper", "--scenario", "square:5:1");
    TEST_ASSERT_EQUAL_INT(SIL_OK, sil_cli_prepare(&cli, &sc, err, sizeof(err)));
    TEST_ASSERT_EQUAL_INT(SIL_SCENARIO_SQUARE, (int)sc.kind);
    TEST_ASSERT_DOUBLE_WITHIN(0.0, 5.0, sc.amp_m_per_s);
}

static void test_mode_names(void)
{
    TEST_ASSERT_EQUAL_STRING("adaptive", sil_mode_names[EPAC_MODE_ADAPTIVE]);
    TEST_ASSERT_EQUAL_STRING("viscous", sil_mode_names[EPAC_MODE_VISCOUS]);
    TEST_ASSERT_EQUAL_STRING("none", sil_mode_names[EPAC_MODE_NONE]);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_defaults);
    RUN_TEST(test_options_apply_in_order);
    RUN_TEST(test_bad_options_name_themselves);
    RUN_TEST(test_prepare_checks_config_and_scenario);
    RUN_TEST(test_mode_names);
    return UNITY_END();
}
