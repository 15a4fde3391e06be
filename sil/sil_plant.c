/*
 * sil_plant.c - single-state elastoplastic friction plant, docs/model.md reading
 * of eqs. (1)-(8), (23), (24) of the paper, with the Stribeck exponent, the
 * position ripple, the load and the end stops of sil_plant.h.
 */
#include "sil_plant.h"
#include "sil_util.h"
#include "epac/epac_config.h"
#include "epac/epac_defaults.h"

#include <math.h>
#include <stdbool.h>
#include <stddef.h>

static const double SIL_PI = 3.14159265358979323846;

void sil_plant_params_default(sil_plant_params_t *p)
{
    if (p == NULL) {
        return;
    }
    /* the paper's Table 1, the same numbers the firmware starts from */
    p->mass_kg = EPAC_DEFAULT_M;
    p->sigma0_n_per_m = EPAC_DEFAULT_SIGMA0;
    p->sigma1_ns_per_m = EPAC_DEFAULT_SIGMA1;
    p->sigma2_ns_per_m = EPAC_DEFAULT_SIGMA2;
    p->fc_n = EPAC_DEFAULT_FC;
    p->fs_n = EPAC_DEFAULT_FS;
    p->vs_m_per_s = EPAC_DEFAULT_VS;
    p->k_ba = EPAC_DEFAULT_KBA;
    p->delta = 2.0;   /* eq. (23) */
    p->ripple_n = 0.0;
    p->ripple_period_m = SIL_PLANT_RIPPLE_PERIOD_DEFAULT_M;
    p->load_n = 0.0;
    p->travel_m = 0.0;
}

int sil_plant_params_validate(const sil_plant_params_t *p, const char **bad_field)
{
    if (p == NULL) {
        return sil_reject(bad_field, "p");
    }
    if (!isfinite(p->mass_kg) || p->mass_kg <= 0.0) {
        return sil_reject(bad_field, "mass_kg");
    }
    if (!isfinite(p->sigma0_n_per_m) || p->sigma0_n_per_m <= 0.0) {
        return sil_reject(bad_field, "sigma0_n_per_m");
    }
    if (!isfinite(p->sigma1_ns_per_m) || p->sigma1_ns_per_m <= 0.0) {
        return sil_reject(bad_field, "sigma1_ns_per_m");
    }
    if (!isfinite(p->sigma2_ns_per_m) || p->sigma2_ns_per_m < 0.0) {
        return sil_reject(bad_field, "sigma2_ns_per_m");
    }
    if (!isfinite(p->fc_n) || p->fc_n <= 0.0) {
        return sil_reject(bad_field, "fc_n");
    }
    if (!isfinite(p->fs_n) || p->fs_n < p->fc_n) {
        return sil_reject(bad_field, "fs_n");
    }
    if (!isfinite(p->vs_m_per_s) || p->vs_m_per_s <= 0.0) {
        return sil_reject(bad_field, "vs_m_per_s");
    }
    if (!isfinite(p->k_ba) || p->k_ba <= 0.0 || p->k_ba >= 1.0) {
        return sil_reject(bad_field, "k_ba");
    }
    if (!isfinite(p->delta) || p->delta <= 0.0 || p->delta > SIL_PLANT_DELTA_MAX) {
        return sil_reject(bad_field, "delta");
    }
    if (!isfinite(p->ripple_n) || p->ripple_n < 0.0) {
        return sil_reject(bad_field, "ripple_n");
    }
    if (!isfinite(p->ripple_period_m) || p->ripple_period_m <= 0.0) {
        return sil_reject(bad_field, "ripple_period_m");
    }
    if (!isfinite(p->load_n)) {
        return sil_reject(bad_field, "load_n");
    }
    if (!isfinite(p->travel_m) || p->travel_m < 0.0) {
        return sil_reject(bad_field, "travel_m");
    }
    if (bad_field != NULL) {
        *bad_field = NULL;
    }
    return 0;
}

/* The largest |λ| of [[tr, -det], [1, 0]]: the roots of λ² - tr λ + det. */
static double largest_root_mag(double tr, double det)
{
    const double disc = tr * tr - 4.0 * det;
    if (disc < 0.0) {
        return sqrt(det);   /* complex pair: |λ|^2 = det */
    }
    return 0.5 * (fabs(tr) + sqrt(disc));
}

