/*
 * sil_bus_socketcan.c - the socketcan:IFACE backend: one raw CAN socket
 * (PF_CAN, SOCK_RAW, CAN_RAW) bound to IFACE, written from the Linux
 * SocketCAN documentation (Documentation/networking/can.rst) and the uapi
 * headers linux/can.h, linux/can/raw.h, linux/can/error.h.
 *
 * Socket set-up, and why:
 *   - non-blocking: the drive never waits for the bus;
 *   - CAN_RAW_RECV_OWN_MSGS off: our own frames are not read back (the core
 *     already logged and delivered them), while local loopback stays on so
 *     other sockets on this host (candump, python-can) do see them;
 *   - CAN_RAW_ERR_FILTER = CAN_ERR_MASK: all error classes arrive as error
 *     frames (counted, logged, the first few told on stderr);
 *   - SO_RXQ_OVFL: each received frame carries the socket's cumulative drop
 *     counter as ancillary data (so recvmsg, not read); its increase is
 *     added to socket_drops;
 *   - SO_RCVBUF 1 MiB (SO_RCVBUFFORCE first, which works as root and lifts
 *     the rmem_max cap), so a burst survives a slow pump.
 */
#define _GNU_SOURCE
#include "sil_bus.h"

#include <errno.h>
#include <net/if.h>
#include <poll.h>
#include <stdbool.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/ioctl.h>
#include <sys/socket.h>
#include <sys/uio.h>
#include <unistd.h>

#include <linux/can.h>
#include <linux/can/error.h>
#include <linux/can/raw.h>

/* Receive buffer asked for, bytes. */
#define RCVBUF_BYTES (1 << 20)
/* Most frames read in one pump (so one pump call is bounded in time): a
 * 1 Mbit/s bus carries at most ~18 500 frames/s, so at one pump per
 * millisecond this keeps up with any real bus with room to spare. */
#define PUMP_MAX_FRAMES 4096
/* Error frames told on stderr before we only count them. */
#define ERR_FRAMES_TOLD 10u

typedef struct {
    sil_bus_t *bus;          /* the core */
    int fd;                  /* raw CAN socket */
    uint32_t drops_seen;     /* last SO_RXQ_OVFL value, frames */
    uint64_t err_told;       /* error frames written to stderr */
    bool down_told;          /* "interface down" said on stderr */
    char iface[IFNAMSIZ];    /* bound interface */
} sc_ctx_t;

static void sc_close(void *vctx)
{
    sc_ctx_t *c = vctx;
    if (c == NULL) {
        return;
    }
    if (c->fd >= 0) {
        (void)close(c->fd);
    }
    free(c);
}

static void tell_io_error(sc_ctx_t *c, const char *what, int e)
{
    if (!c->down_told) {
        fprintf(stderr, "sil_bus: %s on CAN interface '%s' failed: %s%s\n", what, c->iface, strerror(e),
                e == ENETDOWN ? " (sudo ip link set up the interface)" : "");
        c->down_told = true;
    }
}

/* epac frame -> struct can_frame (the core has validated f). */
static void to_can_frame(const epac_can_frame_t *f, struct can_frame *cf)
{
    memset(cf, 0, sizeof *cf);
    canid_t id;
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        id = (f->id & CAN_ERR_MASK) | CAN_ERR_FLAG;
    } else if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
        id = (f->id & CAN_EFF_MASK) | CAN_EFF_FLAG;
    } else {
        id = f->id & CAN_SFF_MASK;
    }
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
        id |= CAN_RTR_FLAG;
    }
    cf->can_id = id;
    cf->can_dlc = f->dlc;
    memcpy(cf->data, f->data, f->dlc);
}

/* struct can_frame -> epac frame. */
static void from_can_frame(const struct can_frame *cf, epac_can_frame_t *f)
{
    memset(f, 0, sizeof *f);
    if ((cf->can_id & CAN_ERR_FLAG) != 0u) {
        f->flags = EPAC_CAN_FLAG_ERR;
        f->id = cf->can_id & CAN_ERR_MASK;
    } else if ((cf->can_id & CAN_EFF_FLAG) != 0u) {
        f->flags = EPAC_CAN_FLAG_EXT;
        f->id = cf->can_id & CAN_EFF_MASK;
    } else {
        f->id = cf->can_id & CAN_SFF_MASK;
    }
    if ((cf->can_id & CAN_RTR_FLAG) != 0u && (f->flags & EPAC_CAN_FLAG_ERR) == 0u) {
        f->flags |= EPAC_CAN_FLAG_RTR;
    }
    f->dlc = cf->can_dlc > CAN_MAX_DLEN ? (uint8_t)CAN_MAX_DLEN : cf->can_dlc;
    if ((f->flags & EPAC_CAN_FLAG_RTR) == 0u) {
        memcpy(f->data, cf->data, f->dlc);
    }
}

