/*
 * test_bus.c - the simulated drive bus (sil/sil_bus.h): inproc delivery
 * rules (others' frames, not one's own, in order, bounded queues), frame
 * validation, the candump -L log byte for byte, the spec errors, the
 * socketcan backend's clear error on a kernel without SocketCAN (or a real
 * vcan0 round trip where there is one), and the socketcand server spoken
 * to over raw TCP sockets from this test.
 */
#define _GNU_SOURCE
#include <arpa/inet.h>
#include <errno.h>
#include <net/if.h>
#include <netinet/in.h>
#include <poll.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <time.h>
#include <unistd.h>

#include "unity.h"
#include "sil_bus.h"
#include "sil_canlog.h"

#define LOG_PATH "/tmp/epac_test_bus.log"
#define ERR_LEN 512u
#define OVERFLOW_EXTRA 10u
#define ORDER_FRAMES 1000u
#define IO_TIMEOUT_MS 3000
#define PUMP_SLICE_MS 5
#define RX_BUF 8192u
#define SLOW_CLIENT_FRAMES 200000u
#define SLOW_CLIENT_RCVBUF 4096
#define LOG_FLUSH_WAIT_US 1200000u
#define SIM_TIME_S 12.5
#define WALL_SLACK_S 5
#define FRAMES_AFTER_OK 3
#define VCAN_BURST_FRAMES 50000u

void test_inproc_endpoints_see_others_not_own(void);
void test_inproc_order_kept(void);
void test_inproc_queue_overflow_counted(void);
void test_attach_limit(void);
void test_invalid_frames_refused(void);
void test_log_content_exact(void);
void test_log_wall_clock_and_periodic_flush(void);
void test_bad_specs_named(void);
void test_socketcan_clear_error_here(void);
void test_socketcan_vcan0_round_trip(void);
void test_socketcand_port0_and_handshake(void);
void test_socketcand_frames_both_ways(void);
void test_socketcand_two_clients_and_disconnect(void);
void test_socketcand_frame_kinds_text(void);
void test_socketcand_garbage_counted_connection_lives(void);
void test_socketcand_slow_client_never_blocks(void);

static sil_bus_t *bus;
static char err[ERR_LEN];

void setUp(void)
{
    bus = NULL;
    err[0] = '\0';
    (void)remove(LOG_PATH);
}

void tearDown(void)
{
    sil_bus_close(bus);
    bus = NULL;
}

static epac_can_frame_t frame(uint32_t id, uint8_t flags, uint8_t dlc, const uint8_t *data)
{
    epac_can_frame_t f;
    memset(&f, 0, sizeof f);
    f.id = id;
    f.flags = flags;
    f.dlc = dlc;
    if (data != NULL) {
        memcpy(f.data, data, dlc);
    }
    return f;
}

static void open_bus(const char *spec, const char *log)
{
    const int rc = sil_bus_open(&bus, spec, log, err, sizeof err);
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, rc, err);
    TEST_ASSERT_NOT_NULL(bus);
}

/* Whole file as a NUL-terminated string (static storage). */
static const char *slurp(const char *path)
{
    static char text[1u << 20];
    text[0] = '\0';
    FILE *fp = fopen(path, "r");
    if (fp == NULL) {
        return text;
    }
    const size_t n = fread(text, 1, sizeof text - 1u, fp);
    text[n] = '\0';
    (void)fclose(fp);
    return text;
}

static size_t count_lines(const char *s)
{
    size_t n = 0;
    for (; *s != '\0'; s++) {
        n += *s == '\n';
    }
    return n;
}

/* ---- inproc ------------------------------------------------------------------- */

void test_inproc_endpoints_see_others_not_own(void)
{
    open_bus("inproc", NULL);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(bus);
    const int c = sil_bus_attach(bus);
    TEST_ASSERT_EQUAL_INT(0, a);
    TEST_ASSERT_EQUAL_INT(1, b);
    TEST_ASSERT_EQUAL_INT(2, c);
    const uint8_t da[2] = {0x11, 0x22};
    const uint8_t db[1] = {0x33};
    const epac_can_frame_t fa = frame(0x21, 0, 2, da);
    const epac_can_frame_t fb = frame(0x22, 0, 1, db);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &fa));
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, b, &fb));
    TEST_ASSERT_EQUAL_INT(0, sil_bus_pump(bus, 0));

    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, a, &got));
    TEST_ASSERT_EQUAL_MEMORY(&fb, &got, sizeof got);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, a, &got));

    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, b, &got));
    TEST_ASSERT_EQUAL_MEMORY(&fa, &got, sizeof got);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, b, &got));

    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, c, &got));
    TEST_ASSERT_EQUAL_MEMORY(&fa, &got, sizeof got);
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, c, &got));
    TEST_ASSERT_EQUAL_MEMORY(&fb, &got, sizeof got);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, c, &got));

    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(2u, st.tx_frames);
    TEST_ASSERT_EQUAL_UINT64(0u, st.rx_frames);
    TEST_ASSERT_EQUAL_UINT64(0u, st.rx_queue_drops);
    TEST_ASSERT_EQUAL_UINT32(0u, sil_bus_port(bus));
}

