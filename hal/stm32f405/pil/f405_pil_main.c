/*
 * f405_pil_main.c - the PIL image: the same firmware, startup, clock code and
 * tick interrupt as the board image, with the I/O over USART1 instead of the
 * encoder timer, the DAC and bxCAN (QEMU models none of those; it models the
 * USART).  Lock step with the host (hal/pil/epac_pil_link.h):
 *
 *   HELLO; host STORE (optional) and SETUP (the settings, the force limit)
 *     -> epac_node_init as on the board: the defaults, then the store
 *     -> READY
 *   host TICK (time, encoder reading, CAN frames in)
 *     -> the tick interrupt (TIM3's vector, pended in the NVIC by main) runs
 *        epac_node_tick exactly as on the board
 *     -> STATUS (the drive's snapshot) and REPLY (force, observer state, α̂,
 *        CAN frames out)
 *
 * The drive's clock is the host's time_us at the TICK plus the time the
 * MCU's own instructions took since the TICK arrived, counted by its TIM2
 * (free-running on QEMU's 1 GHz timer clock, which -icount shift=0, the
 * PIL's default, advances 1 ns per instruction) and read as the board's
 * 168 MHz core would run them, one instruction per cycle: the watchdog,
 * heartbeat and telemetry follow simulated time as in the SIL, and the clock
 * runs while the tick runs, as the board's TIM5 does (a tick of 600
 * instructions moves it 3 us).  Without -icount TIM2 counts wall time,
 * which a stalled emulator stretches.  The port's status reports
 * that host-paced clock as the nominal one (the MCU's own clock source,
 * which falls back to HSI on QEMU, is in HELLO).  The encoder reading is a
 * velocity (the SIL's sensor model, sampled by the host) or a count, which
 * then goes through the board's counts -> velocity logic (f405_encoder.c:
 * wrap, jump and stall checks) with the amplifier enable the drive set.
 * The actuator's limit is the host's (SETUP).  The parameter store is the
 * host's: STORE hands its record over, a ParamSave goes back as STORE_WRITE
 * and waits for STORE_ACK.
 *
 * Faults: INJECT makes a stack overflow, a bus fault or a failed assertion;
 * the shared fault entry (f405_startup.c) drops the force first (its stores
 * to GPIOB_BSRR and DAC_DHR12R1 show in QEMU's -d unimp log), then this
 * image's report zeroes the port's force and sends a FAULT frame, and waits
 * for QUIT.  Semihosting ends the emulation (QUIT).
 */
#include <math.h>
#include <stddef.h>
#include <stdint.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_hal.h"
#include "epac/epac_node.h"
#include "epac/epac_param_record.h"
#include "f405_board.h"
#include "f405_encoder.h"
#include "f405_regs.h"
#include "f405_semihost.h"
#include "pil/epac_pil_link.h"

int main(void);
void TIM3_IRQHandler(void);
void f405_nvic_enable(uint32_t irq, uint32_t prio);

/* instances this image owns */
epac_node_t f405_node;
static f405_clock_status_t pil_clock;
static f405_enc_t pil_enc;
static f405_enc_config_t pil_enc_cfg;    /* its config (the board's, with enc_res) */
static epac_board_config_t pil_board;    /* the board settings in force */
static epac_pil_rx_t pil_rx;
static epac_pil_tick_t pil_in;           /* the TICK being served */
static epac_pil_reply_t pil_out;         /* its REPLY */
static epac_drive_status_t pil_status;   /* the node's snapshot after the tick */
static uint8_t pil_rx_next;              /* next CAN frame of pil_in to deliver */
static uint32_t pil_tick_ns0;            /* TIM2 when pil_in arrived [instructions
                                            under -icount shift=0] */
static volatile float pil_force_n;       /* the force the port holds [N] */
static volatile uint8_t pil_amp_enable;  /* the amplifier enable the port holds */
static volatile bool pil_tick_done;
static epac_status_t pil_tick_status;
static uint32_t pil_last_seq;
static bool pil_ready;                   /* SETUP done: the drive runs */
static float pil_force_limit_n = INFINITY; /* the host actuator's limit [N] */
static uint8_t pil_store_state;          /* the host's store: 0 none, 1 present,
                                            2 present but unreadable (STORE) */
static uint8_t pil_store[EPAC_PIL_MAX_PAYLOAD]; /* its record */
static size_t pil_store_len;             /* bytes in it, 0 = empty */

