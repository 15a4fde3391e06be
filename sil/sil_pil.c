/*
 * sil_pil.c - the PIL firmware target (see sil_pil.h).
 */
#define _POSIX_C_SOURCE 200809L
#include <errno.h>
#include <fcntl.h>
#include <math.h>
#include <poll.h>
#include <signal.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <sys/wait.h>
#include <time.h>
#include <unistd.h>
#include "epac/epac_param_record.h"
#include "sil_pil.h"
#include "epac/epac_le.h"

#define PIL_RESENDS_MAX 8   /* a TICK the MCU keeps refusing: the link is broken */

void sil_pil_config_default(sil_pil_config_t *pc)
{
    pc->elf = NULL;
    pc->qemu = NULL;
    pc->timeout_s = 120.0;
    pc->icount = true;
}

static double mono_s(void)
{
    struct timespec ts;
    clock_gettime(CLOCK_MONOTONIC, &ts);
    return (double)ts.tv_sec + 1e-9 * (double)ts.tv_nsec;
}

/* The default image: <dir of this binary>/../stm32f405/epac-pil.elf. */
static void default_elf(char *buf, size_t len)
{
    char exe[4096];
    const ssize_t n = readlink("/proc/self/exe", exe, sizeof(exe) - 1u);
    if (n <= 0) {
        snprintf(buf, len, "build/stm32f405/epac-pil.elf");
        return;
    }
    exe[n] = '\0';
    char *slash = strrchr(exe, '/');
    if (slash != NULL) {
        *slash = '\0';
    }
    snprintf(buf, len, "%s/../stm32f405/epac-pil.elf", exe);
}

/* What QEMU printed (its log in the temporary folder), for an error. */
static void qemu_said(const sil_pil_t *p, char *err, size_t err_len)
{
    char path[300];
    snprintf(path, sizeof(path), "%s/qemu.log", p->dir);
    FILE *f = fopen(path, "r");
    if (f == NULL) {
        return;
    }
    char line[160] = "";
    if (fgets(line, sizeof(line), f) != NULL) {
        line[strcspn(line, "\n")] = '\0';
        const size_t used = strlen(err);
        if (used + 12u < err_len) {
            snprintf(err + used, err_len - used, " (qemu: %s)", line);
        }
    }
    (void)fclose(f);
}

static bool qemu_running(sil_pil_t *p)
{
    if (p->qemu <= 0) {
        return false;
    }
    int status = 0;
    if (waitpid(p->qemu, &status, WNOHANG) == p->qemu) {
        p->qemu = 0;
        return false;
    }
    return true;
}

static int send_frame(sil_pil_t *p, uint8_t type, const uint8_t *payload, size_t len,
                      char *err, size_t err_len)
{
    uint8_t frame[EPAC_PIL_MAX_FRAME];
    const size_t n = epac_pil_frame(frame, type, payload, len);
    size_t done = 0u;
    while (n > 0u && done < n) {
        const ssize_t w = write(p->fd, &frame[done], n - done);
        if (w < 0 && errno == EINTR) {
            continue;
        }
        if (w <= 0) {
            snprintf(err, err_len, "PIL link: cannot write to the emulator: %s",
                     strerror(errno));
            return -1;
        }
        done += (size_t)w;
    }
    return (n > 0u) ? 0 : -1;
}

/* The next good frame from the MCU (its payload in p->payload), waiting up
 * to timeout_s. */
