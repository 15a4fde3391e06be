/*
 * sil_plant.h - the simulated "world": a rigid mass with single-state
 * elastoplastic friction (Dupont et al. 2002), as read in docs/model.md.
 *
 *   m v' = u - f - F_r(x) - F_l                      eq. (8), plus F_r and F_l
 *   f    = sigma0 z + sigma1 z' + sigma2 v           eq. (2)
 *   z'   = v (1 - alpha(z, v) z / z_ss(v))           eq. (3)
 *
 * Beyond the paper's model, and off by default (then every result is the
 * paper model's, bit for bit):
 *   - the Stribeck exponent delta of eq. (23) (the paper's is 2);
 *   - a position ripple F_r(x) = ripple sin(2 pi x / ripple_period), like
 *     cogging;
 *   - a constant load F_l, e.g. gravity on a vertical axis: F_l > 0 pushes
 *     toward -x, against a positive force u;
 *   - hard end stops at x0 -+ travel (x0: the start position), inelastic:
 *     see sil_plant_rk4_step.
 *
 * Everything here is double precision and host-only; the firmware never
 * includes this header (it only sees the measured velocity).
 */
#ifndef SIL_PLANT_H
#define SIL_PLANT_H

#include <stdint.h>

/* Plant parameters, paper Table 1 plus the Stribeck velocity and k_ba, and
 * the effects the paper's model does not have (see the header comment). */
typedef struct {
    double mass_kg;          /* moving mass m, kg (> 0) */
    double sigma0_n_per_m;   /* bristle stiffness sigma0, N/m (> 0) */
    double sigma1_ns_per_m;  /* bristle damping sigma1, N*s/m (> 0) */
    double sigma2_ns_per_m;  /* viscous coefficient sigma2, N*s/m (>= 0) */
    double fc_n;             /* Coulomb level f_m, N (> 0) */
    double fs_n;             /* static / break-away level f_M, N (>= f_m) */
    double vs_m_per_s;       /* Stribeck velocity v_s, m/s (> 0) */
    double k_ba;             /* z_ba / z_ss ratio, dimensionless, in (0, 1) */
    double delta;            /* Stribeck exponent delta of eq. (23), dimensionless,
                                in (0, 10]; the paper's is 2 */
    double ripple_n;         /* amplitude of the position ripple F_r(x), N (>= 0; 0 = off) */
    double ripple_period_m;  /* period of F_r in x, m (> 0) */
    double load_n;           /* constant load F_l, N; > 0 pushes toward -x, opposing
                                a positive force u (any finite value; 0 = none) */
    double travel_m;         /* end stops at x0 - travel and x0 + travel, m (>= 0;
                                0 = none), x0 being the start position */
} sil_plant_params_t;

/* The default ripple period, m, and the largest Stribeck exponent, -. */
#define SIL_PLANT_RIPPLE_PERIOD_DEFAULT_M 0.01
#define SIL_PLANT_DELTA_MAX 10.0

/* Fill p with paper Table 1: m = 10, sigma0 = 100, sigma1 = 10, sigma2 = 0.4,
 * f_m = 50, f_M = 200, and v_s = 1e-3, delta = 2 (eq. (23)), k_ba = 0.7169
 * (eq. (24)); no ripple (ripple 0, period SIL_PLANT_RIPPLE_PERIOD_DEFAULT_M),
 * no load, no end stops (travel 0). */
void sil_plant_params_default(sil_plant_params_t *p);

/* Check every field. Returns 0 if p is usable, -1 otherwise; on -1 and when
 * bad_field is not NULL, *bad_field names the first offending member (a static
 * string such as "mass_kg"; "p" when p itself is NULL). Rejects NaN/Inf,
 * mass, sigma0, sigma1 <= 0, sigma2 < 0, f_m <= 0, f_M < f_m, v_s <= 0,
 * k_ba outside the open interval (0, 1), delta outside (0, SIL_PLANT_DELTA_MAX],
 * ripple < 0, ripple_period <= 0, travel < 0 (load: only NaN/Inf). */
int sil_plant_params_validate(const sil_plant_params_t *p, const char **bad_field);

