/*
 * test_bus.c - the simulated drive bus (sil/sil_bus.h): inproc delivery
 * rules (others' frames, not one's own, in order, bounded queues), frame
 * validation, the candump -L log byte for byte, the spec errors, the
 * socketcan backend's clear error on a kernel without SocketCAN (or a real
 * vcan0 round trip where there is one), and the socketcand server spoken
 * to over raw TCP sockets from this test: its protocol as socketcand
 * answers it, strict ids, the bus capacity against
 * a flooding client with bounded work per pump (A3), and the per-client
 * records (A5).  Capacity tests run on the simulated clock and assert on
 * counts, never on wall time.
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

/* the log of each test, per process (several runs may share /tmp) */
static char log_path[64];
#define LOG_PATH log_path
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
/* capacity: simulated time of the flood, its step, and the
 * period of the well-behaved client's frames */
#define FLOOD_SIM_MS 3000u
#define FLOOD_STEP_S 1.0e-3
#define OTHER_PERIOD_MS 10u
#define FLOOD_CHUNK_BYTES 4096u
#define SETTLE_STEPS 200
#define BOUNDED_PUMPS 10
#define CLOCK_T0_S 100.0
/* bits of the frames used: 8-byte and 1-byte 11-bit data frames, a 0-byte
 * one, worst-case stuffing (hand-derived: 47 + 8 n + floor((33 + 8 n) / 4)) */
#define BITS_STD8 135u
#define BITS_STD1 65u
#define BITS_STD0 55u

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
void test_socketcand_id_digits_strict(void);
void test_frame_bits_worst_case(void);
void test_capacity_counts_local_frames_never_holds_them(void);
void test_socketcand_flood_capacity_per_client(void);
void test_socketcand_pump_work_bounded(void);
void test_socketcand_client_records(void);
void test_socketcand_answers_as_socketcand(void);
void test_socketcand_options_in_spec(void);
void test_socketcand_records_bounded(void);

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
    (void)remove(LOG_PATH);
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

/* Lines of a file of any size. */
static size_t count_file_lines(const char *path)
{
    FILE *fp = fopen(path, "r");
    if (fp == NULL) {
        return 0u;
    }
    size_t n = 0;
    int ch;
    while ((ch = fgetc(fp)) != EOF) {
        n += ch == '\n';
    }
    (void)fclose(fp);
    return n;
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
                             "< error 004 12.500000 >",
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
    /* unknown, misplaced and empty commands get socketcand's answer; syntax
     * errors of known commands and text outside < > get none */
    TEST_ASSERT_EQUAL_UINT32(4u, (uint32_t)pump_and_read(&c, 4));
    TEST_ASSERT_EQUAL_STRING("< error unknown command >< error unknown command >< error unknown command >"
                             "< echo >",
                             c.buf);
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(n_garbage, st.bad_client_lines);
    TEST_ASSERT_EQUAL_UINT64(0u, st.rx_frames);
    TEST_ASSERT_EQUAL_UINT64(1u, st.clients_active);
    sil_bus_client_stats_t cs;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_client_stats(bus, 0, &cs));
    TEST_ASSERT_EQUAL_UINT64(n_garbage, cs.bad_lines);
    TEST_ASSERT_EQUAL_UINT64(2u + n_garbage + 1u, cs.commands); /* open, rawmode, the garbage, echo */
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

/* socketcand's ids are exactly 3 hex digits (11-bit) or exactly
 * 8 (29-bit); every other width is refused and counted, never taken for a
 * standard id. */
