/*
 * sil_bus_socketcand.c - the socketcand:PORT backend: epac-sil is a
 * socketcand server on 127.0.0.1:PORT, speaking the protocol of
 * linux-can/socketcand's doc/protocol.md (parsed and formatted by
 * sil_socketcand_proto.c) as socketcand itself answers it, and as
 * python-can's "socketcand" interface (can/interfaces/socketcand) uses it.
 *
 * Modes of a client, and what each accepts (anything else is refused,
 * counted in the client's bad_lines, and answered as socketcand answers it):
 *
 *   NO_BUS   after "< hi >".  "< open CHANNEL >": "< ok >" and BCM mode
 *            when CHANNEL is the configured channel (socketcand:PORT,
 *            channel=NAME; default can0); any other name, or a malformed
 *            open, gets "< error could not open bus >" and the connection
 *            is closed, as socketcand does.
 *   BCM      "< send ... >", "< sendrtr ... >" (frames onto the bus; the
 *            client gets no frames: the broadcast manager's receive jobs are
 *            not implemented); "< rawmode >", "< controlmode >".
 *            socketcand's BCM jobs "< add >", "< update >", "< delete >",
 *            "< filter >", "< muxfilter >", "< subscribe >",
 *            "< unsubscribe >", and "< isotpmode >" (and its isotpconf,
 *            sendpdu), "< fdsend >" get "< error VERB not supported >".
 *   RAW      "< send >", "< sendrtr >"; every frame of the bus but the
 *            client's own comes as "< frame ID SECS.USECS DATA >",
 *            stamped with the bus's timestamp, or in a live run with the
 *            wall clock as socketcand stamps (sil_bus_socketcand.h),
 *            "< rtr ID SECS.USECS DLC >" or "< error CLASS SECS.USECS >"
 *            (CLASS = the error class of CAN_ERR_MASK in at least 3
 *            upper-case hex digits; like socketcand, the error data bytes are
 *            not sent); "< bcmmode >", "< controlmode >".  As in socketcand,
 *            raw mode has no receive filters: "< filter ... >" there is an
 *            unknown command.
 *   CONTROL  "< statistics IVAL >": every IVAL ms (0 = off) the line
 *            "< stat RBYTES RPACKETS TBYTES TPACKETS >", the counters of the
 *            channel as the socketcand host's interface would count them:
 *            R = frames (data bytes) the bus carried from its other nodes (the
 *            local endpoints: the drive, an in-process master), T = frames
 *            (data bytes) the socketcand clients put on the bus; since the
 *            bus opened, modulo 2^32.  IVAL runs on sil_bus_clock_us()
 *            (simulated time when set, else CLOCK_MONOTONIC).  "< rawmode >",
 *            "< bcmmode >" leave (and stop the statistics).
 *   any      "< echo >" -> "< echo >".
 *
 * Refusals: an unknown (or empty, or in this mode not allowed) command gets
 * "< error unknown command >", socketcand's answer; a known command with bad
 * arguments (an id not exactly 3 or 8 hex digits, a dlc over 8, bytes that
 * do not match the dlc, ...) is not answered, as socketcand only logs it;
 * text outside < >, over-long and unterminated commands are not answered.
 * Every refusal is counted (bad_lines of the client, bad_client_lines of
 * the bus) and the first of each client is told on stderr.  A client that
 * does not read gets its frames and replies dropped (drops_out) when its
 * output buffer is full; the drive never waits.
 *
 * Every raw-mode client sees every frame of the other clients and of the
 * local endpoints; a client does not get its own frames back (as with
 * socketcand over a real bus: its RAW socket does not receive its own
 * messages).  A client's frames go on the bus through the core's capacity
 * model (sil_bus.h): they wait in the client's queue until the bus has time
 * for them.
 *
 * python-can reads each handshake reply with ONE recv() and compares it
 * with "< ok >" exactly, so nothing may follow the rawmode "< ok >" in the
 * same TCP read: frames for a new raw-mode client are held (not lost) for
 * RAW_GRACE_MS after its "< ok >" went out.
 *
 * Discovery beacon (on by default; socketcand:PORT,beacon=off turns it
 * off): every BEACON_PERIOD_MS of wall time a UDP datagram of socketcand's
 * <CANBeacon> XML (sil_scd_format_beacon: URL can://127.0.0.1:PORT, one Bus
 * with the channel name) to 127.0.0.1:42000, where python-can's
 * can.detect_available_configs(["socketcand"]) listens.  socketcand
 * broadcasts it on its network; this server listens on 127.0.0.1 only, so
 * the beacon goes to 127.0.0.1 only: no packet leaves the host, and with
 * nobody listening the datagram is just discarded (harmless on CI).
 */
