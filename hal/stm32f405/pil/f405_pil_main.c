/*
 * f405_pil_main.c - the PIL image: the same firmware, startup, clock code and
 * tick interrupt as the board image, with the I/O over USART1 instead of the
 * encoder timer, the DAC and bxCAN (QEMU models none of those; it models the
 * USART).  Lock step with the host (hal/pil/epac_pil_link.h):
 *
 *   host TICK (time, encoder reading, CAN frames in)
 *     -> the tick interrupt (TIM3's vector, pended in the NVIC by main) runs
 *        epac_drive_tick exactly as on the board
 *     -> REPLY (force, observer state, α̂, CAN frames out)
 *
 * The drive's clock is the host's time_us, so the watchdog, heartbeat and
 * telemetry follow simulated time as in the SIL.  The encoder reading is a
 * velocity (ideal sensor, as the SIL's default) or a count, which then goes
 * through the board's counts -> velocity logic (f405_encoder.c: wrap, jump
 * and stall checks) with the amplifier enable following the drive state.
 * The actuator is ideal (no limit), as the SIL's port.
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
#include "epac/epac_drive.h"
#include "epac_hal.h"
#include "f405_board.h"
#include "f405_encoder.h"
#include "f405_regs.h"
#include "f405_semihost.h"
#include "pil/epac_pil_link.h"

int main(void);
void TIM3_IRQHandler(void);
void f405_nvic_enable(uint32_t irq, uint32_t prio);

/* instances this image owns */
epac_drive_t f405_drive;
static f405_clock_status_t pil_clock;
static f405_enc_t pil_enc;
static epac_pil_rx_t pil_rx;
static epac_pil_tick_t pil_in;           /* the TICK being served */
static epac_pil_reply_t pil_out;         /* its REPLY */
static epac_drive_status_t pil_status;   /* the drive's snapshot after the tick */
static uint8_t pil_rx_next;              /* next CAN frame of pil_in to deliver */
static volatile float pil_force_n;       /* the force the port holds [N] */
static volatile uint8_t pil_amp_enable;  /* the amplifier enable the port holds */
static volatile bool pil_tick_done;
static epac_status_t pil_tick_status;
static uint32_t pil_last_seq;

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

static void send(uint8_t type, const uint8_t *payload, size_t len)
{
    uint8_t frame[EPAC_PIL_MAX_FRAME];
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
    return f405_enc_step(&pil_enc, pil_in.enc_value, pil_force_n, pil_amp_enable != 0u,
                         v_m_per_s);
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
    return INFINITY;
}

uint32_t epac_hal_time_us(void)
{
    return pil_in.time_us;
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
    pil_tick_status = epac_drive_tick(&f405_drive);
    epac_drive_status(&f405_drive, &pil_status);
    pil_amp_enable = (pil_status.state == EPAC_STATE_OPERATION_ENABLED) ? 1u : 0u;
    /* instructions of the tick when QEMU runs with -icount shift=0 */
    pil_out.exec_instr = F405_TIM2->CNT - t0;
    pil_tick_done = true;
}

static void run_tick(void)
{
    pil_rx_next = 0u;
    pil_out = (epac_pil_reply_t){0};
    pil_out.seq = pil_in.seq;
    pil_tick_done = false;
    F405_NVIC_ISPR(F405_IRQ_TIM3 / 32u) = 1u << (F405_IRQ_TIM3 % 32u);
    __asm__ volatile("dsb\n\tisb" ::: "memory");
    while (!pil_tick_done) {
    }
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
        (void)epac_drive_tick(NULL);                          /* EPAC_ASSERT(d != NULL) */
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
    const epac_status_t enc_st = f405_enc_init(&pil_enc, &bcfg.enc);
    epac_config_f32_t cfg;
    epac_config_default_f32(&cfg);
    epac_drive_config_t dcfg;
    epac_drive_config_default(&dcfg);
    epac_param_id_t bad = EPAC_PARAM_NONE;
    const epac_status_t st = epac_drive_init(&f405_drive, &cfg, &dcfg, &bad);
    const uint8_t hello[4] = { EPAC_PIL_PROTO, (uint8_t)((st != EPAC_OK) ? st : enc_st),
                               (uint8_t)pil_clock.source, 0u };
    send(EPAC_PIL_HELLO, hello, sizeof(hello));

    epac_pil_rx_init(&pil_rx);
    for (;;) {
        uint8_t type = 0u;
        const uint8_t *payload = NULL;
        size_t len = 0u;
        const uint32_t bad_before = pil_rx.crc_errors;
        const bool got = epac_pil_rx_push(&pil_rx, usart_read(), &type, &payload, &len);
        if (pil_rx.crc_errors != bad_before) {
            const uint8_t nak[5] = { 1u, (uint8_t)pil_last_seq, (uint8_t)(pil_last_seq >> 8),
                                     (uint8_t)(pil_last_seq >> 16), (uint8_t)(pil_last_seq >> 24) };
            send(EPAC_PIL_NAK, nak, sizeof(nak));
        }
        if (!got) {
            continue;
        }
        if (type == EPAC_PIL_TICK && epac_pil_get_tick(payload, len, &pil_in)) {
            if (pil_in.seq != pil_last_seq || pil_last_seq == 0u) {
                run_tick();                       /* a repeat is answered, not re-run */
                pil_last_seq = pil_in.seq;
            }
            uint8_t p[EPAC_PIL_MAX_PAYLOAD];
            send(EPAC_PIL_REPLY, p, epac_pil_put_reply(p, &pil_out));
        } else if (type == EPAC_PIL_QUIT) {
            f405_sh_exit(0u);
        } else if (type == EPAC_PIL_INJECT && len == 1u) {
            inject(payload[0]);
        } else {
            const uint8_t nak[5] = { 2u, (uint8_t)pil_last_seq, (uint8_t)(pil_last_seq >> 8),
                                     (uint8_t)(pil_last_seq >> 16), (uint8_t)(pil_last_seq >> 24) };
            send(EPAC_PIL_NAK, nak, sizeof(nak));
        }
    }
}
