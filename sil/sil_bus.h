/*
 * sil_bus.h - the simulated drive bus: one interface, three backends chosen
 * by a spec string.
 *
 *   "inproc"           an in-memory bus (the default in batch SIL runs)
 *   "socketcan:IFACE"  a raw CAN socket bound to IFACE (vcan0, can0, ...)
 *   "socketcand:PORT[,channel=NAME][,beacon=on|off]"
 *                      epac-sil is a socketcand server on
 *                      127.0.0.1:PORT that python-can's "socketcand"
 *                      interface connects to; PORT 0 picks a free port
 *                      (sil_bus_port() tells which).  NAME is the one
 *                      channel "< open NAME >" accepts (default can0, as
 *                      python-can's examples and our tools use); the
 *                      discovery beacon (on by default) is sent to
 *                      127.0.0.1 only, see sil_bus_socketcand.c.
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
 * Capacity.  The bus is a classic CAN bus of
 * SIL_BUS_BITRATE_BPS: each frame occupies sil_can_frame_bits(f) bit times
 * (worst-case stuffing, see sil_canlog.h).  Frames from socketcand clients
 * ("sources") wait in a queue of SIL_BUS_SOURCE_QUEUE_FRAMES per client
 * and go on the bus, in sil_bus_pump(), only as far as the bus time since
 * the last pump allows; the clients with frames waiting take turns, one
 * frame each (round robin, so a client that floods cannot starve another:
 * a real bus would let the lower id win instead).  A frame offered to a
 * full queue is dropped and counted for that client (drops_capacity).  At
 * most SIL_BUS_IDLE_CREDIT_US of idle bus time is carried over to a late
 * pump, so over any stretch T the clients' frames take at most
 * T + SIL_BUS_IDLE_CREDIT_US of bus time.  Frames of local endpoints and
 * frames from a CAN socket are never held (the firmware's rates are bounded
 * by its config, and a real interface has already carried them); they use
 * the bus time first, and the clients get what is left.
 *
 * The clock of the capacity: simulated time once sil_bus_set_clock() has
 * been called (batch runs and tests: deterministic), else CLOCK_MONOTONIC
 * (live mode, where the clients are real programs in wall time; at
 * --rtf 1 wall and simulated time run together, at another rtf the bus
 * carries SIL_BUS_BITRATE_BPS per WALL second, as the clients see it).  If
 * the simulated clock goes back, the capacity restarts from the new time.
 *
 * Work per sil_bus_pump() is bounded whatever the clients do: at most
 * SIL_BUS_CLIENT_READ_BYTES read and SIL_BUS_CLIENT_LINES_PER_PUMP commands
 * parsed per client, at most SIL_BUS_IDLE_CREDIT_US of bus time admitted,
 * at most a few new connections accepted; so the control tick never waits
 * on a client, and the log grows at most as fast as the bus carries.  A
 * client whose queue is full is read again only after
 * SIL_BUS_FULL_PAUSE_US of the capacity clock (still far faster than the
 * bus drains it, so its excess is still dropped and counted, but a flood
 * does not keep the pump spinning).
 *
 * Bus log: every frame that appears on the bus, in both directions, exactly
 * once, in `candump -L` format, e.g.
 *     (1700000000.123456) socketcand0 123#DEADBEEF
 * (extended ids as 8 hex digits, remote frames as 123#R or 123#R<dlc>,
 * error frames with CAN_ERR_FLAG in the id: 20000004#0004000000000000).
 * IFACE is the socketcan interface name, or inproc0 / socketcand0.  A
 * client's frame appears when the bus carries it; a dropped one never does.
 * The log is buffered, flushed at least once a second (checked on send and
 * pump) and on close.  Hence: lines in the log == tx_frames + rx_frames.
 *
 * Threading: none.  One thread owns a bus.
 */
#ifndef SIL_BUS_H
#define SIL_BUS_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_hal.h"

/* ==== Part 1: the bus, for its users ===================================== */

typedef struct sil_bus sil_bus_t; /* opaque */

/** Counters since sil_bus_open; all in frames unless said otherwise. */
typedef struct {
    uint64_t tx_frames;         /**< frames local endpoints put on the bus */
    uint64_t rx_frames;         /**< frames that arrived from outside (socket, TCP clients) and went on
                                     the bus; 0 for inproc */
    uint64_t socket_drops;      /**< frames the kernel dropped on our CAN socket (SO_RXQ_OVFL; the
                                     kernel reports drops with the next frame received after them) */
    uint64_t tx_errors;         /**< sends refused: invalid frame, bad endpoint, socket full/down */
    uint64_t rx_queue_drops;    /**< frames lost because an endpoint's receive queue was full */
    uint64_t error_frames;      /**< CAN error frames seen on the bus (also counted in tx/rx) */
    uint64_t bad_client_lines;  /**< socketcand: refused commands and runs of garbage from TCP clients
                                     (sum over clients of sil_bus_client_stats_t.bad_lines), commands */
    uint64_t clients_connected; /**< socketcand: TCP clients accepted since open, clients */
    uint64_t clients_active;    /**< socketcand: TCP clients connected now, clients */
    uint64_t client_drops;      /**< socketcand: frames (and replies) not delivered TO a client whose
                                     output buffer was full (sum of drops_out), messages */
    uint64_t capacity_drops;    /**< socketcand: frames FROM clients the bus did not carry: the client's
                                     queue was full while the bus was busy, or the client left with
                                     frames queued (sum of drops_capacity) */
    uint64_t bus_bits;          /**< bit times the bus was busy with the frames it carried (worst-case
                                     stuffing, sil_can_frame_bits), bits */
    uint64_t clients_unrecorded; /**< socketcand: clients past the first SIL_BUS_CLIENT_RECORDS, counted
                                      in the totals above but without a record of their own, clients */
} sil_bus_stats_t;