#define _GNU_SOURCE
#include "sil_bus.h"

#include <arpa/inet.h>
#include <errno.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "sil_bus_socketcand.h"
#include "sil_canlog.h"
#include "sil_socketcand_proto.h"

/* Most TCP clients at once; more are accepted and closed at once. */
#define MAX_CLIENTS SIL_BUS_MAX_SOURCES
/* Output buffer per client, bytes (~5000 frames of ~50 bytes). */
#define CLIENT_OUT_BYTES (256u * 1024u)
/* Frames to a new raw-mode client are held this long after its "< ok >". */
#define RAW_GRACE_MS 100
/* New connections accepted in one pump (bounded work). */
#define ACCEPTS_PER_PUMP 4
/* Period of the discovery beacon, ms of wall time (socketcand's protocol
 * asks for at most 3 s; python-can listens 3.1 s). */
#define BEACON_PERIOD_MS 1000
/* Longest wait in poll while a client has statistics on, ms. */
#define STAT_POLL_MS 10
/* Longest wait in poll while a client's reading is paused, ms. */
#define PAUSE_POLL_MS 1
#define NS_PER_MS 1000000LL
#define US_PER_MS 1000u
#define BEACON_DESCRIPTION "epac SIL drive bus"

typedef enum {
    CL_NO_BUS,  /* "< hi >" sent, waiting for "< open >" */
    CL_BCM,     /* bus opened (socketcand's BCM mode): may send, gets nothing */
    CL_RAW,     /* raw mode: gets every frame */
    CL_CONTROL  /* control mode: statistics */
} cl_state_t;

typedef struct {
    int fd;                   /* TCP socket; -1 = slot free */
    int src;                  /* the core's source id */
    cl_state_t state;         /* protocol mode */
    char peer[48];            /* "127.0.0.1:PORT" for messages */
    sil_scd_framer_t fr;      /* cuts the byte stream into commands */
    char in[SIL_BUS_CLIENT_READ_BYTES]; /* bytes read, not yet framed */
    size_t in_off;            /* first unframed byte in in, bytes */
    size_t in_len;            /* bytes in in, bytes */
    bool bad_told;            /* a bad line of this client told on stderr */
    bool full_told;           /* an output drop of this client told */
    bool dead;                /* disconnect at the end of this pump */
    bool quiet;               /* past the recorded clients: connect/disconnect not told */
    char *out;                /* output buffer, CLIENT_OUT_BYTES */
    size_t out_off;           /* first unsent byte, bytes */
    size_t out_len;           /* end of queued bytes, bytes */
    int64_t hold_until_ns;    /* CLOCK_MONOTONIC; no flush before this */
    uint64_t paused_until_us; /* its queue was full: not read before this (sil_bus_clock_us), us */
    uint32_t stat_ival_ms;    /* statistics interval, ms; 0 = off */
    uint64_t stat_next_us;    /* next statistics line due (sil_bus_clock_us), us */
} client_t;

typedef struct {
    sil_bus_t *bus;              /* the core */
    int lfd;                     /* listening socket */
    unsigned port;               /* bound port */
    char channel[SIL_SCD_CHANNEL_MAX + 1u]; /* the one channel served */
    client_t cl[MAX_CLIENTS];    /* clients */
    bool full_told;              /* "too many clients" told */
    bool quiet_told;             /* "further connections only counted" told */
    int bfd;                     /* beacon UDP socket; -1 = no beacon */
    int64_t beacon_next_ns;      /* CLOCK_MONOTONIC of the next beacon */
    bool beacon_told;            /* a beacon send error told */
    char beacon[SIL_SCD_BEACON_MAX]; /* the beacon datagram */
    size_t beacon_len;           /* its length, bytes */
    uint64_t local_frames;       /* frames of local endpoints on the bus, frames */
    uint64_t local_bytes;        /* their data bytes, bytes */
    uint64_t client_frames;      /* frames of clients the bus carried, frames */
    uint64_t client_bytes;       /* their data bytes, bytes */
} scd_ctx_t;

