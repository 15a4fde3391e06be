/*
 * axis_sim.h - a small axis for the drive's tests against the fake HAL
 * (tests/fakes/fake_hal.h): a mass of 10 kg (the model's) with 20 N of
 * Coulomb and 2 N s/m of viscous friction under the force the drive
 * commanded (0 N while the power stage is off), integrated in ten Euler
 * substeps per 1 ms period; the fake's encoder reads its velocity and its
 * count at 1 um.  Used by tests/test_drive_motion.c and the drive fuzz
 * target's axis mode (tests/fuzz/fuzz_drive.c).
 */
#ifndef AXIS_SIM_H
#define AXIS_SIM_H

#define AXIS_SIM_MASS_KG 10.0
#define AXIS_SIM_COULOMB_N 20.0
#define AXIS_SIM_VISCOUS_NS_PER_M 2.0
#define AXIS_SIM_RES_M 1.0e-6
#define AXIS_SIM_DT_S 1.0e-3

typedef struct {
    double x_m;          /* position [m] */
    double v_m_per_s;    /* velocity [m/s] */
} axis_sim_t;

/** At rest at x = 0. */
void axis_sim_init(axis_sim_t *a);

/** The fake encoder reads the axis: velocity and count (mod 2^32). */
void axis_sim_sense(const axis_sim_t *a);

/** One period under the force the fake last took (the power stage on). */
void axis_sim_move(axis_sim_t *a);

#endif /* AXIS_SIM_H */