/** One socketcand client's counters, kept from its connection
 *  on, also after it left.  Times are bus timestamps, the clock of the bus
 *  log: simulated time [s] after sil_bus_set_clock(), else Unix time [s]. */
typedef struct {
    char peer[48];              /**< the client's address, "127.0.0.1:PORT" */
    double connect_s;           /**< when it connected, s (bus timestamp) */
    double disconnect_s;        /**< when it left, s (bus timestamp); 0 while connected */
    bool connected;             /**< true while it is connected */
    uint64_t bytes_in;          /**< bytes received from it, bytes */
    uint64_t commands;          /**< commands and runs of garbage it sent, each once, commands */
    uint64_t bad_lines;         /**< of those, refused (unparsable, invalid, unknown or not allowed in
                                     its mode) and garbage, commands */
    uint64_t frames_in;         /**< its frames the bus carried, frames */
    uint64_t drops_capacity;    /**< its frames the bus did not carry (queue full while the bus was
                                     busy, or queued when it left), frames */
    uint64_t drops_out;         /**< frames (and replies) not delivered TO it: its output buffer was
                                     full, messages */
    uint32_t queued;            /**< its frames waiting for the bus now, frames */
    uint32_t queue_max;         /**< most of its frames waiting at once, frames */
} sil_bus_client_stats_t;

/** Bit rate of the simulated bus, bit/s (the DBC's 1 Mbit/s). */
#define SIL_BUS_BITRATE_BPS 1000000u
/** Frames one socketcand client may have waiting for the bus, frames. */
#define SIL_BUS_SOURCE_QUEUE_FRAMES 256u
/** Idle bus time carried over to a late pump, us (10 ms: 74 frames of 135 bits). */
#define SIL_BUS_IDLE_CREDIT_US 10000u
/** Bytes read from one socketcand client in one sil_bus_pump(), bytes. */
#define SIL_BUS_CLIENT_READ_BYTES 4096u
/** Commands (and garbage runs) parsed from one client in one sil_bus_pump(),
 *  commands; below SIL_BUS_SOURCE_QUEUE_FRAMES, so one pump's burst always
 *  fits an empty queue. */
#define SIL_BUS_CLIENT_LINES_PER_PUMP 128u
/** A client whose queue is full is not read for this long, us. */
#define SIL_BUS_FULL_PAUSE_US 1000u
/** Clients with a record of their own (the first ones to connect). */
#define SIL_BUS_CLIENT_RECORDS 64u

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
 *  from now on, and run the capacity on it (see the head of this file).
 *  If never called, the wall clock is used: CLOCK_REALTIME for timestamps,
 *  CLOCK_MONOTONIC for the capacity. */
void sil_bus_set_clock(sil_bus_t *bus, double t_s);

/** socketcand: the TCP port actually bound; 0 for the other backends. */
unsigned sil_bus_port(const sil_bus_t *bus);

/** Copy the counters. */
void sil_bus_stats(const sil_bus_t *bus, sil_bus_stats_t *st);

/** Number of client records (socketcand clients so far, at most
 *  SIL_BUS_CLIENT_RECORDS; 0 for the other backends). */
size_t sil_bus_client_count(const sil_bus_t *bus);

/** Copy record i (0 = the first client to connect) into *cs: 0 ok, -1 no
 *  such record (*cs zeroed). */
int sil_bus_client_stats(const sil_bus_t *bus, size_t i, sil_bus_client_stats_t *cs);

/** Flush and close the log, close the sockets, free the bus (NULL ok). */
void sil_bus_close(sil_bus_t *bus);

/* ==== Part 2: the backend contract (for sil_bus_*.c only) ================= */
/* sil_bus.c owns the endpoints, the log, validation, the capacity, the
 * client queues and records, and the counters; a backend owns its sockets.
 * A backend provides the ops below; the core provides the sil_bus_source_*
 * functions, sil_bus_from_outside(), sil_bus_now_us(), sil_bus_clock_us(),
 * sil_bus_frame_us(), sil_bus_counters() and sil_bus_iface() to it. */

