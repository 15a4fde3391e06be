/*
 * f405_clock.c - the clock tree (RM0090 chapter 6): 168 MHz from the 8 MHz
 * crystal through the PLL, every wait bounded, with two fallbacks that are
 * reported in f405_clock_status_t:
 *
 *   HSE 8 MHz / M 4 = 2 MHz (VCO input; 2 MHz for the lowest PLL jitter)
 *   x N 168 = 336 MHz VCO, / P 2 = 168 MHz SYSCLK, / Q 7 = 48 MHz
 *   AHB /1 = 168 MHz, APB1 /4 = 42 MHz (its maximum), APB2 /2 = 84 MHz
 *   TIM2/3/5 clock = 2 x APB1 = 84 MHz; flash 5 wait states (2.7-3.6 V)
 *
 * No HSE within 5 ms (no crystal, a broken one): the same PLL from the
 * internal 16 MHz RC (M 8).  Its ±1 % (factory trim, more over temperature)
 * is enough for the control loop but marginal for CAN at 1 Mbit/s: the
 * status says so and the drive can report it.  No PLL lock within 2 ms
 * either: HSI 16 MHz directly, all buses /1.
 *
 * The bounds are measured with SysTick on the processor clock (HSI 16 MHz
 * at this point), which needs no other clock to run.
 */
#include <stdbool.h>
#include <stdint.h>
#include "f405_board.h"
#include "f405_regs.h"

#define HSE_TIMEOUT_US 5000u
#define PLL_TIMEOUT_US 2000u
#define SWITCH_TIMEOUT_US 1000u

/* Wait until (*reg & mask) == want, at most timeout_us at 16 MHz. */
static bool wait_bits(volatile uint32_t *reg, uint32_t mask, uint32_t want,
                      uint32_t timeout_us)
{
    const uint32_t budget = timeout_us * (F405_HSI_HZ / 1000000u);
    F405_SYSTICK->CTRL = 0u;
    F405_SYSTICK->LOAD = 0x00FFFFFFu;
    F405_SYSTICK->VAL = 0u;
    F405_SYSTICK->CTRL = SYSTICK_CTRL_ENABLE | SYSTICK_CTRL_CLKSOURCE;
    uint32_t last = F405_SYSTICK->VAL;
    uint32_t elapsed = 0u;
    bool ok = false;
    while (elapsed < budget) {
        if ((*reg & mask) == want) {
            ok = true;
            break;
        }
        const uint32_t now = F405_SYSTICK->VAL;
        elapsed += (last - now) & 0x00FFFFFFu;   /* counts down, 24 bits */
        last = now;
    }
    F405_SYSTICK->CTRL = 0u;
    return ok;
}

static uint32_t pllcfgr(uint32_t m, bool hse)
{
    return (m << RCC_PLLCFGR_M_POS) | (168u << RCC_PLLCFGR_N_POS) |
           (0u << RCC_PLLCFGR_P_POS) | (7u << RCC_PLLCFGR_Q_POS) |
           (hse ? RCC_PLLCFGR_SRC_HSE : 0u);
}

void f405_clock_init(f405_clock_status_t *st)
{
    f405_rcc_t *rcc = F405_RCC;
    st->reset_flags = rcc->CSR & 0xFE000000u;
    rcc->CSR |= RCC_CSR_RMVF;
    st->hse_timeout = false;
    st->pll_timeout = false;

    /* running on HSI (the reset state) while the PLL is set up */
    rcc->CR |= RCC_CR_HSION;
    rcc->CR |= RCC_CR_HSEON;
    const bool hse = wait_bits(&rcc->CR, RCC_CR_HSERDY, RCC_CR_HSERDY, HSE_TIMEOUT_US);
    if (!hse) {
        rcc->CR &= ~RCC_CR_HSEON;
        st->hse_timeout = true;
    }
    rcc->CR &= ~RCC_CR_PLLON;
    rcc->PLLCFGR = pllcfgr(hse ? 4u : 8u, hse);
    /* flash wait states before the clock rises; buses divided before too */
    F405_FLASHIF->ACR = (5u << FLASH_ACR_LATENCY_POS) | FLASH_ACR_PRFTEN |
                        FLASH_ACR_ICEN | FLASH_ACR_DCEN;
    rcc->CFGR = (rcc->CFGR & ~(RCC_CFGR_SW_MASK | 0xFFF0u)) | RCC_CFGR_HPRE_DIV1 |
                (RCC_CFGR_PPRE_DIV4 << RCC_CFGR_PPRE1_POS) |
                (RCC_CFGR_PPRE_DIV2 << RCC_CFGR_PPRE2_POS);
    rcc->CR |= RCC_CR_PLLON;
    bool pll = wait_bits(&rcc->CR, RCC_CR_PLLRDY, RCC_CR_PLLRDY, PLL_TIMEOUT_US);
    if (pll) {
        rcc->CFGR = (rcc->CFGR & ~RCC_CFGR_SW_MASK) | RCC_CFGR_SW_PLL;
        pll = wait_bits(&rcc->CFGR, RCC_CFGR_SWS_MASK, RCC_CFGR_SWS_PLL, SWITCH_TIMEOUT_US);
    }
    if (pll) {
        st->source = hse ? F405_CLK_HSE_PLL : F405_CLK_HSI_PLL;
        st->sysclk_hz = F405_SYSCLK_HZ;
        st->pclk1_hz = F405_SYSCLK_HZ / 4u;
        st->pclk2_hz = F405_SYSCLK_HZ / 2u;
        st->tim_apb1_hz = 2u * st->pclk1_hz;
        return;
    }
    /* no PLL: back to HSI with undivided buses */
    st->pll_timeout = true;
    rcc->CFGR = (rcc->CFGR & ~(RCC_CFGR_SW_MASK | 0xFFF0u)) | RCC_CFGR_SW_HSI;
    rcc->CR &= ~RCC_CR_PLLON;
    st->source = F405_CLK_HSI;
    st->sysclk_hz = F405_HSI_HZ;
    st->pclk1_hz = F405_HSI_HZ;
    st->pclk2_hz = F405_HSI_HZ;
    st->tim_apb1_hz = F405_HSI_HZ;
}