void test_inproc_order_kept(void)
{
    open_bus("inproc", NULL);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(bus);
    for (uint32_t i = 0; i < ORDER_FRAMES; i++) {
        const uint8_t d[4] = {(uint8_t)i, (uint8_t)(i >> 8), 0, 0};
        const epac_can_frame_t f = frame(i & SIL_CAN_SFF_MAX, 0, 4, d);
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f));
    }
    for (uint32_t i = 0; i < ORDER_FRAMES; i++) {
        epac_can_frame_t got;
        TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, b, &got));
        TEST_ASSERT_EQUAL_UINT32(i & SIL_CAN_SFF_MAX, got.id);
        TEST_ASSERT_EQUAL_UINT32(i, (uint32_t)got.data[0] | ((uint32_t)got.data[1] << 8));
    }
    epac_can_frame_t none;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, b, &none));
}

/* A full queue drops the NEW frame (the queued ones stay, in order). */
void test_inproc_queue_overflow_counted(void)
{
    open_bus("inproc", NULL);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(bus);
    const uint32_t total = SIL_BUS_QUEUE_FRAMES + OVERFLOW_EXTRA;
    for (uint32_t i = 0; i < total; i++) {
        const uint8_t d[2] = {(uint8_t)i, (uint8_t)(i >> 8)};
        const epac_can_frame_t f = frame(0x100, 0, 2, d);
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f)); /* the send itself never fails */
    }
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(OVERFLOW_EXTRA, st.rx_queue_drops);
    TEST_ASSERT_EQUAL_UINT64(total, st.tx_frames);
    for (uint32_t i = 0; i < SIL_BUS_QUEUE_FRAMES; i++) {
        epac_can_frame_t got;
        TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, b, &got));
        TEST_ASSERT_EQUAL_UINT32(i, (uint32_t)got.data[0] | ((uint32_t)got.data[1] << 8));
    }
    epac_can_frame_t none;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, b, &none));
}

void test_attach_limit(void)
{
    open_bus("inproc", NULL);
    for (int i = 0; i < SIL_BUS_MAX_ENDPOINTS; i++) {
        TEST_ASSERT_EQUAL_INT(i, sil_bus_attach(bus));
    }
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_attach(bus));
}

void test_invalid_frames_refused(void)
{
    open_bus("inproc", LOG_PATH);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(bus);
    const epac_can_frame_t bad[] = {
        frame(0x123, 0, 9, NULL),                               /* dlc > 8 */
        frame(0x800, 0, 0, NULL),                               /* standard id > 0x7FF */
        frame(0x20000000u, EPAC_CAN_FLAG_EXT, 0, NULL),         /* extended id > 29 bits */
        frame(0x20000000u, EPAC_CAN_FLAG_ERR, 8, NULL),         /* error class > 29 bits */
        frame(0x123, 0x80u, 0, NULL),                           /* unknown flag */
    };
    const size_t n_bad = sizeof bad / sizeof bad[0];
    for (size_t i = 0; i < n_bad; i++) {
        TEST_ASSERT_EQUAL_INT(-1, sil_bus_send(bus, a, &bad[i]));
    }
    const epac_can_frame_t ok = frame(0x7FF, 0, 0, NULL);
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_send(bus, 7, &ok));  /* unknown endpoint */
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_send(bus, -1, &ok));
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_send(bus, a, NULL));
    const epac_can_frame_t ext_max = frame(SIL_CAN_EFF_MAX, EPAC_CAN_FLAG_EXT, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &ok));
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &ext_max));

    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(n_bad + 3u, st.tx_errors);
    TEST_ASSERT_EQUAL_UINT64(2u, st.tx_frames);
    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, b, &got));
    TEST_ASSERT_EQUAL_UINT32(0x7FFu, got.id);
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, b, &got));
    TEST_ASSERT_EQUAL_UINT32(SIL_CAN_EFF_MAX, got.id);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, b, &got));
    sil_bus_close(bus);
    bus = NULL;
    TEST_ASSERT_EQUAL_UINT32(2u, (uint32_t)count_lines(slurp(LOG_PATH)));
}

/* Every kind of frame, simulated clock, byte for byte as candump -L writes
 * it; bytes past dlc in the caller's frame do not leak into the log or the
 * receiver. */