/* Frames to clients stamped with the wall clock (sil_bus_socketcand.h). */
static bool wall_stamps;

void sil_bus_socketcand_wall_stamps(bool on)
{
    wall_stamps = on;
}

/* The stamp of a frame sent to the clients now [us]. */
static uint64_t client_stamp_us(const sil_bus_t *bus)
{
    if (!wall_stamps) {
        return sil_bus_frame_us(bus);
    }
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

static int64_t mono_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + (int64_t)ts.tv_nsec;
}

static unsigned data_bytes(const epac_can_frame_t *f)
{
    return (f->flags & (EPAC_CAN_FLAG_RTR | EPAC_CAN_FLAG_ERR)) != 0u ? 0u : f->dlc;
}

/* ---- output ---------------------------------------------------------------- */

/* Queue n bytes for client c; false (nothing queued) when they do not fit. */
static bool queue_bytes(client_t *c, const char *s, size_t n)
{
    if (c->out_len + n > CLIENT_OUT_BYTES && c->out_off > 0u) {
        memmove(c->out, c->out + c->out_off, c->out_len - c->out_off);
        c->out_len -= c->out_off;
        c->out_off = 0u;
    }
    if (c->out_len + n > CLIENT_OUT_BYTES) {
        return false;
    }
    memcpy(c->out + c->out_len, s, n);
    c->out_len += n;
    return true;
}

/* Send what can be sent now.  Marks the client dead on a hard error. */
static void flush_client(client_t *c, int64_t now_ns)
{
    if (c->fd < 0 || c->dead || now_ns < c->hold_until_ns) {
        return;
    }
    while (c->out_off < c->out_len) {
        const ssize_t n = send(c->fd, c->out + c->out_off, c->out_len - c->out_off, MSG_DONTWAIT | MSG_NOSIGNAL);
        if (n > 0) {
            c->out_off += (size_t)n;
        } else if (n < 0 && errno == EINTR) {
            continue;
        } else if (n < 0 && (errno == EAGAIN || errno == EWOULDBLOCK)) {
            return;
        } else {
            c->dead = true; /* EPIPE, ECONNRESET, ... */
            return;
        }
    }
    c->out_off = 0u;
    c->out_len = 0u;
}

static bool has_output(const client_t *c)
{
    return c->out_off < c->out_len;
}

static bool has_input(const client_t *c)
{
    return c->in_off < c->in_len;
}

/* Queue msg for c; counted in its drops_out when its buffer is full. */
static void queue_msg(scd_ctx_t *x, client_t *c, const char *msg, size_t n)
{
    if (!queue_bytes(c, msg, n)) {
        sil_bus_source_count(x->bus, c->src, SIL_BUS_SRC_OUT_DROP, 1u);
        if (!c->full_told) {
            fprintf(stderr, "sil_bus: socketcand client %s cannot keep up: frames to it are dropped "
                            "(counted in client_drops)\n", c->peer);
            c->full_told = true;
        }
    }
}

/* A control reply ("< ok >", ...): queued and sent at once. */
static void reply(scd_ctx_t *x, client_t *c, const char *msg)
{
    queue_msg(x, c, msg, strlen(msg));
    flush_client(c, mono_ns());
}

/* Queue f for every raw-mode client but `except` (-1: all). */
static void broadcast(scd_ctx_t *x, const epac_can_frame_t *f, int except)
{
    char msg[SIL_SCD_MSG_MAX];
    size_t n = 0;
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        if (i == except || c->fd < 0 || c->dead || c->state != CL_RAW) {
            continue;
        }
        if (n == 0u) {
            n = sil_scd_format_frame(msg, sizeof msg, client_stamp_us(x->bus), f);
            if (n == 0u) {
                return;
            }
        }
        queue_msg(x, c, msg, n);
    }
}