static int recv_frame(sil_pil_t *p, uint8_t *type, size_t *len, char *err, size_t err_len)
{
    const double deadline = mono_s() + p->timeout_s;
    for (;;) {
        /* the bytes already read first: a frame boundary may fall anywhere */
        while (p->in_pos < p->in_len) {
            const uint8_t *payload = NULL;
            if (epac_pil_rx_push(&p->rx, p->in[p->in_pos++], type, &payload, len)) {
                memcpy(p->payload, payload, *len);
                return 0;
            }
        }
        const double left = deadline - mono_s();
        if (left <= 0.0) {
            snprintf(err, err_len, "PIL link: no answer from the emulated MCU within %g s%s",
                     p->timeout_s, qemu_running(p) ? "" : " (the emulator has exited)");
            qemu_said(p, err, err_len);
            return -1;
        }
        struct pollfd pfd = {.fd = p->fd, .events = POLLIN, .revents = 0};
        const int ready = poll(&pfd, 1, (int)fmin(left * 1e3 + 1.0, 1000.0));
        if (ready < 0 && errno == EINTR) {
            continue;
        }
        if (ready <= 0) {
            if (!qemu_running(p)) {
                snprintf(err, err_len, "PIL link: the emulator exited");
                qemu_said(p, err, err_len);
                return -1;
            }
            continue;
        }
        const ssize_t r = read(p->fd, p->in, sizeof(p->in));
        if (r < 0 && errno == EINTR) {
            continue;
        }
        if (r <= 0) {
            snprintf(err, err_len, "PIL link: the emulator closed the link");
            qemu_said(p, err, err_len);
            return -1;
        }
        p->in_len = (size_t)r;
        p->in_pos = 0u;
    }
}

/* Wait for a frame of type want; a FAULT from the MCU is an error. */
static int expect(sil_pil_t *p, uint8_t want, size_t *len, char *err, size_t err_len)
{
    for (;;) {
        uint8_t type = 0u;
        if (recv_frame(p, &type, len, err, err_len) != 0) {
            return -1;
        }
        if (type == want) {
            return 0;
        }
        if (type == EPAC_PIL_FAULT) {
            snprintf(err, err_len, "PIL link: the MCU faulted (kind %u): its fault handler "
                     "dropped the force", (unsigned)p->payload[0]);
            return -1;
        }
        if (type == EPAC_PIL_NAK) {
            snprintf(err, err_len, "PIL link: the MCU refused a frame (reason %u)",
                     (unsigned)p->payload[0]);
            return -1;
        }
    }
}

