/*
 * test_drive_robust.c - the drive's tests (tests/test_drive.c: state
 * machine, watchdog, the bad-frame table, parameter access, telemetry,
 * sensor and actuator faults, 20 000 random frames), unchanged, with the
 * compensator in the robust mode (EPAC_MODE_ROBUST): the mode must survive
 * every one of them as the paper's mode does.
 */
#define EPAC_DRIVE_TEST_MODE EPAC_MODE_ROBUST
#include "test_drive.c"