double sil_plant_stiffness_per_s(const sil_plant_params_t *p)
{
    const double tr = -(p->sigma1_ns_per_m + p->sigma2_ns_per_m) / p->mass_kg;
    const double kr = 2.0 * SIL_PI * p->ripple_n / p->ripple_period_m;   /* max |dF_r/dx| */
    if (kr == 0.0) {
        return largest_root_mag(tr, p->sigma0_n_per_m / p->mass_kg);
    }
    return fmax(largest_root_mag(tr, (p->sigma0_n_per_m + kr) / p->mass_kg),
                largest_root_mag(tr, (p->sigma0_n_per_m - kr) / p->mass_kg));
}

/* exp(-x) is exactly 0.0 in double for x >= 746 (the smallest subnormal is
 * e^-744.4), so skipping the call there changes no bit of the result; it
 * saves libm's underflow path on every evaluation while sliding. */
#define STRIBECK_EXP_ZERO_ARG 746.0

/* The argument of the exponential of eq. (23), |v/v_s|^delta. */
static double stribeck_arg(const sil_plant_params_t *p, double v_m_per_s)
{
    const double r = v_m_per_s / p->vs_m_per_s;
    /* delta = 2 is eq. (23) as printed: keep the product r r (pow need not
     * round the same), so that the paper's curve stays the same bit for bit */
    return (p->delta == 2.0) ? r * r : pow(fabs(r), p->delta);
}

/* Unsigned Stribeck curve, the bracket of eq. (23) with the exponent
 * delta; between f_m and f_M. */
static double stribeck_mag_n(const sil_plant_params_t *p, double v_m_per_s)
{
    const double x = stribeck_arg(p, v_m_per_s);
    if (x >= STRIBECK_EXP_ZERO_ARG) {
        return p->fc_n;
    }
    return p->fc_n + (p->fs_n - p->fc_n) * exp(-x);
}

double sil_fss(const sil_plant_params_t *p, double v_m_per_s)
{
    if (v_m_per_s > 0.0) {
        return stribeck_mag_n(p, v_m_per_s);
    }
    if (v_m_per_s < 0.0) {
        return -stribeck_mag_n(p, v_m_per_s);
    }
    if (v_m_per_s == 0.0) {
        return 0.0;
    }
    return v_m_per_s; /* NaN propagates */
}

double sil_zss(const sil_plant_params_t *p, double v_m_per_s)
{
    if (v_m_per_s == 0.0) {
        /* eq. (4): limit from 0+ of f_ss(v)/sigma0 is f_M/sigma0 */
        return p->fs_n / p->sigma0_n_per_m;
    }
    return sil_fss(p, v_m_per_s) / p->sigma0_n_per_m;
}

double sil_zba(const sil_plant_params_t *p, double v_m_per_s)
{
    return p->k_ba * sil_zss(p, v_m_per_s);
}

/* ---- sin(pi u) for the blend of eq. (7) ------------------------------------
 *
 * The argument of eq. (7)'s sine, pi (|z| - mid) / width, lies in
 * [-pi/2, pi/2] (|z_ba| <= |z| <= |z_ss|).  With u = (|z| - mid) / width in
 * [-1/2, 1/2], sin(pi u) = u Q(u^2), Q the minimax polynomial of degree 8 in
 * s = u^2 for the relative error of sin(pi u) on [0, 1/4] (Remez; its own
 * error is 2.6e-19, far below the rounding of the evaluation).
 * tests/test_plant.c measures the whole over a dense grid against libm. */
static const double SINPI_Q[9] = {
    3.141592653589793,       -5.167712780049969,      2.550164039877294,
    -0.5992645293187383,     0.0821458865698929,      -0.007370430478763412,
    0.0004662996887731898,   -2.190318541432337e-05,  7.694727227424692e-07,
};

/* Q(s) by Estrin's scheme, a short chain of dependent operations (each of
 * the plant's derivatives waits on it), in three pieces:
 * Q = q03 + q48 s4 with q03 = Q0 + Q1 s + Q2 s^2 + Q3 s^3 and s4 = s^4. */
typedef struct {
    double q03;
    double q48;
    double s4;
} sinpi_q_t;

