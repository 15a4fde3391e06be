/*
 * sil_bus.c - the bus core: spec parsing, local endpoints and their
 * receive rings, validation, the capacity of the bus with the queues and
 * records of its sources (socketcand clients), the candump -L log, the
 * counters, and the inproc backend (which is just the core with no
 * outside).
 */
#define _POSIX_C_SOURCE 200809L
#include "sil_bus.h"

#include <errno.h>
#include <limits.h>
#include <math.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sil_canlog.h"
#include "sil_socketcand_proto.h"

/* The log's own buffer: each line is formatted straight into it, and it is
 * written out (one write) when the next line might not fit, when a flush is
 * due and on close; lines are < 100 bytes, so ~700 lines per write.  Small
 * enough to stay in the cache, and no stdio copy of each line. */
#define LOG_BUFFER_BYTES (64u * 1024u)
/* The log is flushed when the last flush is older than this. */
#define LOG_FLUSH_PERIOD_NS 1000000000LL
/* The clock of that check, read on every send and pump: the coarse clock
 * (a few ms resolution, plenty for a period of a second) is a plain read of
 * the kernel's tick time, without the time stamp counter and its scaling. */
#define LOG_FLUSH_CLOCK CLOCK_MONOTONIC_COARSE
/* Longest interface name kept (Linux IFNAMSIZ - 1 is 15). */
#define IFACE_CHARS 32u
#define US_PER_S 1000000.0
#define NS_PER_US 1000u
/* Bit time, ns (1000 at 1 Mbit/s). */
#define NS_PER_BIT (1000000000u / SIL_BUS_BITRATE_BPS)
_Static_assert(1000000000u % SIL_BUS_BITRATE_BPS == 0u, "bit time must be a whole number of ns");
#define IDLE_CREDIT_NS ((uint64_t)SIL_BUS_IDLE_CREDIT_US * NS_PER_US)
/* Default channel name of the socketcand backend. */
#define SCD_DEFAULT_CHANNEL "can0"

/* One endpoint's receive ring. */
typedef struct {
    epac_can_frame_t *frames; /* SIL_BUS_QUEUE_FRAMES slots */
    size_t head;              /* index of the oldest frame */
    size_t count;             /* frames queued, frames */
} ep_queue_t;

/* One source (a socketcand client): its frames waiting for the bus. */
typedef struct {
    bool open;                                       /* slot in use */
    epac_can_frame_t q[SIL_BUS_SOURCE_QUEUE_FRAMES]; /* ring of frames waiting */
    size_t head;                                     /* index of the oldest, frames */
    size_t count;                                    /* frames waiting, frames */
    int rec;                                         /* index in recs, -1 = no record */
} source_t;

struct sil_bus {
    const sil_bus_ops_t *ops;        /* backend; NULL for inproc */
    void *ctx;                       /* backend state */
    char iface[IFACE_CHARS];         /* name in the log */
    ep_queue_t eps[SIL_BUS_MAX_ENDPOINTS];
    int n_eps;                       /* endpoints attached */
    FILE *log;                       /* NULL = no log; unbuffered: log_buf is its buffer */
    char log_buf[LOG_BUFFER_BYTES];  /* lines not yet written to log */
    size_t log_len;                  /* bytes in log_buf, bytes */
    struct timespec last_flush;      /* LOG_FLUSH_CLOCK at the last flush */
    bool sim_clock;                  /* sil_bus_set_clock was called */
    uint64_t sim_us;                 /* simulated time, us */
    uint64_t frame_us;               /* timestamp of the frame being put on the bus, us */
    sil_bus_stats_t st;              /* counters */
    source_t src[SIL_BUS_MAX_SOURCES]; /* socketcand clients' queues */
    int n_src_open;                  /* sources open now */
    int rr;                          /* source whose turn it is next */
    sil_bus_client_stats_t recs[SIL_BUS_CLIENT_RECORDS]; /* per-client records */
    size_t n_recs;                   /* records in use */
    bool cap_started;                /* the capacity timeline has a start */
    uint64_t cap_last_ns;            /* capacity clock at the last use, ns */
    uint64_t busy_ns;                /* the bus is busy up to here (capacity clock), ns */
};

static void set_err(char *err, size_t err_len, const char *msg, const char *arg)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, msg, arg);
    }
}

