/*
 * test_friction.c - the compensator's float32 friction model
 * (firmware/src/epac_friction_f32.c): f_ss (eq. 23), z_ss (eq. 4), z_ba
 * (eq. 24), α (eqs. 6-7) and ρ = v / z_ss(v) against hand-derived values, and
 * against the SIL plant's independent double implementation (sil/sil_plant.h).
 *
 * Paper defaults throughout: f_m = 50 N, f_M = 200 N, v_s = 1e-3 m/s,
 * σ0 = 100 N/m, k_ba = 0.7169.
 */
#include "unity.h"
#include "expect_assert.h"

#include <math.h>
#include <stddef.h>

#include "epac/epac_params.h"
#include "epac/epac_friction.h"
#include "sil_plant.h"

/* Tolerances, named by what they cover. */
#define TOL_FORCE_N   1e-4f   /* closed-form f_ss values up to 200 N */
#define TOL_DEFL_M    1e-6f   /* closed-form deflections up to 2 m */
#define TOL_DEFL_SOFT_M 1e-3f /* a deflection of 1000 m (soft bristles), float */
#define TOL_ALPHA     1e-6f   /* closed-form α values in [0, 1] */
#define TOL_ALPHA_BLEND 1e-5f /* α inside the blend (slope up to 11 1/m) */
#define TOL_ALPHA_EDGE 1e-4f  /* α 1e-5 m inside either edge of the blend */
#define TOL_RHO_PER_S 1e-5f   /* closed-form ρ values up to 20 1/s */
#define TOL_REL_F64   1e-5    /* float model vs double plant, relative */
#define TOL_ALPHA_F64 1e-5    /* float α vs double α, absolute */
#define TOL_EXACT     0.0f    /* mirrored / identical evaluations */

void setUp(void);
void tearDown(void);
void test_fss_at_zero(void);
void test_fss_at_stribeck_velocity(void);
void test_fss_large_v_is_coulomb(void);
void test_fss_odd_symmetric(void);
void test_zss_at_zero_is_limit_from_above(void);
void test_zss_sign_and_lower_bound(void);
void test_zba_is_kba_times_zss(void);
void test_alpha_zero_when_signs_differ(void);
void test_alpha_edges_exact(void);
void test_alpha_midpoint_and_interior(void);
void test_alpha_continuous_at_edges(void);
void test_alpha_monotone_in_blend(void);
void test_alpha_mirrored(void);
void test_rho_hand_values(void);
void test_rho_is_v_over_zss(void);
void test_matches_double_plant(void);
void test_programmer_bugs_assert(void);
void test_alpha_stiff_bristles(void);
void test_soft_bristles_init(void);

static epac_config_f32_t cfg;
static epac_friction_f32_t F;

void setUp(void)
{
    epac_config_default_f32(&cfg);
    epac_friction_init_f32(&F, &cfg.model);
}

void tearDown(void)
{
}

/* A velocity grid over both signs: 0, around v_s, and sliding speeds. */
static const float V_GRID[] = {
    -10.0f, -1.0f, -0.1f, -5.0e-3f, -2.0e-3f, -1.0e-3f, -5.0e-4f, -1.0e-5f,
    0.0f,
    1.0e-5f, 5.0e-4f, 1.0e-3f, 2.0e-3f, 5.0e-3f, 0.1f, 1.0f, 10.0f,
};
#define N_V (sizeof(V_GRID) / sizeof(V_GRID[0]))

/* ---- f_ss, eq. (23) ------------------------------------------------------- */

void test_fss_at_zero(void)
{
    /* sgn(0) = 0 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 0.0f, epac_fss_f32(&F, 0.0f));
    /* the magnitude at 0 is f_m + (f_M - f_m) e^0 = f_M = 200 N */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 200.0f, epac_fss_mag_f32(&F, 0.0f));
}

void test_fss_at_stribeck_velocity(void)
{
    /* v = ±v_s: f_m + (f_M - f_m) e^-1 = 50 + 150 * 0.367879 = 105.18192 N */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 105.18192f, epac_fss_f32(&F, 1.0e-3f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -105.18192f, epac_fss_f32(&F, -1.0e-3f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 105.18192f, epac_fss_mag_f32(&F, -1.0e-3f));
    /* v = v_s/2: 50 + 150 e^-0.25 = 166.82012 N */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 166.82012f, epac_fss_f32(&F, 5.0e-4f));
}