static inline sinpi_q_t sinpi_q_parts(double s)
{
    const double s2 = s * s;
    const double p01 = SINPI_Q[0] + SINPI_Q[1] * s;
    const double p23 = SINPI_Q[2] + SINPI_Q[3] * s;
    const double p45 = SINPI_Q[4] + SINPI_Q[5] * s;
    const double p67 = SINPI_Q[6] + SINPI_Q[7] * s;
    sinpi_q_t q;
    q.s4 = s2 * s2;
    q.q03 = p01 + p23 * s2;
    q.q48 = (p45 + p67 * s2) + SINPI_Q[8] * q.s4;
    return q;
}

static inline double sinpi_q(double s)
{
    const sinpi_q_t q = sinpi_q_parts(s);
    return q.q03 + q.q48 * q.s4;
}

/* x - y Q(s) with Q's last product split in two,
 * (x - y q03) - (y s4) q48: one product and one difference after Q's
 * pieces, for the chains of the blend path (blend_stage). */
static inline double minus_y_q(double x, double y, double s)
{
    const sinpi_q_t q = sinpi_q_parts(s);
    return (x - y * q.q03) - (y * q.s4) * q.q48;
}

double sil_plant_sinpi(double u)
{
    return u * sinpi_q(u * u);
}

/* ---- the right-hand side ---------------------------------------------------- */

typedef sil_plant_zss_terms_t zss_terms_t;
typedef sil_plant_rhs_consts_t rhs_consts_t;

/* The terms of |z_ss| = |f_ss| / sigma0 from |f_ss| (> 0).  The width's
 * reciprocal is 1/|z_ss| times 1/(1 - k_ba). */
static zss_terms_t zss_terms(const sil_plant_params_t *p, double inv_one_minus_kba,
                             double fss_abs_n)
{
    zss_terms_t t;
    t.zss_m = fss_abs_n / p->sigma0_n_per_m;
    t.inv_zss_per_m = p->sigma0_n_per_m / fss_abs_n;
    t.zba_m = p->k_ba * t.zss_m;
    t.mid_m = 0.5 * (t.zss_m + t.zba_m);
    t.inv_width_per_m = t.inv_zss_per_m * inv_one_minus_kba;
    return t;
}

/* The constants of p that the right-hand side uses (sil_plant_rhs_consts_t). */
static rhs_consts_t rhs_consts(const sil_plant_params_t *p)
{
    rhs_consts_t c;
    c.inv_mass_per_kg = 1.0 / p->mass_kg;
    c.inv_one_minus_kba = 1.0 / (1.0 - p->k_ba);
    /* |v/v_s|^delta >= 746 (1 + 1e-9) from here on, so stribeck_mag_n is f_m
     * there with the margin covering the rounding of its argument; inf when
     * the threshold overflows (then every |v| takes the dip's path) */
    const double arg = STRIBECK_EXP_ZERO_ARG * (1.0 + 1e-9);
    c.v_coulomb_m_per_s = p->vs_m_per_s * ((p->delta == 2.0) ? sqrt(arg) : pow(arg, 1.0 / p->delta));
    c.coulomb = zss_terms(p, c.inv_one_minus_kba, p->fc_n);
    return c;
}

static bool same_sign(double z_m, double v_m_per_s)
{
    return (z_m > 0.0 && v_m_per_s > 0.0) || (z_m < 0.0 && v_m_per_s < 0.0);
}

/* Inside the Stribeck dip z_ss depends on v: its terms, out of line (exp or
 * pow, two divisions), v != 0. */
EPAC_NOINLINE static void dip_terms(const sil_plant_params_t *p, const rhs_consts_t *c,
                                    double v_m_per_s, zss_terms_t *t)
{
    *t = zss_terms(p, c->inv_one_minus_kba, stribeck_mag_n(p, v_m_per_s));
}

/* The terms of |z_ss(v)|, v != 0: the Coulomb ones beyond the dip, else
 * *dip's (filled here). */
static inline const zss_terms_t *terms_at(const sil_plant_params_t *p, const rhs_consts_t *c,
                                          double v_m_per_s, zss_terms_t *dip)
{
    if (fabs(v_m_per_s) >= c->v_coulomb_m_per_s) {
        return &c->coulomb;
    }
    dip_terms(p, c, v_m_per_s, dip);
    return dip;
}

/* The magnitudes' regime of eqs. (6)-(7), signs known to agree. */
typedef enum { REGIME_ELASTIC, REGIME_BLEND, REGIME_SLIDING } regime_t;

static inline regime_t regime_of(const zss_terms_t *t, double az)
{
    if (az <= t->zba_m) {
        return REGIME_ELASTIC;
    }
    return (az >= t->zss_m) ? REGIME_SLIDING : REGIME_BLEND;
}