/* Write out the lines in log_buf. */
static void log_write_out(sil_bus_t *bus)
{
    if (bus->log_len > 0u) {
        (void)fwrite(bus->log_buf, 1, bus->log_len, bus->log);
        bus->log_len = 0u;
    }
}

static void flush_log_if_due(sil_bus_t *bus)
{
    if (bus->log == NULL) {
        return;
    }
    struct timespec now;
    (void)clock_gettime(LOG_FLUSH_CLOCK, &now);
    const int64_t age = ((int64_t)now.tv_sec - (int64_t)bus->last_flush.tv_sec) * 1000000000LL +
                        ((int64_t)now.tv_nsec - (int64_t)bus->last_flush.tv_nsec);
    if (age >= LOG_FLUSH_PERIOD_NS) {
        log_write_out(bus);
        bus->last_flush = now;
    }
}

/* Write one log line for a frame that appeared on the bus. */
static void log_frame(sil_bus_t *bus, const epac_can_frame_t *f)
{
    if (bus->log == NULL) {
        return;
    }
    if (LOG_BUFFER_BYTES - bus->log_len < SIL_CANLOG_LINE_MAX) {
        log_write_out(bus);
    }
    bus->log_len += sil_canlog_format(bus->log_buf + bus->log_len, LOG_BUFFER_BYTES - bus->log_len,
                                      bus->frame_us, bus->iface, f);
}

/* Queue f for every endpoint but `except` (-1: all). */
static void deliver(sil_bus_t *bus, const epac_can_frame_t *f, int except)
{
    for (int e = 0; e < bus->n_eps; e++) {
        if (e == except) {
            continue;
        }
        ep_queue_t *q = &bus->eps[e];
        if (q->count == SIL_BUS_QUEUE_FRAMES) {
            bus->st.rx_queue_drops++;
            continue;
        }
        q->frames[(q->head + q->count) % SIL_BUS_QUEUE_FRAMES] = *f;
        q->count++;
    }
}

/* ---- capacity --------------------------------------------------------------- */

static uint64_t cap_now_ns(const sil_bus_t *bus)
{
    const uint64_t us = sil_bus_clock_us(bus);
    return us > UINT64_MAX / NS_PER_US ? UINT64_MAX : us * NS_PER_US;
}

/* Bring the timeline to now: at most IDLE_CREDIT_NS of idle bus time is
 * kept; a clock that went back (a new simulated run) restarts it. */
static void cap_sync(sil_bus_t *bus, uint64_t now_ns)
{
    const uint64_t floor_ns = now_ns > IDLE_CREDIT_NS ? now_ns - IDLE_CREDIT_NS : 0u;
    if (!bus->cap_started || now_ns < bus->cap_last_ns) {
        bus->cap_started = true;
        bus->busy_ns = floor_ns;
    }
    bus->cap_last_ns = now_ns;
    if (bus->busy_ns < floor_ns) {
        bus->busy_ns = floor_ns;
    }
}

/* A frame that is never held (local endpoint, CAN socket) takes its bus
 * time now; the timeline may run ahead of now by at most IDLE_CREDIT_NS,
 * so that an overloaded drive cannot lock the clients out for longer. */
static void cap_take(sil_bus_t *bus, const epac_can_frame_t *f)
{
    const uint32_t bits = sil_can_frame_bits(f);
    bus->st.bus_bits += bits;
    const uint64_t now = cap_now_ns(bus);
    cap_sync(bus, now);
    bus->busy_ns += (uint64_t)bits * NS_PER_BIT;
    const uint64_t ceil_ns = now > UINT64_MAX - IDLE_CREDIT_NS ? UINT64_MAX : now + IDLE_CREDIT_NS;
    if (bus->busy_ns > ceil_ns) {
        bus->busy_ns = ceil_ns;
    }
}

static sil_bus_client_stats_t *record_of(sil_bus_t *bus, int src)
{
    if (src < 0 || src >= SIL_BUS_MAX_SOURCES || bus->src[src].rec < 0) {
        return NULL;
    }
    return &bus->recs[bus->src[src].rec];
}

/* The bus carries frame f of source s: stamp, log, count, deliver, and hand
 * it to the backend for its other clients. */