void test_log_content_exact(void)
{
    open_bus("inproc", LOG_PATH);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(bus);
    const uint8_t d8[8] = {0xDE, 0xAD, 0xBE, 0xEF, 0x01, 0x23, 0x45, 0x67};
    const uint8_t err_data[8] = {0x00, 0x04, 0x00, 0x00, 0x00, 0x00, 0x00, 0x00};
    epac_can_frame_t dirty = frame(0x021, 0, 2, d8);
    dirty.data[5] = 0x99; /* past dlc */

    sil_bus_set_clock(bus, 0.0);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &dirty));
    sil_bus_set_clock(bus, 0.001);
    const epac_can_frame_t f_ext = frame(0x1ABCDEF0u, EPAC_CAN_FLAG_EXT, 8, d8);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, b, &f_ext));
    sil_bus_set_clock(bus, 1.5);
    const epac_can_frame_t f_empty = frame(0x026, 0, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f_empty));
    const epac_can_frame_t f_rtr0 = frame(0x123, EPAC_CAN_FLAG_RTR, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f_rtr0));
    const epac_can_frame_t f_rtr4 = frame(0x123, EPAC_CAN_FLAG_RTR, 4, d8);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f_rtr4));
    sil_bus_set_clock(bus, 1700000000.123456);
    const epac_can_frame_t f_err = frame(0x004, EPAC_CAN_FLAG_ERR, 8, err_data);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f_err));

    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, b, &got));
    TEST_ASSERT_EQUAL_HEX8_ARRAY(d8, got.data, 2);
    TEST_ASSERT_EQUAL_INT(0, got.data[5]);

    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(1u, st.error_frames);
    sil_bus_close(bus);
    bus = NULL;
    TEST_ASSERT_EQUAL_STRING("(0000000000.000000) inproc0 021#DEAD\n"
                             "(0000000000.001000) inproc0 1ABCDEF0#DEADBEEF01234567\n"
                             "(0000000001.500000) inproc0 026#\n"
                             "(0000000001.500000) inproc0 123#R\n"
                             "(0000000001.500000) inproc0 123#R4\n"
                             "(1700000000.123456) inproc0 20000004#0004000000000000\n",
                             slurp(LOG_PATH));
}

/* Without sil_bus_set_clock the wall clock stamps the log; the log reaches
 * the file within about a second, before close. */
void test_log_wall_clock_and_periodic_flush(void)
{
    open_bus("inproc", LOG_PATH);
    const int a = sil_bus_attach(bus);
    const epac_can_frame_t f = frame(0x22, 0, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f));
    TEST_ASSERT_EQUAL_STRING("", slurp(LOG_PATH)); /* buffered */
    const struct timespec wait = {LOG_FLUSH_WAIT_US / 1000000u, (LOG_FLUSH_WAIT_US % 1000000u) * 1000L};
    (void)nanosleep(&wait, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_pump(bus, 0));
    const char *text = slurp(LOG_PATH);
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)count_lines(text));
    const long long stamp = atoll(text + 1);
    const long long now = (long long)time(NULL);
    TEST_ASSERT_TRUE(stamp > now - WALL_SLACK_S && stamp <= now);
    TEST_ASSERT_TRUE(strstr(text, ") inproc0 022#\n") != NULL);
}

void test_bad_specs_named(void)
{
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_open(&bus, "bogus", NULL, err, sizeof err));
    TEST_ASSERT_TRUE(bus == NULL);
    TEST_ASSERT_TRUE_MESSAGE(strstr(err, "'bogus'") != NULL, err);
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_open(&bus, "socketcand:99999", NULL, err, sizeof err));
    TEST_ASSERT_TRUE_MESSAGE(strstr(err, "'99999'") != NULL, err);
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_open(&bus, "socketcand:12ab", NULL, err, sizeof err));
    TEST_ASSERT_TRUE_MESSAGE(strstr(err, "'12ab'") != NULL, err);
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_open(&bus, "socketcan:", NULL, err, sizeof err));
    TEST_ASSERT_TRUE_MESSAGE(strstr(err, "interface name") != NULL, err);
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_open(&bus, "inproc", "/nonexistent-dir/bus.log", err, sizeof err));
    TEST_ASSERT_TRUE_MESSAGE(strstr(err, "/nonexistent-dir/bus.log") != NULL, err);
    TEST_ASSERT_TRUE(bus == NULL);
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_open(&bus, "bogus", NULL, NULL, 0)); /* no message buffer: fine */
}

/* ---- socketcan ------------------------------------------------------------------ */

/* 1: the kernel has AF_CAN; 0: it does not. */
static int kernel_has_af_can(void)
{
    const int fd = socket(PF_CAN, SOCK_RAW, 1 /* CAN_RAW */);
    if (fd < 0) {
        return 0;
    }
    (void)close(fd);
    return 1;
}

