/*
 * drive_check.h - the invariants of a drive in its node (epac_node.h: the
 * drive with its protocol and transmit queue), checked after every tick by
 * the drive tests (tests/test_drive*.c, tests/test_node.c) and the drive
 * fuzz target (tests/fuzz/fuzz_drive.c), against the fake HAL
 * (tests/fakes/fake_hal.h):
 *
 *  - the state is one of the five, and the application is enabled exactly
 *    in OPERATION_ENABLED and STOPPING (a stop toward SwitchOnDisabled,
 *    QuickStop or Fault, with its ramp running);
 *  - the commanded force is finite, and 0 N in every state but those two;
 *    the status snapshot reports that very force;
 *  - the set-point in use is within v_max, and (outside a stop ramp) its
 *    acceleration within a_max; the board settings never change with the
 *    power stage on;
 *  - the receive counters add up (frames = accepted + rejected + ignored +
 *    error frames, rejected = the sum of the reasons), and every frame the
 *    test injected was taken (rx_frames == injected - still waiting);
 *  - the transmit side adds up (pushed = sent + queued) and what the queue
 *    counts as sent is what the HAL accepted;
 *  - the watchdog is on time: enabled with the watchdog on means the last
 *    accepted SetVelocity is less than watchdog_ms old;
 *  - the heartbeat is on time: the last one is less than heartbeat_ms old;
 *    and while the fake's CAN controller has taken every frame offered
 *    since init, every heartbeat the drive queued went out in its tick,
 *    whatever else the tick answered (no load displaces it);
 *  - EmergencyStop latches: QUICK_STOP_ACTIVE is entered only in a tick
 *    that received an EmergencyStop or at the end of a stop one began, and
 *    left only for SWITCH_ON_DISABLED, in a tick that received a ClearFault;
 *    FAULT likewise (or for QUICK_STOP_ACTIVE on an EmergencyStop), and its
 *    cause does not change while latched; a cause is set in FAULT, and is
 *    kept through an EmergencyStop that follows it, nowhere else;
 *  - the overspeed counter (app.counters.overspeed, the SIL summary's
 *    "overspeed") matches the faults: it never goes down (a parameter
 *    write, a load, a ClearFault keep it), it moves only in a tick that
 *    ends in FAULT (an overspeed cuts at once), and
 *    every entry into FAULT with the cause Overspeed moved it.
 */
#ifndef DRIVE_CHECK_H
#define DRIVE_CHECK_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_node.h"

typedef struct {
    bool have_prev;                 /* a tick was checked before */
    epac_drive_state_t prev_state;  /* state after the previous tick */
    epac_fault_t prev_fault;        /* fault after the previous tick */
    epac_drive_state_t prev_target; /* the stop's target after the previous tick */
    uint32_t injected;              /* frames the test gave the fake HAL, in all */
    bool tx_unlimited;              /* the fake took every frame offered since init */
    uint32_t hb_sent_base;          /* heartbeats the fake had sent at init */
    uint32_t prev_overspeed;        /* app.counters.overspeed after the previous tick */
} drive_check_t;

void drive_check_init(drive_check_t *c);

/* Check node n (its drive, counters and queue) after a tick.
 * clear_fault_seen / estop_seen: a ClearFault or an EmergencyStop addressed
 * to the drive (its node or the broadcast) was among the frames of this
 * tick.  NULL when every invariant holds, else a message
 * naming the first that failed. */
const char *drive_check_tick(drive_check_t *c, const epac_node_t *n, bool clear_fault_seen,
                             bool estop_seen);

/* A SetForce frame of f_n [N] and its rate [N/s] for node, the DBC's DLC
 * (the drive tests' and the fuzz target's one way to build it). */
epac_can_frame_t drive_check_set_force_frame(unsigned node, float f_n, float f_rate_n_per_s);

#endif /* DRIVE_CHECK_H */
