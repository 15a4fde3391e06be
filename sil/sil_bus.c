/*
 * sil_bus.c - the bus core: spec parsing, local endpoints and their
 * receive rings, validation, the candump -L log, the counters, and the
 * inproc backend (which is just the core with no outside).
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

/* stdio buffer of the log; lines are < 100 bytes, so ~10k lines per write. */
#define LOG_BUFFER_BYTES (1u << 20)
/* The log is flushed when the last flush is older than this. */
#define LOG_FLUSH_PERIOD_NS 1000000000LL
/* Longest interface name kept (Linux IFNAMSIZ - 1 is 15). */
#define IFACE_CHARS 32u
#define US_PER_S 1000000.0

/* One endpoint's receive ring. */
typedef struct {
    epac_can_frame_t *frames; /* SIL_BUS_QUEUE_FRAMES slots */
    size_t head;              /* index of the oldest frame */
    size_t count;             /* frames queued, frames */
} ep_queue_t;

struct sil_bus {
    const sil_bus_ops_t *ops;        /* backend; NULL for inproc */
    void *ctx;                       /* backend state */
    char iface[IFACE_CHARS];         /* name in the log */
    ep_queue_t eps[SIL_BUS_MAX_ENDPOINTS];
    int n_eps;                       /* endpoints attached */
    FILE *log;                       /* NULL = no log */
    char *log_buf;                   /* setvbuf storage of log */
    struct timespec last_flush;      /* CLOCK_MONOTONIC of the last flush */
    bool sim_clock;                  /* sil_bus_set_clock was called */
    uint64_t sim_us;                 /* simulated time, us */
    uint64_t frame_us;               /* timestamp of the frame being put on the bus, us */
    sil_bus_stats_t st;              /* counters */
};

static void set_err(char *err, size_t err_len, const char *msg, const char *arg)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, msg, arg);
    }
}

static void flush_log_if_due(sil_bus_t *bus)
{
    if (bus->log == NULL) {
        return;
    }
    struct timespec now;
    (void)clock_gettime(CLOCK_MONOTONIC, &now);
    const int64_t age = ((int64_t)now.tv_sec - (int64_t)bus->last_flush.tv_sec) * 1000000000LL +
                        ((int64_t)now.tv_nsec - (int64_t)bus->last_flush.tv_nsec);
    if (age >= LOG_FLUSH_PERIOD_NS) {
        (void)fflush(bus->log);
        bus->last_flush = now;
    }
}

/* Write one log line for a frame that appeared on the bus. */
static void log_frame(sil_bus_t *bus, const epac_can_frame_t *f)
{
    if (bus->log == NULL) {
        return;
    }
    char line[SIL_CANLOG_LINE_MAX];
    const size_t n = sil_canlog_format(line, sizeof line, bus->frame_us, bus->iface, f);
    if (n > 0u) {
        (void)fwrite(line, 1, n, bus->log);
    }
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
        unsigned port = 0;
        if (!parse_port(spec + 11, &port)) {
            set_err(err, err_len, "bad socketcand port '%s' (want 0..65535, 0 = any free port)", spec + 11);
        } else {
            (void)snprintf(bus->iface, sizeof bus->iface, "socketcand0");
            rc = sil_bus_socketcand_open(bus, port, &bus->ops, &bus->ctx, err, err_len);
        }
    } else {
        set_err(err, err_len, "unknown bus '%s' (want inproc, socketcan:IFACE or socketcand:PORT)", spec);
    }
    if (rc == 0 && log_path != NULL) {
        bus->log = fopen(log_path, "w");
        bus->log_buf = malloc(LOG_BUFFER_BYTES);
        if (bus->log == NULL) {
            char msg[256];
            (void)snprintf(msg, sizeof msg, "cannot write bus log '%s': %s", log_path, strerror(errno));
            set_err(err, err_len, "%s", msg);
            rc = -1;
        } else if (bus->log_buf != NULL) {
            (void)setvbuf(bus->log, bus->log_buf, _IOFBF, LOG_BUFFER_BYTES);
        }
        (void)clock_gettime(CLOCK_MONOTONIC, &bus->last_flush);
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
    flush_log_if_due(bus);
    return rc;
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

void sil_bus_close(sil_bus_t *bus)
{
    if (bus == NULL) {
        return;
    }
    if (bus->ops != NULL) {
        bus->ops->close(bus->ctx);
    }
    if (bus->log != NULL) {
        (void)fclose(bus->log);
    }
    free(bus->log_buf);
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
    log_frame(bus, &c);
    deliver(bus, &c, -1);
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