/* eq. (7) on magnitudes, |z_ba| < |z| < |z_ss|: u = (|z| - mid) / width in
 * (-1/2, 1/2). */
static inline double blend_u(const zss_terms_t *t, double az)
{
    return (az - t->mid_m) * t->inv_width_per_m;
}

/* eq. (3) in the blend of eq. (7), z' = v (1 - alpha r) with r = |z| / |z_ss|
 * and alpha = 1/2 + sin(pi u) / 2 = 1/2 + u Q(u^2) / 2, u = blend_u:
 * z' = (v - v r / 2) - (v r u / 2) Q(u^2). */
static inline double blend_zdot(double v_m_per_s, double r, double u)
{
    const double hvr = 0.5 * v_m_per_s * r;
    return (v_m_per_s - hvr) - (hvr * u) * sinpi_q(u * u);
}

/* eq. (3), z' = v (1 - alpha(z, v) z / z_ss(v)), alpha of eqs. (6)-(7).
 * When the signs agree z / z_ss = |z| / |z_ss|. */
static inline double zdot_c(const sil_plant_params_t *p, const rhs_consts_t *c, double z_m,
                            double v_m_per_s)
{
    if (!same_sign(z_m, v_m_per_s)) {
        return v_m_per_s; /* alpha = 0 (eq. (6), last case; z = 0, v = 0): z' = v exactly */
    }
    zss_terms_t dip;
    const zss_terms_t *t = terms_at(p, c, v_m_per_s, &dip);
    const double az = fabs(z_m);
    switch (regime_of(t, az)) {
    case REGIME_ELASTIC:
        return v_m_per_s; /* alpha = 0: elastic pre-sliding, z' = v exactly */
    case REGIME_SLIDING:
        return v_m_per_s * (1.0 - az * t->inv_zss_per_m); /* alpha = 1 */
    case REGIME_BLEND:
    default:
        break;
    }
    return blend_zdot(v_m_per_s, az * t->inv_zss_per_m, blend_u(t, az));
}

/* eqs. (6)-(7) on magnitudes: alpha(z, v). */
static double alpha_c(const sil_plant_params_t *p, const rhs_consts_t *c, double z_m,
                      double v_m_per_s)
{
    if (!same_sign(z_m, v_m_per_s)) {
        return 0.0; /* eq. (6), last case; covers z = 0 and v = 0 */
    }
    zss_terms_t dip;
    const zss_terms_t *t = terms_at(p, c, v_m_per_s, &dip);
    const double az = fabs(z_m);
    switch (regime_of(t, az)) {
    case REGIME_ELASTIC:
        return 0.0; /* elastic pre-sliding */
    case REGIME_SLIDING:
        return 1.0; /* pure sliding */
    case REGIME_BLEND:
    default:
        break;
    }
    return 0.5 * sil_plant_sinpi(blend_u(t, az)) + 0.5; /* eq. (7) */
}

double sil_alpha(const sil_plant_params_t *p, double z_m, double v_m_per_s)
{
    const rhs_consts_t c = rhs_consts(p);
    return alpha_c(p, &c, z_m, v_m_per_s);
}

double sil_zdot(const sil_plant_params_t *p, double z_m, double v_m_per_s)
{
    const rhs_consts_t c = rhs_consts(p);
    return zdot_c(p, &c, z_m, v_m_per_s);
}

/* eq. (2) given z' */
static inline double friction_of(const sil_plant_params_t *p, double z_m, double zd_m_per_s,
                                 double v_m_per_s)
{
    return p->sigma0_n_per_m * z_m + p->sigma1_ns_per_m * zd_m_per_s +
           p->sigma2_ns_per_m * v_m_per_s;
}

double sil_friction_n(const sil_plant_params_t *p, double z_m, double v_m_per_s)
{
    return friction_of(p, z_m, sil_zdot(p, z_m, v_m_per_s), v_m_per_s);
}

double sil_ripple_n(const sil_plant_params_t *p, double x_m)
{
    return p->ripple_n * sin(2.0 * SIL_PI * x_m / p->ripple_period_m);
}

/* eq. (8)'s right side from the friction f_n: u - f - F_r(x) - F_l.  A term
 * that is off is not subtracted at all, so that without ripple and load the
 * result is u - f to the bit (subtracting a zero can flip the sign of a
 * zero result). */