static void carry(sil_bus_t *bus, int s, const epac_can_frame_t *f, uint32_t bits)
{
    bus->frame_us = sil_bus_now_us(bus);
    bus->st.rx_frames++;
    bus->st.bus_bits += bits;
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        bus->st.error_frames++;
    }
    sil_bus_client_stats_t *r = record_of(bus, s);
    if (r != NULL) {
        r->frames_in++;
        r->queued = (uint32_t)bus->src[s].count;
    }
    log_frame(bus, f);
    deliver(bus, f, -1);
    if (bus->ops != NULL && bus->ops->carried != NULL) {
        bus->ops->carried(bus->ctx, s, f);
    }
}

/* Put the sources' waiting frames on the bus as far as its time allows,
 * one frame per source in turn.  Returns the frames carried (at most
 * IDLE_CREDIT_NS / the shortest frame's bus time). */
static int admit_sources(sil_bus_t *bus)
{
    if (bus->n_src_open == 0) {
        return 0;
    }
    const uint64_t now = cap_now_ns(bus);
    cap_sync(bus, now);
    int carried = 0;
    int idle_turns = 0; /* sources in a row with nothing waiting */
    int s = bus->rr;
    while (idle_turns < SIL_BUS_MAX_SOURCES) {
        source_t *src = &bus->src[s];
        if (src->open && src->count > 0u) {
            const epac_can_frame_t f = src->q[src->head];
            const uint32_t bits = sil_can_frame_bits(&f);
            const uint64_t dur = (uint64_t)bits * NS_PER_BIT;
            if (bus->busy_ns + dur > now) {
                break; /* the bus is full up to now; s keeps its turn */
            }
            bus->busy_ns += dur;
            src->head = (src->head + 1u) % SIL_BUS_SOURCE_QUEUE_FRAMES;
            src->count--;
            carry(bus, s, &f, bits);
            carried++;
            idle_turns = 0;
        } else {
            idle_turns++;
        }
        s = (s + 1) % SIL_BUS_MAX_SOURCES;
    }
    bus->rr = s;
    return carried;
}

/* A clean copy of f: bytes past dlc zeroed. */
static epac_can_frame_t normalised(const epac_can_frame_t *f)
{
    epac_can_frame_t c = *f;
    for (size_t i = c.dlc; i < sizeof c.data; i++) {
        c.data[i] = 0u;
    }
    return c;
}

/* Parse "PORT" (decimal 0..65535). */
static bool parse_port(const char *s, unsigned *port)
{
    if (s == NULL || *s == '\0') {
        return false;
    }
    char *end = NULL;
    errno = 0;
    const unsigned long v = strtoul(s, &end, 10);
    if (errno != 0 || *end != '\0' || v > 65535ul || s[0] == '-' || s[0] == '+' || s[0] == ' ') {
        return false;
    }
    *port = (unsigned)v;
    return true;
}

/* "PORT[,channel=NAME][,beacon=on|off]" -> *opt; false with a message. */
static bool parse_scd_spec(const char *spec, sil_bus_scd_options_t *opt, char *err, size_t err_len)
{
    char work[128];
    if (strlen(spec) >= sizeof work) {
        set_err(err, err_len, "socketcand spec too long: '%.60s...'", spec);
        return false;
    }
    (void)snprintf(work, sizeof work, "%s", spec);
    memset(opt, 0, sizeof *opt);
    (void)snprintf(opt->channel, sizeof opt->channel, "%s", SCD_DEFAULT_CHANNEL);
    opt->beacon = true;
    char *comma = strchr(work, ',');
    if (comma != NULL) {
        *comma = '\0';
    }
    if (!parse_port(work, &opt->port)) {
        set_err(err, err_len, "bad socketcand port '%s' (want 0..65535, 0 = any free port)", work);
        return false;
    }
    for (char *item = comma != NULL ? comma + 1 : NULL; item != NULL;) {
        char *next = strchr(item, ',');
        if (next != NULL) {
            *next++ = '\0';
        }
        if (strncmp(item, "channel=", 8) == 0) {
            if (!sil_scd_channel_is_valid(item + 8)) {
                set_err(err, err_len, "bad socketcand channel '%s' (want 1..16 of A-Z a-z 0-9 _ . -)", item + 8);
                return false;
            }
            (void)snprintf(opt->channel, sizeof opt->channel, "%s", item + 8);
        } else if (strcmp(item, "beacon=on") == 0 || strcmp(item, "beacon=off") == 0) {
            opt->beacon = item[8] == 'n';
        } else {
            set_err(err, err_len, "unknown socketcand option '%s' (want channel=NAME or beacon=on|off)", item);
            return false;
        }
        item = next;
    }
    return true;
}

