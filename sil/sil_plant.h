/*
 * sil_plant.h - the simulated "world": a rigid mass with single-state
 * elastoplastic friction (Dupont et al. 2002), as read in docs/model.md.
 *
 *   m v' = u - f                                     eq. (8)
 *   f    = sigma0 z + sigma1 z' + sigma2 v           eq. (2)
 *   z'   = v (1 - alpha(z, v) z / z_ss(v))           eq. (3)
 *
 * Everything here is double precision and host-only; the firmware never
 * includes this header (it only sees the measured velocity).
 */
#ifndef SIL_PLANT_H
#define SIL_PLANT_H

/* Plant parameters, paper Table 1 plus the Stribeck velocity and k_ba. */
typedef struct {
    double mass_kg;          /* moving mass m, kg (> 0) */
    double sigma0_n_per_m;   /* bristle stiffness sigma0, N/m (> 0) */
    double sigma1_ns_per_m;  /* bristle damping sigma1, N*s/m (> 0) */
    double sigma2_ns_per_m;  /* viscous coefficient sigma2, N*s/m (>= 0) */
    double fc_n;             /* Coulomb level f_m, N (> 0) */
    double fs_n;             /* static / break-away level f_M, N (>= f_m) */
    double vs_m_per_s;       /* Stribeck velocity v_s, m/s (> 0) */
    double k_ba;             /* z_ba / z_ss ratio, dimensionless, in (0, 1) */
} sil_plant_params_t;

/* Fill p with paper Table 1: m = 10, sigma0 = 100, sigma1 = 10, sigma2 = 0.4,
 * f_m = 50, f_M = 200, and v_s = 1e-3 (eq. (23)), k_ba = 0.7169 (eq. (24)). */
void sil_plant_params_default(sil_plant_params_t *p);

/* Check every field. Returns 0 if p is usable, -1 otherwise; on -1 and when
 * bad_field is not NULL, *bad_field names the first offending member (a static
 * string such as "mass_kg"; "p" when p itself is NULL). Rejects NaN/Inf,
 * mass, sigma0, sigma1 <= 0, sigma2 < 0, f_m <= 0, f_M < f_m, v_s <= 0,
 * k_ba outside the open interval (0, 1). */
int sil_plant_params_validate(const sil_plant_params_t *p, const char **bad_field);

/* The fastest rate of the plant's pre-sliding dynamics, 1/s: the largest
 * |λ| of A = [[-(σ1+σ2)/m, -σ0/m], [1, 0]] (eqs. (9)-(12) with α = 0, the
 * stiffest regime).  Fixed-step RK4 with step h stays inside its stability
 * region while h |λ| <= SIL_RK4_STEP_LIMIT (the region reaches 2.78 on the
 * real axis and 2.83 on the imaginary one). */
double sil_plant_stiffness_per_s(const sil_plant_params_t *p);
#define SIL_RK4_STEP_LIMIT 2.5

/* Stribeck steady-state friction, eq. (23), signed:
 * f_ss(v) = [f_m + (f_M - f_m) exp(-(v/v_s)^2)] sgn(v); f_ss(0) = 0. N. */
double sil_fss(const sil_plant_params_t *p, double v_m_per_s);

/* Steady-state bristle deflection, eq. (4): f_ss(v)/sigma0 for v != 0 and the
 * limit from 0+, f_M/sigma0, at v = 0. Carries the sign of v. m. */
double sil_zss(const sil_plant_params_t *p, double v_m_per_s);

/* Break-away deflection, eq. (24): z_ba(v) = k_ba z_ss(v). m. */
double sil_zba(const sil_plant_params_t *p, double v_m_per_s);

/* Elastoplastic switching function, eqs. (6)-(7), on magnitudes:
 * 0 when sgn(v) != sgn(z) (including z = 0 or v = 0) or |z| <= |z_ba|,
 * 1 when |z| >= |z_ss|, the sine blend alpha_m of eq. (7) in between.
 * Dimensionless, in [0, 1]. */
double sil_alpha(const sil_plant_params_t *p, double z_m, double v_m_per_s);

/* Bristle rate, eq. (3): z' = v (1 - alpha(z, v) z / z_ss(v)). m/s. */
double sil_zdot(const sil_plant_params_t *p, double z_m, double v_m_per_s);

/* Friction force, eq. (2): f = sigma0 z + sigma1 z' + sigma2 v. N. */
double sil_friction_n(const sil_plant_params_t *p, double z_m, double v_m_per_s);

/* Plant state. x = z + w (eq. (1)), w being the plastic displacement. */
typedef struct {
    double x_m;        /* rigid-body position x, m */
    double v_m_per_s;  /* rigid-body velocity v = x', m/s */
    double z_m;        /* elastic bristle deflection z, m */
    double work_j;     /* integral of f v dt, energy taken by friction, J */
} sil_plant_state_t;

/* Plant instance: parameters, state and simulated time. */
typedef struct {
    sil_plant_params_t p;  /* parameters (validated by sil_plant_init) */
    sil_plant_state_t s;   /* current state */
    double t_s;            /* simulated time, s */
} sil_plant_t;

/* Copy p into pl and zero the state and time. Returns 0, or -1 (state still
 * zeroed, parameters copied) when p fails sil_plant_params_validate. */
int sil_plant_init(sil_plant_t *pl, const sil_plant_params_t *p);

/* Replace the state (time is kept). Returns 0, or -1 and leaves the state
 * unchanged when s is NULL or holds a non-finite value. */
int sil_plant_set_state(sil_plant_t *pl, const sil_plant_state_t *s);

/* One classic fourth-order Runge-Kutta step of (x, v, z, work) of
 * eqs. (2), (3), (8) with the force u_n (N) held over the step of h_s (s).
 * Returns 0, or -1 and leaves the plant unchanged when u_n is not finite or
 * h_s is not a finite positive number. */
int sil_plant_rk4_step(sil_plant_t *pl, double u_n, double h_s);

/* Plastic displacement w = x - z, eq. (1). m. */
double sil_plant_plastic_m(const sil_plant_t *pl);

/* Friction force at the current state, eq. (2). N. */
double sil_plant_friction_n(const sil_plant_t *pl);

#endif /* SIL_PLANT_H */
