/*
 * sil_actuator.h - force actuator between the controller and the plant.
 *
 * Optional symmetric force limit, then an optional first-order lag
 *   tau y' = sat(u_cmd) - y,
 * discretized exactly over each RK4 substep (input held over the substep).
 */
#ifndef SIL_ACTUATOR_H
#define SIL_ACTUATOR_H

/* Actuator configuration. */
typedef struct {
    double force_max_n;  /* |force| limit, N; 0 = no limit */
    double tau_s;        /* lag time constant, s; 0 = no lag */
} sil_actuator_config_t;

/* Actuator instance (caller-owned). */
typedef struct {
    sil_actuator_config_t cfg;  /* validated configuration */
    double y_n;                 /* lag output at the end of the last substep, N */
} sil_actuator_t;

/* No limit, no lag. */
void sil_actuator_config_default(sil_actuator_config_t *cfg);

/* 0 if usable, else -1 with *bad_field naming the member ("cfg" if NULL):
 * both fields finite and >= 0. */
int sil_actuator_config_validate(const sil_actuator_config_t *cfg, const char **bad_field);

/* Validate and copy cfg, then reset to force 0. Returns 0 or -1. */
int sil_actuator_init(sil_actuator_t *a, const sil_actuator_config_t *cfg,
                      const char **bad_field);

/* Set the lag output to y0_n (clipped to the limit), keep the configuration.
 * Returns 0, or -1 and leaves the state unchanged when y0_n is not finite. */
int sil_actuator_reset(sil_actuator_t *a, double y0_n);

/* Pass u_cmd_n (N) through the limit and the lag over one substep of h_s (s)
 * and return the force the plant sees over that substep: with no lag, the
 * limited command; with a lag, the exact mean of the lag output over the
 * substep, u + (y0 - u) (tau/h) (1 - exp(-h/tau)), while the state advances
 * to the exact end value u + (y0 - u) exp(-h/tau). Returns NaN and leaves the
 * state unchanged when u_cmd_n is not finite or h_s is not finite and > 0. */
double sil_actuator_apply(sil_actuator_t *a, double u_cmd_n, double h_s);

#endif /* SIL_ACTUATOR_H */