void test_socketcand_id_digits_strict(void)
{
    open_bus("socketcand:0", NULL);
    const int ep = sil_bus_attach(bus);
    tcp_client_t c;
    handshake(&c, 0);
    const char *const refused[] = {
        "< send 20 1 01 >",        /* 2 digits */
        "< send 0020 1 01 >",      /* 4 digits */
        "< send 1 0 >",            /* 1 digit */
        "< send 00123 0 >",        /* 5 digits */
        "< send 0000020 0 >",      /* 7 digits */
        "< send 000000020 0 >",    /* 9 digits */
        "< send 20000000 0 >",     /* 8 digits beyond 29 bits */
        "< sendrtr 20 0 >",        /* the same rule for remote frames */
        "< sendrtr 0020 1 >",
    };
    const size_t n_refused = sizeof refused / sizeof refused[0];
    for (size_t i = 0; i < n_refused; i++) {
        say(&c, refused[i]);
        (void)pump_idle(NULL, PUMP_SLICE_MS * 2);
    }
    say(&c, "< send 020 1 01 >< send 00000020 1 02 >");
    epac_can_frame_t got[2];
    size_t n_got = 0;
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && n_got < 2u; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        while (n_got < 2u && sil_bus_recv(bus, ep, &got[n_got]) == 1) {
            n_got++;
        }
    }
    TEST_ASSERT_EQUAL_UINT32(2u, (uint32_t)n_got);
    TEST_ASSERT_EQUAL_UINT32(0x020u, got[0].id);
    TEST_ASSERT_EQUAL_INT(0, got[0].flags);
    TEST_ASSERT_EQUAL_UINT32(0x020u, got[1].id);
    TEST_ASSERT_EQUAL_INT(EPAC_CAN_FLAG_EXT, got[1].flags);
    epac_can_frame_t none;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_recv(bus, ep, &none));
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(n_refused, st.bad_client_lines);
    TEST_ASSERT_EQUAL_UINT64(2u, st.rx_frames);
    sil_bus_client_stats_t cs;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_client_stats(bus, 0, &cs));
    TEST_ASSERT_EQUAL_UINT64(n_refused, cs.bad_lines);
    TEST_ASSERT_EQUAL_UINT64(2u, cs.frames_in);
    /* a syntax error of send is not answered (socketcand only logs it) */
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)pump_idle(&c, 20));
    (void)close(c.fd);
}

/* ---- frame length and capacity ------------------------------------------------- */

/* Hand-derived lengths: 11-bit 47 + 8 n nominal, 29-bit 67 + 8 n, plus
 * floor((L - 1) / 4) stuff bits for the L stuffed bits SOF..CRC. */
void test_frame_bits_worst_case(void)
{
    const uint8_t d[8] = {0};
    epac_can_frame_t f = frame(0x123, 0, 0, NULL);
    TEST_ASSERT_EQUAL_UINT32(BITS_STD0, sil_can_frame_bits(&f)); /* 47 + 8 */
    f = frame(0x123, 0, 1, d);
    TEST_ASSERT_EQUAL_UINT32(BITS_STD1, sil_can_frame_bits(&f)); /* 55 + 10 */
    f = frame(0x123, 0, 8, d);
    TEST_ASSERT_EQUAL_UINT32(BITS_STD8, sil_can_frame_bits(&f)); /* 111 + 24 */
    f = frame(0x123, EPAC_CAN_FLAG_EXT, 0, NULL);
    TEST_ASSERT_EQUAL_UINT32(80u, sil_can_frame_bits(&f));       /* 67 + 13 */
    f = frame(0x123, EPAC_CAN_FLAG_EXT, 8, d);
    TEST_ASSERT_EQUAL_UINT32(160u, sil_can_frame_bits(&f));      /* 131 + 29 */
    f = frame(0x123, EPAC_CAN_FLAG_RTR, 8, NULL);                /* a remote frame has no data field */
    TEST_ASSERT_EQUAL_UINT32(BITS_STD0, sil_can_frame_bits(&f));
    f = frame(0x004, EPAC_CAN_FLAG_ERR, 8, d);                   /* an error report, not a frame */
    TEST_ASSERT_EQUAL_UINT32(0u, sil_can_frame_bits(&f));
    f = frame(0x800, 0, 0, NULL);                                /* invalid */
    TEST_ASSERT_EQUAL_UINT32(0u, sil_can_frame_bits(&f));
    TEST_ASSERT_EQUAL_UINT32(0u, sil_can_frame_bits(NULL));
}

