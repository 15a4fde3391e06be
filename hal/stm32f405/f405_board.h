/*
 * f405_board.h - the STM32F405 board port of epac: pins, interrupt
 * priorities, the board parameters with their defaults, and the drivers'
 * interfaces.  The target is a lab linear-motor stage: a quadrature encoder
 * on TIM2, a torque-mode servo amplifier commanded by DAC1 with an enable
 * line, CAN on bxCAN1.
 *
 * Pins (STM32F405RG, LQFP64):
 *   PA0  TIM2_CH1 (AF1)   encoder A        PA1  TIM2_CH2 (AF1)  encoder B
 *   PA4  DAC_OUT1 (analog) amplifier command, 0..3.3 V into the level shifter
 *   PB12 GPIO out, push-pull, active high: amplifier enable.  The board needs
 *        an external pull-down on this line: during reset, in a lock-up and
 *        before the firmware runs the pin floats, and the amplifier must then
 *        be disabled by hardware.
 *   PB8  CAN1_RX (AF9)     PB9  CAN1_TX (AF9)   to a 3.3 V CAN transceiver
 *   PA9  USART1_TX (AF7)   PA10 USART1_RX (AF7) (the PIL link; unused on the board)
 *   PH0/PH1 the 8 MHz HSE crystal.
 *
 * Timers: TIM2 encoder (32-bit), TIM3 control tick interrupt, TIM5 the
 * 32-bit free-running microsecond clock.
 *
 * Interrupt priorities (4 bits, lower = more urgent): the control tick (TIM3)
 * 1 preempts the CAN RX FIFO interrupt 3, so a frame storm cannot delay the
 * tick; the RX interrupt takes at most the FIFO's 3 frames per entry.
 *
 * Contexts: epac_hal_init runs in main before the tick starts; the drive tick
 * and every other HAL function run in the TIM3 interrupt; only the
 * RX FIFO interrupt touches the receive ring's head (the tick owns its tail).
 */
#ifndef F405_BOARD_H
#define F405_BOARD_H

#include <stdbool.h>
#include <stdint.h>
#include "epac/epac_status.h"
#include "epac/epac_hal.h"
#include "f405_can_util.h"
#include "f405_dac.h"
#include "f405_encoder.h"
#include "f405_regs.h"

#define F405_HSE_HZ 8000000u
#define F405_HSI_HZ 16000000u
#define F405_SYSCLK_HZ 168000000u

#define F405_AMP_EN_GPIO F405_GPIOB
#define F405_AMP_EN_PIN 12u
#define F405_AMP_EN_BSRR_OFF (1u << (F405_AMP_EN_PIN + 16u))
#define F405_AMP_EN_BSRR_ON (1u << F405_AMP_EN_PIN)

#define F405_PRIO_TICK 1u
#define F405_PRIO_CAN_RX 3u
#define F405_PRIO_USART 3u

#define F405_CAN_BITRATE 1000000u

/** Board parameters (the amplifier and the encoder of the stage). */
typedef struct {
    f405_dac_config_t dac;      /**< N -> V scaling, offset, limit */
    f405_enc_config_t enc;      /**< resolution, plausibility, stall rule */
    uint32_t ctrl_rate_hz;      /**< control tick rate [Hz] (1/dt of the drive) */
    uint8_t node_id;            /**< CAN node 1..62 (filters) */
} f405_board_config_t;

/** Defaults: DAC zero at 1.65 V, 2000 N for ±1.65 V (a ±10 V amplifier input
 *  behind a x6.06 level shifter); encoder 1 µm/count, v_max 20 m/s, stall
 *  check above 400 N (twice the paper's break-away force f_M) after 1
 *  tolerated period; 1 kHz; node 1. */
void f405_board_config_default(f405_board_config_t *cfg);

/* ---- clock ------------------------------------------------------------------- */
typedef enum {
    F405_CLK_HSE_PLL = 0,   /**< 8 MHz crystal, PLL to 168 MHz: the intended clock */
    F405_CLK_HSI_PLL = 1,   /**< HSE did not start: internal RC (±1 %), PLL to 168 MHz */
    F405_CLK_HSI = 2,       /**< the PLL did not lock either: HSI 16 MHz directly */
} f405_clk_source_t;

typedef struct {
    f405_clk_source_t source;   /**< what the core runs on */
    uint32_t sysclk_hz;         /**< core clock */
    uint32_t pclk1_hz;          /**< APB1 (CAN, TIM2/3/5 bus) */
    uint32_t pclk2_hz;          /**< APB2 (USART1) */
    uint32_t tim_apb1_hz;       /**< TIM2/3/5 kernel clock (2 x PCLK1 when APB1 is divided) */
    bool hse_timeout;           /**< HSERDY did not come within the bound */
    bool pll_timeout;           /**< PLLRDY (or the switch to the PLL) did not come */
    uint32_t reset_flags;       /**< RCC_CSR reset flags at boot (then cleared) */
} f405_clock_status_t;

/** Bring the clock tree up, every wait bounded by SysTick (HSE 5 ms, PLL
 *  2 ms, switch 1 ms); falls back HSE -> HSI+PLL -> HSI and says so. */
void f405_clock_init(f405_clock_status_t *st);