static int start_qemu(sil_pil_t *p, const sil_pil_config_t *pc, char *err, size_t err_len)
{
    char elf[4200];
    if (pc->elf != NULL) {
        snprintf(elf, sizeof(elf), "%s", pc->elf);
    } else {
        default_elf(elf, sizeof(elf));
    }
    if (access(elf, R_OK) != 0) {
        snprintf(err, err_len, "PIL image %s: %s (build it with make pil-image)", elf,
                 strerror(errno));
        return -1;
    }
    const char *qemu = pc->qemu;
    if (qemu == NULL) {
        qemu = getenv("QEMU_ARM");
    }
    if (qemu == NULL || *qemu == '\0') {
        qemu = "qemu-system-arm";
    }
    const char *tmp = getenv("TMPDIR");
    snprintf(p->dir, sizeof(p->dir), "%s/epac-pil-XXXXXX", (tmp != NULL && *tmp) ? tmp : "/tmp");
    if (mkdtemp(p->dir) == NULL) {
        snprintf(err, err_len, "PIL: cannot create a temporary folder: %s", strerror(errno));
        p->dir[0] = '\0';
        return -1;
    }
    char sock[320];
    char chardev[400];
    char log[300];
    snprintf(sock, sizeof(sock), "%s/usart1.sock", p->dir);
    snprintf(chardev, sizeof(chardev), "socket,id=pil,path=%s,server=on,wait=on", sock);
    snprintf(log, sizeof(log), "%s/qemu.log", p->dir);
    const pid_t pid = fork();
    if (pid < 0) {
        snprintf(err, err_len, "PIL: cannot start %s: %s", qemu, strerror(errno));
        return -1;
    }
    if (pid == 0) {
        const int out = open(log, O_WRONLY | O_CREAT | O_TRUNC, 0644);
        const int in = open("/dev/null", O_RDONLY);
        if (out >= 0) {
            (void)dup2(out, 1);
            (void)dup2(out, 2);
        }
        if (in >= 0) {
            (void)dup2(in, 0);
        }
        char *argv[24];
        int a = 0;
        argv[a++] = (char *)qemu;
        argv[a++] = (char *)"-M";
        argv[a++] = (char *)"netduinoplus2";
        argv[a++] = (char *)"-nographic";
        argv[a++] = (char *)"-monitor";
        argv[a++] = (char *)"none";
        argv[a++] = (char *)"-chardev";
        argv[a++] = chardev;
        argv[a++] = (char *)"-serial";
        argv[a++] = (char *)"chardev:pil";
        argv[a++] = (char *)"-semihosting-config";
        argv[a++] = (char *)"enable=on,target=native";
        if (pc->icount) {
            argv[a++] = (char *)"-icount";
            argv[a++] = (char *)"shift=0";
        }
        argv[a++] = (char *)"-kernel";
        argv[a++] = elf;
        argv[a] = NULL;
        execvp(qemu, argv);
        fprintf(stderr, "cannot run %s: %s\n", qemu, strerror(errno));
        _exit(127);
    }
    p->qemu = pid;
    if (strlen(sock) >= sizeof(((struct sockaddr_un *)NULL)->sun_path)) {
        snprintf(err, err_len, "PIL: the socket path %s is too long (set TMPDIR shorter)", sock);
        return -1;
    }
    /* QEMU makes the socket, then waits for us before the MCU starts */
    const double deadline = mono_s() + p->timeout_s;
    for (;;) {
        const int fd = socket(AF_UNIX, SOCK_STREAM, 0);
        if (fd < 0) {
            snprintf(err, err_len, "PIL: socket: %s", strerror(errno));
            return -1;
        }
        struct sockaddr_un addr;
        memset(&addr, 0, sizeof(addr));
        addr.sun_family = AF_UNIX;
        memcpy(addr.sun_path, sock, strlen(sock) + 1u);   /* fits: checked above */
        if (connect(fd, (struct sockaddr *)&addr, sizeof(addr)) == 0) {
            p->fd = fd;
            return 0;
        }
        (void)close(fd);
        if (!qemu_running(p)) {
            snprintf(err, err_len, "PIL: %s exited before it opened the link", qemu);
            qemu_said(p, err, err_len);
            return -1;
        }
        if (mono_s() > deadline) {
            snprintf(err, err_len, "PIL: %s did not open the link within %g s", qemu,
                     p->timeout_s);
            return -1;
        }
        const struct timespec ts = {.tv_sec = 0, .tv_nsec = 50000000L};
        (void)nanosleep(&ts, NULL);
    }
}

