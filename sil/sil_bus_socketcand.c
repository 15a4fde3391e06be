/*
 * sil_bus_socketcand.c - the socketcand:PORT backend: epac-sil is a
 * socketcand server (raw mode) on 127.0.0.1:PORT, speaking the protocol of
 * linux-can/socketcand's doc/protocol.md as python-can's "socketcand"
 * interface (can/interfaces/socketcand) uses it:
 *
 *   server: < hi >                    on connect
 *   client: < open CHANNEL >          server: < ok >   (any 1..16 char name)
 *   client: < rawmode >               server: < ok >   (frames flow from now)
 *   client: < send ID DLC B0 B1 .. >  a frame onto the bus; ID 3 hex digits
 *                                     = standard, 8 = extended; bytes hex
 *   client: < sendrtr ID DLC >        a remote frame onto the bus
 *   client: < echo >                  server: < echo >
 *   client: < bcmmode >               server: < ok >   (frames stop)
 *   server: < frame ID SECS.USECS DATA >   DATA = 2 hex digits per byte, no
 *                                          spaces (python-can needs that)
 *   server: < rtr ID SECS.USECS DLC >      remote frame
 *   server: < error CLASS SECS.USECS >     error frame (CLASS = 8 hex digits)
 *
 * Every raw-mode client sees every frame of the other clients and of the
 * local endpoints; a client does not get its own frames back (as with
 * socketcand over a real bus: its RAW socket does not receive its own
 * messages).  Commands are delimited by < and >; newlines and spaces
 * between them are ignored.
 *
 * Nothing blocks the drive: sockets are non-blocking, each client has a
 * bounded output buffer (a frame that does not fit is dropped and counted in
 * client_drops), garbage is counted in bad_client_lines and told on stderr
 * once per client, and is never answered (python-can would take a
 * "< error ... >" reply for an error frame and fail to parse it).
 *
 * python-can reads each handshake reply with ONE recv() and compares it
 * with "< ok >" exactly, so nothing may follow the rawmode "< ok >" in the
 * same TCP read: frames for a new raw-mode client are held (not lost) for
 * RAW_GRACE_MS after its "< ok >" went out.
 */
#define _GNU_SOURCE
#include "sil_bus.h"

#include <arpa/inet.h>
#include <errno.h>
#include <inttypes.h>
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

#include "sil_canlog.h"

/* Most TCP clients at once; more are accepted and closed at once. */
#define MAX_CLIENTS 16
/* Output buffer per client, bytes (~5000 frames of ~50 bytes). */
#define CLIENT_OUT_BYTES (256u * 1024u)
/* Longest command accepted from a client, bytes including < and >. */
#define CMD_MAX 256u
/* Most tokens in a command ("send" ID DLC and 8 bytes = 11). */
#define CMD_TOKENS 16
/* Most bytes read from one client in one pump (fairness), bytes. */
#define READ_BUDGET_BYTES (64u * 1024u)
/* Frames to a new raw-mode client are held this long after its "< ok >". */
#define RAW_GRACE_MS 100
/* Longest channel name in "< open NAME >", characters (as socketcand). */
#define CHANNEL_MAX 16u
/* Longest server message, bytes. */
#define MSG_MAX 96u

typedef enum {
    CL_GREETED, /* "< hi >" sent, waiting for "< open >" */
    CL_OPEN,    /* bus opened (socketcand's BCM mode): may send, gets nothing */
    CL_RAW      /* raw mode: gets every frame */
} cl_state_t;