void test_fss_large_v_is_coulomb(void)
{
    /* |v| >> v_s: exp(-(v/v_s)^2) underflows to 0, f_ss -> ±f_m = ±50 N */
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 50.0f, epac_fss_f32(&F, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 50.0f, epac_fss_f32(&F, 10.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, -50.0f, epac_fss_f32(&F, -10.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_FORCE_N, 50.0f, epac_fss_f32(&F, 1.0e6f));
    TEST_ASSERT_TRUE(isfinite(epac_fss_f32(&F, 1.0e30f)));
}

void test_fss_odd_symmetric(void)
{
    for (size_t i = 0; i < N_V; i++) {
        const float v = V_GRID[i];
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, -epac_fss_f32(&F, v), epac_fss_f32(&F, -v));
        /* magnitude is even and >= f_m */
        TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, epac_fss_mag_f32(&F, v),
                                 epac_fss_mag_f32(&F, -v));
        TEST_ASSERT_TRUE(epac_fss_mag_f32(&F, v) >= 50.0f);
    }
}

/* ---- z_ss, eq. (4), and z_ba, eq. (24) ------------------------------------ */

void test_zss_at_zero_is_limit_from_above(void)
{
    /* z_ss(0) = f_M/σ0 = 200/100 = 2 m, the limit from 0+ */
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 2.0f, epac_zss_f32(&F, 0.0f));
    /* and close to it just above 0: v = 1e-6, exp(-1e-6) ~ 1 - 1e-6 */
    TEST_ASSERT_FLOAT_WITHIN(1e-5f, 2.0f, epac_zss_f32(&F, 1.0e-6f));
}

void test_zss_sign_and_lower_bound(void)
{
    /* v = 1: 50/100 = 0.5 m; v = -1: -0.5 m; v = v_s: 105.18192/100 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 0.5f, epac_zss_f32(&F, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, -0.5f, epac_zss_f32(&F, -1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 1.0518192f, epac_zss_f32(&F, 1.0e-3f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, -1.0518192f, epac_zss_f32(&F, -1.0e-3f));
    for (size_t i = 0; i < N_V; i++) {
        const float v = V_GRID[i];
        const float zss = epac_zss_f32(&F, v);
        /* carries the sign of v (v = 0 gives +f_M/σ0) */
        if (v < 0.0f) {
            TEST_ASSERT_TRUE(zss < 0.0f);
        } else {
            TEST_ASSERT_TRUE(zss > 0.0f);
        }
        /* |z_ss| >= f_m/σ0 = 0.5 m and <= f_M/σ0 = 2 m */
        TEST_ASSERT_TRUE(fabsf(zss) >= 0.5f);
        TEST_ASSERT_TRUE(fabsf(zss) <= 2.0f);
    }
}

void test_zba_is_kba_times_zss(void)
{
    /* v = 0: 0.7169 * 2 = 1.4338 m; v = 1: 0.7169 * 0.5 = 0.35845 m */
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 1.4338f, epac_zba_f32(&F, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 0.35845f, epac_zba_f32(&F, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, -0.35845f, epac_zba_f32(&F, -1.0f));
    for (size_t i = 0; i < N_V; i++) {
        const float v = V_GRID[i];
        TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 0.7169f * epac_zss_f32(&F, v),
                                 epac_zba_f32(&F, v));
    }
}

/* ---- α, eqs. (6)-(7) ------------------------------------------------------ */

void test_alpha_zero_when_signs_differ(void)
{
    /* z beyond z_ss so that only the sign rule can give 0 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, 1.0f, -1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, -1.0f, 1.0f));
    /* z = 0 and v = 0 count as "signs differ" */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, 0.0f, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, 0.0f, -1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, 3.0f, 0.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, -3.0f, 0.0f));
    /* control: same signs and |z| > |z_ss| gives 1, so the zeros above come
     * from the sign rule */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_alpha_f32(&F, 1.0f, 1.0f));
}