static int sc_send(void *vctx, const epac_can_frame_t *f)
{
    sc_ctx_t *c = vctx;
    struct can_frame cf;
    to_can_frame(f, &cf);
    for (;;) {
        const ssize_t n = send(c->fd, &cf, sizeof cf, MSG_DONTWAIT);
        if (n == (ssize_t)sizeof cf) {
            return 0;
        }
        if (n < 0 && errno == EINTR) {
            continue;
        }
        if (n < 0 && errno != EAGAIN && errno != EWOULDBLOCK && errno != ENOBUFS) {
            tell_io_error(c, "send", errno);
        }
        return -1; /* queue full (EAGAIN/ENOBUFS) or down: dropped */
    }
}

/* Read one frame with its ancillary data.  1 frame, 0 none, -1 error. */
static int read_one(sc_ctx_t *c, epac_can_frame_t *f)
{
    struct can_frame cf;
    struct iovec iov = {.iov_base = &cf, .iov_len = sizeof cf};
    union {
        char buf[CMSG_SPACE(sizeof(uint32_t))];
        struct cmsghdr align;
    } ctrl;
    struct msghdr msg;
    memset(&msg, 0, sizeof msg);
    msg.msg_iov = &iov;
    msg.msg_iovlen = 1;
    msg.msg_control = ctrl.buf;
    msg.msg_controllen = sizeof ctrl.buf;
    ssize_t n;
    do {
        n = recvmsg(c->fd, &msg, MSG_DONTWAIT);
    } while (n < 0 && errno == EINTR);
    if (n < 0) {
        if (errno == EAGAIN || errno == EWOULDBLOCK) {
            return 0;
        }
        tell_io_error(c, "recvmsg", errno);
        return -1;
    }
    for (struct cmsghdr *cm = CMSG_FIRSTHDR(&msg); cm != NULL; cm = CMSG_NXTHDR(&msg, cm)) {
        if (cm->cmsg_level == SOL_SOCKET && cm->cmsg_type == SO_RXQ_OVFL &&
            cm->cmsg_len >= CMSG_LEN(sizeof(uint32_t))) {
            uint32_t drops;
            memcpy(&drops, CMSG_DATA(cm), sizeof drops);
            /* cumulative since the socket was made; modulo 2^32 */
            sil_bus_counters(c->bus)->socket_drops += (uint32_t)(drops - c->drops_seen);
            c->drops_seen = drops;
        }
    }
    if (n != (ssize_t)CAN_MTU || (msg.msg_flags & MSG_TRUNC) != 0) {
        return 2; /* not a classic CAN frame (we never enable CAN FD): skip */
    }
    from_can_frame(&cf, f);
    return 1;
}

static void tell_error_frame(sc_ctx_t *c, const epac_can_frame_t *f)
{
    if (c->err_told < ERR_FRAMES_TOLD) {
        fprintf(stderr, "sil_bus: error frame on '%s': class 0x%08X data", c->iface, (unsigned)f->id);
        for (unsigned i = 0; i < f->dlc; i++) {
            fprintf(stderr, " %02X", f->data[i]);
        }
        fprintf(stderr, "%s\n", c->err_told + 1u == ERR_FRAMES_TOLD ? " (further ones only counted)" : "");
    }
    c->err_told++;
}

static int sc_pump(void *vctx, int timeout_ms)
{
    sc_ctx_t *c = vctx;
    if (timeout_ms > 0) {
        struct pollfd p = {.fd = c->fd, .events = POLLIN, .revents = 0};
        const int r = poll(&p, 1, timeout_ms);
        if (r < 0 && errno != EINTR) {
            tell_io_error(c, "poll", errno);
            return -1;
        }
        if (r <= 0) {
            return 0;
        }
    }
    int got = 0;
    for (int i = 0; i < PUMP_MAX_FRAMES; i++) {
        epac_can_frame_t f;
        const int r = read_one(c, &f);
        if (r == 0) {
            break;
        }
        if (r < 0) {
            return got > 0 ? got : -1;
        }
        if (r == 1) {
            if ((f.flags & EPAC_CAN_FLAG_ERR) != 0u) {
                tell_error_frame(c, &f);
            }
            sil_bus_from_outside(c->bus, &f);
            got++;
        }
    }
    return got;
}

static unsigned sc_port(const void *vctx)
{
    (void)vctx;
    return 0u;
}

static const sil_bus_ops_t sc_ops = {sc_send, sc_pump, NULL, NULL, sc_port, sc_close};

