/*
 * drive_fixture.h - the fixture of the drive tests split by topic
 * (tests/test_drive.c: states, test_drive_params.c, test_drive_frames.c,
 * test_drive_limits.c, and their robust-mode twins tests/test_drive*_robust.c):
 * one drive on node NODE, in a node (epac_node.h: the drive, its protocol
 * and its transmit queue, the instance dut), against the fake HAL
 * (tests/fakes/fake_hal.h),
 * with the compensator mode EPAC_DRIVE_TEST_MODE, stops that cut at once
 * and set-points used as they come; frames injected for its next tick and
 * node ticks of 1 ms after each of which the drive's invariants
 * (tests/support/drive_check.h) are checked; the frame helpers the topics
 * share.
 *
 * Each test file's setUp calls drive_fixture_set_up(EPAC_DRIVE_TEST_MODE);
 * a robust-mode twin defines EPAC_DRIVE_TEST_MODE before it includes the
 * topic's file.
 */
#ifndef DRIVE_FIXTURE_H
#define DRIVE_FIXTURE_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_node.h"
#include "epac_can.h"
#include "drive_check.h"
#include "fake_hal.h"

#define TICK_US 1000u
#define NODE 5u
/* The compensator mode of every test (tests/test_drive*_robust.c run the
 * topic files unchanged in the robust mode). */
#ifndef EPAC_DRIVE_TEST_MODE
#define EPAC_DRIVE_TEST_MODE EPAC_MODE_ADAPTIVE
#endif
#define TOL_VALUE 1.0e-6f

/* The node whose drive is under test (dut.drive), its configurations
 * (setUp's; a test may change them and re-init) and the invariant
 * checker's state. */
extern epac_config_f32_t cfg;
extern epac_drive_config_t dcfg;
extern epac_node_t dut;
extern drive_check_t check;

/* setUp's body: a fresh fake HAL and checker, the default configurations
 * with mode, node NODE, category-0 stops, no a_max; the node initialised. */
void drive_fixture_set_up(epac_mode_t mode);

/* A frame for the drive's next tick (noted for the latch invariant). */
void inject(const epac_can_frame_t *f);
/* One control period: the node's tick, check the invariants, the clock on
 * by 1 ms. */
void tick(void);
void ticks(int n);
epac_can_frame_t mk(unsigned node, unsigned cmd, uint8_t dlc);
void send_command(unsigned node, uint8_t command);
void send_setvel(float vd, float vd_dot);
/* A SetForce of f [N], no rate, with DLC dlc (the DBC's is
 * EPAC_CAN_SET_FORCE_LENGTH). */
void send_force(float f, uint8_t dlc);
void send_param_write(uint8_t id, float value);
/* The last frame sent with cmd id `cmd` (within the fake's ring), or NULL. */
const epac_can_frame_t *last_tx(unsigned cmd);
uint32_t count_tx(unsigned cmd);
struct epac_can_heartbeat_t last_heartbeat(void);
struct epac_can_param_response_t last_response(void);
/* The last ParamRefusal sent (it must be the frame right after the last
 * ParamResponse: the fake's ring order), and a check of its fields (bound
 * within a relative 1e-6). */
struct epac_can_param_refusal_t last_refusal(void);
void expect_refusal(uint8_t param, uint8_t status, uint8_t constraint, float bound);
/* A ParamStage of id = value, a ParamCommit of op with count; the last
 * ParamCommitResponse sent. */
void send_param_stage(uint8_t id, float value);
void send_param_commit(uint8_t op, uint8_t count);
struct epac_can_param_commit_response_t last_commit_response(void);
/* Enable with a set-point of 1 m/s and one tick: OperationEnabled. */
void enable_and_run(void);
/* Ticks until the next heartbeat has gone out; how many it took. */
uint32_t heartbeats_until_next(void);
/* Re-init the node with cfg and dcfg (after a test changed them). */
void reinit(void);

#endif /* DRIVE_FIXTURE_H */