void test_socketcan_clear_error_here(void)
{
    const int rc = sil_bus_open(&bus, "socketcan:vcan0", NULL, err, sizeof err);
    if (kernel_has_af_can() == 0) {
        TEST_ASSERT_EQUAL_INT(-1, rc);
        TEST_ASSERT_TRUE_MESSAGE(strstr(err, "this kernel has no SocketCAN (AF_CAN)") != NULL, err);
        TEST_ASSERT_TRUE_MESSAGE(strstr(err, "socketcand:PORT") != NULL, err);
        TEST_ASSERT_TRUE_MESSAGE(strstr(err, "tools/vcan-vm") != NULL, err);
        return;
    }
    if (if_nametoindex("vcan0") == 0u) {
        TEST_ASSERT_EQUAL_INT(-1, rc);
        TEST_ASSERT_EQUAL_STRING("no CAN interface 'vcan0': sudo modprobe vcan && sudo ip link add dev vcan0 "
                                 "type vcan && sudo ip link set up vcan0",
                                 err);
        return;
    }
    TEST_IGNORE_MESSAGE("this kernel has AF_CAN and vcan0: see test_socketcan_vcan0_round_trip");
}

/* Two buses on vcan0 are two sockets: each sees the other's frames, not its
 * own; both logs hold each frame once. */
void test_socketcan_vcan0_round_trip(void)
{
    if (kernel_has_af_can() == 0 || if_nametoindex("vcan0") == 0u) {
        TEST_IGNORE_MESSAGE("no AF_CAN or no vcan0 here (run inside tools/vcan-vm)");
    }
    sil_bus_t *other = NULL;
    open_bus("socketcan:vcan0", LOG_PATH);
    TEST_ASSERT_EQUAL_INT_MESSAGE(0, sil_bus_open(&other, "socketcan:vcan0", NULL, err, sizeof err), err);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(other);
    const uint8_t d[3] = {1, 2, 3};
    const epac_can_frame_t f = frame(0x21, 0, 3, d);
    const epac_can_frame_t g = frame(0x1234567u, EPAC_CAN_FLAG_EXT, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f));
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(other, b, &g));
    epac_can_frame_t got;
    int have_b = 0;
    int have_a = 0;
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && (have_a == 0 || have_b == 0); i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        (void)sil_bus_pump(other, PUMP_SLICE_MS);
        if (have_b == 0 && sil_bus_recv(other, b, &got) == 1) {
            TEST_ASSERT_EQUAL_MEMORY(&f, &got, sizeof got);
            have_b = 1;
        }
        if (have_a == 0 && sil_bus_recv(bus, a, &got) == 1) {
            TEST_ASSERT_EQUAL_MEMORY(&g, &got, sizeof got);
            have_a = 1;
        }
    }
    TEST_ASSERT_TRUE(have_a == 1 && have_b == 1);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, a, &got)); /* not its own */

    /* an error frame put on vcan0 by the other side arrives as one */
    const uint8_t ed[8] = {0, 4, 0, 0, 0, 0, 0, 0};
    const epac_can_frame_t e = frame(0x004, EPAC_CAN_FLAG_ERR, 8, ed);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(other, b, &e));
    int have_e = 0;
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && have_e == 0; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        have_e = sil_bus_recv(bus, a, &got);
    }
    TEST_ASSERT_EQUAL_INT(1, have_e);
    TEST_ASSERT_EQUAL_MEMORY(&e, &got, sizeof got);

    /* a burst far beyond the receive buffer while we do not pump: every
     * frame is either received or counted as a socket drop */
    uint64_t sent = 0;
    for (uint32_t i = 0; i < VCAN_BURST_FRAMES; i++) {
        const uint8_t d8[8] = {(uint8_t)i, (uint8_t)(i >> 8), (uint8_t)(i >> 16), 0, 0, 0, 0, 0};
        const epac_can_frame_t g8 = frame(0x100, 0, 8, d8);
        sent += sil_bus_send(other, b, &g8) == 0;
    }
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    const uint64_t rx0 = st.rx_frames;
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS; i++) {
        if (sil_bus_pump(bus, PUMP_SLICE_MS) == 0) {
            break;
        }
        while (sil_bus_recv(bus, a, &got) == 1) {
        }
    }
    /* the kernel reports drops with the next frame queued after them */
    const epac_can_frame_t marker = frame(0x101, 0, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(other, b, &marker));
    sent++;
    int have_m = 0;
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && have_m == 0; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        while (sil_bus_recv(bus, a, &got) == 1) {
            have_m |= got.id == marker.id;
        }
    }
    TEST_ASSERT_EQUAL_INT(1, have_m);
    sil_bus_stats(bus, &st);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)sent);
    TEST_ASSERT_EQUAL_UINT64(sent, st.rx_frames - rx0 + st.socket_drops);
    TEST_ASSERT_EQUAL_UINT64(1u, st.error_frames);
    char note[160];
    (void)snprintf(note, sizeof note, "vcan0 burst: %llu sent, %llu received, %llu socket drops",
                   (unsigned long long)sent, (unsigned long long)(st.rx_frames - rx0),
                   (unsigned long long)st.socket_drops);
    TEST_MESSAGE(note);
    sil_bus_close(other);
    sil_bus_close(bus);
    bus = NULL;
    const char *text = slurp(LOG_PATH);
    TEST_ASSERT_EQUAL_UINT32((uint32_t)(3u + st.rx_frames - rx0), (uint32_t)count_lines(text));
    TEST_ASSERT_TRUE(strstr(text, " vcan0 021#010203\n") != NULL);
    TEST_ASSERT_TRUE(strstr(text, " vcan0 01234567#\n") != NULL);
    TEST_ASSERT_TRUE(strstr(text, " vcan0 20000004#0004000000000000\n") != NULL);
}