/* Local endpoints' frames take bus time (bus_bits) but are never held, even
 * far beyond the bit rate (in one instant of simulated time). */
void test_capacity_counts_local_frames_never_holds_them(void)
{
    open_bus("inproc", NULL);
    sil_bus_set_clock(bus, CLOCK_T0_S);
    const int a = sil_bus_attach(bus);
    const int b = sil_bus_attach(bus);
    const uint8_t d[8] = {1, 2, 3, 4, 5, 6, 7, 8};
    const epac_can_frame_t f = frame(0x100, 0, 8, d);
    for (uint32_t i = 0; i < ORDER_FRAMES; i++) {
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, a, &f));
    }
    TEST_ASSERT_EQUAL_INT(0, sil_bus_pump(bus, 0));
    uint32_t got_n = 0;
    epac_can_frame_t got;
    while (sil_bus_recv(bus, b, &got) == 1) {
        got_n++;
    }
    TEST_ASSERT_EQUAL_UINT32(ORDER_FRAMES, got_n);
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64((uint64_t)ORDER_FRAMES * BITS_STD8, st.bus_bits);
    TEST_ASSERT_EQUAL_UINT64(0u, st.capacity_drops);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)sil_bus_client_count(bus));
}

/* Append whole copies of line to buf up to cap bytes; returns the length. */
static size_t repeat_line(char *buf, size_t cap, const char *line)
{
    const size_t n = strlen(line);
    size_t len = 0;
    while (len + n <= cap) {
        memcpy(buf + len, line, n);
        len += n;
    }
    return len;
}

/* Write as much of an endless repetition of chunk[0..len) as the socket
 * takes now (at most max bytes); *off is where the stream stands. */
static size_t stream_out(int fd, const char *chunk, size_t len, size_t *off, size_t max)
{
    size_t sent = 0;
    while (sent < max) {
        size_t n = len - *off;
        if (n > max - sent) {
            n = max - sent;
        }
        const ssize_t w = send(fd, chunk + *off, n, MSG_DONTWAIT | MSG_NOSIGNAL);
        if (w <= 0) {
            break;
        }
        sent += (size_t)w;
        *off = (*off + (size_t)w) % len;
    }
    return sent;
}

static void discard_input(int fd)
{
    char buf[RX_BUF];
    while (recv(fd, buf, sizeof buf, MSG_DONTWAIT) > 0) {
    }
}

static sil_bus_client_stats_t record(size_t i)
{
    sil_bus_client_stats_t cs;
    TEST_ASSERT_EQUAL_INT(0, sil_bus_client_stats(bus, i, &cs));
    return cs;
}

/* A client floods valid 8-byte frames as fast as TCP takes
 * them while another sends one frame every 10 ms.  Over 3 simulated
 * seconds: the bus carries no more bit times per simulated second than
 * 1 Mbit/s (plus the idle credit), the flooder's excess is dropped and
 * counted for it alone, every frame of the other client arrives in order,
 * and the log holds exactly the frames carried. */
