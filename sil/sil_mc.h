/*
 * sil_mc.h - one Monte Carlo run of the closed loop: a plant whose six model
 * parameters (m, σ0, σ1, σ2, f_m, f_M) are drawn around a base plant, the
 * drive in a SIL session without a bus (sil_session.h: the loop of
 * `epac-sil --bus none --paper`, which equals the protocol run at a
 * set-point per tick), and per-tick checks that every estimate stays inside
 * its physical bounds.
 *
 * Draws are uniform, factor = 1 + spread (2 U - 1), independent per
 * parameter; draw `index` depends only on (seed, index), so shards of a
 * Monte Carlo give the same draws as one process, and every mode sees the
 * same plants and the same sensor noise.
 *
 * Physical bounds checked every tick (what "an estimate left its bounds"
 * means in the Monte Carlo's counts):
 *  - every mode: the α the law uses in [0, 1] (the paper's α̂ in adaptive,
 *    viscous and none; α(ẑ, v) in robust), every estimate finite;
 *  - robust: every adapted parameter m̂, σ̂0, f̂_m, σ̂1, σ̂2 > 0 and inside its
 *    configured box [rob_pmin, rob_pmax] x model, and |ẑ| <= (f̂_m + f_M -
 *    f_m) / σ̂0, the largest steady-state deflection of the estimated model.
 * The run reads them as any caller outside the firmware does: the drive's
 * status snapshot (α̂, ẑ, v̂) and its read-only estimates
 * (epac_drive_estimates), never the firmware's fields.
 * A run diverged when the drive faulted with Diverged (its compensator's
 * state became non-finite), the
 * plant state became non-finite or |v - v_d| exceeded SIL_MC_RUNAWAY_M_PER_S.
 */
#ifndef SIL_MC_H
#define SIL_MC_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_params.h"
#include "epac/epac_robust.h"
#include "sil_metrics.h"
#include "sil_plant.h"
#include "sil_scenario.h"
#include "sil_sensor.h"

/* Drawn parameters, in this order. */
enum {
    SIL_MC_M = 0,
    SIL_MC_SIGMA0,
    SIL_MC_SIGMA1,
    SIL_MC_SIGMA2,
    SIL_MC_FC,
    SIL_MC_FS,
    SIL_MC_NPARAM
};

/* |v - v_d| beyond this counts as divergence, m/s. */
#define SIL_MC_RUNAWAY_M_PER_S 100.0

/* Names of the drawn parameters ("m", "sigma0", ...), for tables. */
extern const char *const sil_mc_param_names[SIL_MC_NPARAM];

/* One draw: plant value = base value x factor. */
typedef struct {
    double factor[SIL_MC_NPARAM];  /* dimensionless, in [1 - spread, 1 + spread] */
} sil_mc_draw_t;

/* Monte Carlo settings shared by every run. */
typedef struct {
    uint64_t seed;                 /* seed of the draws and the sensor noise */
    double spread;                 /* half-width of the draws, relative, in [0, 0.9] */
    sil_plant_params_t base;       /* plant around which the draws are made */
    double sensor_res_m;           /* encoder resolution, m/count, 0 = ideal */
    double sensor_noise_m_per_s;   /* sensor noise std, m/s */
    double actuator_force_max_n;   /* actuator limit, N, 0 = none */
    double rate_hz;                /* control rate, Hz */
    double duration_s;             /* simulated time per run, s */
    sil_metrics_config_t metrics;  /* metric window */
} sil_mc_config_t;

/* What one run gives. */
typedef struct {
    double rms_err_m_per_s;        /* RMS(v - v_d) over the metric window, m/s */
    double max_err_m_per_s;        /* max |v - v_d| over the window, m/s */
    double alpha_min;              /* smallest α the law used, dimensionless */
    double alpha_max;              /* largest α the law used, dimensionless */
    double alpha_final;            /* α the law used at the last tick, dimensionless */
    double theta_final[EPAC_ROB_NPAR]; /* robust: final m̂, σ̂0, f̂_m, σ̂1, σ̂2 (SI); NaN otherwise */
    uint64_t ticks;                /* control ticks run, count */
    uint64_t ticks_out_of_bounds;  /* ticks with an estimate outside its bounds, count */
    uint32_t faults;               /* ticks that ended with the drive in Fault, count */
    uint32_t saturations;          /* ticks whose force was clipped, count */
    bool diverged;                 /* see the header comment */
} sil_mc_result_t;

/* Paper plant, seed 1, spread 0.3, the realistic encoder and noise
 * (1e-6 m, 1e-3 m/s), no force limit, 1 kHz, 10 s, metrics from 1 s. */
void sil_mc_config_default(sil_mc_config_t *mc);

/* Draw `index` of seed `seed`. */
void sil_mc_draw(uint64_t seed, uint64_t index, double spread, sil_mc_draw_t *d);

/* Seed of run `index`'s sensor noise (the same for every mode). */
uint64_t sil_mc_sensor_seed(uint64_t seed, uint64_t index);

/* The plant of a draw: base x factors. */
void sil_mc_plant(const sil_plant_params_t *base, const sil_mc_draw_t *d, sil_plant_params_t *p);

/* Run the firmware config fw (its mode, its dt is set from mc->rate_hz) on
 * scenario sc against the plant of draw `index`.  Returns 0, or -1 with a
 * message in err (invalid firmware or world config; never for a run that
 * merely goes badly: that is in *r). */
int sil_mc_run(const sil_mc_config_t *mc, const epac_config_f32_t *fw, const sil_scenario_t *sc,
               uint64_t index, sil_mc_result_t *r, char *err, size_t err_len);

#endif /* SIL_MC_H */