int sil_pil_open(sil_pil_t *p, const sil_pil_config_t *pc, const epac_settings_t *s,
                 float force_limit_n, const sil_port_t *port, bool *config, char *err,
                 size_t err_len)
{
    memset(p, 0, sizeof(*p));
    p->fd = -1;
    p->timeout_s = (pc->timeout_s > 0.0) ? pc->timeout_s : 120.0;
    p->icount = pc->icount;
    *config = false;
    epac_pil_rx_init(&p->rx);
    if (start_qemu(p, pc, err, err_len) != 0) {
        return -1;
    }
    size_t len = 0u;
    if (expect(p, EPAC_PIL_HELLO, &len, err, err_len) != 0) {
        return -1;
    }
    memcpy(p->hello, p->payload, sizeof(p->hello));
    if (p->hello[0] != EPAC_PIL_PROTO) {
        snprintf(err, err_len, "PIL image speaks link protocol %u, this host %u: rebuild it",
                 (unsigned)p->hello[0], (unsigned)EPAC_PIL_PROTO);
        return -1;
    }
    /* the store first: the MCU's drive reads it in its init */
    uint8_t payload[EPAC_PIL_MAX_PAYLOAD];
    if (port->store_path != NULL) {
        size_t n = 0u;
        const epac_status_t st = sil_port_store_read(port, &payload[1], sizeof(payload) - 1u, &n);
        payload[0] = (st == EPAC_OK || st == EPAC_ERR_EMPTY) ? 1u : 2u;
        if (st != EPAC_OK) {
            n = 0u;
        }
        if (send_frame(p, EPAC_PIL_STORE, payload, 1u + n, err, err_len) != 0) {
            return -1;
        }
    }
    uint32_t bits = 0u;
    memcpy(&bits, &force_limit_n, sizeof(bits));
    for (unsigned i = 0; i < 4u; i++) {
        payload[i] = (uint8_t)(bits >> (8u * i));
    }
    /* rob_vel_avg auto: the velocity the board receives is this host's
     * sensor's (TICK sends a velocity), so the answer is this port's, as in
     * the host SIL, and the board gets it resolved */
    epac_settings_t sent = *s;
    if (sent.comp.robust.vel_avg == EPAC_ROB_VEL_AVG_AUTO) {
        sent.comp.robust.vel_avg = sil_port_velocity_is_mean(port) ? 1.0f : 0.0f;
    }
    size_t rec_len = 0u;
    size_t count = 0u;
    if (epac_param_record_write(&sent, false, 0u, &payload[4], sizeof(payload) - 4u, &rec_len,
                                &count) != EPAC_OK) {
        snprintf(err, err_len, "PIL: the settings do not fit a record");
        *config = true;
        return -1;
    }
    if (send_frame(p, EPAC_PIL_SETUP, payload, 4u + rec_len, err, err_len) != 0 ||
        expect(p, EPAC_PIL_READY, &len, err, err_len) != 0) {
        return -1;
    }
    memcpy(p->ready, p->payload, sizeof(p->ready));
    if (p->ready[0] != (uint8_t)EPAC_OK) {
        const epac_param_info_t *info = epac_param_info((epac_param_id_t)p->ready[1]);
        snprintf(err, err_len, "the MCU refused the settings: parameter '%s': %s",
                 info ? info->name : "?", epac_status_str((epac_status_t)p->ready[0]));
        *config = true;
        return -1;
    }
    return 0;
}

/* A ParamSave of the MCU's drive: into the store's file. */
static int store_write(sil_pil_t *p, sil_port_t *port, size_t len, char *err, size_t err_len)
{
    const epac_status_t st = sil_port_store_put(port, p->payload, len);
    const uint8_t ack = (uint8_t)st;
    return send_frame(p, EPAC_PIL_STORE_ACK, &ack, 1u, err, err_len);
}

