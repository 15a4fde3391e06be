/*
 * bus_relay.c - a tiny host program for the bus tests: opens a bus, prints
 * the socketcand port (0 for other backends) on stdout, attaches one local
 * endpoint that echoes every received data or remote frame back with
 * id + 1 (wrapping inside the id range), and exits after --seconds or on
 * SIGINT/SIGTERM, closing (and so flushing) the log.  Counters go to stderr
 * at exit as one "bus_relay: key=value ..." line for the bus, then one
 * "bus_relay: client PEER key=value ..." line per client record.
 *
 * usage: bus_relay [--bus SPEC] [--log PATH] [--seconds S]
 *        SPEC as sil_bus_open (default socketcand:0), S in seconds (default 10)
 */
#define _POSIX_C_SOURCE 200809L
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <time.h>

#include "sil_bus.h"
#include "sil_canlog.h"

/* Longest wait in one pump, ms: bounds the echo latency and the exit delay. */
#define PUMP_WAIT_MS 5

static volatile sig_atomic_t stop_requested;

static void on_signal(int sig)
{
    (void)sig;
    stop_requested = 1;
}

static double monotonic_s(void)
{
    struct timespec ts;
    (void)clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + (double)ts.tv_nsec * 1e-9;
}

static int usage(void)
{
    fprintf(stderr, "usage: bus_relay [--bus SPEC] [--log PATH] [--seconds S]\n"
                    "  SPEC  inproc | socketcan:IFACE | socketcand:PORT (default socketcand:0)\n"
                    "  PATH  candump -L log of every frame on the bus (default: none)\n"
                    "  S     run time in seconds (default 10)\n");
    return 2;
}

int main(int argc, char **argv)
{
    const char *spec = "socketcand:0";
    const char *log_path = NULL;
    double seconds = 10.0;
    for (int i = 1; i < argc; i++) {
        if (strcmp(argv[i], "--bus") == 0 && i + 1 < argc) {
            spec = argv[++i];
        } else if (strcmp(argv[i], "--log") == 0 && i + 1 < argc) {
            log_path = argv[++i];
        } else if (strcmp(argv[i], "--seconds") == 0 && i + 1 < argc) {
            char *end = NULL;
            seconds = strtod(argv[++i], &end);
            if (end == argv[i] || *end != '\0' || !(seconds >= 0.0)) {
                fprintf(stderr, "bus_relay: bad --seconds '%s'\n", argv[i]);
                return 2;
            }
        } else {
            return usage();
        }
    }

    struct sigaction sa;
    memset(&sa, 0, sizeof sa);
    sa.sa_handler = on_signal;
    (void)sigemptyset(&sa.sa_mask);
    (void)sigaction(SIGINT, &sa, NULL);
    (void)sigaction(SIGTERM, &sa, NULL);

    char err[512];
    sil_bus_t *bus = NULL;
    if (sil_bus_open(&bus, spec, log_path, err, sizeof err) != 0) {
        fprintf(stderr, "bus_relay: %s\n", err);
        return 1;
    }
    const int ep = sil_bus_attach(bus);
    printf("%u\n", sil_bus_port(bus));
    (void)fflush(stdout);

    const double end_s = monotonic_s() + seconds;
    while (stop_requested == 0 && monotonic_s() < end_s) {
        if (sil_bus_pump(bus, PUMP_WAIT_MS) < 0) {
            break;
        }
        epac_can_frame_t f;
        while (sil_bus_recv(bus, ep, &f) == 1) {
            if ((f.flags & EPAC_CAN_FLAG_ERR) != 0u) {
                continue;
            }
            const uint32_t mask = (f.flags & EPAC_CAN_FLAG_EXT) != 0u ? SIL_CAN_EFF_MAX : SIL_CAN_SFF_MAX;
            f.id = (f.id + 1u) & mask;
            (void)sil_bus_send(bus, ep, &f);
        }
    }
    sil_bus_stats_t st;
    sil_bus_stats(bus, &st);
    const size_t n_clients = sil_bus_client_count(bus);
    sil_bus_client_stats_t cs[SIL_BUS_CLIENT_RECORDS];
    for (size_t i = 0; i < n_clients; i++) {
        (void)sil_bus_client_stats(bus, i, &cs[i]);
    }
    sil_bus_close(bus);
    fprintf(stderr,
            "bus_relay: tx_frames=%llu rx_frames=%llu tx_errors=%llu rx_queue_drops=%llu socket_drops=%llu "
            "error_frames=%llu bad_client_lines=%llu clients_connected=%llu client_drops=%llu "
            "capacity_drops=%llu bus_bits=%llu\n",
            (unsigned long long)st.tx_frames, (unsigned long long)st.rx_frames, (unsigned long long)st.tx_errors,
            (unsigned long long)st.rx_queue_drops, (unsigned long long)st.socket_drops,
            (unsigned long long)st.error_frames, (unsigned long long)st.bad_client_lines,
            (unsigned long long)st.clients_connected, (unsigned long long)st.client_drops,
            (unsigned long long)st.capacity_drops, (unsigned long long)st.bus_bits);
    for (size_t i = 0; i < n_clients; i++) {
        fprintf(stderr,
                "bus_relay: client %s connect_s=%.6f disconnect_s=%.6f bytes_in=%llu commands=%llu "
                "bad_lines=%llu frames_in=%llu drops_capacity=%llu drops_out=%llu queue_max=%u\n",
                cs[i].peer, cs[i].connect_s, cs[i].disconnect_s, (unsigned long long)cs[i].bytes_in,
                (unsigned long long)cs[i].commands, (unsigned long long)cs[i].bad_lines,
                (unsigned long long)cs[i].frames_in, (unsigned long long)cs[i].drops_capacity,
                (unsigned long long)cs[i].drops_out, (unsigned)cs[i].queue_max);
    }
    return 0;
}
