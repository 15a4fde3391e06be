/*
 * epac_status.h - status codes shared by the firmware, the HAL and the ports.
 *
 * Two kinds of failure: runtime or input faults are returned as an
 * epac_status_t that the caller must handle; programmer bugs (a NULL instance,
 * a step before init) trip EPAC_ASSERT, which calls the port's
 * epac_hal_assert_failed().
 */
#ifndef EPAC_STATUS_H
#define EPAC_STATUS_H

typedef enum {
    EPAC_OK = 0,
    EPAC_ERR_NOT_FINITE,    /**< a value is NaN or +-Inf */
    EPAC_ERR_NOT_POSITIVE,  /**< a value that must be > 0 is not */
    EPAC_ERR_ORDER,         /**< two values are in the wrong order (f_M < f_m) */
    EPAC_ERR_RANGE,         /**< a value lies outside its documented range */
    EPAC_ERR_UNSTABLE,      /**< the gains/period give an unstable loop */
    EPAC_ERR_UNKNOWN_PARAM, /**< no parameter has that id or name */
    EPAC_ERR_INPUT,         /**< a runtime input (v, v_d, dt) was rejected */
    EPAC_ERR_DIVERGED,      /**< the estimator state became non-finite; reset */
    EPAC_ERR_SENSOR,        /**< the encoder read failed */
    EPAC_ERR_ACTUATOR,      /**< the force command was refused */
    EPAC_ERR_BUSY,          /**< a queue is full (non-blocking send) */
    EPAC_ERR_EMPTY,         /**< nothing to receive (non-blocking receive) */
    EPAC_ERR_STATE,         /**< refused in the current state */
    EPAC_ERR_READ_ONLY,     /**< the parameter cannot be written from outside */
    EPAC_ERR_OVERSPEED,     /**< |v| beyond the velocity limit; 0 N commanded */
    EPAC_ERR_UNSUPPORTED,   /**< the port does not provide this (no parameter store) */
    EPAC_ERR_PORT,          /**< the port reports a value the drive cannot use (a
                                 force limit outside the force_max range) */
    EPAC_ERR_NO_STAGE,      /**< an atomic set's frame with no stage open */
    EPAC_ERR_STAGE_OPEN,    /**< refused while a stage is open (Commit or Abort it) */
    EPAC_ERR_COUNT,         /**< a Commit's count is not the number of entries staged */
    EPAC_STATUS_COUNT
} epac_status_t;

/** Short, stable, human-readable name of a status ("ok", "not-finite", ...). */
const char *epac_status_str(epac_status_t status);

#endif /* EPAC_STATUS_H */