int sil_pil_tick(sil_pil_t *p, sil_port_t *port, sil_bus_t *bus, int ep,
                 epac_status_t *tick_status, epac_drive_status_t *st, char *err, size_t err_len)
{
    epac_pil_tick_t t;
    memset(&t, 0, sizeof(t));
    t.seq = ++p->seq;
    t.time_us = (uint32_t)(port->time_us & 0xFFFFFFFFu);
    t.enc_kind = 0u;
    float v = 0.0f;
    t.enc_status = (uint8_t)((sil_port_sample_encoder(port, &v) == EPAC_OK) ? 0u : 1u);
    memcpy(&t.enc_value, &v, sizeof(t.enc_value));
    int32_t count = 0;
    t.count_kind = (uint8_t)((sil_port_sample_count(port, &count) == EPAC_OK) ? 1u : 0u);
    t.count = (uint32_t)count;
    while (bus != NULL && t.n_rx < EPAC_PIL_MAX_CAN && sil_bus_recv(bus, ep, &t.rx[t.n_rx]) == 1) {
        t.n_rx++;
    }
    uint8_t payload[EPAC_PIL_MAX_PAYLOAD];
    const size_t n = epac_pil_put_tick(payload, &t);
    if (send_frame(p, EPAC_PIL_TICK, payload, n, err, err_len) != 0) {
        return -1;
    }
    bool have_status = false;
    unsigned resends = 0u;
    for (;;) {
        uint8_t type = 0u;
        size_t len = 0u;
        if (recv_frame(p, &type, &len, err, err_len) != 0) {
            return -1;
        }
        if (type == EPAC_PIL_STORE_WRITE) {
            if (store_write(p, port, len, err, err_len) != 0) {
                return -1;
            }
        } else if (type == EPAC_PIL_STATUS && len == 4u + EPAC_PIL_STATUS_BYTES) {
            const uint32_t seq = epac_le_get_u32(&p->payload[0]);
            have_status = seq == t.seq && epac_pil_get_status(&p->payload[4], len - 4u, st);
        } else if (type == EPAC_PIL_REPLY) {
            epac_pil_reply_t r;
            if (!epac_pil_get_reply(p->payload, len, &r) || r.seq != t.seq || !have_status) {
                snprintf(err, err_len, "PIL link: a REPLY that does not answer tick %u",
                         (unsigned)t.seq);
                return -1;
            }
            *tick_status = (epac_status_t)r.status;
            (void)sil_port_command(port, r.u_n, r.amp_enable != 0u);
            for (uint8_t i = 0u; i < r.n_tx; i++) {
                if (bus == NULL || sil_bus_send(bus, ep, &r.tx[i]) != 0) {
                    p->bridge_drops++;
                }
            }
            if (p->icount) {   /* without -icount the counter is the virtual clock: no figure */
                if (r.exec_instr > p->exec_instr_max) {
                    p->exec_instr_max = r.exec_instr;
                }
                p->exec_instr_sum += r.exec_instr;
            }
            p->ticks++;
            return 0;
        } else if (type == EPAC_PIL_NAK && resends < PIL_RESENDS_MAX) {
            resends++;   /* the TICK arrived damaged: again (the seq tells a repeat) */
            p->resends++;
            if (send_frame(p, EPAC_PIL_TICK, payload, n, err, err_len) != 0) {
                return -1;
            }
        } else if (type == EPAC_PIL_FAULT) {
            snprintf(err, err_len, "PIL: the MCU faulted in tick %u (kind %u): its fault "
                     "handler dropped the force", (unsigned)t.seq, (unsigned)p->payload[0]);
            return -1;
        } else {
            snprintf(err, err_len, "PIL link: unexpected frame type 0x%02x in tick %u",
                     (unsigned)type, (unsigned)t.seq);
            return -1;
        }
    }
}

int sil_pil_settings(sil_pil_t *p, epac_settings_t *s, char *err, size_t err_len)
{
    size_t len = 0u;
    if (send_frame(p, EPAC_PIL_SETTINGS_QUERY, NULL, 0u, err, err_len) != 0 ||
        expect(p, EPAC_PIL_SETTINGS, &len, err, err_len) != 0) {
        return -1;
    }
    epac_settings_default(s);
    epac_param_id_t bad = EPAC_PARAM_NONE;
    if (epac_param_record_apply_entries(s, p->payload, len, true, NULL, NULL, &bad) != EPAC_OK) {
        snprintf(err, err_len, "PIL link: the MCU's settings record is not readable");
        return -1;
    }
    return 0;
}

void sil_pil_close(sil_pil_t *p)
{
    if (p->fd >= 0) {
        char err[64];
        (void)send_frame(p, EPAC_PIL_QUIT, NULL, 0u, err, sizeof(err));
    }
    const double deadline = mono_s() + 30.0;
    while (p->qemu > 0 && qemu_running(p) && mono_s() < deadline) {
        const struct timespec ts = {.tv_sec = 0, .tv_nsec = 20000000L};
        (void)nanosleep(&ts, NULL);
    }
    if (p->qemu > 0) {
        (void)kill(p->qemu, SIGKILL);
        (void)waitpid(p->qemu, NULL, 0);
        p->qemu = 0;
    }
    if (p->fd >= 0) {
        (void)close(p->fd);
        p->fd = -1;
    }
    if (p->dir[0] != '\0') {
        char path[320];
        snprintf(path, sizeof(path), "%s/usart1.sock", p->dir);
        (void)unlink(path);
        snprintf(path, sizeof(path), "%s/qemu.log", p->dir);
        (void)unlink(path);
        (void)rmdir(p->dir);
        p->dir[0] = '\0';
    }
}