/* ---- USART1, polled ------------------------------------------------------------------ */
static void usart_init(uint32_t pclk2_hz)
{
    F405_RCC->APB2ENR |= RCC_APB2ENR_USART1EN;
    (void)F405_RCC->APB2ENR;
    f405_usart_t *u = F405_USART1;
    u->CR1 = 0u;
    u->BRR = (pclk2_hz + 115200u / 2u) / 115200u;        /* oversampling 16 */
    u->CR1 = USART_CR1_UE | USART_CR1_TE | USART_CR1_RE;
}

static void usart_write(const uint8_t *p, size_t n)
{
    for (size_t i = 0; i < n; i++) {
        while ((F405_USART1->SR & USART_SR_TXE) == 0u) {
        }
        F405_USART1->DR = p[i];
    }
}

static uint8_t usart_read(void)
{
    while ((F405_USART1->SR & USART_SR_RXNE) == 0u) {
    }
    return (uint8_t)F405_USART1->DR;
}

/* The frame and payload buffers are the port's, not the stack's: a frame
 * is up to EPAC_PIL_MAX_FRAME bytes (a whole parameter record). */
static uint8_t pil_frame[EPAC_PIL_MAX_FRAME];
static uint8_t pil_payload[EPAC_PIL_MAX_PAYLOAD];

static void send(uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t *frame = pil_frame;
    const size_t n = epac_pil_frame(frame, type, payload, len);
    usart_write(frame, n);
}

/* ---- the HAL over the link -------------------------------------------------------------- */
epac_status_t epac_hal_init(void)
{
    return EPAC_OK;
}

epac_status_t epac_hal_encoder_velocity(float *v_m_per_s)
{
    if (v_m_per_s == NULL || pil_in.enc_status != 0u) {
        return EPAC_ERR_SENSOR;
    }
    if (pil_in.enc_kind == 0u) {
        memcpy(v_m_per_s, &pil_in.enc_value, sizeof(*v_m_per_s));
        return EPAC_OK;
    }
    const uint32_t c = (pil_board.enc_dir < 0.0f) ? 0u - pil_in.enc_value : pil_in.enc_value;
    return f405_enc_step(&pil_enc, c, pil_force_n, pil_amp_enable != 0u,
                         v_m_per_s);
}

bool epac_hal_encoder_velocity_is_mean(void)
{
    /* never asked with rob_vel_avg auto: the host resolves it from its
     * sensor before SETUP (sil_pil.c), and the drive asks only at init,
     * before any TICK says what the readings are */
    return false;
}

epac_status_t epac_hal_motor_force(float force_n)
{
    if (!isfinite(force_n)) {
        pil_force_n = 0.0f;
        return EPAC_ERR_ACTUATOR;
    }
    pil_force_n = force_n;
    return EPAC_OK;
}

float epac_hal_motor_force_limit_n(void)
{
    return pil_force_limit_n;
}

epac_status_t epac_hal_motor_enable(bool enable)
{
    pil_amp_enable = enable ? 1u : 0u;
    return EPAC_OK;
}

/* The position's count: the host's encoder count, through the board's
 * direction; none when the host's port has no count. */
epac_status_t epac_hal_encoder_count(int32_t *count)
{
    if (count == NULL || pil_in.enc_status != 0u) {
        return EPAC_ERR_SENSOR;
    }
    if (pil_in.count_kind == 0u) {
        return EPAC_ERR_UNSUPPORTED;
    }
    const uint32_t c = pil_in.count;
    *count = (int32_t)((pil_board.enc_dir < 0.0f) ? 0u - c : c);
    return EPAC_OK;
}

/* The board settings: kept, the encoder's resolution put into the counts ->
 * velocity logic (the amplifier's are the host's to model: its force limit
 * came with SETUP). */
epac_status_t epac_hal_board_configure(const epac_board_config_t *board,
                                       epac_param_id_t *bad_param)
{
    if (bad_param != NULL) {
        *bad_param = EPAC_PARAM_NONE;
    }
    f405_enc_config_t enc = pil_enc_cfg;
    enc.resolution_m = board->enc_res_m;
    f405_enc_t fresh;
    if (f405_enc_init(&fresh, &enc) != EPAC_OK) {
        if (bad_param != NULL) {
            *bad_param = EPAC_PARAM_ENC_RES;
        }
        return EPAC_ERR_RANGE;
    }
    pil_enc = fresh;
    pil_enc_cfg = enc;
    pil_board = *board;
    return EPAC_OK;
}