/* ---- bxCAN1 ------------------------------------------------------------------------ */
typedef struct {
    bool init_ok;               /**< entered and left init mode within the bounds */
    uint8_t tec;                /**< transmit error counter (ESR) */
    uint8_t rec;                /**< receive error counter (ESR) */
    uint8_t lec;                /**< last error code (ESR) */
    bool bus_off;               /**< in bus-off now (recovers by itself: ABOM) */
    bool error_passive;         /**< TEC or REC > 127 */
    uint32_t bus_off_events;    /**< entries into bus-off seen by the tick */
    uint32_t rx_fifo_overruns;  /**< frames the hardware FIFO lost (FOVR0) */
    uint32_t rx_ring_overflow;  /**< frames the software ring lost */
    uint32_t tx_busy;           /**< sends refused: no free mailbox */
} f405_can_status_t;

/** Init bxCAN1 at 1 Mbit/s with the node's filters; ring: the receive ring,
 *  storage owned by the caller (like the drive instance). */
epac_status_t f405_can_init(uint32_t pclk1_hz, uint8_t node_id, f405_can_ring_t *ring);
/** Once per tick: read ESR, count bus-off entries. */
void f405_can_poll(void);
void f405_can_get_status(f405_can_status_t *st);
epac_status_t f405_can_send(const epac_can_frame_t *f);
epac_status_t f405_can_receive(epac_can_frame_t *f);

/* ---- peripherals ------------------------------------------------------------------ */
void f405_gpio_init(void);
void f405_encoder_timer_init(void);
uint32_t f405_encoder_count(void);
void f405_us_clock_init(uint32_t tim_hz);
void f405_dac_hw_init(uint16_t zero_code);
void f405_dac_write(uint16_t code);
void f405_amp_enable(bool on);
bool f405_amp_enabled(void);
/** Start the control tick interrupt at rate_hz (TIM3). */
epac_status_t f405_tick_timer_start(uint32_t tim_hz, uint32_t rate_hz);
/** At the start of the tick interrupt: clear its flag. */
void f405_tick_ack(void);
/** At the end: true when the next period already began (an overrun). */
bool f405_tick_overran(void);
/** IWDG: about 20 ms (LSI 32 kHz, /4, reload 159; 13.6..37.6 ms over the
 *  LSI's 17..47 kHz spread); cannot be stopped once started. */
void f405_iwdg_start(void);
void f405_iwdg_refresh(void);
/** Freeze TIM2/3/5, the IWDG and CAN1 while a debugger halts the core. */
void f405_debug_freeze(void);

/* ---- safe state and faults ---------------------------------------------------------- */
/** The DAC code for 0 N, read by the fault handlers (set by epac_hal_init;
 *  before that, mid-scale of the default configuration). */
extern volatile uint32_t f405_dac_zero_code;

/** The GPIOB_BSRR words that switch the amplifier enable off and on, as the
 *  board's polarity (enable_active_high) wants them; read by the fault
 *  handlers.  Active high until the drive's init configures the board. */
extern volatile uint32_t f405_amp_off_bsrr;
extern volatile uint32_t f405_amp_on_bsrr;

/** The enable's polarity: active_high true drives the pin high to enable. */
void f405_amp_polarity(bool active_high);

/** Amplifier enable off, DAC to the zero-force code: two stores. */
static inline void f405_safe_state(void)
{
    F405_AMP_EN_GPIO->BSRR = f405_amp_off_bsrr;
    F405_DAC->DHR12R1 = f405_dac_zero_code;
}

/** What the fault entry (f405_startup.c) found, kept in .noinit RAM across
 *  the watchdog reset that follows, for the next boot and a debugger. */
typedef struct {
    uint32_t magic;             /**< F405_FAULT_MAGIC when valid */
    uint32_t ipsr;              /**< exception number */
    uint32_t cfsr;              /**< configurable fault status */
    uint32_t hfsr;              /**< hard fault status */
    uint32_t bfar;              /**< bus fault address */
    uint32_t sp;                /**< MSP at the fault */
    uint32_t pc;                /**< stacked PC (0 when the stack was unusable) */
    uint32_t lr;                /**< EXC_RETURN */
    const char *file;           /**< assert: file (NULL for a fault) */
    int line;                   /**< assert: line */
    uint32_t count;             /**< faults recorded since power-on */
} f405_fault_record_t;
#define F405_FAULT_MAGIC 0xFA017EC0u
extern f405_fault_record_t f405_fault_record;

/** The stack region of f405.ld: [_sstack, _estack). */
extern uint32_t _sstack;
extern uint32_t _estack;

/** Called by the fault entry after the safe state, on a fresh stack.  Each
 *  image provides it (the board: record and wait for the watchdog). */
_Noreturn void f405_fault_report(uint32_t sp, uint32_t exc_return);

/** Record an assertion (safe state first) and stop. */
_Noreturn void f405_assert_stop(const char *file, int line);

/* ---- flash parameter store (sector 3, 0x0800 C000, 16 KiB) --------------------------- */
#define F405_PARAM_SECTOR 3u
#define F405_PARAM_BASE 0x0800C000u
#define F405_PARAM_SIZE 0x4000u
/** Append a record (epac_pstore.h) to the parameter sector, erasing it first
 *  when the record does not fit.  Refused with EPAC_ERR_STATE while the
 *  amplifier is enabled (erase stalls the flash for up to ~0.5 s, and the
 *  tick with it); EPAC_ERR_RANGE when len is not a multiple of 4 or exceeds
 *  the sector; EPAC_ERR_INPUT when the flash reports an error or the
 *  read-back differs.  Runs from RAM with interrupts masked and refreshes
 *  the IWDG while it waits. */
epac_status_t f405_flash_param_append(const uint8_t *rec, uint32_t len);

#endif /* F405_BOARD_H */