void test_alpha_edges_exact(void)
{
    /* v = 1: z_ss = 0.5, z_ba = 0.35845 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, 0.35845f, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, 0.2f, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_alpha_f32(&F, 0.5f, 1.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_alpha_f32(&F, 0.8f, 1.0f));
    /* the same at the module's own edge values for several v */
    for (size_t i = 0; i < N_V; i++) {
        const float v = V_GRID[i];
        if (v == 0.0f) {
            continue;
        }
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f,
                                 epac_alpha_f32(&F, epac_zba_f32(&F, v), v));
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f,
                                 epac_alpha_f32(&F, epac_zss_f32(&F, v), v));
    }
}

void test_alpha_midpoint_and_interior(void)
{
    /* (z_ss + z_ba)/2 = 0.429225 at v = 1: sin(0) -> α = 0.5 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_BLEND, 0.5f, epac_alpha_f32(&F, 0.429225f, 1.0f));
    /* z = 0.4: ½ sin(π (0.4 - 0.429225)/0.14155) + ½ = ½ sin(-0.648627) + ½
     *        = 0.197954 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_BLEND, 0.197954f, epac_alpha_f32(&F, 0.4f, 1.0f));
    /* z = 0.45: ½ sin(π (0.020775)/0.14155) + ½ = 0.722460 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_BLEND, 0.722460f, epac_alpha_f32(&F, 0.45f, 1.0f));
    /* v = 0+ side (v = 1e-6): z_ss ~ 2, z_ba ~ 1.4338, midpoint 1.7169 */
    TEST_ASSERT_FLOAT_WITHIN(1e-4f, 0.5f, epac_alpha_f32(&F, 1.7169f, 1.0e-6f));
}

void test_alpha_continuous_at_edges(void)
{
    static const float v_list[] = {1.0f, 1.0e-3f, -1.0f, -2.0e-3f};
    for (size_t i = 0; i < sizeof(v_list) / sizeof(v_list[0]); i++) {
        const float v = v_list[i];
        const float s = (v > 0.0f) ? 1.0f : -1.0f;
        const float zss = fabsf(epac_zss_f32(&F, v));
        const float zba = fabsf(epac_zba_f32(&F, v));
        /* 1e-5 m inside each edge: α_m ≈ 0 + O((π 1e-5/Δ)^2) and 1 - O(.) */
        const float a_lo = epac_alpha_f32(&F, s * (zba + 1.0e-5f), v);
        const float a_hi = epac_alpha_f32(&F, s * (zss - 1.0e-5f), v);
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_EDGE, 0.0f, a_lo);
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_EDGE, 1.0f, a_hi);
        /* and strictly inside the blend they are in [0, 1] */
        TEST_ASSERT_TRUE(a_lo >= 0.0f && a_lo <= 1.0f);
        TEST_ASSERT_TRUE(a_hi >= 0.0f && a_hi <= 1.0f);
    }
}

void test_alpha_monotone_in_blend(void)
{
    /* α is non-decreasing in |z| across the whole range at v = 1 */
    float prev = 0.0f;
    for (int i = 0; i <= 100; i++) {
        const float z = 0.3f + 0.003f * (float)i;   /* 0.3 .. 0.6 m */
        const float a = epac_alpha_f32(&F, z, 1.0f);
        TEST_ASSERT_TRUE(a >= prev);
        TEST_ASSERT_TRUE(a >= 0.0f && a <= 1.0f);
        prev = a;
    }
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, prev);
}