void test_socketcand_flood_capacity_per_client(void)
{
    open_bus("socketcand:0,beacon=off", LOG_PATH);
    double t = CLOCK_T0_S;
    sil_bus_set_clock(bus, t);
    const int ep = sil_bus_attach(bus);
    tcp_client_t flood;
    tcp_client_t other;
    handshake(&flood, 0);
    handshake(&other, 0);
    static char chunk[FLOOD_CHUNK_BYTES];
    const size_t chunk_len = repeat_line(chunk, sizeof chunk, "< send 7FF 8 11 22 33 44 55 66 77 88 >");
    size_t flood_off = 0;

    uint64_t bits_per_s[FLOOD_SIM_MS / 1000u + 1u];
    memset(bits_per_s, 0, sizeof bits_per_s);
    uint32_t other_sent = 0;
    uint32_t other_got = 0;
    uint32_t flood_got = 0;
    for (uint32_t ms = 0; ms < FLOOD_SIM_MS; ms++) {
        (void)stream_out(flood.fd, chunk, chunk_len, &flood_off, FLOOD_CHUNK_BYTES);
        if (ms % OTHER_PERIOD_MS == 0u) {
            char line[40];
            (void)snprintf(line, sizeof line, "< send 123 1 %02X >", (unsigned)(other_sent & 0xFFu));
            say(&other, line);
            other_sent++;
        }
        (void)sil_bus_pump(bus, 0);
        epac_can_frame_t got;
        while (sil_bus_recv(bus, ep, &got) == 1) {
            if (got.id == 0x123u) {
                TEST_ASSERT_EQUAL_UINT8((uint8_t)other_got, got.data[0]); /* in order, none lost */
                other_got++;
                bits_per_s[ms / 1000u] += BITS_STD1;
            } else {
                TEST_ASSERT_EQUAL_UINT32(0x7FFu, got.id);
                flood_got++;
                bits_per_s[ms / 1000u] += BITS_STD8;
            }
        }
        discard_input(flood.fd);
        discard_input(other.fd);
        t += FLOOD_STEP_S;
        sil_bus_set_clock(bus, t);
    }
    /* the last of the other client's frames may still be on its way through TCP */
    for (int i = 0; i < SETTLE_STEPS && other_got < other_sent; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        epac_can_frame_t got;
        while (sil_bus_recv(bus, ep, &got) == 1) {
            other_got += got.id == 0x123u;
            flood_got += got.id == 0x7FFu;
        }
        t += FLOOD_STEP_S;
        sil_bus_set_clock(bus, t);
    }
    const sil_bus_client_stats_t fs = record(0);
    const sil_bus_client_stats_t os = record(1);
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    char note[200];
    (void)snprintf(note, sizeof note,
                   "flood: %u carried, %llu dropped, %llu parsed; other: %u of %u; bits/s %llu %llu %llu",
                   flood_got, (unsigned long long)fs.drops_capacity, (unsigned long long)fs.commands, other_got,
                   other_sent, (unsigned long long)bits_per_s[0], (unsigned long long)bits_per_s[1],
                   (unsigned long long)bits_per_s[2]);
    TEST_MESSAGE(note);

    /* the other client: everything through, nothing dropped or refused */
    TEST_ASSERT_EQUAL_UINT32(other_sent, other_got);
    TEST_ASSERT_EQUAL_UINT64(other_sent, os.frames_in);
    TEST_ASSERT_EQUAL_UINT64(0u, os.drops_capacity);
    TEST_ASSERT_EQUAL_UINT64(0u, os.bad_lines);
    /* the flooder: its excess dropped and counted for it, nothing refused */
    TEST_ASSERT_EQUAL_UINT64(flood_got, fs.frames_in);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)fs.drops_capacity);
    TEST_ASSERT_EQUAL_UINT64(0u, fs.bad_lines);
    TEST_ASSERT_EQUAL_UINT64(fs.commands - 2u, fs.frames_in + fs.drops_capacity + fs.queued); /* -open, rawmode */
    TEST_ASSERT_EQUAL_UINT32(SIL_BUS_SOURCE_QUEUE_FRAMES, fs.queue_max);
    TEST_ASSERT_EQUAL_UINT64(fs.drops_capacity, st.capacity_drops);
    /* capacity: within the bit rate in every simulated second (the first
     * may add the idle credit), and the flood does fill the bus */
    for (size_t s_i = 0; s_i < FLOOD_SIM_MS / 1000u; s_i++) {
        TEST_ASSERT_TRUE_MESSAGE(bits_per_s[s_i] <= SIL_BUS_BITRATE_BPS + SIL_BUS_IDLE_CREDIT_US, note);
        TEST_ASSERT_TRUE_MESSAGE(bits_per_s[s_i] >= SIL_BUS_BITRATE_BPS - 2u * BITS_STD8, note);
    }
    const double span_s = t - CLOCK_T0_S;
    TEST_ASSERT_TRUE_MESSAGE((double)st.bus_bits <= span_s * SIL_BUS_BITRATE_BPS + SIL_BUS_IDLE_CREDIT_US, note);
    TEST_ASSERT_EQUAL_UINT64((uint64_t)flood_got * BITS_STD8 + (uint64_t)other_got * BITS_STD1, st.bus_bits);
    (void)close(flood.fd);
    (void)close(other.fd);
    sil_bus_close(bus);
    bus = NULL;
    TEST_ASSERT_EQUAL_UINT32(flood_got + other_got, (uint32_t)count_file_lines(LOG_PATH));
}