/* The fastest rate of the plant's pre-sliding dynamics, 1/s: the largest
 * |λ| of A = [[-(σ1+σ2)/m, -σ0/m], [1, 0]] (eqs. (9)-(12) with α = 0, the
 * stiffest regime).  The ripple adds a position stiffness dF_r/dx between
 * -k_r and +k_r, k_r = 2π ripple / ripple_period, to σ0: the larger |λ| of
 * σ0 + k_r and σ0 - k_r counts (k_r = 0 without ripple).  Fixed-step RK4
 * with step h stays inside its stability region while h |λ| <=
 * SIL_RK4_STEP_LIMIT (the region reaches 2.78 on the real axis and 2.83 on
 * the imaginary one). */
double sil_plant_stiffness_per_s(const sil_plant_params_t *p);
#define SIL_RK4_STEP_LIMIT 2.5

/* Stribeck steady-state friction, eq. (23) with the exponent delta, signed:
 * f_ss(v) = [f_m + (f_M - f_m) exp(-|v/v_s|^delta)] sgn(v); f_ss(0) = 0. N.
 * For delta = 2 it is computed as eq. (23) is printed, with (v/v_s)^2 as a
 * product, not through pow. */
double sil_fss(const sil_plant_params_t *p, double v_m_per_s);

/* Steady-state bristle deflection, eq. (4): f_ss(v)/sigma0 for v != 0 and the
 * limit from 0+, f_M/sigma0, at v = 0. Carries the sign of v. m. */
double sil_zss(const sil_plant_params_t *p, double v_m_per_s);

/* Break-away deflection, eq. (24): z_ba(v) = k_ba z_ss(v). m. */
double sil_zba(const sil_plant_params_t *p, double v_m_per_s);

/* sin(pi u) for |u| <= 1/2, as the blend of eq. (7) computes it: an odd
 * polynomial u Q(u^2) (the minimax Q for the relative error), within
 * 4.5e-16 (4 ulp) of sin(pi u) (measured in tests/test_plant.c). */
double sil_plant_sinpi(double u);

/* Elastoplastic switching function, eqs. (6)-(7), on magnitudes:
 * 0 when sgn(v) != sgn(z) (including z = 0 or v = 0) or |z| <= |z_ba|,
 * 1 when |z| >= |z_ss|, the sine blend alpha_m of eq. (7) in between
 * (its sine by sil_plant_sinpi). Dimensionless, in [0, 1]. */
double sil_alpha(const sil_plant_params_t *p, double z_m, double v_m_per_s);

/* Bristle rate, eq. (3): z' = v (1 - alpha(z, v) z / z_ss(v)). m/s. */
double sil_zdot(const sil_plant_params_t *p, double z_m, double v_m_per_s);

/* Friction force, eq. (2): f = sigma0 z + sigma1 z' + sigma2 v. N. */
double sil_friction_n(const sil_plant_params_t *p, double z_m, double v_m_per_s);

/* Position ripple: F_r(x) = ripple sin(2 pi x / ripple_period). N. */
double sil_ripple_n(const sil_plant_params_t *p, double x_m);

/* The force that accelerates the mass, the right side of eq. (8) with the
 * ripple and the load: m v' = u - f(z, v) - F_r(x) - F_l. N.  (Away from
 * the end stops; at a stop see sil_plant_rk4_step.) */
double sil_net_force_n(const sil_plant_params_t *p, double x_m, double z_m,
                       double v_m_per_s, double u_n);

/* Plant state. x = z + w (eq. (1)), w being the plastic displacement. */
typedef struct {
    double x_m;        /* rigid-body position x, m */
    double v_m_per_s;  /* rigid-body velocity v = x', m/s */
    double z_m;        /* elastic bristle deflection z, m */
    double work_j;     /* integral of f v dt, energy taken by friction, J */
} sil_plant_state_t;

/* The right-hand side of the step, eqs. (8) (with the ripple and the load),
 * (3) and f v (eq. (2)), at the state s with the force u_n (N), for the
 * parameters p: (x', v', z', work').  v' is the net force of
 * sil_net_force_n times 1/m.  The step integrates exactly this function. */
sil_plant_state_t sil_plant_rhs(const sil_plant_params_t *p, const sil_plant_state_t *s,
                                double u_n);

/* What eqs. (6)-(7) need of one |z_ss| (eq. (4)): |z_ss| and its
 * reciprocal, |z_ba| = k_ba |z_ss| (eq. (24)), eq. (7)'s centre and the
 * reciprocal of its width. */