void epac_hal_port_status(epac_port_status_t *st)
{
    /* no CAN controller, nothing lost on the link (lock step), and the
     * control clock is the host's */
    *st = (epac_port_status_t){.clock = EPAC_CLOCK_CRYSTAL};
}

epac_status_t epac_hal_param_store_read(uint8_t *buf, size_t cap, size_t *len)
{
    *len = 0u;
    if (pil_store_state == 0u) {
        return EPAC_ERR_UNSUPPORTED;
    }
    if (pil_store_state != 1u) {
        return EPAC_ERR_INPUT;
    }
    if (pil_store_len == 0u) {
        return EPAC_ERR_EMPTY;
    }
    const size_t n = (pil_store_len < cap) ? pil_store_len : cap;
    memcpy(buf, pil_store, n);
    *len = n;
    return EPAC_OK;
}

/* Wait for the next frame of the given type (others: NAK), in the tick. */
static bool wait_frame(uint8_t want, const uint8_t **payload, size_t *len);

epac_status_t epac_hal_param_store_write(const uint8_t *rec, size_t len)
{
    if (pil_store_state == 0u) {
        return EPAC_ERR_UNSUPPORTED;
    }
    if (pil_amp_enable != 0u) {
        return EPAC_ERR_STATE;
    }
    if (len > sizeof(pil_store)) {
        return EPAC_ERR_INPUT;
    }
    send(EPAC_PIL_STORE_WRITE, rec, len);
    const uint8_t *p = NULL;
    size_t n = 0u;
    if (!wait_frame(EPAC_PIL_STORE_ACK, &p, &n) || p[0] != (uint8_t)EPAC_OK) {
        return EPAC_ERR_INPUT;
    }
    memcpy(pil_store, rec, len);
    pil_store_len = len;
    pil_store_state = 1u;   /* readable again, whatever it was */
    return EPAC_OK;
}

uint32_t epac_hal_time_us(void)
{
    /* instructions since the TICK, at the board's F405_SYSCLK_HZ */
    return pil_in.time_us + (F405_TIM2->CNT - pil_tick_ns0) / (F405_SYSCLK_HZ / 1000000u);
}

epac_status_t epac_hal_can_send(const epac_can_frame_t *frame)
{
    if (pil_out.n_tx >= EPAC_PIL_MAX_CAN) {
        return EPAC_ERR_BUSY;
    }
    pil_out.tx[pil_out.n_tx++] = *frame;
    return EPAC_OK;
}

epac_status_t epac_hal_can_receive(epac_can_frame_t *frame)
{
    if (pil_rx_next >= pil_in.n_rx) {
        return EPAC_ERR_EMPTY;
    }
    *frame = pil_in.rx[pil_rx_next++];
    return EPAC_OK;
}

_Noreturn void epac_hal_assert_failed(const char *file, int line)
{
    f405_assert_stop(file, line);
}

/* ---- the tick: TIM3's vector, as on the board, pended by main ----------------------------- */
void TIM3_IRQHandler(void)
{
    const uint32_t t0 = F405_TIM2->CNT;
    pil_tick_status = epac_node_tick(&f405_node);
    /* instructions of the tick when QEMU runs with -icount shift=0 */
    pil_out.exec_instr = F405_TIM2->CNT - t0;
    pil_tick_done = true;
}

static void run_tick(void)
{
    pil_tick_ns0 = F405_TIM2->CNT;   /* the host's time_us is now */
    pil_rx_next = 0u;
    pil_out = (epac_pil_reply_t){0};
    pil_out.seq = pil_in.seq;
    pil_tick_done = false;
    F405_NVIC_ISPR(F405_IRQ_TIM3 / 32u) = 1u << (F405_IRQ_TIM3 % 32u);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    while (!pil_tick_done) {
    }
    epac_node_status(&f405_node, &pil_status);
    const epac_drive_status_t *o = &pil_status;
    pil_out.status = (uint8_t)pil_tick_status;
    pil_out.state = (uint8_t)o->state;
    pil_out.fault = (uint8_t)o->fault;
    pil_out.amp_enable = pil_amp_enable;
    pil_out.u_n = pil_force_n;
    pil_out.v_m_per_s = o->v_m_per_s;
    pil_out.zhat_m = o->zhat_m;
    pil_out.vhat_m_per_s = o->vhat_m_per_s;
    pil_out.alpha_hat = o->alpha_hat;
}