/* With megabytes waiting in the socket, one pump reads at most
 * SIL_BUS_CLIENT_READ_BYTES, parses at most SIL_BUS_CLIENT_LINES_PER_PUMP
 * commands and carries at most the idle credit's worth of frames, however
 * long the bus clock jumped. */
void test_socketcand_pump_work_bounded(void)
{
    open_bus("socketcand:0,beacon=off", NULL);
    double t = CLOCK_T0_S;
    sil_bus_set_clock(bus, t);
    (void)sil_bus_attach(bus);
    static char chunk[FLOOD_CHUNK_BYTES];
    /* short lines (the command budget binds), long ones (the byte budget
     * binds); one client each */
    const char *const lines[] = {"< send 7FF 0 >", "< send 7FF 8 11 22 33 44 55 66 77 88 >"};
    const uint32_t max_carried = SIL_BUS_IDLE_CREDIT_US * (SIL_BUS_BITRATE_BPS / 1000000u) / BITS_STD0;
    for (size_t k = 0; k < sizeof lines / sizeof lines[0]; k++) {
        tcp_client_t c;
        handshake(&c, 0);
        const size_t chunk_len = repeat_line(chunk, sizeof chunk, lines[k]);
        size_t off = 0;
        size_t queued = 0;
        for (int i = 0; i < 64; i++) { /* a lot waiting (the socket takes what it takes) */
            queued += stream_out(c.fd, chunk, chunk_len, &off, FLOOD_CHUNK_BYTES);
        }
        TEST_ASSERT_GREATER_THAN_INT((int)(4u * SIL_BUS_CLIENT_READ_BYTES), (int)queued);
        for (int p = 0; p < BOUNDED_PUMPS; p++) {
            t += 1.0; /* a long jump: the idle credit still caps what goes on the bus */
            sil_bus_set_clock(bus, t);
            const sil_bus_client_stats_t before = record(k);
            const int carried = sil_bus_pump(bus, 0);
            const sil_bus_client_stats_t after = record(k);
            TEST_ASSERT_TRUE(after.bytes_in - before.bytes_in <= SIL_BUS_CLIENT_READ_BYTES);
            TEST_ASSERT_TRUE(after.commands - before.commands <= SIL_BUS_CLIENT_LINES_PER_PUMP);
            TEST_ASSERT_GREATER_THAN_INT(0, (int)(after.commands - before.commands)); /* but it progresses */
            TEST_ASSERT_TRUE(carried >= 0 && (uint32_t)carried <= max_carried);
            TEST_ASSERT_TRUE(after.frames_in - before.frames_in <= (uint64_t)carried); /* k = 1: 0's leftovers */
        }
        TEST_ASSERT_EQUAL_UINT64(0u, record(k).bad_lines);
        (void)close(c.fd);
    }
}

/* Each client's record: connection times on the bus clock,
 * frames in, refused lines, drops both ways; kept after it leaves. */
