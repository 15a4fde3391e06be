/*
 * axis_sim.c - a small axis for the drive's tests (see axis_sim.h).
 */
#include <math.h>
#include <stdint.h>
#include "axis_sim.h"
#include "fake_hal.h"

void axis_sim_init(axis_sim_t *a)
{
    a->x_m = 0.0;
    a->v_m_per_s = 0.0;
}

void axis_sim_sense(const axis_sim_t *a)
{
    fake_hal.velocity_m_per_s = (float)a->v_m_per_s;
    const double c = floor(a->x_m / AXIS_SIM_RES_M);
    fake_hal.count = (int32_t)(uint32_t)((uint64_t)(int64_t)c & 0xFFFFFFFFu);
}

void axis_sim_move(axis_sim_t *a)
{
    const double f = (fake_hal.motor_enabled && isfinite(fake_hal.last_force_n))
                         ? (double)fake_hal.last_force_n : 0.0;
    const double h = AXIS_SIM_DT_S / 10.0;
    for (int i = 0; i < 10; i++) {
        const double v = a->v_m_per_s;
        double fr = AXIS_SIM_VISCOUS_NS_PER_M * v;
        if (v > 0.0) {
            fr += AXIS_SIM_COULOMB_N;
        } else if (v < 0.0) {
            fr -= AXIS_SIM_COULOMB_N;
        } else if (fabs(f) <= AXIS_SIM_COULOMB_N) {
            fr = f;   /* sticking */
        } else {
            fr = (f > 0.0) ? AXIS_SIM_COULOMB_N : -AXIS_SIM_COULOMB_N;
        }
        const double v_new = v + h * (f - fr) / AXIS_SIM_MASS_KG;
        /* friction stops the mass, it does not reverse it */
        a->v_m_per_s = (v != 0.0 && v_new * v < 0.0 && fabs(f) <= AXIS_SIM_COULOMB_N) ? 0.0 : v_new;
        a->x_m += h * a->v_m_per_s;
    }
}
