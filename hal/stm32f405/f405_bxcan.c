/*
 * f405_bxcan.c - bxCAN1 at 1 Mbit/s, classic frames (RM0090 chapter 32).
 *
 * - Filters: bank 0 in dual 16-bit mask mode, FIFO 0: the node's 32 ids
 *   (node << 5 | cmd) and the broadcast node's (63 << 5 | cmd); standard
 *   ids only.  Everything else never reaches the CPU.
 * - Receive: the FIFO 0 interrupt (priority below the tick) moves frames
 *   into a bounded ring (f405_can_util.h); a full ring drops and counts,
 *   a hardware FIFO overrun (FOVR0) is counted too.
 * - Transmit: epac_hal_can_send puts a frame into a free mailbox or says
 *   EPAC_ERR_BUSY; the drive's priority queue keeps the rest.  TXFP sends
 *   in request order, so the queue's priorities decide the bus order.
 *   Only the tick writes mailboxes: no transmit interrupt is needed.
 * - Errors: ABOM recovers from bus-off by itself (after 128 x 11 recessive
 *   bits); the tick reads ESR each period, so every bus-off (which lasts at
 *   least 1.4 ms at 1 Mbit/s) is counted; TEC/REC/LEC are kept for the
 *   heartbeat.  While bus-off no SetVelocity arrives, so the drive's
 *   watchdog trips: a bus-off leaves the drive safe.
 */
#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_le.h"
#include "f405_board.h"
#include "f405_can_util.h"
#include "f405_regs.h"

#define INIT_TIMEOUT_LOOPS 200000u   /* > 10 ms at 168 MHz; 11 recessive bits = 11 us */

void f405_nvic_enable(uint32_t irq, uint32_t prio);

static f405_can_ring_t *rx_ring;   /* owned by the image's main */
static f405_can_status_t can_status;

static bool wait_msr(uint32_t mask, uint32_t want)
{
    for (uint32_t i = 0u; i < INIT_TIMEOUT_LOOPS; i++) {
        if ((F405_CAN1->MSR & mask) == want) {
            return true;
        }
    }
    return false;
}

epac_status_t f405_can_init(uint32_t pclk1_hz, uint8_t node_id, f405_can_ring_t *ring)
{
    rx_ring = ring;
    f405_can_ring_init(rx_ring);
    can_status = (f405_can_status_t){0};
    f405_can_timing_t tm;
    if (f405_can_timing(pclk1_hz, F405_CAN_BITRATE, &tm) != EPAC_OK) {
        return EPAC_ERR_RANGE;
    }
    F405_RCC->APB1ENR |= RCC_APB1ENR_CAN1EN;
    (void)F405_RCC->APB1ENR;
    f405_can_t *c = F405_CAN1;
    c->MCR = CAN_MCR_INRQ;                                  /* leaves sleep, asks for init */
    bool ok = wait_msr(CAN_MSR_INAK | CAN_MSR_SLAK, CAN_MSR_INAK);
    c->MCR = CAN_MCR_INRQ | CAN_MCR_ABOM | CAN_MCR_TXFP | CAN_MCR_DBF;
    c->BTR = tm.btr;

    c->FMR |= CAN_FMR_FINIT;
    c->FA1R &= ~1u;
    c->FM1R &= ~1u;                                         /* mask mode */
    c->FS1R &= ~1u;                                         /* dual 16-bit */
    c->FFA1R &= ~1u;                                        /* FIFO 0 */
    c->FB[0].R1 = f405_can_filter16((uint16_t)((uint32_t)node_id << 5), 0x7E0u);
    c->FB[0].R2 = f405_can_filter16((uint16_t)(63u << 5), 0x7E0u);
    c->FA1R |= 1u;
    c->FMR &= ~CAN_FMR_FINIT;

    c->IER = CAN_IER_FMPIE0 | CAN_IER_FOVIE0;
    f405_nvic_enable(F405_IRQ_CAN1_RX0, F405_PRIO_CAN_RX);
    c->MCR &= ~CAN_MCR_INRQ;                                /* join the bus */
    ok = wait_msr(CAN_MSR_INAK, 0u) && ok;
    can_status.init_ok = ok;
    return ok ? EPAC_OK : EPAC_ERR_STATE;
}

