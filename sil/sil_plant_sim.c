/*
 * sil_plant_sim.c - the plant alone under a force history (sil_plant_sim.h).
 */
#include "sil_plant_sim.h"

#include <math.h>

void sil_plant_sim_params(const double params[SIL_PLANT_SIM_NPARAMS], sil_plant_params_t *p)
{
    sil_plant_params_default(p);
    p->mass_kg = params[0];
    p->sigma0_n_per_m = params[1];
    p->sigma1_ns_per_m = params[2];
    p->sigma2_ns_per_m = params[3];
    p->fc_n = params[4];
    p->fs_n = params[5];
    p->vs_m_per_s = params[6];
    p->k_ba = params[7];
}

int sil_plant_simulate(const double params[SIL_PLANT_SIM_NPARAMS], double v0_m_per_s,
                       double z0_m, const double *u_n, size_t n, double dt_s,
                       int substeps, double *x_m, double *v_m_per_s)
{
    if (params == NULL || u_n == NULL || x_m == NULL || v_m_per_s == NULL || n == 0u ||
        !(dt_s > 0.0) || !isfinite(dt_s) || substeps < 1 || !isfinite(v0_m_per_s) ||
        !isfinite(z0_m)) {
        return -1;
    }
    sil_plant_params_t p;
    sil_plant_sim_params(params, &p);
    sil_plant_t pl;
    if (sil_plant_init(&pl, &p) != 0) {
        return -1;
    }
    for (size_t i = 0u; i < n; i++) {
        if (!isfinite(u_n[i])) {
            return -1;
        }
    }
    const sil_plant_state_t s0 = {.x_m = 0.0, .v_m_per_s = v0_m_per_s, .z_m = z0_m};
    if (sil_plant_start(&pl, &s0) != 0) {
        return -1;
    }
    const double h = dt_s / (double)substeps;
    x_m[0] = 0.0;
    v_m_per_s[0] = v0_m_per_s;
    for (size_t i = 0u; i < n; i++) {
        for (int k = 0; k < substeps; k++) {
            if (sil_plant_rk4_step(&pl, u_n[i], h) != 0) {
                return -1;
            }
        }
        x_m[i + 1u] = pl.s.x_m;
        v_m_per_s[i + 1u] = pl.s.v_m_per_s;
    }
    return 0;
}