/* ---- socketcand over raw TCP -------------------------------------------------- */

typedef struct {
    int fd;             /* TCP socket to the bus */
    char buf[RX_BUF];   /* bytes received, NUL-terminated */
    size_t len;         /* bytes in buf */
} tcp_client_t;

static int connect_to(unsigned port, int rcvbuf)
{
    const int fd = socket(AF_INET, SOCK_STREAM | SOCK_NONBLOCK, 0);
    if (fd < 0) {
        return -1;
    }
    if (rcvbuf > 0) {
        (void)setsockopt(fd, SOL_SOCKET, SO_RCVBUF, &rcvbuf, sizeof rcvbuf);
    }
    struct sockaddr_in a;
    memset(&a, 0, sizeof a);
    a.sin_family = AF_INET;
    a.sin_port = htons((uint16_t)port);
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (connect(fd, (struct sockaddr *)&a, sizeof a) < 0 && errno != EINPROGRESS) {
        (void)close(fd);
        return -1;
    }
    return fd;
}

static size_t count_char(const char *s, char ch)
{
    size_t n = 0;
    for (; *s != '\0'; s++) {
        n += *s == ch;
    }
    return n;
}

/* Pump the bus and read until the client holds `msgs` complete messages
 * (counted by '>') or the time runs out.  Returns the messages held. */
static size_t pump_and_read(tcp_client_t *c, size_t msgs)
{
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && count_char(c->buf, '>') < msgs; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        const ssize_t n = recv(c->fd, c->buf + c->len, RX_BUF - 1u - c->len, MSG_DONTWAIT);
        if (n > 0) {
            c->len += (size_t)n;
            c->buf[c->len] = '\0';
        }
    }
    return count_char(c->buf, '>');
}

/* Pump a little while so nothing more is expected; returns bytes now held. */
static size_t pump_idle(tcp_client_t *c, int ms)
{
    for (int i = 0; i < ms / PUMP_SLICE_MS; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        if (c != NULL) {
            const ssize_t n = recv(c->fd, c->buf + c->len, RX_BUF - 1u - c->len, MSG_DONTWAIT);
            if (n > 0) {
                c->len += (size_t)n;
                c->buf[c->len] = '\0';
            }
        }
    }
    return c != NULL ? c->len : 0u;
}

static void clear(tcp_client_t *c)
{
    c->len = 0u;
    c->buf[0] = '\0';
}

static void say(tcp_client_t *c, const char *text)
{
    const size_t n = strlen(text);
    TEST_ASSERT_EQUAL_INT((int)n, (int)send(c->fd, text, n, MSG_NOSIGNAL));
}