static void errf(char *err, size_t err_len, const char *fmt, const char *a, const char *b)
{
    if (err != NULL && err_len > 0u) {
        (void)snprintf(err, err_len, fmt, a, b);
    }
}

static int set_int_opt(int fd, int level, int name, int value)
{
    return setsockopt(fd, level, name, &value, sizeof value);
}

int sil_bus_socketcan_open(sil_bus_t *bus, const char *iface, const sil_bus_ops_t **ops, void **vctx,
                           char *err, size_t err_len)
{
    sc_ctx_t *c = calloc(1, sizeof *c);
    if (c == NULL) {
        errf(err, err_len, "socketcan:%s: %s", iface, "out of memory");
        return -1;
    }
    c->bus = bus;
    c->fd = -1;
    (void)snprintf(c->iface, sizeof c->iface, "%s", iface);

    c->fd = socket(PF_CAN, SOCK_RAW | SOCK_NONBLOCK | SOCK_CLOEXEC, CAN_RAW);
    if (c->fd < 0) {
        const int e = errno;
        if (e == EAFNOSUPPORT || e == EPROTONOSUPPORT || e == ESOCKTNOSUPPORT) {
            errf(err, err_len,
                 "this kernel has no SocketCAN (AF_CAN): socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: %s "
                 "(try sudo modprobe can-raw); use socketcand:PORT or tools/vcan-vm%s",
                 strerror(e), "");
        } else {
            errf(err, err_len, "socketcan: socket(PF_CAN, SOCK_RAW, CAN_RAW) failed: %s%s", strerror(e), "");
        }
        sc_close(c);
        return -1;
    }

    struct ifreq ifr;
    memset(&ifr, 0, sizeof ifr);
    (void)snprintf(ifr.ifr_name, sizeof ifr.ifr_name, "%s", iface);
    if (ioctl(c->fd, SIOCGIFINDEX, &ifr) < 0) {
        char msg[320];
        if (errno == ENODEV) {
            (void)snprintf(msg, sizeof msg,
                           "no CAN interface '%s': sudo modprobe vcan && sudo ip link add dev %s type vcan && "
                           "sudo ip link set up %s",
                           iface, iface, iface);
        } else {
            (void)snprintf(msg, sizeof msg, "socketcan: cannot look up interface '%s': %s", iface, strerror(errno));
        }
        errf(err, err_len, "%s%s", msg, "");
        sc_close(c);
        return -1;
    }
    const int ifindex = ifr.ifr_ifindex;

    if (ioctl(c->fd, SIOCGIFFLAGS, &ifr) == 0 && (ifr.ifr_flags & IFF_UP) == 0) {
        char msg[200];
        (void)snprintf(msg, sizeof msg, "CAN interface '%s' is down: sudo ip link set up %s", iface, iface);
        errf(err, err_len, "%s%s", msg, "");
        sc_close(c);
        return -1;
    }

    const can_err_mask_t err_mask = CAN_ERR_MASK;
    if (set_int_opt(c->fd, SOL_CAN_RAW, CAN_RAW_RECV_OWN_MSGS, 0) < 0 ||
        setsockopt(c->fd, SOL_CAN_RAW, CAN_RAW_ERR_FILTER, &err_mask, sizeof err_mask) < 0 ||
        set_int_opt(c->fd, SOL_SOCKET, SO_RXQ_OVFL, 1) < 0) {
        errf(err, err_len, "socketcan:%s: setsockopt failed: %s", iface, strerror(errno));
        sc_close(c);
        return -1;
    }
    if (set_int_opt(c->fd, SOL_SOCKET, SO_RCVBUFFORCE, RCVBUF_BYTES) < 0 &&
        set_int_opt(c->fd, SOL_SOCKET, SO_RCVBUF, RCVBUF_BYTES) < 0) {
        fprintf(stderr, "sil_bus: socketcan:%s: could not enlarge the receive buffer: %s\n", iface,
                strerror(errno));
    }

    struct sockaddr_can addr;
    memset(&addr, 0, sizeof addr);
    addr.can_family = AF_CAN;
    addr.can_ifindex = ifindex;
    if (bind(c->fd, (struct sockaddr *)&addr, sizeof addr) < 0) {
        char msg[200];
        if (errno == ENODEV) {
            (void)snprintf(msg, sizeof msg, "'%s' is not a CAN interface", iface);
        } else {
            (void)snprintf(msg, sizeof msg, "socketcan: bind to '%s' failed: %s", iface, strerror(errno));
        }
        errf(err, err_len, "%s%s", msg, "");
        sc_close(c);
        return -1;
    }
    *ops = &sc_ops;
    *vctx = c;
    return 0;
}