void test_socketcand_client_records(void)
{
    open_bus("socketcand:0,beacon=off", NULL);
    sil_bus_set_clock(bus, 5.0);
    const int ep = sil_bus_attach(bus);
    tcp_client_t a;
    tcp_client_t slow;
    handshake(&a, 0);
    sil_bus_set_clock(bus, 6.25);
    handshake(&slow, SLOW_CLIENT_RCVBUF);
    (void)pump_idle(NULL, 150); /* past the raw-mode hold */
    TEST_ASSERT_EQUAL_UINT32(2u, (uint32_t)sil_bus_client_count(bus));

    say(&a, "< send 010 1 aa >< send 011 0 >< send 20 0 >< send 012 2 01 02 >");
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && record(0).commands < 6u; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
    }
    /* the slow client never reads: frames to it are dropped and counted */
    for (uint32_t i = 0; i < SLOW_CLIENT_FRAMES; i++) {
        const uint8_t d[8] = {(uint8_t)i, 0, 0, 0, 0, 0, 0, 0};
        const epac_can_frame_t f = frame(0x28, 0, 8, d);
        TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &f));
        if (i % 64u == 0u) {
            (void)sil_bus_pump(bus, 0);
            discard_input(a.fd);
        }
    }
    sil_bus_set_clock(bus, 7.5);
    (void)close(a.fd);
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && record(0).connected; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
    }
    const sil_bus_client_stats_t ra = record(0);
    const sil_bus_client_stats_t rs = record(1);
    TEST_ASSERT_TRUE(strncmp(ra.peer, "127.0.0.1:", 10) == 0);
    TEST_ASSERT_FALSE(ra.connected);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 5.0, ra.connect_s);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 7.5, ra.disconnect_s);
    TEST_ASSERT_EQUAL_UINT64(6u, ra.commands); /* open, rawmode, 4 sends */
    TEST_ASSERT_EQUAL_UINT64(3u, ra.frames_in);
    TEST_ASSERT_EQUAL_UINT64(1u, ra.bad_lines);
    TEST_ASSERT_EQUAL_UINT64(0u, ra.drops_capacity);
    TEST_ASSERT_EQUAL_UINT64(0u, ra.drops_out);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)ra.bytes_in);
    TEST_ASSERT_TRUE(rs.connected);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 6.25, rs.connect_s);
    TEST_ASSERT_DOUBLE_WITHIN(1e-9, 0.0, rs.disconnect_s);
    TEST_ASSERT_GREATER_THAN_INT(0, (int)rs.drops_out);
    TEST_ASSERT_EQUAL_UINT64(0u, rs.frames_in);
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    TEST_ASSERT_EQUAL_UINT64(ra.drops_out + rs.drops_out, st.client_drops);
    TEST_ASSERT_EQUAL_UINT64(ra.bad_lines + rs.bad_lines, st.bad_client_lines);
    TEST_ASSERT_EQUAL_UINT64(3u, st.rx_frames);
    TEST_ASSERT_EQUAL_UINT64(2u, st.clients_connected);
    TEST_ASSERT_EQUAL_UINT64(1u, st.clients_active);
    TEST_ASSERT_EQUAL_UINT64(0u, st.clients_unrecorded);
    sil_bus_client_stats_t none;
    TEST_ASSERT_EQUAL_INT(-1, sil_bus_client_stats(bus, 2, &none));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)none.frames_in);
    (void)close(slow.fd);
}

/* Read until `want` is what the client holds (or the time is up). */
static void expect_text(tcp_client_t *c, const char *want)
{
    (void)pump_and_read(c, count_char(want, '>'));
    TEST_ASSERT_EQUAL_STRING(want, c->buf);
    clear(c);
}

/* The protocol as socketcand answers it: only the configured
 * channel opens, unknown commands get "< error unknown command >", the
 * broadcast manager's jobs are named as not supported, raw mode has no
 * filters, statistics come in control mode. */