static inline double balance_n(const sil_plant_params_t *p, double x_m, double u_n, double f_n)
{
    double net = u_n - f_n;
    if (p->ripple_n != 0.0) {
        net -= sil_ripple_n(p, x_m);
    }
    if (p->load_n != 0.0) {
        net -= p->load_n;
    }
    return net;
}

double sil_net_force_n(const sil_plant_params_t *p, double x_m, double z_m,
                       double v_m_per_s, double u_n)
{
    return balance_n(p, x_m, u_n, sil_friction_n(p, z_m, v_m_per_s));
}

/* Right-hand side of (x, v, z, work): eqs. (8) (with F_r and F_l, and
 * 1/m), (3), and f v from eq. (2). */
static inline sil_plant_state_t deriv(const sil_plant_params_t *p, const rhs_consts_t *c,
                                      const sil_plant_state_t *s, double u_n)
{
    const double zd = zdot_c(p, c, s->z_m, s->v_m_per_s);
    const double f = friction_of(p, s->z_m, zd, s->v_m_per_s);
    sil_plant_state_t d;
    d.x_m = s->v_m_per_s;
    d.v_m_per_s = balance_n(p, s->x_m, u_n, f) * c->inv_mass_per_kg;
    d.z_m = zd;
    d.work_j = f * s->v_m_per_s;
    return d;
}

sil_plant_state_t sil_plant_rhs(const sil_plant_params_t *p, const sil_plant_state_t *s,
                                double u_n)
{
    const rhs_consts_t c = rhs_consts(p);
    return deriv(p, &c, s, u_n);
}

int sil_plant_init(sil_plant_t *pl, const sil_plant_params_t *p)
{
    if (pl == NULL) {
        return -1;
    }
    const sil_plant_state_t zero = { 0.0, 0.0, 0.0, 0.0 };
    pl->s = zero;
    pl->t_s = 0.0;
    pl->x0_m = 0.0;
    pl->contact = 0;
    pl->end_stop_hits = 0u;
    pl->first_hit_t_s = (double)NAN;
    int rc = 0;
    if (p == NULL) {
        sil_plant_params_default(&pl->p);
        rc = -1;
    } else {
        pl->p = *p;
        rc = sil_plant_params_validate(p, NULL);
    }
    pl->rhs = rhs_consts(&pl->p);
    return rc;
}

static bool state_finite(const sil_plant_state_t *s)
{
    return isfinite(s->x_m) && isfinite(s->v_m_per_s) && isfinite(s->z_m) &&
           isfinite(s->work_j);
}

int sil_plant_set_state(sil_plant_t *pl, const sil_plant_state_t *s)
{
    if (pl == NULL || s == NULL || !state_finite(s)) {
        return -1;
    }
    pl->s = *s;
    pl->contact = 0;
    return 0;
}

int sil_plant_start(sil_plant_t *pl, const sil_plant_state_t *s)
{
    if (pl == NULL || s == NULL || !state_finite(s)) {
        return -1;
    }
    pl->s = *s;
    pl->t_s = 0.0;
    pl->x0_m = s->x_m;
    pl->contact = 0;
    pl->end_stop_hits = 0u;
    pl->first_hit_t_s = (double)NAN;
    return 0;
}

/* s + k d, component-wise. */
static inline sil_plant_state_t axpy(const sil_plant_state_t *s, double k,
                              const sil_plant_state_t *d)
{
    sil_plant_state_t r;
    r.x_m = s->x_m + k * d->x_m;
    r.v_m_per_s = s->v_m_per_s + k * d->v_m_per_s;
    r.z_m = s->z_m + k * d->z_m;
    r.work_j = s->work_j + k * d->work_j;
    return r;
}

/* The step h, h/2 and the weight h/6 of the classic RK4 step, s. */
typedef struct {
    double h_s;
    double half_h_s;
    double w_s;
} step_sizes_t;

/* s0 + w (k1 + 2 k2 + 2 k3 + k4), component-wise. */
static inline sil_plant_state_t rk4_combine(const sil_plant_state_t *s0, const sil_plant_state_t *k1,
                                            const sil_plant_state_t *k2, const sil_plant_state_t *k3,
                                            const sil_plant_state_t *k4, double w_s)
{
    sil_plant_state_t r;
    r.x_m = s0->x_m + w_s * (k1->x_m + 2.0 * k2->x_m + 2.0 * k3->x_m + k4->x_m);
    r.v_m_per_s = s0->v_m_per_s + w_s * (k1->v_m_per_s + 2.0 * k2->v_m_per_s +
                                         2.0 * k3->v_m_per_s + k4->v_m_per_s);
    r.z_m = s0->z_m + w_s * (k1->z_m + 2.0 * k2->z_m + 2.0 * k3->z_m + k4->z_m);
    r.work_j = s0->work_j + w_s * (k1->work_j + 2.0 * k2->work_j +
                                   2.0 * k3->work_j + k4->work_j);
    return r;
}