typedef struct {
    int fd;                   /* TCP socket; -1 = slot free */
    cl_state_t state;         /* protocol state */
    char peer[48];            /* "127.0.0.1:PORT" for messages */
    char cmd[CMD_MAX];        /* command being received */
    size_t cmd_len;           /* bytes in cmd, bytes */
    bool in_cmd;              /* between < and > */
    bool skipping;            /* an over-long command: drop until > */
    bool in_garbage;          /* inside a run of bytes outside < > */
    bool bad_told;            /* a bad line of this client told on stderr */
    bool full_told;           /* a client drop of this client told */
    bool dead;                /* disconnect at the end of this pump */
    char *out;                /* output buffer, CLIENT_OUT_BYTES */
    size_t out_off;           /* first unsent byte, bytes */
    size_t out_len;           /* end of queued bytes, bytes */
    int64_t hold_until_ns;    /* CLOCK_MONOTONIC; no flush before this */
} client_t;

typedef struct {
    sil_bus_t *bus;              /* the core */
    int lfd;                     /* listening socket */
    unsigned port;               /* bound port */
    client_t cl[MAX_CLIENTS];    /* clients */
    bool full_told;              /* "too many clients" told */
    int arrived;                 /* frames from clients in this pump */
} scd_ctx_t;

static int64_t mono_ns(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (int64_t)ts.tv_sec * 1000000000LL + (int64_t)ts.tv_nsec;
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

/* A control reply ("< ok >", ...): queued and sent at once. */
static void reply(scd_ctx_t *x, client_t *c, const char *msg)
{
    if (!queue_bytes(c, msg, strlen(msg))) {
        sil_bus_counters(x->bus)->client_drops++;
    }
    flush_client(c, mono_ns());
}

/* The socketcand text of a frame. */
static size_t format_frame(char *buf, size_t len, uint64_t t_us, const epac_can_frame_t *f)
{
    const unsigned long long sec = (unsigned long long)(t_us / 1000000u);
    const unsigned long long usec = (unsigned long long)(t_us % 1000000u);
    int n;
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        n = snprintf(buf, len, "< error %08" PRIX32 " %llu.%06llu >", f->id, sec, usec);
    } else {
        char id[12];
        if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
            (void)snprintf(id, sizeof id, "%08" PRIX32, f->id);
        } else {
            (void)snprintf(id, sizeof id, "%03" PRIX32, f->id);
        }
        if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
            n = snprintf(buf, len, "< rtr %s %llu.%06llu %u >", id, sec, usec, (unsigned)f->dlc);
        } else {
            char data[17];
            for (unsigned i = 0; i < f->dlc; i++) {
                (void)snprintf(data + 2u * i, 3, "%02X", f->data[i]);
            }
            data[2u * f->dlc] = '\0';
            n = snprintf(buf, len, "< frame %s %llu.%06llu %s >", id, sec, usec, data);
        }
    }
    return (n < 0 || (size_t)n >= len) ? 0u : (size_t)n;
}

/* Queue f for every raw-mode client but `except` (-1: all). */
static void broadcast(scd_ctx_t *x, const epac_can_frame_t *f, int except)
{
    char msg[MSG_MAX];
    size_t n = 0;
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        if (i == except || c->fd < 0 || c->dead || c->state != CL_RAW) {
            continue;
        }
        if (n == 0u) {
            n = format_frame(msg, sizeof msg, sil_bus_frame_us(x->bus), f);
            if (n == 0u) {
                return;
            }
        }
        if (!queue_bytes(c, msg, n)) {
            sil_bus_counters(x->bus)->client_drops++;
            if (!c->full_told) {
                fprintf(stderr, "sil_bus: socketcand client %s cannot keep up: frames to it are dropped "
                                "(counted in client_drops)\n", c->peer);
                c->full_told = true;
            }
        }
    }
}

/* ---- input ------------------------------------------------------------------ */

static void bad_line(scd_ctx_t *x, client_t *c, const char *what, const char *text)
{
    sil_bus_counters(x->bus)->bad_client_lines++;
    if (!c->bad_told) {
        fprintf(stderr, "sil_bus: socketcand client %s: %s '%.60s' ignored (further bad lines only counted)\n",
                c->peer, what, text);
        c->bad_told = true;
    }
}