void test_alpha_mirrored(void)
{
    static const float z_list[] = {0.1f, 0.36f, 0.4f, 0.429225f, 0.45f, 0.49f,
                                   0.7f, 1.2f, 1.5f, 1.9f, 2.5f};
    for (size_t i = 0; i < N_V; i++) {
        for (size_t j = 0; j < sizeof(z_list) / sizeof(z_list[0]); j++) {
            const float v = V_GRID[i];
            const float z = z_list[j];
            TEST_ASSERT_FLOAT_WITHIN(TOL_EXACT, epac_alpha_f32(&F, z, v),
                                     epac_alpha_f32(&F, -z, -v));
        }
    }
    /* and one non-trivial mirrored value: z = -0.4, v = -1 -> 0.197954 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_BLEND, 0.197954f, epac_alpha_f32(&F, -0.4f, -1.0f));
}

/* ---- ρ = v / z_ss(v) ------------------------------------------------------ */

void test_rho_hand_values(void)
{
    /* ρ(0) = 0 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_RHO_PER_S, 0.0f, epac_rho_f32(&F, 0.0f));
    /* v = ±10: σ0 |v| / |f_ss| = 100 * 10 / 50 = 20 1/s */
    TEST_ASSERT_FLOAT_WITHIN(TOL_RHO_PER_S, 20.0f, epac_rho_f32(&F, 10.0f));
    TEST_ASSERT_FLOAT_WITHIN(TOL_RHO_PER_S, 20.0f, epac_rho_f32(&F, -10.0f));
    /* v = ±1: 100 / 50 = 2 1/s */
    TEST_ASSERT_FLOAT_WITHIN(TOL_RHO_PER_S, 2.0f, epac_rho_f32(&F, -1.0f));
    /* v = v_s: 100 * 1e-3 / 105.18192 = 9.507338e-4 1/s */
    TEST_ASSERT_FLOAT_WITHIN(1e-9f, 9.507338e-4f, epac_rho_f32(&F, 1.0e-3f));
}

void test_rho_is_v_over_zss(void)
{
    for (size_t i = 0; i < N_V; i++) {
        const float v = V_GRID[i];
        const float rho = epac_rho_f32(&F, v);
        TEST_ASSERT_TRUE(rho >= 0.0f);
        TEST_ASSERT_TRUE(isfinite(rho));
        /* v / z_ss(v): both carry sgn(v); relative check */
        const float ref = v / epac_zss_f32(&F, v);
        TEST_ASSERT_FLOAT_WITHIN(1e-6f * (1.0f + ref), ref, rho);
        /* σ0 |v| / |f_ss(v)| (for v != 0, where f_ss != 0) */
        if (v != 0.0f) {
            const float ref2 = 100.0f * fabsf(v) / fabsf(epac_fss_f32(&F, v));
            TEST_ASSERT_FLOAT_WITHIN(1e-6f * (1.0f + ref2), ref2, rho);
        }
    }
}

/* ---- against the double plant -------------------------------------------- */

static void check_rel(double ref, float got, const char *what)
{
    TEST_ASSERT_TRUE_MESSAGE(isfinite(got), what);
    const double tol = TOL_REL_F64 * fmax(fabs(ref), 1e-6);
    TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(tol, ref, (double)got, what);
}

void test_matches_double_plant(void)
{
    sil_plant_params_t P;
    sil_plant_params_default(&P);
    TEST_ASSERT_EQUAL_INT(0, sil_plant_params_validate(&P, NULL));
    static const float z_list[] = {-2.5f, -1.9f, -1.5f, -1.0f, -0.45f, -0.4f,
                                   -0.2f, 0.0f, 0.2f, 0.4f, 0.429225f, 0.45f,
                                   0.49f, 0.8f, 1.05f, 1.2f, 1.7169f, 2.5f};
    for (size_t i = 0; i < N_V; i++) {
        const float v = V_GRID[i];
        const double vd = (double)v;
        check_rel(sil_fss(&P, vd), epac_fss_f32(&F, v), "fss");
        check_rel(sil_zss(&P, vd), epac_zss_f32(&F, v), "zss");
        check_rel(sil_zba(&P, vd), epac_zba_f32(&F, v), "zba");
        check_rel(vd / sil_zss(&P, vd), epac_rho_f32(&F, v), "rho");
        for (size_t j = 0; j < sizeof(z_list) / sizeof(z_list[0]); j++) {
            const float z = z_list[j];
            const float a = epac_alpha_f32(&F, z, v);
            TEST_ASSERT_TRUE(isfinite(a));
            TEST_ASSERT_DOUBLE_WITHIN_MESSAGE(TOL_ALPHA_F64,
                                              sil_alpha(&P, (double)z, vd),
                                              (double)a, "alpha");
        }
    }
}

/* Stiffer bristles (σ0 = 1000 N/m): z_ss = f_m/σ0 = 0.05 m and z_ba =
 * 0.0358 m when sliding at |v| = 1 m/s, so deflections under 0.1 m already
 * reach full sliding, α = 1, when z and v agree in sign, and α = 0 when they
 * do not. */
void test_alpha_stiff_bristles(void)
{
    cfg.model.sigma0_n_per_m = 1000.0f;
    epac_friction_init_f32(&F, &cfg.model);
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_M, 0.05f, epac_zss_f32(&F, 1.0f));
    static const float z_list[] = {0.05f, 0.06f, 0.09f};
    for (size_t i = 0; i < sizeof(z_list) / sizeof(z_list[0]); i++) {
        const float z = z_list[i];
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_alpha_f32(&F, z, 1.0f));
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 1.0f, epac_alpha_f32(&F, -z, -1.0f));
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, z, -1.0f));
        TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA, 0.0f, epac_alpha_f32(&F, -z, 1.0f));
    }
    /* and inside the blend: the midpoint (z_ss + z_ba)/2 gives 1/2 */
    TEST_ASSERT_FLOAT_WITHIN(TOL_ALPHA_BLEND, 0.5f, epac_alpha_f32(&F, 0.0429225f, 1.0f));
}