/* In contact with a stop (side +1 or -1, v = 0): does the net force at
 * v = 0 push into the stop, or not at all?  Then the stop holds the mass. */
static bool held_by_stop(const sil_plant_t *pl, double u_n)
{
    const sil_plant_params_t *p = &pl->p;
    const double zd = zdot_c(p, &pl->rhs, pl->s.z_m, 0.0);
    const double net = balance_n(p, pl->s.x_m, u_n, friction_of(p, pl->s.z_m, zd, 0.0));
    return (double)pl->contact * net >= 0.0;
}

/* After a step: a mass beyond a stop, or on it and not moving inward, is
 * put on the stop with v = 0 (z kept); the first step of a contact is a hit. */
static void apply_end_stops(sil_plant_t *pl)
{
    if (pl->p.travel_m == 0.0) {
        return;   /* no stops */
    }
    const double hi = pl->x0_m + pl->p.travel_m;
    const double lo = pl->x0_m - pl->p.travel_m;
    sil_plant_state_t *s = &pl->s;
    int side = 0;
    if (s->x_m > hi || (s->x_m == hi && s->v_m_per_s >= 0.0)) {
        side = 1;
        s->x_m = hi;
    } else if (s->x_m < lo || (s->x_m == lo && s->v_m_per_s <= 0.0)) {
        side = -1;
        s->x_m = lo;
    }
    if (side != 0) {
        s->v_m_per_s = 0.0;   /* inelastic: the stop takes the momentum */
        if (pl->contact != side) {
            pl->end_stop_hits++;
            if (isnan(pl->first_hit_t_s)) {
                pl->first_hit_t_s = pl->t_s;
            }
        }
    }
    pl->contact = side;
}

/* The step's paths.  Each is the classic RK4 step of sil_plant_rhs; the
 * elastic and the blend path hold while every stage's state is in their
 * regime, where eq. (3) is simpler, and compute it without the general
 * right-hand side's case analysis: the same values but for rounding. */
typedef enum {
    PATH_GENERAL,  /* sil_plant_rhs */
    PATH_ELASTIC,  /* alpha = 0 for sure: z and v of opposite signs (or 0), or
                      |z| <= k_ba f_m / sigma0 (<= |z_ba(v)| for every v):
                      z' = v (eq. (6)) */
    PATH_BLEND,    /* z and v of the sign sg, |v| beyond the Stribeck dip
                      (z_ss = sg f_m / sigma0) and |z_ba| < |z| < |z_ss|:
                      blend_zdot */
} path_t;

/* Is the state s in the regime of the path? */
static inline bool on_path(path_t path, const rhs_consts_t *c, double sg,
                           const sil_plant_state_t *s)
{
    const double z = s->z_m;
    const double v = s->v_m_per_s;
    switch (path) {
    case PATH_ELASTIC:
        return !same_sign(z, v) || fabs(z) <= c->coulomb.zba_m;
    case PATH_BLEND:
        return sg * v >= c->v_coulomb_m_per_s && sg * z > c->coulomb.zba_m &&
               sg * z < c->coulomb.zss_m;
    case PATH_GENERAL:
    default:
        return true;
    }
}

/* The right-hand side on the path (s on it): (x', v', z', work').  f_ext
 * is u_n - F_l, the force beyond friction on the elastic and blend paths
 * (they have no ripple). */
static inline sil_plant_state_t deriv_on(path_t path, const sil_plant_params_t *p,
                                         const rhs_consts_t *c, double sg,
                                         const sil_plant_state_t *s, double u_n, double f_ext)
{
    const double v = s->v_m_per_s;
    double zd = v;
    switch (path) {
    case PATH_ELASTIC:
        break;
    case PATH_BLEND: {
        const double az = sg * s->z_m;
        zd = blend_zdot(v, az * c->coulomb.inv_zss_per_m, blend_u(&c->coulomb, az));
        break;
    }
    case PATH_GENERAL:
    default:
        return deriv(p, c, s, u_n);
    }
    const double f = friction_of(p, s->z_m, zd, v);
    sil_plant_state_t d;
    d.x_m = v;
    d.v_m_per_s = (f_ext - f) * c->inv_mass_per_kg;
    d.z_m = zd;
    d.work_j = f * v;
    return d;
}

