/*
 * f405_periph.c - GPIO, the encoder timer, the microsecond clock, the
 * control tick timer, DAC1, the amplifier enable and the IWDG (register
 * level; see f405_board.h for the pins and the reasons).
 */
#include <stdbool.h>
#include <stdint.h>
#include "f405_board.h"
#include "f405_regs.h"

#define DBGMCU_APB1_FZ (*F405_REG_AT(volatile uint32_t, 0xE0042008u))
#define DBG_TIM2_STOP (1u << 0)
#define DBG_TIM3_STOP (1u << 1)
#define DBG_TIM5_STOP (1u << 3)
#define DBG_IWDG_STOP (1u << 12)
#define DBG_CAN1_STOP (1u << 25)

void f405_board_config_default(f405_board_config_t *cfg)
{
    cfg->dac = (f405_dac_config_t){
        .vref_v = 3.3f, .zero_v = 1.65f, .v_per_n = 1.65f / 2000.0f, .force_limit_n = 2000.0f,
    };
    cfg->enc = (f405_enc_config_t){
        .resolution_m = 1e-6f, .dt_s = 1e-3f, .v_max_m_per_s = 20.0f,
        .push_force_n = 400.0f, .stall_periods = 1u,
    };
    cfg->ctrl_rate_hz = 1000u;
    cfg->node_id = 1u;
}

static void pin_mode(f405_gpio_t *g, uint32_t pin, uint32_t mode, uint32_t af, uint32_t pull)
{
    g->AFR[pin / 8u] = (g->AFR[pin / 8u] & ~(0xFu << (4u * (pin % 8u)))) | (af << (4u * (pin % 8u)));
    g->PUPDR = (g->PUPDR & ~(3u << (2u * pin))) | (pull << (2u * pin));
    g->OSPEEDR |= 2u << (2u * pin);                      /* high speed */
    g->MODER = (g->MODER & ~(3u << (2u * pin))) | (mode << (2u * pin));
}

void f405_gpio_init(void)
{
    F405_RCC->AHB1ENR |= RCC_AHB1ENR_GPIOAEN | RCC_AHB1ENR_GPIOBEN | RCC_AHB1ENR_GPIOCEN;
    (void)F405_RCC->AHB1ENR;                             /* clock on before the access */
    /* amplifier enable: low before it becomes an output */
    F405_AMP_EN_GPIO->BSRR = F405_AMP_EN_BSRR_OFF;
    pin_mode(F405_AMP_EN_GPIO, F405_AMP_EN_PIN, GPIO_MODE_OUT, 0u, GPIO_PULL_DOWN);
    pin_mode(F405_GPIOA, 0u, GPIO_MODE_AF, 1u, GPIO_PULL_UP);    /* TIM2_CH1 */
    pin_mode(F405_GPIOA, 1u, GPIO_MODE_AF, 1u, GPIO_PULL_UP);    /* TIM2_CH2 */
    pin_mode(F405_GPIOA, 4u, GPIO_MODE_ANALOG, 0u, GPIO_PULL_NONE); /* DAC_OUT1 */
    pin_mode(F405_GPIOB, 8u, GPIO_MODE_AF, 9u, GPIO_PULL_UP);    /* CAN1_RX */
    pin_mode(F405_GPIOB, 9u, GPIO_MODE_AF, 9u, GPIO_PULL_NONE);  /* CAN1_TX */
}

void f405_encoder_timer_init(void)
{
    F405_RCC->APB1ENR |= RCC_APB1ENR_TIM2EN;
    (void)F405_RCC->APB1ENR;
    f405_tim_t *t = F405_TIM2;
    t->CR1 = 0u;
    /* TI1 -> IC1, TI2 -> IC2, digital filter N = 8 at f_CK_INT (0b0011)
     * against ringing on the A/B lines; encoder mode 3 (x4) */
    t->CCMR1 = TIM_CCMR1_CC1S_TI1 | (3u << TIM_CCMR1_IC1F_POS) |
               TIM_CCMR1_CC2S_TI2 | (3u << TIM_CCMR1_IC2F_POS);
    t->CCER = 0u;                                        /* non-inverted */
    t->SMCR = TIM_SMCR_SMS_ENC3;
    t->ARR = 0xFFFFFFFFu;                                /* full 32-bit range */
    t->CNT = 0u;
    t->CR1 = TIM_CR1_CEN;
}

uint32_t f405_encoder_count(void)
{
    return F405_TIM2->CNT;
}