int sil_bus_open(sil_bus_t **busp, const char *spec, const char *log_path, char *err, size_t err_len)
{
    char spare[8];
    if (err == NULL || err_len == 0u) { /* backends may always write a message */
        err = spare;
        err_len = sizeof spare;
    }
    err[0] = '\0';
    if (busp == NULL || spec == NULL) {
        set_err(err, err_len, "sil_bus_open: %s", "no bus pointer or spec given");
        return -1;
    }
    *busp = NULL;
    sil_bus_t *bus = calloc(1, sizeof *bus);
    if (bus == NULL) {
        set_err(err, err_len, "sil_bus_open: %s", "out of memory");
        return -1;
    }
    int rc = -1;
    if (strcmp(spec, "inproc") == 0) {
        (void)snprintf(bus->iface, sizeof bus->iface, "inproc0");
        rc = 0;
    } else if (strncmp(spec, "socketcan:", 10) == 0) {
        const char *iface = spec + 10;
        if (iface[0] == '\0' || strlen(iface) >= 16u || strpbrk(iface, " \t/:") != NULL) {
            set_err(err, err_len, "bad CAN interface name '%s' (want e.g. socketcan:vcan0)", iface);
        } else {
            (void)snprintf(bus->iface, sizeof bus->iface, "%s", iface);
            rc = sil_bus_socketcan_open(bus, iface, &bus->ops, &bus->ctx, err, err_len);
        }
    } else if (strncmp(spec, "socketcand:", 11) == 0) {
        sil_bus_scd_options_t opt;
        if (parse_scd_spec(spec + 11, &opt, err, err_len)) {
            (void)snprintf(bus->iface, sizeof bus->iface, "socketcand0");
            rc = sil_bus_socketcand_open(bus, &opt, &bus->ops, &bus->ctx, err, err_len);
        }
    } else {
        set_err(err, err_len, "unknown bus '%s' (want inproc, socketcan:IFACE or socketcand:PORT)", spec);
    }
    if (rc == 0 && log_path != NULL) {
        bus->log = fopen(log_path, "w");
        if (bus->log == NULL) {
            char msg[256];
            (void)snprintf(msg, sizeof msg, "cannot write bus log '%s': %s", log_path, strerror(errno));
            set_err(err, err_len, "%s", msg);
            rc = -1;
        } else {
            (void)setvbuf(bus->log, NULL, _IONBF, 0); /* log_buf is the buffer */
        }
        (void)clock_gettime(LOG_FLUSH_CLOCK, &bus->last_flush);
    }
    if (rc != 0) {
        sil_bus_close(bus);
        return -1;
    }
    *busp = bus;
    return 0;
}

int sil_bus_attach(sil_bus_t *bus)
{
    if (bus == NULL || bus->n_eps >= SIL_BUS_MAX_ENDPOINTS) {
        return -1;
    }
    ep_queue_t *q = &bus->eps[bus->n_eps];
    q->frames = calloc(SIL_BUS_QUEUE_FRAMES, sizeof *q->frames);
    if (q->frames == NULL) {
        return -1;
    }
    q->head = 0;
    q->count = 0;
    return bus->n_eps++;
}

int sil_bus_send(sil_bus_t *bus, int ep, const epac_can_frame_t *f)
{
    if (bus == NULL) {
        return -1;
    }
    if (ep < 0 || ep >= bus->n_eps || !sil_can_frame_is_valid(f)) {
        bus->st.tx_errors++;
        return -1;
    }
    const epac_can_frame_t c = normalised(f);
    bus->frame_us = sil_bus_now_us(bus);
    if (bus->ops != NULL && bus->ops->send(bus->ctx, &c) != 0) {
        bus->st.tx_errors++;
        return -1;
    }
    bus->st.tx_frames++;
    if ((c.flags & EPAC_CAN_FLAG_ERR) != 0u) {
        bus->st.error_frames++;
    }
    cap_take(bus, &c);
    log_frame(bus, &c);
    deliver(bus, &c, ep);
    flush_log_if_due(bus);
    return 0;
}

