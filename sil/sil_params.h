/*
 * sil_params.h - every name `--set NAME=VALUE` takes, in one place: the
 * firmware's parameters and the drive's settings (their table is the
 * firmware's, epac_params.h), and the SIL's own (plant.*, sensor.*, act.*,
 * metrics.*) in the table below.  The command line, summary.json and the
 * help text all read these tables; nothing lists the names again.
 *
 * A bare model name (m, sigma0, sigma1, sigma2, fc, fs, vs, kba) sets the
 * firmware's model AND the plant's, so the model stays matched; plant.NAME
 * sets the plant only (model mismatch).  dt sets the control rate (1/dt).
 */
#ifndef SIL_PARAMS_H
#define SIL_PARAMS_H

#include <stddef.h>
#include "sil_run.h"

/** One SIL-side parameter: a double inside sil_run_config_t. */
typedef struct {
    const char *name;       /**< --set name ("plant.m") */
    const char *field;      /**< the struct member's name, as the SIL's
                                 validation functions report it ("mass_kg") */
    const char *unit;       /**< SI unit */
    const char *doc;        /**< one line */
    size_t offset;          /**< byte offset of the double in sil_run_config_t */
} sil_param_t;

/** The SIL-side table and its length. */
extern const sil_param_t sil_params[];
extern const size_t sil_params_count;

/** The entry called name, or NULL. */
const sil_param_t *sil_param_find(const char *name);

/** The entry of a plant/sensor/actuator field as the SIL's validation names
 *  it ("mass_kg" in the plant), or NULL. */
const sil_param_t *sil_param_by_field(const char *prefix, const char *field);

/** The value of p in rc. */
double sil_param_get(const sil_run_config_t *rc, const sil_param_t *p);

/** Set one parameter by name (see the header comment).  The single value is
 *  checked (finite; fits float32 for the firmware's, without underflowing
 *  to 0; the firmware's table range); the whole config is checked later by
 *  sil_run_check.  SIL_OK, or SIL_ERR_CONFIG with a message naming it. */
sil_status_t sil_params_set(sil_run_config_t *rc, const char *name, double value,
                            char *err, size_t err_len);

#endif /* SIL_PARAMS_H */