/* ---- fault injection (INJECT) -------------------------------------------------------------- */
static uint32_t overflow_depth(uint32_t n)
{
    volatile uint8_t pad[256];
    pad[n % 256u] = (uint8_t)n;
    if (n == 0xFFFFFFFFu) {
        return 0u;                /* unreachable: the 8 KiB stack ends first */
    }
    return overflow_depth(n + 1u) + pad[(n + 1u) % 256u];
}

static void inject(uint8_t kind)
{
    switch (kind) {
    case 1u:
        (void)overflow_depth(0u);
        break;
    case 2u:
        (void)*(volatile uint32_t *)(uintptr_t)0x60000000u;   /* FSMC bank: nothing there */
        break;
    case 3u:
        (void)epac_node_tick(NULL);                           /* EPAC_ASSERT(n != NULL) */
        break;
    default:
        break;
    }
}

static void send_fault(uint8_t kind, uint32_t ipsr)
{
    uint8_t p[10];
    p[0] = kind;
    for (uint32_t i = 0u; i < 4u; i++) {
        p[1u + i] = (uint8_t)(ipsr >> (8u * i));
    }
    const float u = pil_force_n;
    uint32_t bits;
    memcpy(&bits, &u, sizeof(bits));
    for (uint32_t i = 0u; i < 4u; i++) {
        p[5u + i] = (uint8_t)(bits >> (8u * i));
    }
    p[9] = pil_amp_enable;
    send(EPAC_PIL_FAULT, p, sizeof(p));
}

/* After a fault: the port's force and enable off, tell the host, wait for QUIT. */
static _Noreturn void fault_tail(uint8_t kind, uint32_t ipsr)
{
    pil_force_n = 0.0f;
    pil_amp_enable = 0u;
    send_fault(kind, ipsr);
    epac_pil_rx_init(&pil_rx);
    for (;;) {
        uint8_t type = 0u;
        const uint8_t *payload = NULL;
        size_t len = 0u;
        if (epac_pil_rx_push(&pil_rx, usart_read(), &type, &payload, &len) &&
            type == EPAC_PIL_QUIT) {
            f405_sh_exit(0u);
        }
    }
}

_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return)
{
    (void)sp;
    (void)exc_return;
    uint32_t ipsr;
    __asm__ volatile("mrs %0, ipsr" : "=r"(ipsr));
    f405_fault_record.magic = F405_FAULT_MAGIC;
    f405_fault_record.ipsr = ipsr & 0x1FFu;
    f405_fault_record.cfsr = F405_SCB->CFSR;
    fault_tail(0u, ipsr & 0x1FFu);
}

_Noreturn void f405_assert_stop(const char *file, int line)
{
    f405_safe_state();
    __asm__ volatile("cpsid i" ::: "memory");
    f405_fault_record.magic = F405_FAULT_MAGIC;
    f405_fault_record.file = file;
    f405_fault_record.line = line;
    fault_tail(1u, 0u);
}

/* ---- set-up ---------------------------------------------------------------------------- */
static void send_nak(uint8_t reason)
{
    const uint8_t nak[5] = { reason, (uint8_t)pil_last_seq, (uint8_t)(pil_last_seq >> 8),
                             (uint8_t)(pil_last_seq >> 16), (uint8_t)(pil_last_seq >> 24) };
    send(EPAC_PIL_NAK, nak, sizeof(nak));
}

/* The next good frame from the host; NAK for each damaged one. */
static void next_frame(uint8_t *type, const uint8_t **payload, size_t *len)
{
    for (;;) {
        const uint32_t bad_before = pil_rx.crc_errors;
        const bool got = epac_pil_rx_push(&pil_rx, usart_read(), type, payload, len);
        if (pil_rx.crc_errors != bad_before) {
            send_nak(1u);
        }
        if (got) {
            return;
        }
    }
}

static bool wait_frame(uint8_t want, const uint8_t **payload, size_t *len)
{
    uint8_t type = 0u;
    for (;;) {
        next_frame(&type, payload, len);
        if (type == want) {
            return true;
        }
        if (type == EPAC_PIL_QUIT) {
            f405_sh_exit(0u);
        }
        send_nak(2u);
    }
}

/* SETUP: the settings on the firmware's defaults (every parameter may be
 * given, dt and node_id included: they are this port's), then the drive's
 * own init, which reads the store. */