/* Connect, and take the client through hi / open / rawmode. */
static void handshake(tcp_client_t *c, int rcvbuf)
{
    memset(c, 0, sizeof *c);
    c->fd = connect_to(sil_bus_port(bus), rcvbuf);
    TEST_ASSERT_TRUE(c->fd >= 0);
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(c, 1));
    TEST_ASSERT_EQUAL_STRING("< hi >", c->buf);
    clear(c);
    say(c, "< open can0 >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(c, 1));
    TEST_ASSERT_EQUAL_STRING("< ok >", c->buf);
    clear(c);
    say(c, "< rawmode >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(c, 1));
    TEST_ASSERT_EQUAL_STRING("< ok >", c->buf); /* alone, as python-can needs */
    clear(c);
}

void test_socketcand_port0_and_handshake(void)
{
    open_bus("socketcand:0", NULL);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)sil_bus_port(bus));
    const int ep = sil_bus_attach(bus);
    tcp_client_t c;
    memset(&c, 0, sizeof c);
    c.fd = connect_to(sil_bus_port(bus), 0);
    TEST_ASSERT_TRUE(c.fd >= 0);
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c, 1));
    TEST_ASSERT_EQUAL_STRING("< hi >", c.buf);
    clear(&c);
    say(&c, "< echo >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c, 1));
    TEST_ASSERT_EQUAL_STRING("< echo >", c.buf);
    clear(&c);
    say(&c, "< open can0 >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c, 1));
    TEST_ASSERT_EQUAL_STRING("< ok >", c.buf);
    clear(&c);
    /* not in raw mode yet: frames on the bus do not reach the client */
    const epac_can_frame_t f = frame(0x28, 0, 0, NULL);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &f));
    say(&c, "< rawmode >");
    /* the server answers, then the drive sends at once, before the client
     * reads: the "< ok >" must still arrive alone in the first read */
    struct pollfd p = {.fd = c.fd, .events = POLLIN, .revents = 0};
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && p.revents == 0; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        (void)poll(&p, 1, 0);
    }
    for (int i = 0; i < FRAMES_AFTER_OK; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &f));
        (void)sil_bus_pump(bus, 0);
    }
    const ssize_t n = recv(c.fd, c.buf, RX_BUF - 1u, 0);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)n);
    c.buf[n] = '\0';
    TEST_ASSERT_EQUAL_STRING("< ok >", c.buf);
    clear(&c);
    /* the frames sent after rawmode arrive, held but not lost; not the one before */
    TEST_ASSERT_EQUAL_UINT32(FRAMES_AFTER_OK, (uint32_t)pump_and_read(&c, FRAMES_AFTER_OK));
    TEST_ASSERT_TRUE_MESSAGE(strncmp(c.buf, "< frame 028 ", 12) == 0, c.buf);
    TEST_ASSERT_EQUAL_UINT32(FRAMES_AFTER_OK, (uint32_t)count_char(c.buf, '>'));
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(1u, st.clients_connected);
    TEST_ASSERT_EQUAL_UINT64(1u, st.clients_active);
    TEST_ASSERT_EQUAL_UINT64(0u, st.bad_client_lines);
    (void)close(c.fd);
}

void test_socketcand_frames_both_ways(void)
{
    open_bus("socketcand:0", LOG_PATH);
    sil_bus_set_clock(bus, SIM_TIME_S);
    const int ep = sil_bus_attach(bus);
    tcp_client_t c;
    handshake(&c, 0);

    const uint8_t d[4] = {0xDE, 0xAD, 0xBE, 0xEF};
    const epac_can_frame_t f = frame(0x123, 0, 4, d);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &f));
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c, 1));
    TEST_ASSERT_EQUAL_STRING("< frame 123 12.500000 DEADBEEF >", c.buf);
    clear(&c);

    /* as python-can writes it: lower-case, unpadded bytes; and a pipelined pair */
    say(&c, "< send 321 3 de ad 5 >< send 1ABCDEF0 0  >\n");
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS; i++) {
        if (sil_bus_pump(bus, PUMP_SLICE_MS) > 0) {
            break;
        }
    }
    (void)pump_idle(NULL, 20);
    epac_can_frame_t got;
    const uint8_t want[3] = {0xDE, 0xAD, 0x05};
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, ep, &got));
    TEST_ASSERT_EQUAL_UINT32(0x321u, got.id);
    TEST_ASSERT_EQUAL_INT(0, got.flags);
    TEST_ASSERT_EQUAL_INT(3, got.dlc);
    TEST_ASSERT_EQUAL_HEX8_ARRAY(want, got.data, 3);
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, ep, &got));
    TEST_ASSERT_EQUAL_UINT32(0x1ABCDEF0u, got.id);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_FLAG_EXT, got.flags);
    TEST_ASSERT_EQUAL_INT(0, got.dlc);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, ep, &got));
    /* its own frames do not come back to the client */
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)pump_idle(&c, 50));

    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(1u, st.tx_frames);
    TEST_ASSERT_EQUAL_UINT64(2u, st.rx_frames);
    (void)close(c.fd);
    sil_bus_close(bus);
    bus = NULL;
    TEST_ASSERT_EQUAL_STRING("(0000000012.500000) socketcand0 123#DEADBEEF\n"
                             "(0000000012.500000) socketcand0 321#DEAD05\n"
                             "(0000000012.500000) socketcand0 1ABCDEF0#\n",
                             slurp(LOG_PATH));
}