/* ---- input ------------------------------------------------------------------ */

static void bad_line(scd_ctx_t *x, client_t *c, const char *what, const char *text)
{
    sil_bus_source_count(x->bus, c->src, SIL_BUS_SRC_BAD_LINE, 1u);
    if (!c->bad_told) {
        fprintf(stderr, "sil_bus: socketcand client %s: %s: '%.60s' refused (further bad lines only counted)\n",
                c->peer, what, text);
        c->bad_told = true;
    }
}

/* A refused command that socketcand answers with "< error unknown command >". */
static void unknown_command(scd_ctx_t *x, client_t *c, const char *what, const char *text)
{
    bad_line(x, c, what, text);
    reply(x, c, "< error unknown command >");
}

static void set_mode(client_t *c, cl_state_t mode)
{
    if (mode != CL_RAW) {
        c->out_off = c->out_len = 0u; /* frames not yet sent are no longer wanted */
    }
    if (mode == CL_RAW && c->state != CL_RAW) {
        c->hold_until_ns = mono_ns() + (int64_t)RAW_GRACE_MS * NS_PER_MS;
    }
    c->stat_ival_ms = 0u; /* leaving (or re-entering) control mode stops the statistics */
    c->state = mode;
}

/* One complete "< ... >" command of client c. */
static void handle_command(scd_ctx_t *x, client_t *c, const char *text, size_t len)
{
    sil_scd_cmd_t cmd;
    const sil_scd_status_t st = sil_scd_parse(text, len, &cmd);
    if (st != SIL_SCD_OK) {
        if (cmd.kind == SIL_SCD_CMD_OPEN && c->state == CL_NO_BUS) {
            bad_line(x, c, sil_scd_status_str(st), text);
            reply(x, c, "< error could not open bus >");
            c->dead = true; /* as socketcand: error, then the connection ends */
        } else if (sil_scd_status_is_syntax(st) && (cmd.kind == SIL_SCD_CMD_SEND ||
                                                    cmd.kind == SIL_SCD_CMD_SENDRTR ||
                                                    cmd.kind == SIL_SCD_CMD_STATISTICS)) {
            bad_line(x, c, sil_scd_status_str(st), text); /* socketcand logs it, no answer */
        } else {
            unknown_command(x, c, sil_scd_status_str(st), text);
        }
        return;
    }
    const bool opened = c->state != CL_NO_BUS;
    switch (cmd.kind) {
    case SIL_SCD_CMD_ECHO:
        reply(x, c, "< echo >");
        break;
    case SIL_SCD_CMD_OPEN:
        if (opened) {
            unknown_command(x, c, "open on an open bus", text);
        } else if (strcmp(cmd.channel, x->channel) != 0) {
            char what[64];
            (void)snprintf(what, sizeof what, "channel not served (only '%s')", x->channel);
            bad_line(x, c, what, text);
            reply(x, c, "< error could not open bus >");
            c->dead = true;
        } else {
            c->state = CL_BCM;
            reply(x, c, "< ok >");
        }
        break;
    case SIL_SCD_CMD_RAWMODE:
    case SIL_SCD_CMD_BCMMODE:
    case SIL_SCD_CMD_CONTROLMODE:
        if (!opened) {
            unknown_command(x, c, "mode change before open", text);
            break;
        }
        if (cmd.kind == SIL_SCD_CMD_RAWMODE) {
            reply(x, c, "< ok >"); /* out before the hold of raw mode starts */
            set_mode(c, CL_RAW);
        } else {
            set_mode(c, cmd.kind == SIL_SCD_CMD_BCMMODE ? CL_BCM : CL_CONTROL); /* clears the output */
            reply(x, c, "< ok >");
        }
        break;
    case SIL_SCD_CMD_SEND:
    case SIL_SCD_CMD_SENDRTR:
        if (c->state != CL_BCM && c->state != CL_RAW) {
            unknown_command(x, c, "send outside bcm and raw mode", text);
        } else {
            (void)sil_bus_source_offer(x->bus, c->src, &cmd.frame); /* a full queue is counted there */
        }
        break;
    case SIL_SCD_CMD_STATISTICS:
        if (c->state != CL_CONTROL) {
            unknown_command(x, c, "statistics outside control mode", text);
        } else {
            c->stat_ival_ms = cmd.ival_ms;
            c->stat_next_us = sil_bus_clock_us(x->bus) + (uint64_t)cmd.ival_ms * US_PER_MS;
        }
        break;
    case SIL_SCD_CMD_UNSUPPORTED:
    case SIL_SCD_CMD_NONE:
    default:
        if (c->state == CL_BCM) {
            char msg[SIL_SCD_MSG_MAX];
            (void)snprintf(msg, sizeof msg, "< error %s not supported >", cmd.verb);
            bad_line(x, c, "command not supported", text);
            reply(x, c, msg);
        } else {
            unknown_command(x, c, "not a command of this mode", text);
        }
        break;
    }
}

