/*
 * sil_bus_socketcand.h - what the socketcand backend (sil_bus_socketcand.c)
 * offers besides the backend contract of sil_bus.h.
 */
#ifndef SIL_BUS_SOCKETCAND_H
#define SIL_BUS_SOCKETCAND_H

#include <stdbool.h>

/** Stamp the frames sent to socketcand clients with the wall clock
 *  (CLOCK_REALTIME, Unix time), as socketcand itself does, instead of the
 *  bus's timestamp (simulated time once sil_bus_set_clock was called, the
 *  clock of bus.log).  Process-wide, like the HAL port: the live loop
 *  (sil_live.c) turns it on for its run, where the clients are programs
 *  that stamp their own frames with the wall clock; a batch run keeps the
 *  simulated time (off, the default). */
void sil_bus_socketcand_wall_stamps(bool on);

#endif /* SIL_BUS_SOCKETCAND_H */
