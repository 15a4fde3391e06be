/*
 * sil_bus.h - the simulated drive bus: one interface, three backends chosen
 * by a spec string.
 *
 *   "inproc"           an in-memory bus (the default in batch SIL runs)
 *   "socketcan:IFACE"  a raw CAN socket bound to IFACE (vcan0, can0, ...)
 *   "socketcand:PORT"  epac-sil is a socketcand server (raw mode) on
 *                      127.0.0.1:PORT that python-can's "socketcand"
 *                      interface connects to; PORT 0 picks a free port
 *                      (sil_bus_port() tells which)
 *
 * Local endpoints (the drive, an optional in-process master) attach to the
 * bus; each endpoint receives every frame sent by any OTHER endpoint and
 * every frame arriving from outside (the CAN socket, the TCP clients), in
 * the order the bus saw them.  Nothing ever blocks: sends into a full
 * queue and frames into a full receive queue are dropped and counted.
 *
 * Frames from local endpoints reach the outside at once (socketcan) or at
 * the next sil_bus_pump() (socketcand); frames from outside reach the
 * endpoint queues only in sil_bus_pump().  So a SIL loop is
 *     send ... ; sil_bus_pump(bus, 0); ... recv
 *
 * Bus log: every frame that appears on the bus, in both directions, exactly
 * once, in `candump -L` format, e.g.
 *     (1700000000.123456) socketcand0 123#DEADBEEF
 * (extended ids as 8 hex digits, remote frames as 123#R or 123#R<dlc>,
 * error frames with CAN_ERR_FLAG in the id: 20000004#0004000000000000).
 * IFACE is the socketcan interface name, or inproc0 / socketcand0.  The
 * log is buffered, flushed at least once a second (checked on send and
 * pump) and on close.  Hence: lines in the log == tx_frames + rx_frames.
 *
 * Threading: none.  One thread owns a bus.
 */
#ifndef SIL_BUS_H
#define SIL_BUS_H

#include <stddef.h>
#include <stdint.h>
#include "epac_hal.h"

/* ==== Part 1: the bus, for its users ===================================== */

typedef struct sil_bus sil_bus_t; /* opaque */

/** Counters since sil_bus_open; all in frames unless said otherwise. */
typedef struct {
    uint64_t tx_frames;         /**< frames local endpoints put on the bus */
    uint64_t rx_frames;         /**< frames that arrived from outside (socket, TCP clients); 0 for inproc */
    uint64_t socket_drops;      /**< frames the kernel dropped on our CAN socket (SO_RXQ_OVFL; the
                                     kernel reports drops with the next frame received after them) */
    uint64_t tx_errors;         /**< sends refused: invalid frame, bad endpoint, socket full/down */
    uint64_t rx_queue_drops;    /**< frames lost because an endpoint's receive queue was full */
    uint64_t error_frames;      /**< CAN error frames seen on the bus (also counted in tx/rx) */
    uint64_t bad_client_lines;  /**< socketcand: unparsable or invalid commands from TCP clients */
    uint64_t clients_connected; /**< socketcand: TCP clients accepted since open */
    uint64_t clients_active;    /**< socketcand: TCP clients connected now, clients */
    uint64_t client_drops;      /**< socketcand: frames not delivered to a client whose buffer was full */
} sil_bus_stats_t;

/** Maximum number of local endpoints on one bus. */
#define SIL_BUS_MAX_ENDPOINTS 4
/** Capacity of each endpoint's receive queue, frames. */
#define SIL_BUS_QUEUE_FRAMES 4096u

/** Open the bus named by spec ("inproc", "socketcan:IFACE",
 *  "socketcand:PORT"); log_path NULL = no log.  0 ok; -1 with a message in
 *  err that names the problem and, where there is one, the remedy. */
int sil_bus_open(sil_bus_t **bus, const char *spec, const char *log_path, char *err, size_t err_len);

/** Attach a new local endpoint: its id (0, 1, ...), or -1 when
 *  SIL_BUS_MAX_ENDPOINTS are attached already. */
int sil_bus_attach(sil_bus_t *bus);