typedef struct {
    double zss_m;            /* |z_ss|, m */
    double inv_zss_per_m;    /* 1 / |z_ss|, 1/m */
    double zba_m;            /* |z_ba|, m */
    double mid_m;            /* (|z_ss| + |z_ba|) / 2, m */
    double inv_width_per_m;  /* 1 / (|z_ss| - |z_ba|), 1/m */
} sil_plant_zss_terms_t;

/* The constants of one parameter set that the right-hand side uses. */
typedef struct {
    double inv_mass_per_kg;          /* 1 / m, 1/kg */
    double inv_one_minus_kba;        /* 1 / (1 - k_ba), - */
    double v_coulomb_m_per_s;        /* |v| >= this: f_ss = +-f_m exactly (beyond the
                                        Stribeck dip), m/s */
    sil_plant_zss_terms_t coulomb;   /* the terms of |z_ss| = f_m / sigma0 */
} sil_plant_rhs_consts_t;

/* Plant instance: parameters, state, simulated time and the end stops. */
typedef struct {
    sil_plant_params_t p;     /* parameters (validated by sil_plant_init) */
    sil_plant_state_t s;      /* current state */
    double t_s;               /* simulated time, s */
    double x0_m;              /* start position, the centre of the end stops, m */
    int contact;              /* at an end stop: +1 the upper, -1 the lower, 0 none;
                                 when not 0, x is that stop and v = 0 */
    uint64_t end_stop_hits;   /* entries into contact with a stop, count */
    double first_hit_t_s;     /* plant time of the first hit, s; NAN if none */
    sil_plant_rhs_consts_t rhs; /* derived from p by sil_plant_init: change p only
                                   through sil_plant_init */
} sil_plant_t;

/* Copy p into pl (and its constants into pl->rhs), zero the state and
 * time, start position x0 = 0, no hits.
 * Returns 0, or -1 (state still zeroed, parameters copied) when p fails
 * sil_plant_params_validate. */
int sil_plant_init(sil_plant_t *pl, const sil_plant_params_t *p);

/* Replace the state (time, x0 and the hit count are kept; the plant is no
 * longer in contact: a state at or beyond a stop enters contact, and counts
 * a hit, at the next step unless it moves inward). Returns 0, or -1 and
 * leaves the state unchanged when s is NULL or holds a non-finite value. */
int sil_plant_set_state(sil_plant_t *pl, const sil_plant_state_t *s);

/* Start again from s: the state s, time 0, the start position x0 = s->x_m
 * (the end stops move with it), no hits, no contact.  Returns 0, or -1 and
 * leaves the plant unchanged when s is NULL or holds a non-finite value. */
int sil_plant_start(sil_plant_t *pl, const sil_plant_state_t *s);

/* One classic fourth-order Runge-Kutta step of (x, v, z, work) of
 * eqs. (2), (3), (8) (with the ripple and the load; sil_plant_rhs) with the
 * force u_n (N) held over the step of h_s (s).
 *
 * End stops (travel > 0), at x0 - travel and x0 + travel, checked after the
 * step: a step that ends at or beyond a stop moving outward (or at rest)
 * ends at the stop exactly, with v = 0 (an inelastic hit); the first step
 * of a contact counts one hit.  The bristle state z is kept at a hit (the
 * stop holds the body, not the friction contact; the clamp of x goes into
 * the plastic displacement w = x - z).  While in contact, a step whose net
 * force at v = 0, u - sigma0 z - F_r(x) - F_l, pushes outward (or is 0)
 * leaves the state as it is (v = 0 gives z' = 0); one that pulls inward is
 * an ordinary step, and the mass leaves the stop.
 *
 * Returns 0, or -1 and leaves the plant unchanged when u_n is not finite or
 * h_s is not a finite positive number. */
int sil_plant_rk4_step(sil_plant_t *pl, double u_n, double h_s);

/* n steps of sil_plant_rk4_step with the same u_n and h_s: the same result
 * as n calls. */
int sil_plant_rk4_steps(sil_plant_t *pl, double u_n, double h_s, unsigned n);

/* Plastic displacement w = x - z, eq. (1). m. */
double sil_plant_plastic_m(const sil_plant_t *pl);

/* Friction force at the current state, eq. (2). N. */
double sil_plant_friction_n(const sil_plant_t *pl);

#endif /* SIL_PLANT_H */