static void setup(const uint8_t *p, size_t len)
{
    uint8_t ready[4] = {0u, 0u, (uint8_t)EPAC_STORE_NO_STORE, 0u};
    uint32_t bits = 0u;
    for (uint32_t i = 0u; i < 4u; i++) {
        bits |= (uint32_t)p[i] << (8u * i);
    }
    float limit;
    memcpy(&limit, &bits, sizeof(limit));
    epac_settings_t s;
    epac_settings_default(&s);
    epac_param_id_t bad = EPAC_PARAM_NONE;
    epac_status_t st = (limit > 0.0f) ? EPAC_OK : EPAC_ERR_RANGE;   /* +Inf: none; NaN fails */
    if (st == EPAC_OK) {
        pil_force_limit_n = limit;
        st = epac_param_record_apply(&s, &p[4], len - 4u, true, NULL, NULL, &bad);
    }
    if (st == EPAC_OK) {
        st = epac_node_init(&f405_node, &s.comp, &s.drive, &bad);
    }
    if (st == EPAC_OK) {
        epac_node_status(&f405_node, &pil_status);
        ready[2] = (uint8_t)pil_status.store_boot.result;
        pil_ready = true;
    }
    ready[0] = (uint8_t)st;
    ready[1] = (uint8_t)bad;
    send(EPAC_PIL_READY, ready, sizeof(ready));
}

static void send_settings(void)
{
    epac_settings_t s;
    epac_drive_settings(&f405_node.drive, &s);
    uint8_t rec[EPAC_PARAM_RECORD_MAX_BYTES];
    size_t len = 0u;
    size_t count = 0u;
    (void)epac_param_record_write(&s, false, 0u, rec, sizeof(rec), &len, &count);
    send(EPAC_PIL_SETTINGS, rec, len);
}

/* ---- main ------------------------------------------------------------------------------------ */
int main(void)
{
    f405_clock_init(&pil_clock);
    usart_init(pil_clock.pclk2_hz);
    /* TIM2 free-running at prescaler 1: instructions under -icount shift=0 */
    F405_TIM2->PSC = 0u;
    F405_TIM2->ARR = 0xFFFFFFFFu;
    F405_TIM2->EGR = TIM_EGR_UG;
    F405_TIM2->CR1 = TIM_CR1_CEN;
    f405_nvic_enable(F405_IRQ_TIM3, F405_PRIO_TICK);

    f405_board_config_t bcfg;
    f405_board_config_default(&bcfg);
    pil_enc_cfg = bcfg.enc;
    epac_drive_config_t dcfg_default;
    epac_drive_config_default(&dcfg_default);
    pil_board = dcfg_default.board;
    const epac_status_t enc_st = f405_enc_init(&pil_enc, &bcfg.enc);
    const uint8_t hello[4] = { EPAC_PIL_PROTO, (uint8_t)enc_st, (uint8_t)pil_clock.source, 0u };
    send(EPAC_PIL_HELLO, hello, sizeof(hello));

    epac_pil_rx_init(&pil_rx);
    for (;;) {
        uint8_t type = 0u;
        const uint8_t *payload = NULL;
        size_t len = 0u;
        next_frame(&type, &payload, &len);
        if (type == EPAC_PIL_TICK && pil_ready && epac_pil_get_tick(payload, len, &pil_in)) {
            if (pil_in.seq != pil_last_seq || pil_last_seq == 0u) {
                run_tick();                       /* a repeat is answered, not re-run */
                pil_last_seq = pil_in.seq;
            }
            uint8_t *p = pil_payload;
            p[0] = (uint8_t)pil_out.seq;
            p[1] = (uint8_t)(pil_out.seq >> 8);
            p[2] = (uint8_t)(pil_out.seq >> 16);
            p[3] = (uint8_t)(pil_out.seq >> 24);
            send(EPAC_PIL_STATUS, p, 4u + epac_pil_put_status(&p[4], &pil_status));
            send(EPAC_PIL_REPLY, p, epac_pil_put_reply(p, &pil_out));
        } else if (type == EPAC_PIL_STORE && !pil_ready && len - 1u <= sizeof(pil_store)) {
            pil_store_state = payload[0];
            pil_store_len = len - 1u;
            memcpy(pil_store, &payload[1], pil_store_len);
        } else if (type == EPAC_PIL_SETUP && !pil_ready) {
            setup(payload, len);
        } else if (type == EPAC_PIL_SETTINGS_QUERY && pil_ready) {
            send_settings();
        } else if (type == EPAC_PIL_QUIT) {
            f405_sh_exit(0u);
        } else if (type == EPAC_PIL_INJECT && len == 1u) {
            inject(payload[0]);
        } else {
            send_nak(2u);
        }
    }
}