/** Put a frame on the bus from endpoint ep, without blocking.  0 ok;
 *  -1 dropped (counted in tx_errors): invalid frame (dlc > 8, standard id
 *  > 0x7FF, extended/error id > 0x1FFFFFFF, unknown flag bits), unknown
 *  endpoint, or the CAN socket would block / is down.  Bytes past dlc are
 *  sent as 0. */
int sil_bus_send(sil_bus_t *bus, int ep, const epac_can_frame_t *f);

/** Take the oldest frame queued for endpoint ep, without blocking:
 *  1 = *f filled, 0 = none (or unknown endpoint). */
int sil_bus_recv(sil_bus_t *bus, int ep, epac_can_frame_t *f);

/** Move frames between the outside (CAN socket, TCP clients) and the
 *  endpoint queues, accept new socketcand clients, flush the log when due.
 *  Waits up to timeout_ms (0 = just poll) for I/O; inproc has no I/O and
 *  returns at once.  Returns the number of frames that arrived from
 *  outside, or -1 on a hard error of the backend (message on stderr). */
int sil_bus_pump(sil_bus_t *bus, int timeout_ms);

/** Timestamp the log (and socketcand frames) with simulated time t_s [s]
 *  from now on.  If never called, the wall clock (CLOCK_REALTIME) is used. */
void sil_bus_set_clock(sil_bus_t *bus, double t_s);

/** socketcand: the TCP port actually bound; 0 for the other backends. */
unsigned sil_bus_port(const sil_bus_t *bus);

/** Copy the counters. */
void sil_bus_stats(const sil_bus_t *bus, sil_bus_stats_t *st);

/** Flush and close the log, close the sockets, free the bus (NULL ok). */
void sil_bus_close(sil_bus_t *bus);

/* ==== Part 2: the backend contract (for sil_bus_*.c only) ================= */
/* sil_bus.c owns the endpoints, the log, validation and the counters; a
 * backend owns its sockets.  A backend provides the ops below; the core
 * provides sil_bus_from_outside(), sil_bus_now_us(), sil_bus_frame_us(),
 * sil_bus_counters() and
 * sil_bus_iface() to it. */

/** One backend.  ctx is the backend's own state. */
typedef struct {
    /** Take a (validated) frame from a local endpoint outside.  0 ok: the
     *  core then logs it, counts it and queues it for the other endpoints;
     *  -1 it could not leave (socket full or down): the core counts a
     *  tx_error and the frame never appeared on the bus.  Never blocks. */
    int (*send)(void *ctx, const epac_can_frame_t *f);
    /** Do the I/O of sil_bus_pump; returns frames arrived or -1. */
    int (*pump)(void *ctx, int timeout_ms);
    /** TCP port (socketcand) or 0. */
    unsigned (*port)(const void *ctx);
    /** Close the sockets and free ctx. */
    void (*close)(void *ctx);
} sil_bus_ops_t;

/** socketcan backend: open a raw CAN socket on iface. */
int sil_bus_socketcan_open(sil_bus_t *bus, const char *iface, const sil_bus_ops_t **ops, void **ctx,
                           char *err, size_t err_len);

/** socketcand backend: listen on 127.0.0.1:port (0 = any free port). */
int sil_bus_socketcand_open(sil_bus_t *bus, unsigned port, const sil_bus_ops_t **ops, void **ctx,
                            char *err, size_t err_len);

/** A frame arrived from outside: stamp it, log it, count it, queue it for
 *  every local endpoint.  The backend has validated it. */
void sil_bus_from_outside(sil_bus_t *bus, const epac_can_frame_t *f);

/** The bus's current timestamp [us]: simulated time if set, else the
 *  wall clock (CLOCK_REALTIME). */
uint64_t sil_bus_now_us(const sil_bus_t *bus);

/** The timestamp [us] of the frame being put on the bus: valid inside
 *  ops->send and right after sil_bus_from_outside, so that the log and what
 *  a backend forwards carry the same time. */
uint64_t sil_bus_frame_us(const sil_bus_t *bus);

/** The counters, for a backend to bump. */
sil_bus_stats_t *sil_bus_counters(sil_bus_t *bus);

/** The interface name in the log (socketcand0, vcan0, ...). */
const char *sil_bus_iface(const sil_bus_t *bus);

#endif /* SIL_BUS_H */
