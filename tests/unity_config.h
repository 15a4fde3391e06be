/*
 * unity_config.h - test-build configuration for Unity.
 *
 * Read by Unity's unity_internals.h when UNITY_INCLUDE_CONFIG_H is defined
 * (the Makefile passes -DUNITY_INCLUDE_CONFIG_H -Itests).  Works both with
 * our small compatible implementation in tests/unity/ and with a real
 * ThrowTheSwitch Unity checkout (make UNITY_DIR=...).
 */
#ifndef EPAC_UNITY_CONFIG_H
#define EPAC_UNITY_CONFIG_H

/* Unity leaves double precision out by default (UNITY_EXCLUDE_DOUBLE);
 * without this every TEST_ASSERT_DOUBLE_* just fails with
 * "Unity Double Precision Disabled". */
#ifndef UNITY_INCLUDE_DOUBLE
#define UNITY_INCLUDE_DOUBLE
#endif

/* Unity switches 64-bit integer support on by itself only when long or
 * pointers are 64 bits wide.  Say so explicitly so TEST_ASSERT_EQUAL_UINT64
 * also works on a 32-bit host instead of failing with
 * "Unity 64-bit Support Disabled". */
#ifndef UNITY_SUPPORT_64
#define UNITY_SUPPORT_64
#endif

#endif /* EPAC_UNITY_CONFIG_H */
