/*
 * test_drive_limits_robust.c - tests/test_drive_limits.c unchanged, with the
 * compensator in the robust mode (EPAC_MODE_ROBUST): the mode must survive
 * every one of them as the paper's mode does.
 */
#define EPAC_DRIVE_TEST_MODE EPAC_MODE_ROBUST
#include "test_drive_limits.c"