void f405_us_clock_init(uint32_t tim_hz)
{
    F405_RCC->APB1ENR |= RCC_APB1ENR_TIM5EN;
    (void)F405_RCC->APB1ENR;
    f405_tim_t *t = F405_TIM5;
    t->CR1 = 0u;
    t->PSC = tim_hz / 1000000u - 1u;
    t->ARR = 0xFFFFFFFFu;
    t->EGR = TIM_EGR_UG;                                 /* load PSC now */
    t->SR = 0u;
    t->CR1 = TIM_CR1_CEN;
}

void f405_dac_hw_init(uint16_t zero_code)
{
    f405_dac_zero_code = zero_code;
    F405_RCC->APB1ENR |= RCC_APB1ENR_DACEN;
    (void)F405_RCC->APB1ENR;
    F405_DAC->DHR12R1 = zero_code;
    F405_DAC->CR = DAC_CR_EN1;                           /* output buffer on */
}

void f405_dac_write(uint16_t code)
{
    F405_DAC->DHR12R1 = code;
}

void f405_amp_enable(bool on)
{
    F405_AMP_EN_GPIO->BSRR = on ? f405_amp_on_bsrr : f405_amp_off_bsrr;
}

void f405_amp_polarity(bool active_high)
{
    f405_amp_off_bsrr = active_high ? F405_AMP_EN_BSRR_OFF : F405_AMP_EN_BSRR_ON;
    f405_amp_on_bsrr = active_high ? F405_AMP_EN_BSRR_ON : F405_AMP_EN_BSRR_OFF;
    F405_AMP_EN_GPIO->BSRR = f405_amp_off_bsrr;   /* off, in the new sense */
}

bool f405_amp_enabled(void)
{
    const bool high = (F405_AMP_EN_GPIO->ODR & (1u << F405_AMP_EN_PIN)) != 0u;
    return high == (f405_amp_on_bsrr == F405_AMP_EN_BSRR_ON);
}

static void nvic_enable(uint32_t irq, uint32_t prio)
{
    F405_NVIC_IPR(irq) = (uint8_t)(prio << (8u - F405_NVIC_PRIO_BITS));
    F405_NVIC_ICPR(irq / 32u) = 1u << (irq % 32u);
    F405_NVIC_ISER(irq / 32u) = 1u << (irq % 32u);
}

epac_status_t f405_tick_timer_start(uint32_t tim_hz, uint32_t rate_hz)
{
    if (rate_hz == 0u || tim_hz % 1000000u != 0u || 1000000u % rate_hz != 0u) {
        return EPAC_ERR_RANGE;            /* whole microseconds per period only */
    }
    F405_RCC->APB1ENR |= RCC_APB1ENR_TIM3EN;
    (void)F405_RCC->APB1ENR;
    f405_tim_t *t = F405_TIM3;
    t->CR1 = 0u;
    t->PSC = tim_hz / 1000000u - 1u;                    /* 1 MHz count */
    t->ARR = 1000000u / rate_hz - 1u;
    t->EGR = TIM_EGR_UG;
    t->SR = 0u;
    t->DIER = TIM_DIER_UIE;
    nvic_enable(F405_IRQ_TIM3, F405_PRIO_TICK);
    t->CR1 = TIM_CR1_URS | TIM_CR1_CEN;
    return EPAC_OK;
}

void f405_tick_ack(void)
{
    F405_TIM3->SR = ~TIM_SR_UIF;                         /* rc_w0 */
}

bool f405_tick_overran(void)
{
    return (F405_TIM3->SR & TIM_SR_UIF) != 0u;
}

void f405_iwdg_start(void)
{
    F405_RCC->CSR |= RCC_CSR_LSION;                      /* started by the IWDG anyway */
    F405_IWDG->KR = IWDG_KEY_START;
    F405_IWDG->KR = IWDG_KEY_UNLOCK;
    F405_IWDG->PR = 0u;                                  /* /4 */
    F405_IWDG->RLR = 159u;                               /* 160 x 4 / 32 kHz = 20 ms */
    F405_IWDG->KR = IWDG_KEY_REFRESH;
}

void f405_iwdg_refresh(void)
{
    F405_IWDG->KR = IWDG_KEY_REFRESH;
}

void f405_debug_freeze(void)
{
    DBGMCU_APB1_FZ |= DBG_TIM2_STOP | DBG_TIM3_STOP | DBG_TIM5_STOP | DBG_IWDG_STOP |
                      DBG_CAN1_STOP;
}

void f405_nvic_enable(uint32_t irq, uint32_t prio);
void f405_nvic_enable(uint32_t irq, uint32_t prio)
{
    nvic_enable(irq, prio);
}