int sil_bus_recv(sil_bus_t *bus, int ep, epac_can_frame_t *f)
{
    if (bus == NULL || f == NULL || ep < 0 || ep >= bus->n_eps) {
        return 0;
    }
    ep_queue_t *q = &bus->eps[ep];
    if (q->count == 0u) {
        return 0;
    }
    *f = q->frames[q->head];
    q->head = (q->head + 1u) % SIL_BUS_QUEUE_FRAMES;
    q->count--;
    return 1;
}

int sil_bus_pump(sil_bus_t *bus, int timeout_ms)
{
    if (bus == NULL) {
        return -1;
    }
    int rc = 0;
    if (bus->ops != NULL) {
        rc = bus->ops->pump(bus->ctx, timeout_ms < 0 ? 0 : timeout_ms);
    }
    const int carried = admit_sources(bus);
    if (carried > 0 && bus->ops != NULL && bus->ops->flush != NULL) {
        bus->ops->flush(bus->ctx);
    }
    flush_log_if_due(bus);
    return rc < 0 ? -1 : rc + carried;
}

void sil_bus_set_clock(sil_bus_t *bus, double t_s)
{
    if (bus == NULL) {
        return;
    }
    bus->sim_clock = true;
    if (!(t_s > 0.0)) { /* also NaN */
        bus->sim_us = 0u;
    } else if (t_s >= 1.8e13) { /* beyond uint64 us; never in a SIL run */
        bus->sim_us = UINT64_MAX;
    } else {
        bus->sim_us = (uint64_t)llround(t_s * US_PER_S);
    }
}

unsigned sil_bus_port(const sil_bus_t *bus)
{
    if (bus == NULL || bus->ops == NULL) {
        return 0u;
    }
    return bus->ops->port(bus->ctx);
}

void sil_bus_stats(const sil_bus_t *bus, sil_bus_stats_t *st)
{
    if (st == NULL) {
        return;
    }
    if (bus == NULL) {
        memset(st, 0, sizeof *st);
        return;
    }
    *st = bus->st;
}

size_t sil_bus_client_count(const sil_bus_t *bus)
{
    return bus == NULL ? 0u : bus->n_recs;
}

int sil_bus_client_stats(const sil_bus_t *bus, size_t i, sil_bus_client_stats_t *cs)
{
    if (cs == NULL) {
        return -1;
    }
    if (bus == NULL || i >= bus->n_recs) {
        memset(cs, 0, sizeof *cs);
        return -1;
    }
    *cs = bus->recs[i];
    return 0;
}

void sil_bus_close(sil_bus_t *bus)
{
    if (bus == NULL) {
        return;
    }
    if (bus->ops != NULL) {
        bus->ops->close(bus->ctx);
    }
    if (bus->log != NULL) {
        log_write_out(bus);
        (void)fclose(bus->log);
    }
    for (int e = 0; e < bus->n_eps; e++) {
        free(bus->eps[e].frames);
    }
    free(bus);
}

/* ---- Part 2: what the core provides to the backends ---------------------- */

void sil_bus_from_outside(sil_bus_t *bus, const epac_can_frame_t *f)
{
    const epac_can_frame_t c = normalised(f);
    bus->frame_us = sil_bus_now_us(bus);
    bus->st.rx_frames++;
    if ((c.flags & EPAC_CAN_FLAG_ERR) != 0u) {
        bus->st.error_frames++;
    }
    cap_take(bus, &c);
    log_frame(bus, &c);
    deliver(bus, &c, -1);
}