/** Most sources (socketcand clients) at once. */
#define SIL_BUS_MAX_SOURCES 16

/** One backend.  ctx is the backend's own state. */
typedef struct {
    /** Take a (validated) frame from a local endpoint outside.  0 ok: the
     *  core then logs it, counts it and queues it for the other endpoints;
     *  -1 it could not leave (socket full or down): the core counts a
     *  tx_error and the frame never appeared on the bus.  Never blocks. */
    int (*send)(void *ctx, const epac_can_frame_t *f);
    /** Do the I/O of sil_bus_pump, bounded (see the head of this file);
     *  returns the frames put on the bus directly (sil_bus_from_outside),
     *  or -1. */
    int (*pump)(void *ctx, int timeout_ms);
    /** The bus carried frame f of source src (offered with
     *  sil_bus_source_offer; the core has stamped, logged, counted and
     *  queued it for the endpoints): hand it to the backend's other
     *  clients.  NULL for a backend without sources. */
    void (*carried)(void *ctx, int src, const epac_can_frame_t *f);
    /** After the frames of a pump were carried: send what can be sent now
     *  (non-blocking).  NULL for a backend without sources. */
    void (*flush)(void *ctx);
    /** TCP port (socketcand) or 0. */
    unsigned (*port)(const void *ctx);
    /** Close the sockets and free ctx. */
    void (*close)(void *ctx);
} sil_bus_ops_t;

/** What a backend counts for a source (sil_bus_source_count). */
typedef enum {
    SIL_BUS_SRC_BYTES_IN, /**< n bytes received from it */
    SIL_BUS_SRC_COMMAND,  /**< n commands (or garbage runs) parsed */
    SIL_BUS_SRC_BAD_LINE, /**< n of them refused (also bumps bad_client_lines) */
    SIL_BUS_SRC_OUT_DROP  /**< n frames not delivered to it (also bumps client_drops) */
} sil_bus_src_event_t;
/** socketcan backend: open a raw CAN socket on iface. */
int sil_bus_socketcan_open(sil_bus_t *bus, const char *iface, const sil_bus_ops_t **ops, void **ctx,
                           char *err, size_t err_len);

/** Options of the socketcand backend, from the spec string. */
typedef struct {
    unsigned port;                /**< TCP port on 127.0.0.1, 0 = any free one */
    char channel[17];             /**< the one channel "< open >" accepts */
    bool beacon;                  /**< send the discovery beacon to 127.0.0.1 */
} sil_bus_scd_options_t;

/** socketcand backend: listen on 127.0.0.1:opt->port. */
int sil_bus_socketcand_open(sil_bus_t *bus, const sil_bus_scd_options_t *opt, const sil_bus_ops_t **ops,
                            void **ctx, char *err, size_t err_len);

/** A new source (a client that connected from peer): its id 0 ..
 *  SIL_BUS_MAX_SOURCES - 1, or -1 when all are taken.  Its record starts
 *  (connect time now) if there is room for one. */
int sil_bus_source_open(sil_bus_t *bus, const char *peer);

/** Source src left: frames still queued are dropped (counted in
 *  drops_capacity), its record gets the disconnect time, the id is free. */
void sil_bus_source_close(sil_bus_t *bus, int src);

/** A valid frame from source src for the bus: queued for the bus (0), or
 *  dropped and counted because its queue is full (-1). */
int sil_bus_source_offer(sil_bus_t *bus, int src, const epac_can_frame_t *f);

/** Frames source src can still queue (0 for a full queue or a bad src). */
size_t sil_bus_source_room(const sil_bus_t *bus, int src);

/** Count n of event ev for source src (its record and the totals). */
void sil_bus_source_count(sil_bus_t *bus, int src, sil_bus_src_event_t ev, uint64_t n);

/** A frame arrived from outside: stamp it, log it, count it, queue it for
 *  every local endpoint.  The backend has validated it. */
void sil_bus_from_outside(sil_bus_t *bus, const epac_can_frame_t *f);

/** The bus's current timestamp [us]: simulated time if set, else the
 *  wall clock (CLOCK_REALTIME). */
uint64_t sil_bus_now_us(const sil_bus_t *bus);

/** The clock of the capacity and of periodic messages [us]: simulated
 *  time if set, else CLOCK_MONOTONIC (never jumps). */
uint64_t sil_bus_clock_us(const sil_bus_t *bus);

/** The timestamp [us] of the frame being put on the bus: valid inside
 *  ops->send and right after sil_bus_from_outside, so that the log and what
 *  a backend forwards carry the same time. */
uint64_t sil_bus_frame_us(const sil_bus_t *bus);

/** The counters, for a backend to bump. */
sil_bus_stats_t *sil_bus_counters(sil_bus_t *bus);

/** The interface name in the log (socketcand0, vcan0, ...). */
const char *sil_bus_iface(const sil_bus_t *bus);

#endif /* SIL_BUS_H */