/* One framer event of client c. */
static void handle_event(scd_ctx_t *x, client_t *c, sil_scd_event_t ev)
{
    switch (ev) {
    case SIL_SCD_EV_COMMAND:
        handle_command(x, c, c->fr.text, c->fr.len);
        break;
    case SIL_SCD_EV_GARBAGE:
        bad_line(x, c, "text outside < > starting with", c->fr.text);
        break;
    case SIL_SCD_EV_OVERLONG:
        bad_line(x, c, "over-long command", c->fr.text);
        break;
    case SIL_SCD_EV_UNTERMINATED:
        bad_line(x, c, "unterminated command", c->fr.text);
        break;
    case SIL_SCD_EV_NONE:
    default:
        break;
    }
}

/* Read and handle at most SIL_BUS_CLIENT_READ_BYTES new bytes and at most
 * SIL_BUS_CLIENT_LINES_PER_PUMP commands of client c; bytes past the
 * command budget stay in c->in for the next pump. */
static void read_client(scd_ctx_t *x, client_t *c)
{
    size_t got = 0;
    unsigned lines = 0;
    while (!c->dead && lines < SIL_BUS_CLIENT_LINES_PER_PUMP) {
        if (!has_input(c)) {
            if (got >= SIL_BUS_CLIENT_READ_BYTES) {
                break;
            }
            const ssize_t n = recv(c->fd, c->in, SIL_BUS_CLIENT_READ_BYTES - got, MSG_DONTWAIT);
            if (n > 0) {
                c->in_off = 0u;
                c->in_len = (size_t)n;
                got += (size_t)n;
                sil_bus_source_count(x->bus, c->src, SIL_BUS_SRC_BYTES_IN, (uint64_t)n);
            } else if (n == 0) {
                c->dead = true; /* orderly close */
            } else if (errno == EINTR) {
                continue;
            } else if (errno == EAGAIN || errno == EWOULDBLOCK) {
                break;
            } else {
                c->dead = true; /* ECONNRESET, ... */
            }
            continue;
        }
        size_t used = 0;
        const sil_scd_event_t ev = sil_scd_framer_feed(&c->fr, c->in + c->in_off, c->in_len - c->in_off, &used);
        c->in_off += used;
        if (ev != SIL_SCD_EV_NONE) {
            lines++;
            sil_bus_source_count(x->bus, c->src, SIL_BUS_SRC_COMMAND, 1u);
            handle_event(x, c, ev);
        }
    }
    if (sil_bus_source_room(x->bus, c->src) == 0u) { /* flooding: let the bus drain it first */
        c->paused_until_us = sil_bus_clock_us(x->bus) + SIL_BUS_FULL_PAUSE_US;
    }
}

static bool is_paused(const scd_ctx_t *x, const client_t *c, uint64_t now_us)
{
    return now_us < c->paused_until_us && sil_bus_source_room(x->bus, c->src) == 0u;
}