void test_socketcand_two_clients_and_disconnect(void)
{
    open_bus("socketcand:0", LOG_PATH);
    sil_bus_set_clock(bus, SIM_TIME_S);
    const int ep = sil_bus_attach(bus);
    tcp_client_t c1;
    tcp_client_t c2;
    tcp_client_t c3;
    handshake(&c1, 0);
    handshake(&c2, 0);
    handshake(&c3, 0);
    (void)pump_idle(NULL, 150); /* past the raw-mode hold of every client */

    say(&c1, "< send 010 1 aa >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c2, 1));
    TEST_ASSERT_EQUAL_STRING("< frame 010 12.500000 AA >", c2.buf);
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c3, 1));
    TEST_ASSERT_EQUAL_STRING("< frame 010 12.500000 AA >", c3.buf);
    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, ep, &got));
    TEST_ASSERT_EQUAL_UINT32(0x010u, got.id);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)pump_idle(&c1, 30)); /* not to the sender */

    /* c2 hangs up; c1 and c3 go on as before */
    (void)close(c2.fd);
    (void)pump_idle(NULL, 50);
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(3u, st.clients_connected);
    TEST_ASSERT_EQUAL_UINT64(2u, st.clients_active);

    clear(&c3);
    say(&c1, "< send 011 0 >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c3, 1));
    TEST_ASSERT_EQUAL_STRING("< frame 011 12.500000  >", c3.buf);
    const epac_can_frame_t f = frame(0x022, 0, 1, (const uint8_t[]){0x7F});
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &f));
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c1, 1));
    TEST_ASSERT_EQUAL_STRING("< frame 022 12.500000 7F >", c1.buf);
    TEST_ASSERT_EQUAL_UINT32(2u, (uint32_t)pump_and_read(&c3, 2));
    TEST_ASSERT_EQUAL_STRING("< frame 011 12.500000  >< frame 022 12.500000 7F >", c3.buf);

    (void)close(c1.fd);
    (void)close(c3.fd);
    (void)pump_idle(NULL, 50);
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(0u, st.clients_active);
    sil_bus_close(bus);
    bus = NULL;
    TEST_ASSERT_EQUAL_STRING("(0000000012.500000) socketcand0 010#AA\n"
                             "(0000000012.500000) socketcand0 011#\n"
                             "(0000000012.500000) socketcand0 022#7F\n",
                             slurp(LOG_PATH));
}

void test_socketcand_frame_kinds_text(void)
{
    open_bus("socketcand:0", NULL);
    sil_bus_set_clock(bus, SIM_TIME_S);
    const int ep = sil_bus_attach(bus);
    tcp_client_t c;
    handshake(&c, 0);
    const uint8_t d[8] = {0, 1, 2, 3, 4, 5, 6, 0xFF};
    const epac_can_frame_t kinds[] = {
        frame(0x1ABCDEF0u, EPAC_CAN_FLAG_EXT, 8, d),
        frame(0x005, EPAC_CAN_FLAG_EXT, 1, d),
        frame(0x123, EPAC_CAN_FLAG_RTR, 2, NULL),
        frame(0x004, EPAC_CAN_FLAG_ERR, 8, d),
    };
    for (size_t i = 0; i < sizeof kinds / sizeof kinds[0]; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &kinds[i]));
    }
    TEST_ASSERT_EQUAL_UINT32(4u, (uint32_t)pump_and_read(&c, 4));
    TEST_ASSERT_EQUAL_STRING("< frame 1ABCDEF0 12.500000 00010203040506FF >"
                             "< frame 00000005 12.500000 00 >"
                             "< rtr 123 12.500000 2 >"
                             "< error 00000004 12.500000 >",
                             c.buf);
    /* a remote frame from a client */
    say(&c, "< sendrtr 0AB 3 >");
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS; i++) {
        if (sil_bus_pump(bus, PUMP_SLICE_MS) > 0) {
            break;
        }
    }
    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, ep, &got));
    TEST_ASSERT_EQUAL_UINT32(0x0ABu, got.id);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_FLAG_RTR, got.flags);
    TEST_ASSERT_EQUAL_INT(3, got.dlc);
    (void)close(c.fd);
}