void test_socketcand_answers_as_socketcand(void)
{
    open_bus("socketcand:0,channel=vcan7,beacon=off", NULL);
    sil_bus_set_clock(bus, 1.0);
    const int ep = sil_bus_attach(bus);

    /* a wrong channel: error, then the connection ends */
    tcp_client_t c1;
    memset(&c1, 0, sizeof c1);
    c1.fd = connect_to(sil_bus_port(bus), 0);
    TEST_ASSERT_TRUE(c1.fd >= 0);
    expect_text(&c1, "< hi >");
    say(&c1, "< rawmode >");
    expect_text(&c1, "< error unknown command >");
    say(&c1, "< open can0 >");
    expect_text(&c1, "< error could not open bus >");
    ssize_t n = -1;
    for (int i = 0; i < IO_TIMEOUT_MS / PUMP_SLICE_MS && n != 0; i++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        n = recv(c1.fd, c1.buf, RX_BUF - 1u, MSG_DONTWAIT);
    }
    TEST_ASSERT_EQUAL_INT(0, (int)n); /* closed by the server */
    (void)close(c1.fd);
    const sil_bus_client_stats_t r1 = record(0);
    TEST_ASSERT_EQUAL_UINT64(2u, r1.bad_lines);
    TEST_ASSERT_FALSE(r1.connected);

    /* the configured channel, BCM mode */
    tcp_client_t c;
    memset(&c, 0, sizeof c);
    c.fd = connect_to(sil_bus_port(bus), 0);
    TEST_ASSERT_TRUE(c.fd >= 0);
    expect_text(&c, "< hi >");
    say(&c, "< open vcan7 >");
    expect_text(&c, "< ok >");
    say(&c, "< filter 0 0 123 1 FF >");
    expect_text(&c, "< error filter not supported >");
    say(&c, "< subscribe 0 0 123 >");
    expect_text(&c, "< error subscribe not supported >");
    say(&c, "< frobnicate >");
    expect_text(&c, "< error unknown command >");
    say(&c, "< statistics 100 >");
    expect_text(&c, "< error unknown command >");
    say(&c, "< send 20 1 01 >< send 123 1 01 >< echo >"); /* a syntax error is not answered */
    expect_text(&c, "< echo >");
    epac_can_frame_t got;
    TEST_ASSERT_EQUAL_INT(1, sil_bus_recv(bus, ep, &got)); /* BCM mode may send */
    TEST_ASSERT_EQUAL_UINT32(0x123u, got.id);
    const uint8_t d2[2] = {0xAB, 0xCD};
    const epac_can_frame_t local = frame(0x022, 0, 2, d2);
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &local));
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)pump_idle(&c, 20)); /* BCM mode gets no frames */

    /* raw mode: no filters there */
    say(&c, "< rawmode >");
    expect_text(&c, "< ok >");
    say(&c, "< filter 0 0 123 1 FF >");
    expect_text(&c, "< error unknown command >");

    /* control mode: statistics every 100 ms of bus time */
    say(&c, "< controlmode >");
    expect_text(&c, "< ok >");
    say(&c, "< statistics 100 >< echo >");
    expect_text(&c, "< echo >");
    sil_bus_set_clock(bus, 1.05);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)pump_idle(&c, 20));
    sil_bus_set_clock(bus, 1.1);
    /* R: the drive's 1 frame of 2 bytes; T: the client's 1 frame of 1 byte */
    expect_text(&c, "< stat 2 1 1 1 >");
    sil_bus_set_clock(bus, 1.25);
    expect_text(&c, "< stat 2 1 1 1 >");
    TEST_ASSERT_EQUAL_INT(0, sil_bus_send(bus, ep, &local)); /* no frames in control mode */
    say(&c, "< statistics 0 >< send 123 0 >");
    expect_text(&c, "< error unknown command >"); /* no send in control mode */
    sil_bus_set_clock(bus, 2.0);
    TEST_ASSERT_EQUAL_UINT32(0u, (uint32_t)pump_idle(&c, 20)); /* statistics off */
    say(&c, "< bcmmode >");
    expect_text(&c, "< ok >");
    const sil_bus_client_stats_t r2 = record(1);
    TEST_ASSERT_EQUAL_UINT64(7u, r2.bad_lines); /* filter, subscribe, frobnicate, statistics, id, filter, send */
    TEST_ASSERT_EQUAL_UINT64(1u, r2.frames_in);
    (void)close(c.fd);
}

