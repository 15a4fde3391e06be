/*
 * test_drive_robust.c - the drive's state tests (tests/test_drive.c: state
 * machine, watchdog, heartbeat timing, sensor and actuator faults, the
 * power stage), unchanged, with the compensator in the robust mode
 * (EPAC_MODE_ROBUST): the mode must survive every one of them as the
 * paper's mode does.  tests/test_drive_{params,frames,limits}_robust.c do
 * the same for the drive's other test files.
 */
#define EPAC_DRIVE_TEST_MODE EPAC_MODE_ROBUST
#include "test_drive.c"