/* The classic RK4 step from s0 on the path: true and the new state in
 * *next, or false (*next untouched) when a stage's state is off the path. */
static inline bool rk4_on(path_t path, const sil_plant_params_t *p, const rhs_consts_t *c,
                          const sil_plant_state_t *s0, double u_n, const step_sizes_t *hs,
                          sil_plant_state_t *next)
{
    const double sg = (s0->v_m_per_s > 0.0) ? 1.0 : -1.0;
    const double f_ext = (p->load_n != 0.0) ? u_n - p->load_n : u_n;
    if (!on_path(path, c, sg, s0)) {
        return false;
    }
    const sil_plant_state_t k1 = deriv_on(path, p, c, sg, s0, u_n, f_ext);
    const sil_plant_state_t s1 = axpy(s0, hs->half_h_s, &k1);
    if (!on_path(path, c, sg, &s1)) {
        return false;
    }
    const sil_plant_state_t k2 = deriv_on(path, p, c, sg, &s1, u_n, f_ext);
    const sil_plant_state_t s2 = axpy(s0, hs->half_h_s, &k2);
    if (!on_path(path, c, sg, &s2)) {
        return false;
    }
    const sil_plant_state_t k3 = deriv_on(path, p, c, sg, &s2, u_n, f_ext);
    const sil_plant_state_t s3 = axpy(s0, hs->h_s, &k3);
    if (!on_path(path, c, sg, &s3)) {
        return false;
    }
    const sil_plant_state_t k4 = deriv_on(path, p, c, sg, &s3, u_n, f_ext);
    *next = rk4_combine(s0, &k1, &k2, &k3, &k4, hs->w_s);
    return true;
}

/* The blend path's constants of one step: for the Coulomb |z_ss|,
 * r = |z| / |z_ss| = (mid + width u) / |z_ss|, so r/2 = hm + hw u. */
typedef struct {
    double sg;        /* the sign of z and v, +-1 */
    double u0;        /* u of the step's start */
    double hm;        /* mid / (2 |z_ss|) */
    double hw;        /* width / (2 |z_ss|) */
    double f_ext_n;   /* u_n - F_l, N */
} blend_step_t;

/* One stage of the blend path at s, u its u of eq. (7): the derivative of
 * eqs. (3), (7), (8) and f v (eq. (2)) into k, and the next stage's u and v
 * at the offset dz (s0 + dz k), each
 * as one product and one difference after Q (minus_y_q):
 *   z' = v (a - b Q(u^2)), a = 1 - r/2, b = u r/2 (blend_zdot with v
 *   factored out);
 *   u_next = u0 + (sg dz / width) z';
 *   v_next = v0 + dz v' = v0 + (dz / m) (f_ext - sigma0 z - sigma2 v) - (dz sigma1 / m) z'.
 * The same values as through z_next = z0 + dz z', blend_u and the
 * right-hand side, but for rounding. */
static inline void blend_stage(const sil_plant_params_t *p, const rhs_consts_t *c,
                               const blend_step_t *b, const sil_plant_state_t *s0,
                               const sil_plant_state_t *s, double u, double dz,
                               sil_plant_state_t *k, double *u_next, double *v_next)
{
    const double hr = b->hm + b->hw * u;
    const double va = s->v_m_per_s * (1.0 - hr);
    const double vb = s->v_m_per_s * (hr * u);
    const double uu = u * u;
    const double zd = minus_y_q(va, vb, uu);
    const double f = friction_of(p, s->z_m, zd, s->v_m_per_s);
    k->x_m = s->v_m_per_s;
    k->v_m_per_s = (b->f_ext_n - f) * c->inv_mass_per_kg;
    k->z_m = zd;
    k->work_j = f * s->v_m_per_s;
    const double ku = b->sg * dz * c->coulomb.inv_width_per_m;
    *u_next = minus_y_q(b->u0 + ku * va, ku * vb, uu);
    const double dzm = dz * c->inv_mass_per_kg;
    const double pv = s0->v_m_per_s +
                      dzm * ((b->f_ext_n - p->sigma0_n_per_m * s->z_m) - p->sigma2_ns_per_m * s->v_m_per_s);
    const double kv = dzm * p->sigma1_ns_per_m;
    *v_next = minus_y_q(pv - kv * va, -(kv * vb), uu);
}