void test_socketcand_options_in_spec(void)
{
    const char *const bad[][2] = {
        {"socketcand:0,channel=", "bad socketcand channel ''"},
        {"socketcand:0,channel=abcdefghijklmnopq", "bad socketcand channel 'abcdefghijklmnopq'"},
        {"socketcand:0,channel=a/b", "bad socketcand channel 'a/b'"},
        {"socketcand:0,beacon=maybe", "unknown socketcand option 'beacon=maybe'"},
        {"socketcand:0,", "unknown socketcand option ''"},
        {"socketcand:x,beacon=off", "bad socketcand port 'x'"},
    };
    for (size_t i = 0; i < sizeof bad / sizeof bad[0]; i++) {
        TEST_ASSERT_EQUAL_INT_MESSAGE(-1, sil_bus_open(&bus, bad[i][0], NULL, err, sizeof err), bad[i][0]);
        TEST_ASSERT_TRUE_MESSAGE(strstr(err, bad[i][1]) != NULL, err);
        TEST_ASSERT_TRUE(bus == NULL);
    }
    open_bus("socketcand:0,beacon=on,channel=can1,beacon=off", NULL); /* the last one counts */
    tcp_client_t c;
    memset(&c, 0, sizeof c);
    c.fd = connect_to(sil_bus_port(bus), 0);
    TEST_ASSERT_TRUE(c.fd >= 0);
    expect_text(&c, "< hi >");
    say(&c, "< open can1 >");
    expect_text(&c, "< ok >");
    (void)close(c.fd);
}

/* The first SIL_BUS_CLIENT_RECORDS clients get a record; later ones are
 * counted in the totals and in clients_unrecorded. */
void test_socketcand_records_bounded(void)
{
    open_bus("socketcand:0,beacon=off", NULL);
    const uint32_t extra = 6u;
    for (uint32_t i = 0; i < SIL_BUS_CLIENT_RECORDS + extra; i++) {
        const int fd = connect_to(sil_bus_port(bus), 0);
        TEST_ASSERT_TRUE(fd >= 0);
        sil_bus_stats_t st;
        sil_bus_stats(bus, &st);
        for (int k = 0; k < IO_TIMEOUT_MS / PUMP_SLICE_MS && st.clients_connected == i; k++) {
            (void)sil_bus_pump(bus, PUMP_SLICE_MS);
            sil_bus_stats(bus, &st);
        }
        TEST_ASSERT_EQUAL_UINT64(i + 1u, st.clients_connected);
        (void)close(fd);
    }
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    for (int k = 0; k < IO_TIMEOUT_MS / PUMP_SLICE_MS && st.clients_active > 0u; k++) {
        (void)sil_bus_pump(bus, PUMP_SLICE_MS);
        sil_bus_stats(bus, &st);
    }
    TEST_ASSERT_EQUAL_UINT64(0u, st.clients_active);
    TEST_ASSERT_EQUAL_UINT64(extra, st.clients_unrecorded);
    TEST_ASSERT_EQUAL_UINT32(SIL_BUS_CLIENT_RECORDS, (uint32_t)sil_bus_client_count(bus));
    const sil_bus_client_stats_t last = record(SIL_BUS_CLIENT_RECORDS - 1u);
    TEST_ASSERT_FALSE(last.connected);
    TEST_ASSERT_TRUE(last.disconnect_s >= last.connect_s);
}

int main(void)
{
    (void)snprintf(log_path, sizeof log_path, "/tmp/epac_test_bus.%ld.log", (long)getpid());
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
    RUN_TEST(test_socketcand_id_digits_strict);
    RUN_TEST(test_frame_bits_worst_case);
    RUN_TEST(test_capacity_counts_local_frames_never_holds_them);
    RUN_TEST(test_socketcand_flood_capacity_per_client);
    RUN_TEST(test_socketcand_pump_work_bounded);
    RUN_TEST(test_socketcand_client_records);
    RUN_TEST(test_socketcand_answers_as_socketcand);
    RUN_TEST(test_socketcand_options_in_spec);
    RUN_TEST(test_socketcand_records_bounded);
    return UNITY_END();
}