/* Garbage is counted and ignored (never answered); the connection lives. */
void test_socketcand_garbage_counted_connection_lives(void)
{
    open_bus("socketcand:0", LOG_PATH);
    const int ep = sil_bus_attach(bus);
    tcp_client_t c;
    handshake(&c, 0);
    char longcmd[400];
    memset(longcmd, 'x', sizeof longcmd);
    longcmd[0] = '<';
    longcmd[sizeof longcmd - 2u] = '>';
    longcmd[sizeof longcmd - 1u] = '\0';
    const char *const garbage[] = {
        "hello\n",                  /* outside < > */
        "< send 123 9 >",            /* dlc > 8 */
        "< send 800 0 >",            /* standard id > 0x7FF */
        "< send 123 2 01 >",         /* fewer bytes than dlc */
        "< send 123 1 100 >",        /* a byte of 3 digits */
        "< send XYZ 1 00 >",         /* not hex */
        "< frobnicate >",            /* unknown command */
        "< open can1 >",             /* open twice */
        "<>",                        /* empty */
        longcmd,                     /* over-long */
    };
    const size_t n_garbage = sizeof garbage / sizeof garbage[0];
    for (size_t i = 0; i < n_garbage; i++) {
        say(&c, garbage[i]);
        (void)pump_idle(NULL, PUMP_SLICE_MS * 2);
    }
    say(&c, "< echo >");
    TEST_ASSERT_EQUAL_UINT32(1u, (uint32_t)pump_and_read(&c, 1));
    TEST_ASSERT_EQUAL_STRING("< echo >", c.buf);
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(n_garbage, st.bad_client_lines);
    TEST_ASSERT_EQUAL_UINT64(0u, st.rx_frames);
    TEST_ASSERT_EQUAL_UINT64(1u, st.clients_active);
    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, ep, &got));

    /* a client that closes in the middle of a command is no problem either */
    tcp_client_t d;
    handshake(&d, 0);
    say(&d, "< send 12");
    (void)close(d.fd);
    (void)pump_idle(NULL, 50);
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(1u, st.clients_active);
    (void)close(c.fd);
    sil_bus_close(bus);
    bus = NULL;
    TEST_ASSERT_EQUAL_STRING("", slurp(LOG_PATH));
}

/* A client that never reads: its frames are dropped and counted, the drive
 * never waits, another client still gets every frame. */
void test_socketcand_slow_client_never_blocks(void)
{
    open_bus("socketcand:0", NULL);
    const int ep = sil_bus_attach(bus);
    tcp_client_t slow;
    tcp_client_t fast;
    handshake(&slow, SLOW_CLIENT_RCVBUF);
    handshake(&fast, 0);
    (void)pump_idle(NULL, 150);
    uint32_t fast_msgs = 0;
    char buf[RX_BUF];
    for (uint32_t i = 0; i < SLOW_CLIENT_FRAMES; i++) {
        const uint8_t d[8] = {(uint8_t)i, (uint8_t)(i >> 8), (uint8_t)(i >> 16), 0, 0, 0, 0, 0};
        const epac_can_frame_t f = frame(0x28, 0, 8, d);
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &f));
        if (i % 64u == 0u) {
            (void)sil_bus_pump(bus, 0);
            ssize_t n;
            while ((n = recv(fast.fd, buf, sizeof buf - 1u, MSG_DONTWAIT)) > 0) {
                buf[n] = '\0';
                fast_msgs += (uint32_t)count_char(buf, '>');
            }
        }
    }
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && fast_msgs < SLOW_CLIENT_FRAMES; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        ssize_t n;
        while ((n = recv(fast.fd, buf, sizeof buf - 1u, MSG_DONTWAIT)) > 0) {
            buf[n] = '\0';
            fast_msgs += (uint32_t)count_char(buf, '>');
        }
    }
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)st.client_drops);
    TEST_ASSERT_EQUAL_UINT32(SLOW_CLIENT_FRAMES, fast_msgs);
    TEST_ASSERT_EQUAL_UINT64(SLOW_CLIENT_FRAMES, st.tx_frames);
    TEST_ASSERT_EQUAL_UINT64(2u, st.clients_active);
    (void)close(slow.fd);
    (void)close(fast.fd);
}

int main(void)
{
    UNITY_BEGIN();
    RUN_TEST(test_inproc_endpoints_see_others_not_own);
    RUN_TEST(test_inproc_order_kept);
    RUN_TEST(test_inproc_queue_overflow_counted);
    RUN_TEST(test_attach_limit);
    RUN_TEST(test_invalid_frames_refused);
    RUN_TEST(test_log_content_exact);
    RUN_TEST(test_log_wall_clock_and_periodic_flush);
    RUN_TEST(test_bad_specs_named);
    RUN_TEST(test_socketcan_clear_error_here);
    RUN_TEST(test_socketcan_vcan0_round_trip);
    RUN_TEST(test_socketcand_port0_and_handshake);
    RUN_TEST(test_socketcand_frames_both_ways);
    RUN_TEST(test_socketcand_two_clients_and_disconnect);
    RUN_TEST(test_socketcand_frame_kinds_text);
    RUN_TEST(test_socketcand_garbage_counted_connection_lives);
    RUN_TEST(test_socketcand_slow_client_never_blocks);
    return UNITY_END();
}
