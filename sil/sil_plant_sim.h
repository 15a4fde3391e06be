/*
 * sil_plant_sim.h - the plant alone, driven by a force history: what the
 * output-error fit of epac-ident (tools/epac_tools/ident_oe.py) simulates
 * to compare with a drive's measured position, through libepacsil.so.
 */
#ifndef SIL_PLANT_SIM_H
#define SIL_PLANT_SIM_H

#include <stddef.h>
#include "sil_plant.h"

/** The order of the parameters sil_plant_simulate takes: m [kg], sigma0
 *  [N/m], sigma1 [N s/m], sigma2 [N s/m], f_m [N], f_M [N], v_s [m/s],
 *  k_ba [-] (the plant's of sil_plant.h; the paper's exponent 2, no ripple,
 *  load or end stops). */
#define SIL_PLANT_SIM_NPARAMS 8

/** The plant of params (the order above): sil_plant_params_default, then
 *  the eight values.  Not validated here (sil_plant_params_validate). */
void sil_plant_sim_params(const double params[SIL_PLANT_SIM_NPARAMS], sil_plant_params_t *p);

/** Simulate the plant from x = 0, v = v0, z = z0 under the forces u[0..n-1]
 *  [N], each held over dt_s, with substeps RK4 steps per period
 *  (sil_plant_rk4_step).  Writes x[0..n] and v[0..n] (x[0] = 0, v[0] = v0):
 *  the state at the start of each period and after the last.  Returns 0, or
 *  -1 when a pointer is NULL, n is 0, dt_s or substeps is not positive, a
 *  parameter fails sil_plant_params_validate, or a force or the initial
 *  state is not finite (x and v then unwritten). */
int sil_plant_simulate(const double params[SIL_PLANT_SIM_NPARAMS], double v0_m_per_s,
                       double z0_m, const double *u_n, size_t n, double dt_s,
                       int substeps, double *x_m, double *v_m_per_s);

#endif /* SIL_PLANT_SIM_H */
