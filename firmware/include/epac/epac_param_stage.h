/*
 * epac_param_stage.h - a staged set of parameter values: what an atomic
 * parameter set (ParamCommit Begin, ParamStage..., ParamCommit Commit;
 * docs/protocol.md "Atomic parameter sets") collects before the drive
 * validates it as a whole.  The stage only holds values and knows when it
 * was last touched and why the last one closed; the drive decides what a
 * commit does with them (epac_drive.h), the protocol what the frames say
 * (epac_protocol.h).
 *
 * Shape: init (closed, counters 0), begin (open, empty), put (one value per
 * parameter: a staged one is replaced), close (discard with a reason,
 * counted); no step, the drive's tick asks whether it expired.  The caller
 * owns the storage; no heap.  Not reentrant (the tick's context).
 */
#ifndef EPAC_PARAM_STAGE_H
#define EPAC_PARAM_STAGE_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_config.h"
#include "epac/epac_params.h"
#include "epac/epac_pstore.h"
#include "epac/epac_status.h"

/** Entries a stage holds: one per parameter id there is (more than the
 *  writable ones, so a stage of every writable parameter always fits). */
#define EPAC_PARAM_STAGE_MAX \
    ((uint32_t)(EPAC_PARAM_COUNT - 1) + (uint32_t)(EPAC_PARAM_DRIVE_END - EPAC_PARAM_DRIVE_FIRST))

/* A stage untouched (no Begin or ParamStage frame) for
 * EPAC_PARAM_STAGE_TIMEOUT_MS (epac_config.h) is discarded as stale. */

/** Why a stage was closed (the last one: what a later Commit is told).
 *  The values are epac_constraint_t's stage codes (the Constraint signal of
 *  ParamCommitResponse, firmware/protocol/epac.dbc). */
typedef enum {
    EPAC_STAGE_END_NEVER = EPAC_CONSTRAINT_STAGE_NEVER,      /**< none opened since start */
    EPAC_STAGE_END_COMMITTED = EPAC_CONSTRAINT_STAGE_CLOSED, /**< closed by a Commit
                                                                 (applied or refused) */
    EPAC_STAGE_END_ABORTED = EPAC_CONSTRAINT_STAGE_ABORTED,  /**< closed by an Abort */
    EPAC_STAGE_END_EXPIRED = EPAC_CONSTRAINT_STAGE_EXPIRED,  /**< untouched for
                                                                 EPAC_PARAM_STAGE_TIMEOUT_MS */
    EPAC_STAGE_END_STATE = EPAC_CONSTRAINT_STAGE_LEFT_STATE, /**< the drive left
                                                                 SwitchOnDisabled */
} epac_stage_end_t;

/** What happened to stages since init. */
typedef struct {
    uint32_t begins;          /**< stages opened */
    uint32_t puts;            /**< values staged (a replaced one counts again) */
    uint32_t commits;         /**< stages committed and applied */
    uint32_t refused;         /**< commits refused (nothing applied) */
    uint32_t aborts;          /**< stages aborted by the master */
    uint32_t expiries;        /**< stages discarded as stale */
    uint32_t state_discards;  /**< stages discarded because the drive left SwitchOnDisabled */
} epac_stage_counters_t;

/** The stage.  Invariants: count <= EPAC_PARAM_STAGE_MAX; count == 0 while
 *  closed; the ids of entries[0..count) are distinct. */
typedef struct {
    bool open;                       /**< a stage is open */
    uint32_t count;                  /**< entries staged */
    epac_pstore_entry_t entries[EPAC_PARAM_STAGE_MAX]; /**< (id, value), in staging order */
    uint32_t touched_us;             /**< HAL time of the last frame that touched it [us] */
    epac_stage_end_t last_end;       /**< why the last stage closed */
    epac_stage_counters_t counters;  /**< since init */
} epac_param_stage_t;

/** Closed, empty, no stage since start, counters 0. */
void epac_param_stage_init(epac_param_stage_t *st);

/** Open an empty stage at now_us.  EPAC_ERR_STAGE_OPEN when one is open
 *  already (it stays as it was). */
epac_status_t epac_param_stage_begin(epac_param_stage_t *st, uint32_t now_us);

/** Stage value for id at now_us (a staged id gets the new value).
 *  EPAC_ERR_NO_STAGE when none is open; EPAC_ERR_BUSY when full (cannot
 *  happen for distinct ids); nothing changes then.  The value is not
 *  checked here (the drive does it). */
epac_status_t epac_param_stage_put(epac_param_stage_t *st, epac_param_id_t id, float value,
                                   uint32_t now_us);

/** Mark the stage touched at now_us (a Commit's Count check that refuses
 *  closes it anyway; this is for frames that keep it). */
void epac_param_stage_touch(epac_param_stage_t *st, uint32_t now_us);

/** Is a stage open and untouched for at least timeout_us at now_us?
 *  (differences modulo 2^32, the clock wraps) */
bool epac_param_stage_is_stale(const epac_param_stage_t *st, uint32_t now_us,
                               uint32_t timeout_us);

/** Close the stage (its entries discarded) for reason end, counted by it
 *  (COMMITTED is counted by the caller as applied or refused).  No-op when
 *  closed. */
void epac_param_stage_close(epac_param_stage_t *st, epac_stage_end_t end);

#endif /* EPAC_PARAM_STAGE_H */