/* FIFO 0: at most the three frames it can hold, then return. */
void CAN1_RX0_IRQHandler(void);
void CAN1_RX0_IRQHandler(void)
{
    f405_can_t *c = F405_CAN1;
    for (uint32_t n = 0u; n < 3u && (c->RFR[0] & CAN_RFR_FMP_MASK) != 0u; n++) {
        const f405_can_mailbox_t *mb = &c->RX[0];
        const uint32_t ir = mb->IR;
        const uint32_t dtr = mb->DTR;
        const uint32_t lo = mb->DLR;
        const uint32_t hi = mb->DHR;
        c->RFR[0] = CAN_RFR_RFOM;                           /* release the slot */
        epac_can_frame_t f;
        f.flags = 0u;
        if ((ir & CAN_IR_IDE) != 0u) {
            f.id = ir >> CAN_IR_EXID_POS;
            f.flags |= EPAC_CAN_FLAG_EXT;
        } else {
            f.id = ir >> CAN_IR_STID_POS;
        }
        if ((ir & CAN_IR_RTR) != 0u) {
            f.flags |= EPAC_CAN_FLAG_RTR;
        }
        f.dlc = (uint8_t)(dtr & 0xFu);
        for (uint32_t i = 0u; i < 4u; i++) {
            f.data[i] = (uint8_t)(lo >> (8u * i));
            f.data[4u + i] = (uint8_t)(hi >> (8u * i));
        }
        for (uint32_t i = (f.dlc < 8u) ? f.dlc : 8u; i < 8u; i++) {
            f.data[i] = 0u;                                 /* bytes past dlc are 0 */
        }
        (void)f405_can_ring_push(rx_ring, &f);
    }
    if ((c->RFR[0] & CAN_RFR_FOVR) != 0u) {
        can_status.rx_fifo_overruns++;
        c->RFR[0] = CAN_RFR_FOVR;                           /* rc_w1 */
    }
}

epac_status_t f405_can_receive(epac_can_frame_t *f)
{
    return f405_can_ring_pop(rx_ring, f) ? EPAC_OK : EPAC_ERR_EMPTY;
}

epac_status_t f405_can_send(const epac_can_frame_t *f)
{
    f405_can_t *c = F405_CAN1;
    const uint32_t tsr = c->TSR;
    if ((tsr & CAN_TSR_TME_ALL) == 0u) {
        can_status.tx_busy++;
        return EPAC_ERR_BUSY;
    }
    const uint32_t box = (tsr >> CAN_TSR_CODE_POS) & 3u;   /* the next free one */
    if (box > 2u) {
        can_status.tx_busy++;
        return EPAC_ERR_BUSY;
    }
    f405_can_mailbox_t *mb = &c->TX[box];
    uint32_t ir;
    if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
        ir = ((f->id & 0x1FFFFFFFu) << CAN_IR_EXID_POS) | CAN_IR_IDE;
    } else {
        ir = (f->id & 0x7FFu) << CAN_IR_STID_POS;
    }
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
        ir |= CAN_IR_RTR;
    }
    const uint8_t dlc = (f->dlc > 8u) ? 8u : f->dlc;
    mb->IR = ir;
    mb->DTR = dlc;
    mb->DLR = epac_le_get_u32(&f->data[0]);     /* byte 0 in the register's low byte */
    mb->DHR = epac_le_get_u32(&f->data[4]);
    mb->IR = ir | CAN_TIR_TXRQ;
    return EPAC_OK;
}

void f405_can_poll(void)
{
    const uint32_t esr = F405_CAN1->ESR;
    const bool boff = (esr & CAN_ESR_BOFF) != 0u;
    if (boff && !can_status.bus_off) {
        can_status.bus_off_events++;
    }
    can_status.bus_off = boff;
    can_status.error_passive = (esr & CAN_ESR_EPVF) != 0u;
    can_status.tec = (uint8_t)(esr >> CAN_ESR_TEC_POS);
    can_status.rec = (uint8_t)(esr >> CAN_ESR_REC_POS);
    can_status.lec = (uint8_t)((esr >> CAN_ESR_LEC_POS) & 7u);
    can_status.rx_ring_overflow = rx_ring->overflow;
}

void f405_can_get_status(f405_can_status_t *st)
{
    *st = can_status;
}