static bool parse_hex(const char *s, size_t max_digits, uint32_t *v)
{
    const size_t n = strlen(s);
    if (n == 0u || n > max_digits) {
        return false;
    }
    uint32_t acc = 0;
    for (size_t i = 0; i < n; i++) {
        const char ch = s[i];
        uint32_t d;
        if (ch >= '0' && ch <= '9') {
            d = (uint32_t)(ch - '0');
        } else if (ch >= 'a' && ch <= 'f') {
            d = (uint32_t)(ch - 'a' + 10);
        } else if (ch >= 'A' && ch <= 'F') {
            d = (uint32_t)(ch - 'A' + 10);
        } else {
            return false;
        }
        acc = (acc << 4) | d;
    }
    *v = acc;
    return true;
}

/* "< send ID DLC B.. >" / "< sendrtr ID DLC >" tokens -> frame. */
static bool parse_send(char **tok, int ntok, bool rtr, epac_can_frame_t *f)
{
    memset(f, 0, sizeof *f);
    uint32_t id;
    uint32_t dlc;
    if (ntok < 3 || !parse_hex(tok[1], 8u, &id) || !parse_hex(tok[2], 1u, &dlc) || dlc > 8u) {
        return false;
    }
    if (strlen(tok[1]) == 8u) {
        f->flags = EPAC_CAN_FLAG_EXT;
    }
    f->id = id;
    f->dlc = (uint8_t)dlc;
    if (rtr) {
        f->flags |= EPAC_CAN_FLAG_RTR;
        return ntok == 3 && sil_can_frame_is_valid(f);
    }
    if (ntok != 3 + (int)dlc) {
        return false;
    }
    for (uint32_t i = 0; i < dlc; i++) {
        uint32_t b;
        if (!parse_hex(tok[3 + i], 2u, &b)) {
            return false;
        }
        f->data[i] = (uint8_t)b;
    }
    return sil_can_frame_is_valid(f);
}