/* Statistics lines that are due. */
static void send_statistics(scd_ctx_t *x)
{
    uint64_t now_us = 0;
    bool have_now = false;
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        if (c->fd < 0 || c->dead || c->state != CL_CONTROL || c->stat_ival_ms == 0u) {
            continue;
        }
        if (!have_now) {
            now_us = sil_bus_clock_us(x->bus);
            have_now = true;
        }
        if (now_us < c->stat_next_us) {
            continue;
        }
        char msg[SIL_SCD_MSG_MAX];
        const size_t n = sil_scd_format_stat(msg, sizeof msg, x->local_bytes, x->local_frames, x->client_bytes,
                                             x->client_frames);
        queue_msg(x, c, msg, n);
        c->stat_next_us = now_us + (uint64_t)c->stat_ival_ms * US_PER_MS;
    }
}

static void send_beacon(scd_ctx_t *x, int64_t now_ns)
{
    if (x->bfd < 0 || now_ns < x->beacon_next_ns) {
        return;
    }
    x->beacon_next_ns = now_ns + (int64_t)BEACON_PERIOD_MS * NS_PER_MS;
    struct sockaddr_in to;
    memset(&to, 0, sizeof to);
    to.sin_family = AF_INET;
    to.sin_port = htons((uint16_t)SIL_SCD_BEACON_PORT);
    to.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    const ssize_t n = sendto(x->bfd, x->beacon, x->beacon_len, MSG_DONTWAIT | MSG_NOSIGNAL,
                             (const struct sockaddr *)&to, sizeof to);
    if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != ECONNREFUSED && !x->beacon_told) {
        fprintf(stderr, "sil_bus: socketcand: discovery beacon not sent: %s\n", strerror(errno));
        x->beacon_told = true;
    }
}

/* ---- clients ------------------------------------------------------------------ */

static void drop_client(scd_ctx_t *x, client_t *c, bool tell)
{
    if (c->fd < 0) {
        return;
    }
    (void)close(c->fd);
    c->fd = -1;
    free(c->out);
    c->out = NULL;
    sil_bus_source_close(x->bus, c->src);
    c->src = -1;
    if (tell && !c->quiet) {
        fprintf(stderr, "sil_bus: socketcand client %s disconnected\n", c->peer);
    }
}

static void accept_clients(scd_ctx_t *x)
{
    for (int k = 0; k < ACCEPTS_PER_PUMP; k++) {
        struct sockaddr_in peer;
        socklen_t plen = sizeof peer;
        const int fd = accept4(x->lfd, (struct sockaddr *)&peer, &plen, SOCK_NONBLOCK | SOCK_CLOEXEC);
        if (fd < 0) {
            if (errno == EINTR || errno == ECONNABORTED) {
                continue;
            }
            return; /* EAGAIN, or a transient error (EMFILE): try next pump */
        }
        int slot = -1;
        for (int i = 0; i < MAX_CLIENTS && slot < 0; i++) {
            if (x->cl[i].fd < 0) {
                slot = i;
            }
        }
        char addr[INET_ADDRSTRLEN] = "?";
        (void)inet_ntop(AF_INET, &peer.sin_addr, addr, sizeof addr);
        char name[48];
        (void)snprintf(name, sizeof name, "%s:%u", addr, (unsigned)ntohs(peer.sin_port));
        char *out = slot >= 0 ? malloc(CLIENT_OUT_BYTES) : NULL;
        const int src = out != NULL ? sil_bus_source_open(x->bus, name) : -1;
        if (src < 0) {
            if (!x->full_told) {
                fprintf(stderr, "sil_bus: socketcand: more than %d clients; the new one is closed\n", MAX_CLIENTS);
                x->full_told = true;
            }
            free(out);
            (void)close(fd);
            continue;
        }
        const int one = 1;
        (void)setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        client_t *c = &x->cl[slot];
        memset(c, 0, sizeof *c);
        c->fd = fd;
        c->src = src;
        c->out = out;
        c->state = CL_NO_BUS;
        sil_scd_framer_init(&c->fr);
        (void)snprintf(c->peer, sizeof c->peer, "%s", name);
        c->quiet = sil_bus_counters(x->bus)->clients_unrecorded > 0u;
        c->bad_told = c->quiet; /* stderr stays bounded under a reconnect flood */
        c->full_told = c->quiet;
        if (!c->quiet) {
            fprintf(stderr, "sil_bus: socketcand client %s connected\n", c->peer);
        } else if (!x->quiet_told) {
            fprintf(stderr, "sil_bus: socketcand: more than %u clients so far; further connections are only "
                            "counted\n", SIL_BUS_CLIENT_RECORDS);
            x->quiet_told = true;
        }
        reply(x, c, "< hi >");
    }
}