int sil_bus_source_open(sil_bus_t *bus, const char *peer)
{
    int s = -1;
    for (int i = 0; i < SIL_BUS_MAX_SOURCES && s < 0; i++) {
        if (!bus->src[i].open) {
            s = i;
        }
    }
    if (s < 0) {
        return -1;
    }
    source_t *src = &bus->src[s];
    src->open = true;
    src->head = 0u;
    src->count = 0u;
    src->rec = -1;
    bus->n_src_open++;
    bus->st.clients_connected++;
    bus->st.clients_active++;
    if (bus->n_recs < SIL_BUS_CLIENT_RECORDS) {
        src->rec = (int)bus->n_recs++;
        sil_bus_client_stats_t *r = &bus->recs[src->rec];
        memset(r, 0, sizeof *r);
        (void)snprintf(r->peer, sizeof r->peer, "%s", peer != NULL ? peer : "?");
        r->connect_s = (double)sil_bus_now_us(bus) / US_PER_S;
        r->connected = true;
    } else {
        bus->st.clients_unrecorded++;
    }
    return s;
}

void sil_bus_source_close(sil_bus_t *bus, int s)
{
    if (s < 0 || s >= SIL_BUS_MAX_SOURCES || !bus->src[s].open) {
        return;
    }
    source_t *src = &bus->src[s];
    sil_bus_client_stats_t *r = record_of(bus, s);
    bus->st.capacity_drops += src->count;
    if (r != NULL) {
        r->drops_capacity += src->count;
        r->queued = 0u;
        r->connected = false;
        r->disconnect_s = (double)sil_bus_now_us(bus) / US_PER_S;
    }
    src->open = false;
    src->count = 0u;
    src->rec = -1;
    bus->n_src_open--;
    bus->st.clients_active--;
}

int sil_bus_source_offer(sil_bus_t *bus, int s, const epac_can_frame_t *f)
{
    if (s < 0 || s >= SIL_BUS_MAX_SOURCES || !bus->src[s].open || !sil_can_frame_is_valid(f)) {
        return -1;
    }
    source_t *src = &bus->src[s];
    sil_bus_client_stats_t *r = record_of(bus, s);
    if (src->count == SIL_BUS_SOURCE_QUEUE_FRAMES) {
        bus->st.capacity_drops++;
        if (r != NULL) {
            r->drops_capacity++;
        }
        return -1;
    }
    src->q[(src->head + src->count) % SIL_BUS_SOURCE_QUEUE_FRAMES] = normalised(f);
    src->count++;
    if (r != NULL) {
        r->queued = (uint32_t)src->count;
        if (r->queued > r->queue_max) {
            r->queue_max = r->queued;
        }
    }
    return 0;
}

size_t sil_bus_source_room(const sil_bus_t *bus, int s)
{
    if (s < 0 || s >= SIL_BUS_MAX_SOURCES || !bus->src[s].open) {
        return 0u;
    }
    return SIL_BUS_SOURCE_QUEUE_FRAMES - bus->src[s].count;
}

void sil_bus_source_count(sil_bus_t *bus, int s, sil_bus_src_event_t ev, uint64_t n)
{
    sil_bus_client_stats_t *r = record_of(bus, s);
    switch (ev) {
    case SIL_BUS_SRC_BYTES_IN:
        if (r != NULL) {
            r->bytes_in += n;
        }
        break;
    case SIL_BUS_SRC_COMMAND:
        if (r != NULL) {
            r->commands += n;
        }
        break;
    case SIL_BUS_SRC_BAD_LINE:
        bus->st.bad_client_lines += n;
        if (r != NULL) {
            r->bad_lines += n;
        }
        break;
    case SIL_BUS_SRC_OUT_DROP:
        bus->st.client_drops += n;
        if (r != NULL) {
            r->drops_out += n;
        }
        break;
    default:
        break;
    }
}

uint64_t sil_bus_clock_us(const sil_bus_t *bus)
{
    if (bus->sim_clock) {
        return bus->sim_us;
    }
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

uint64_t sil_bus_now_us(const sil_bus_t *bus)
{
    if (bus->sim_clock) {
        return bus->sim_us;
    }
    struct timespec ts;
    (void)clock_gettime(CLOCK_REALTIME, &ts);
    return (uint64_t)ts.tv_sec * 1000000u + (uint64_t)ts.tv_nsec / 1000u;
}

uint64_t sil_bus_frame_us(const sil_bus_t *bus)
{
    return bus->frame_us;
}

sil_bus_stats_t *sil_bus_counters(sil_bus_t *bus)
{
    return &bus->st;
}

const char *sil_bus_iface(const sil_bus_t *bus)
{
    return bus->iface;
}
