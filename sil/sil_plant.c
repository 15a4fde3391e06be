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

/* Unsigned Stribeck curve, the bracket of eq. (23) with the exponent
 * delta; between f_m and f_M. */
/* exp(-x) is exactly 0.0 in double for x >= 746 (the smallest subnormal is
 * e^-744.4), so skipping the call there changes no bit of the result; it
 * saves libm's underflow path on every evaluation while sliding. */
#define STRIBECK_EXP_ZERO_ARG 746.0

/* The argument of the exponential of eq. (23), |v/v_s|^delta. */
static double stribeck_arg(const sil_plant_params_t *p, double v_m_per_s)
{
    const double r = v_m_per_s / p->vs_m_per_s;
    /* delta = 2 is eq. (23) as printed: keep the product r r (pow need not
     * round the same), so that the paper's plant stays the same bit for bit */
    return (p->delta == 2.0) ? r * r : pow(fabs(r), p->delta);
}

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

/* What eqs. (6)-(7) need of one |z_ss|: the magnitudes |z_ss| and
 * |z_ba| = k_ba |z_ss| (eq. (24)) and eq. (7)'s centre and width. */
typedef struct {
    double zss_m;      /* |z_ss|, m */
    double zba_m;      /* |z_ba|, m */
    double mid_m;      /* 0.5 (|z_ss| + |z_ba|), m */
    double width_m;    /* |z_ss| - |z_ba|, m */
} zss_terms_t;

static zss_terms_t zss_terms(const sil_plant_params_t *p, double zss_abs_m)
{
    zss_terms_t t;
    t.zss_m = zss_abs_m;
    t.zba_m = p->k_ba * zss_abs_m;
    t.mid_m = 0.5 * (zss_abs_m + t.zba_m);
    t.width_m = zss_abs_m - t.zba_m;
    return t;
}

/* eqs. (6)-(7) on magnitudes, signs known to agree: |z| given. */
static double alpha_same_sign(const zss_terms_t *t, double az)
{
    if (az <= t->zba_m) {
        return 0.0; /* elastic pre-sliding */
    }
    if (az >= t->zss_m) {
        return 1.0; /* pure sliding */
    }
    /* eq. (7) on magnitudes */
    const double arg = SIL_PI * (az - t->mid_m) / t->width_m;
    return 0.5 * sin(arg) + 0.5;
}

static bool same_sign(double z_m, double v_m_per_s)
{
    return (z_m > 0.0 && v_m_per_s > 0.0) || (z_m < 0.0 && v_m_per_s < 0.0);
}

double sil_alpha(const sil_plant_params_t *p, double z_m, double v_m_per_s)
{
    if (!same_sign(z_m, v_m_per_s)) {
        return 0.0; /* eq. (6), last case; covers z = 0 and v = 0 */
    }
    const zss_terms_t t = zss_terms(p, fabs(sil_zss(p, v_m_per_s)));
    return alpha_same_sign(&t, fabs(z_m));
}

/* eq. (3) with the signs agreeing, so that z/z_ss = |z|/|z_ss|. */
static double zdot_same_sign(const zss_terms_t *t, double az, double v_m_per_s)
{
    const double a = alpha_same_sign(t, az);
    if (a == 0.0) {
        return v_m_per_s;
    }
    return v_m_per_s * (1.0 - a * az / t->zss_m);
}

/* eq. (3).  When the signs agree z/z_ss = |z|/|z_ss|, so z_ss is computed
 * once for α and the ratio. */
double sil_zdot(const sil_plant_params_t *p, double z_m, double v_m_per_s)
{
    if (!same_sign(z_m, v_m_per_s)) {
        return v_m_per_s; /* α = 0: no plastic motion, z' = v exactly */
    }
    const zss_terms_t t = zss_terms(p, fabs(sil_zss(p, v_m_per_s)));
    return zdot_same_sign(&t, fabs(z_m), v_m_per_s);
}

/* sil_zdot inside the RK4 step (the plant's innermost function, 40 calls a
 * control period), given `coulomb`, the terms of |z_ss| = f_m / sigma0 of
 * every velocity beyond the Stribeck dip (f_ss = +-f_m there, sil_fss), so
 * that while sliding they are not computed again for each derivative.  The
 * same operations on the same values as sil_zdot, hence the same result to
 * the bit.  Kept out of its caller: inlined, the registers the sin call
 * clobbers would cost the step spills around each of its four calls. */
EPAC_NOINLINE static double zdot_in_step(const sil_plant_params_t *p, const zss_terms_t *coulomb,
                                         double z_m, double v_m_per_s)
{
    if (!same_sign(z_m, v_m_per_s)) {
        return v_m_per_s; /* α = 0: no plastic motion, z' = v exactly */
    }
    if (stribeck_arg(p, v_m_per_s) >= STRIBECK_EXP_ZERO_ARG) {
        return zdot_same_sign(coulomb, fabs(z_m), v_m_per_s);
    }
    const zss_terms_t t = zss_terms(p, fabs(sil_zss(p, v_m_per_s)));
    return zdot_same_sign(&t, fabs(z_m), v_m_per_s);
}

