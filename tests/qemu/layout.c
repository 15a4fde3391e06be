/*
 * layout.c - field offsets of the port and node structs on the target,
 * published as symbol sizes (nm -S) for tests/qemu/boot_test.py: compiled
 * with the image's compiler and flags, so the test never hard-codes them.
 */
#include <stddef.h>
#include "epac/epac_node.h"
#include "f405_port.h"

#define OFFSET(name, type, member) char name[offsetof(type, member) + 1u]

OFFSET(layout_port_clock, f405_port_t, clock);
OFFSET(layout_port_init_error, f405_port_t, init_error);
OFFSET(layout_port_tick, f405_port_t, tick);
OFFSET(layout_drive_state, epac_node_t, drive.state);
OFFSET(layout_drive_tick_count, epac_node_t, drive.tick_count);
OFFSET(layout_clock_hse_timeout, f405_clock_status_t, hse_timeout);
OFFSET(layout_clock_pll_timeout, f405_clock_status_t, pll_timeout);