/* The classic RK4 step from s0 on the blend path, with the u of eq. (7)
 * and v carried from stage to stage (blend_stage): true and the new state
 * in *next, or false (*next untouched) when a stage's state is off the
 * path. */
static inline bool rk4_blend(const sil_plant_params_t *p, const rhs_consts_t *c,
                             const sil_plant_state_t *s0, double u_n, const step_sizes_t *hs,
                             sil_plant_state_t *next)
{
    const double sg = (s0->v_m_per_s > 0.0) ? 1.0 : -1.0;
    if (!on_path(PATH_BLEND, c, sg, s0)) {
        return false;
    }
    const zss_terms_t *t = &c->coulomb;
    blend_step_t b;
    b.sg = sg;
    b.u0 = blend_u(t, sg * s0->z_m);
    b.hm = 0.5 * t->mid_m * t->inv_zss_per_m;
    b.hw = 0.5 * t->inv_zss_per_m / t->inv_width_per_m;
    b.f_ext_n = (p->load_n != 0.0) ? u_n - p->load_n : u_n;
    sil_plant_state_t k[4];
    sil_plant_state_t s = *s0;
    double u = b.u0;
    const double dz[4] = { hs->half_h_s, hs->half_h_s, hs->h_s, 0.0 };
    for (int i = 0; i < 4; i++) {
        double u_next;
        double v_next;
        blend_stage(p, c, &b, s0, &s, u, dz[i], &k[i], &u_next, &v_next);
        if (i == 3) {
            break;
        }
        s.x_m = s0->x_m + dz[i] * k[i].x_m;
        s.v_m_per_s = v_next;
        s.z_m = s0->z_m + dz[i] * k[i].z_m;
        u = u_next;
        if (!on_path(PATH_BLEND, c, sg, &s)) {
            return false;
        }
    }
    *next = rk4_combine(s0, &k[0], &k[1], &k[2], &k[3], hs->w_s);
    return true;
}

/* One RK4 step of eqs. (2), (3), (8), the end stops after it.  The blend
 * or the elastic path when the step's start is on it and the step stays on
 * it, else the general one; the ripple (a sine of x in every derivative)
 * always takes the general path. */
static inline void rk4_step(sil_plant_t *pl, double u_n, const step_sizes_t *hs)
{
    if (pl->contact != 0 && held_by_stop(pl, u_n)) {
        pl->t_s += hs->h_s;   /* v = 0 and z' = v = 0: nothing moves */
        return;
    }
    const sil_plant_params_t *p = &pl->p;
    const rhs_consts_t *c = &pl->rhs;
    const sil_plant_state_t s0 = pl->s;
    const bool fast = p->ripple_n == 0.0 &&
                      (rk4_blend(p, c, &s0, u_n, hs, &pl->s) ||
                       rk4_on(PATH_ELASTIC, p, c, &s0, u_n, hs, &pl->s));
    if (!fast) {
        (void)rk4_on(PATH_GENERAL, p, c, &s0, u_n, hs, &pl->s);
    }
    pl->t_s += hs->h_s;
    apply_end_stops(pl);
}

int sil_plant_rk4_step(sil_plant_t *pl, double u_n, double h_s)
{
    return sil_plant_rk4_steps(pl, u_n, h_s, 1u);
}

int sil_plant_rk4_steps(sil_plant_t *pl, double u_n, double h_s, unsigned n)
{
    if (pl == NULL || !isfinite(u_n) || !isfinite(h_s) || h_s <= 0.0) {
        return -1;
    }
    const step_sizes_t hs = { h_s, 0.5 * h_s, h_s / 6.0 };
    for (unsigned i = 0; i < n; i++) {
        rk4_step(pl, u_n, &hs);
    }
    return 0;
}

double sil_plant_plastic_m(const sil_plant_t *pl)
{
    return pl->s.x_m - pl->s.z_m;
}

double sil_plant_friction_n(const sil_plant_t *pl)
{
    const double zd = zdot_c(&pl->p, &pl->rhs, pl->s.z_m, pl->s.v_m_per_s);
    return friction_of(&pl->p, pl->s.z_m, zd, pl->s.v_m_per_s);
}