/* ---- ops ------------------------------------------------------------------------ */

static int scd_send(void *vctx, const epac_can_frame_t *f)
{
    scd_ctx_t *x = vctx;
    x->local_frames++;
    x->local_bytes += data_bytes(f);
    broadcast(x, f, -1);
    return 0;
}

static void scd_carried(void *vctx, int src, const epac_can_frame_t *f)
{
    scd_ctx_t *x = vctx;
    x->client_frames++;
    x->client_bytes += data_bytes(f);
    int from = -1;
    for (int i = 0; i < MAX_CLIENTS && from < 0; i++) {
        if (x->cl[i].fd >= 0 && x->cl[i].src == src) {
            from = i;
        }
    }
    broadcast(x, f, from);
}

static void scd_flush(void *vctx)
{
    scd_ctx_t *x = vctx;
    const int64_t now = mono_ns();
    for (int i = 0; i < MAX_CLIENTS; i++) {
        flush_client(&x->cl[i], now);
    }
}

static int scd_pump(void *vctx, int timeout_ms)
{
    scd_ctx_t *x = vctx;
    int64_t now = mono_ns();
    for (int i = 0; i < MAX_CLIENTS; i++) {
        flush_client(&x->cl[i], now);
    }
    send_beacon(x, now);
    struct pollfd pfd[MAX_CLIENTS + 1];
    int who[MAX_CLIENTS + 1];
    nfds_t np = 0;
    pfd[np].fd = x->lfd;
    pfd[np].events = POLLIN;
    pfd[np].revents = 0;
    who[np++] = -1;
    int wait_ms = timeout_ms;
    if (x->bfd >= 0) { /* wake for the beacon */
        const int64_t left_ms = (x->beacon_next_ns - now) / NS_PER_MS + 1;
        if (left_ms < wait_ms) {
            wait_ms = left_ms < 0 ? 0 : (int)left_ms;
        }
    }
    const uint64_t clock_us = sil_bus_clock_us(x->bus);
    bool paused[MAX_CLIENTS];
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        paused[i] = false;
        if (c->fd < 0) {
            continue;
        }
        paused[i] = !c->dead && is_paused(x, c, clock_us);
        short ev = paused[i] ? 0 : POLLIN;
        if (has_output(c) && !c->dead) {
            if (now < c->hold_until_ns) { /* wake when the hold ends */
                const int64_t left_ms = (c->hold_until_ns - now) / NS_PER_MS + 1;
                if (left_ms < wait_ms) {
                    wait_ms = (int)left_ms;
                }
            } else {
                ev = (short)(ev | POLLOUT);
            }
        }
        if (c->dead || (has_input(c) && !paused[i])) { /* work to do now */
            wait_ms = 0;
        }
        if (paused[i] && wait_ms > PAUSE_POLL_MS) {
            wait_ms = PAUSE_POLL_MS;
        }
        if (c->state == CL_CONTROL && c->stat_ival_ms > 0u && wait_ms > STAT_POLL_MS) {
            wait_ms = STAT_POLL_MS;
        }
        pfd[np].fd = c->fd;
        pfd[np].events = ev;
        pfd[np].revents = 0;
        who[np++] = i;
    }
    const int r = poll(pfd, np, wait_ms);
    if (r < 0 && errno != EINTR) {
        fprintf(stderr, "sil_bus: socketcand: poll failed: %s\n", strerror(errno));
        return -1;
    }
    for (nfds_t k = 1; k < np; k++) {
        client_t *c = &x->cl[who[k]];
        const bool readable = r > 0 && (pfd[k].revents & (POLLIN | POLLHUP | POLLERR)) != 0;
        if (c->fd >= 0 && !c->dead && !paused[who[k]] && (readable || has_input(c))) {
            read_client(x, c);
        }
    }
    if (r > 0 && (pfd[0].revents & POLLIN) != 0) {
        accept_clients(x);
    }
    send_statistics(x);
    now = mono_ns();
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        flush_client(c, now);
        if (c->fd >= 0 && c->dead) {
            drop_client(x, c, true);
        }
    }
    return 0; /* clients' frames reach the bus through their sources */
}