/* Soft bristles (σ0 = 0.05 N/m, inside the range of σ0) are a valid model:
 * init takes them, and z_ss = f_ss/σ0 follows (1000 m when sliding). */
void test_soft_bristles_init(void)
{
    cfg.model.sigma0_n_per_m = 0.05f;
    epac_friction_init_f32(&F, &cfg.model);
    TEST_ASSERT_FLOAT_WITHIN(TOL_DEFL_SOFT_M, 1000.0f, epac_zss_f32(&F, 1.0f));
}

#define FRIC_C "firmware/src/epac_friction_f32.c"

/* Programmer bugs trip EPAC_ASSERT: a NULL instance or model, σ0 or v_s not
 * > 0 (1/σ0 and 1/v_s are precomputed). */
void test_programmer_bugs_assert(void)
{
    EXPECT_EPAC_ASSERT(FRIC_C, epac_friction_init_f32(NULL, &cfg.model));
    EXPECT_EPAC_ASSERT(FRIC_C, epac_friction_init_f32(&F, NULL));
    const float bad[2] = {0.0f, -1.0f};
    for (int i = 0; i < 2; i++) {
        epac_config_default_f32(&cfg);
        cfg.model.sigma0_n_per_m = bad[i];
        EXPECT_EPAC_ASSERT(FRIC_C, epac_friction_init_f32(&F, &cfg.model));
        epac_config_default_f32(&cfg);
        cfg.model.vs_m_per_s = bad[i];
        EXPECT_EPAC_ASSERT(FRIC_C, epac_friction_init_f32(&F, &cfg.model));
    }
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_fss_at_zero);
    RUN_TEST(test_fss_at_stribeck_velocity);
    RUN_TEST(test_fss_large_v_is_coulomb);
    RUN_TEST(test_fss_odd_symmetric);
    RUN_TEST(test_zss_at_zero_is_limit_from_above);
    RUN_TEST(test_zss_sign_and_lower_bound);
    RUN_TEST(test_zba_is_kba_times_zss);
    RUN_TEST(test_alpha_zero_when_signs_differ);
    RUN_TEST(test_alpha_edges_exact);
    RUN_TEST(test_alpha_midpoint_and_interior);
    RUN_TEST(test_alpha_continuous_at_edges);
    RUN_TEST(test_alpha_monotone_in_blend);
    RUN_TEST(test_alpha_mirrored);
    RUN_TEST(test_rho_hand_values);
    RUN_TEST(test_rho_is_v_over_zss);
    RUN_TEST(test_matches_double_plant);
    RUN_TEST(test_programmer_bugs_assert);
    RUN_TEST(test_alpha_stiff_bristles);
    RUN_TEST(test_soft_bristles_init);
    return UNITY_END();
}