static bool channel_ok(const char *s)
{
    const size_t n = strlen(s);
    if (n == 0u || n > CHANNEL_MAX) {
        return false;
    }
    for (size_t i = 0; i < n; i++) {
        const char ch = s[i];
        if (!((ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || ch == '_' ||
              ch == '-' || ch == '.')) {
            return false;
        }
    }
    return true;
}

/* One complete "< ... >" command of client index ci. */
static void handle_command(scd_ctx_t *x, int ci)
{
    client_t *c = &x->cl[ci];
    char text[CMD_MAX];
    memcpy(text, c->cmd, c->cmd_len);
    text[c->cmd_len] = '\0';
    char work[CMD_MAX];
    memcpy(work, text, c->cmd_len + 1u);
    /* strip < and >, split on white space */
    work[c->cmd_len - 1u] = '\0';
    char *tok[CMD_TOKENS];
    int ntok = 0;
    char *save = NULL;
    for (char *t = strtok_r(work + 1, " \t\r\n", &save); t != NULL; t = strtok_r(NULL, " \t\r\n", &save)) {
        if (ntok == CMD_TOKENS) {
            bad_line(x, c, "too long a command", text);
            return;
        }
        tok[ntok++] = t;
    }
    if (ntok == 0) {
        bad_line(x, c, "empty command", text);
        return;
    }
    const char *verb = tok[0];
    if (strcmp(verb, "echo") == 0 && ntok == 1) {
        reply(x, c, "< echo >");
    } else if (strcmp(verb, "open") == 0) {
        if (c->state != CL_GREETED || ntok != 2 || !channel_ok(tok[1])) {
            bad_line(x, c, "bad open", text);
            if (c->state == CL_GREETED) {
                reply(x, c, "< error could not open bus >");
                c->dead = true; /* as socketcand: error, then the connection ends */
            }
            return;
        }
        c->state = CL_OPEN;
        reply(x, c, "< ok >");
    } else if (strcmp(verb, "rawmode") == 0 && ntok == 1 && c->state != CL_GREETED) {
        reply(x, c, "< ok >");
        if (c->state != CL_RAW) {
            c->state = CL_RAW;
            c->hold_until_ns = mono_ns() + (int64_t)RAW_GRACE_MS * 1000000LL;
        }
    } else if (strcmp(verb, "bcmmode") == 0 && ntok == 1 && c->state != CL_GREETED) {
        c->state = CL_OPEN;
        c->out_off = c->out_len = 0u; /* frames not yet sent are no longer wanted */
        reply(x, c, "< ok >");
    } else if ((strcmp(verb, "send") == 0 || strcmp(verb, "sendrtr") == 0) && c->state != CL_GREETED) {
        epac_can_frame_t f;
        if (!parse_send(tok, ntok, verb[4] == 'r', &f)) {
            bad_line(x, c, "bad frame", text);
            return;
        }
        sil_bus_from_outside(x->bus, &f); /* stamps it */
        broadcast(x, &f, ci);
        x->arrived++;
    } else {
        bad_line(x, c, "unknown or misplaced command", text);
    }
}

/* Feed received bytes through the < ... > framer. */
static void feed(scd_ctx_t *x, int ci, const char *buf, size_t n)
{
    client_t *c = &x->cl[ci];
    for (size_t i = 0; i < n && !c->dead; i++) {
        const char ch = buf[i];
        if (c->skipping) {
            if (ch == '>') {
                c->skipping = false;
            }
        } else if (c->in_cmd) {
            if (ch == '<' || ch == '\0') { /* a new command before the end of this one */
                c->cmd[c->cmd_len] = '\0';
                bad_line(x, c, "unterminated command", c->cmd);
                c->cmd_len = 0u;
                c->in_cmd = ch == '<';
                if (c->in_cmd) {
                    c->cmd[c->cmd_len++] = ch;
                }
            } else if (c->cmd_len + 1u >= CMD_MAX) {
                c->cmd[c->cmd_len] = '\0';
                bad_line(x, c, "over-long command", c->cmd);
                c->in_cmd = false;
                c->skipping = ch != '>';
            } else {
                c->cmd[c->cmd_len++] = ch;
                if (ch == '>') {
                    c->in_cmd = false;
                    handle_command(x, ci);
                }
            }
        } else if (ch == '<') {
            c->in_cmd = true;
            c->in_garbage = false;
            c->cmd_len = 0u;
            c->cmd[c->cmd_len++] = ch;
        } else if (ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n') {
            c->in_garbage = false;
        } else if (!c->in_garbage) {
            char one[2] = {ch, '\0'};
            bad_line(x, c, "text outside < > starting with", one);
            c->in_garbage = true;
        }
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
    sil_bus_counters(x->bus)->clients_active--;
    if (tell) {
        fprintf(stderr, "sil_bus: socketcand client %s disconnected\n", c->peer);
    }
}

static void accept_clients(scd_ctx_t *x)
{
    for (;;) {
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
        char *out = slot >= 0 ? malloc(CLIENT_OUT_BYTES) : NULL;
        if (out == NULL) {
            if (!x->full_told) {
                fprintf(stderr, "sil_bus: socketcand: more than %d clients; the new one is closed\n", MAX_CLIENTS);
                x->full_told = true;
            }
            (void)close(fd);
            continue;
        }
        const int one = 1;
        (void)setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
        client_t *c = &x->cl[slot];
        memset(c, 0, sizeof *c);
        c->fd = fd;
        c->out = out;
        c->state = CL_GREETED;
        char addr[INET_ADDRSTRLEN] = "?";
        (void)inet_ntop(AF_INET, &peer.sin_addr, addr, sizeof addr);
        (void)snprintf(c->peer, sizeof c->peer, "%s:%u", addr, (unsigned)ntohs(peer.sin_port));
        sil_bus_stats_t *st = sil_bus_counters(x->bus);
        st->clients_connected++;
        st->clients_active++;
        fprintf(stderr, "sil_bus: socketcand client %s connected\n", c->peer);
        reply(x, c, "< hi >");
    }
}

static void read_client(scd_ctx_t *x, int ci)
{
    client_t *c = &x->cl[ci];
    size_t budget = READ_BUDGET_BYTES;
    char buf[4096];
    while (budget > 0u && !c->dead) {
        const ssize_t n = recv(c->fd, buf, sizeof buf, MSG_DONTWAIT);
        if (n > 0) {
            feed(x, ci, buf, (size_t)n);
            budget = (size_t)n >= budget ? 0u : budget - (size_t)n;
        } else if (n == 0) {
            c->dead = true; /* orderly close */
        } else if (errno == EINTR) {
            continue;
        } else if (errno == EAGAIN || errno == EWOULDBLOCK) {
            return;
        } else {
            c->dead = true; /* ECONNRESET, ... */
        }
    }
}

/* ---- ops ------------------------------------------------------------------------ */

static int scd_send(void *vctx, const epac_can_frame_t *f)
{
    broadcast(vctx, f, -1);
    return 0;
}

static int scd_pump(void *vctx, int timeout_ms)
{
    scd_ctx_t *x = vctx;
    x->arrived = 0;
    int64_t now = mono_ns();
    for (int i = 0; i < MAX_CLIENTS; i++) {
        flush_client(&x->cl[i], now);
    }
    struct pollfd pfd[MAX_CLIENTS + 1];
    int who[MAX_CLIENTS + 1];
    nfds_t np = 0;
    pfd[np].fd = x->lfd;
    pfd[np].events = POLLIN;
    pfd[np].revents = 0;
    who[np++] = -1;
    int wait_ms = timeout_ms;
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        if (c->fd < 0) {
            continue;
        }
        short ev = POLLIN;
        if (has_output(c) && !c->dead) {
            if (now < c->hold_until_ns) { /* wake when the hold ends */
                const int64_t left_ms = (c->hold_until_ns - now) / 1000000LL + 1;
                if (left_ms < wait_ms) {
                    wait_ms = (int)left_ms;
                }
            } else {
                ev = (short)(ev | POLLOUT);
            }
        }
        if (c->dead) {
            wait_ms = 0;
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
    if (r > 0) {
        for (nfds_t k = 1; k < np; k++) {
            if ((pfd[k].revents & (POLLIN | POLLHUP | POLLERR)) != 0) {
                read_client(x, who[k]);
            }
        }
        if ((pfd[0].revents & POLLIN) != 0) {
            accept_clients(x);
        }
    }
    now = mono_ns();
    for (int i = 0; i < MAX_CLIENTS; i++) {
        client_t *c = &x->cl[i];
        flush_client(c, now);
        if (c->fd >= 0 && c->dead) {
            drop_client(x, c, true);
        }
    }
    return x->arrived;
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
    free(x);
}

static const sil_bus_ops_t scd_ops = {scd_send, scd_pump, scd_port, scd_close};

int sil_bus_socketcand_open(sil_bus_t *bus, unsigned port, const sil_bus_ops_t **ops, void **vctx,
                            char *err, size_t err_len)
{
    scd_ctx_t *x = calloc(1, sizeof *x);
    if (x == NULL) {
        (void)snprintf(err, err_len, "socketcand: out of memory");
        return -1;
    }
    x->bus = bus;
    for (int i = 0; i < MAX_CLIENTS; i++) {
        x->cl[i].fd = -1;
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
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (bind(x->lfd, (struct sockaddr *)&a, sizeof a) < 0) {
        const int e = errno;
        (void)snprintf(err, err_len, "socketcand: cannot listen on 127.0.0.1:%u: %s%s", port, strerror(e),
                       e == EADDRINUSE ? " (pick another port, or 0 for any free one)" : "");
        scd_close(x);
        return -1;
    }
    if (listen(x->lfd, MAX_CLIENTS) < 0) {
        (void)snprintf(err, err_len, "socketcand: listen on 127.0.0.1:%u failed: %s", port, strerror(errno));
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
    *ops = &scd_ops;
    *vctx = x;
    return 0;
}