static unsigned scd_port(const void *vctx)
{
    return ((const scd_ctx_t *)vctx)->port;
}

static void scd_close(void *vctx)
{
    scd_ctx_t *x = vctx;
    if (x == NULL) {
        return;
    }
    const int64_t now = mono_ns();
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        c->hold_until_ns = 0;
        flush_client(c, now); /* best effort, non-blocking */
        drop_client(x, c, false);
    }
    if (x->lfd >= 0) {
        (void)close(x->lfd);
    }
    if (x->bfd >= 0) {
        (void)close(x->bfd);
    }
    free(x);
}

static const sil_bus_ops_t scd_ops = {scd_send, scd_pump, scd_carried, scd_flush, scd_port, scd_close};

/* The beacon socket and datagram; on failure the bus works without one. */
static void open_beacon(scd_ctx_t *x)
{
    char host[64] = "epac-sil";
    if (gethostname(host, sizeof host) != 0) {
        (void)snprintf(host, sizeof host, "epac-sil");
    }
    host[sizeof host - 1u] = '\0';
    x->beacon_len = sil_scd_format_beacon(x->beacon, sizeof x->beacon, host, BEACON_DESCRIPTION, "127.0.0.1",
                                          x->port, x->channel);
    x->bfd = x->beacon_len > 0u ? socket(AF_INET, SOCK_DGRAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0) : -1;
    if (x->bfd < 0) {
        fprintf(stderr, "sil_bus: socketcand: no discovery beacon: %s\n",
                x->beacon_len > 0u ? strerror(errno) : "beacon text does not fit");
    }
    x->beacon_next_ns = 0; /* the first one at the first pump */
}

int sil_bus_socketcand_open(sil_bus_t *bus, const sil_bus_scd_options_t *opt, const sil_bus_ops_t **ops,
                            void **vctx, char *err, size_t err_len)
{
    scd_ctx_t *x = calloc(1, sizeof *x);
    if (x == NULL) {
        (void)snprintf(err, err_len, "socketcand: out of memory");
        return -1;
    }
    x->bus = bus;
    x->bfd = -1;
    (void)snprintf(x->channel, sizeof x->channel, "%s", opt->channel);
    for (int i = 0; i < MAX_CLIENTS; i++) {
        x->cl[i].fd = -1;
        x->cl[i].src = -1;
    }
    x->lfd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK | SOCK_CLOEXEC, 0);
    if (x->lfd < 0) {
        (void)snprintf(err, err_len, "socketcand: socket(AF_INET, SOCK_STREAM) failed: %s", strerror(errno));
        scd_close(x);
        return -1;
    }
    const int one = 1;
    (void)setsockopt(x->lfd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)opt->port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(x->lfd, (struct sockaddr *)&a, sizeof a) < 0) {
        const int e = errno;
        (void)snprintf(err, err_len, "socketcand: cannot listen on 127.0.0.1:%u: %s%s", opt->port, strerror(e),
                       e == EADDRINUSE ? " (pick another port, or 0 for any free one)" : "");
        scd_close(x);
        return -1;
    }
    if (listen(x->lfd, MAX_CLIENTS) < 0) {
        (void)snprintf(err, err_len, "socketcand: listen on 127.0.0.1:%u failed: %s", opt->port, strerror(errno));
        scd_close(x);
        return -1;
    }
    socklen_t alen = sizeof a;
    if (getsockname(x->lfd, (struct sockaddr *)&a, &alen) < 0) {
        (void)snprintf(err, err_len, "socketcand: getsockname failed: %s", strerror(errno));
        scd_close(x);
        return -1;
    }
    x->port = ntohs(a.sin_port);
    if (opt->beacon) {
        open_beacon(x);
    }
    *ops = &scd_ops;
    *vctx = x;
    return 0;
}