double sil_friction_n(const sil_plant_params_t *p, double z_m, double v_m_per_s)
{
    const double zd = sil_zdot(p, z_m, v_m_per_s);
    return p->sigma0_n_per_m * z_m + p->sigma1_ns_per_m * zd +
           p->sigma2_ns_per_m * v_m_per_s;
}

double sil_ripple_n(const sil_plant_params_t *p, double x_m)
{
    return p->ripple_n * sin(2.0 * SIL_PI * x_m / p->ripple_period_m);
}

/* eq. (8)'s right side from the friction f_n: u - f - F_r(x) - F_l.  A term
 * that is off is not subtracted at all, so that without ripple and load the
 * result is u - f to the bit (subtracting a zero can flip the sign of a
 * zero result). */
static double balance_n(const sil_plant_params_t *p, double x_m, double u_n, double f_n)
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
    if (p == NULL) {
        sil_plant_params_default(&pl->p);
        return -1;
    }
    pl->p = *p;
    return sil_plant_params_validate(p, NULL);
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

/* Right-hand side of (x, v, z, work): eqs. (8) (with F_r and F_l), (3), and
 * f v from eq. (2). */
static sil_plant_state_t deriv(const sil_plant_params_t *p, const zss_terms_t *coulomb,
                               const sil_plant_state_t *s, double u_n)
{
    const double zd = zdot_in_step(p, coulomb, s->z_m, s->v_m_per_s);
    const double f = p->sigma0_n_per_m * s->z_m + p->sigma1_ns_per_m * zd +
                     p->sigma2_ns_per_m * s->v_m_per_s;
    sil_plant_state_t d;
    d.x_m = s->v_m_per_s;
    d.v_m_per_s = balance_n(p, s->x_m, u_n, f) / p->mass_kg;
    d.z_m = zd;
    d.work_j = f * s->v_m_per_s;
    return d;
}

/* s + k d, component-wise. */
static sil_plant_state_t axpy(const sil_plant_state_t *s, double k,
                              const sil_plant_state_t *d)
{
    sil_plant_state_t r;
    r.x_m = s->x_m + k * d->x_m;
    r.v_m_per_s = s->v_m_per_s + k * d->v_m_per_s;
    r.z_m = s->z_m + k * d->z_m;
    r.work_j = s->work_j + k * d->work_j;
    return r;
}

/* In contact with a stop (side +1 or -1, v = 0): does the net force at
 * v = 0 push into the stop, or not at all?  Then the stop holds the mass. */
static bool held_by_stop(const sil_plant_t *pl, double u_n)
{
    const double net = sil_net_force_n(&pl->p, pl->s.x_m, pl->s.z_m, 0.0, u_n);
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

int sil_plant_rk4_step(sil_plant_t *pl, double u_n, double h_s)
{
    if (pl == NULL || !isfinite(u_n) || !isfinite(h_s) || h_s <= 0.0) {
        return -1;
    }
    if (pl->contact != 0 && held_by_stop(pl, u_n)) {
        pl->t_s += h_s;   /* v = 0 and z' = v = 0: nothing moves */
        return 0;
    }
    const sil_plant_params_t *p = &pl->p;
    /* |z_ss| beyond the Stribeck dip, as sil_zss computes it there:
     * |(+-f_m) / sigma0| */
    const zss_terms_t coulomb = zss_terms(p, fabs(p->fc_n / p->sigma0_n_per_m));
    const sil_plant_state_t s0 = pl->s;
    const sil_plant_state_t k1 = deriv(p, &coulomb, &s0, u_n);
    const sil_plant_state_t s1 = axpy(&s0, 0.5 * h_s, &k1);
    const sil_plant_state_t k2 = deriv(p, &coulomb, &s1, u_n);
    const sil_plant_state_t s2 = axpy(&s0, 0.5 * h_s, &k2);
    const sil_plant_state_t k3 = deriv(p, &coulomb, &s2, u_n);
    const sil_plant_state_t s3 = axpy(&s0, h_s, &k3);
    const sil_plant_state_t k4 = deriv(p, &coulomb, &s3, u_n);
    const double w = h_s / 6.0;

    pl->s.x_m = s0.x_m + w * (k1.x_m + 2.0 * k2.x_m + 2.0 * k3.x_m + k4.x_m);
    pl->s.v_m_per_s = s0.v_m_per_s + w * (k1.v_m_per_s + 2.0 * k2.v_m_per_s +
                                          2.0 * k3.v_m_per_s + k4.v_m_per_s);
    pl->s.z_m = s0.z_m + w * (k1.z_m + 2.0 * k2.z_m + 2.0 * k3.z_m + k4.z_m);
    pl->s.work_j = s0.work_j + w * (k1.work_j + 2.0 * k2.work_j +
                                    2.0 * k3.work_j + k4.work_j);
    pl->t_s += h_s;
    apply_end_stops(pl);
    return 0;
}

double sil_plant_plastic_m(const sil_plant_t *pl)
{
    return pl->s.x_m - pl->s.z_m;
}

double sil_plant_friction_n(const sil_plant_t *pl)
{
    return sil_friction_n(&pl->p, pl->s.z_m, pl->s.v_m_per_s);
}
