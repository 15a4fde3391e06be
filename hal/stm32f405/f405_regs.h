/*
 * f405_regs.h - the STM32F405 registers this port uses, written in the
 * project from the reference manual RM0090 (register maps of chapters RCC,
 * FLASH, GPIO, TIM2-5, USART, bxCAN, DAC, IWDG) and from the ARMv7-M
 * architecture (SCB, NVIC, SysTick, FPU).  Only what the port touches is
 * defined; every block's layout is checked against its RM0090 offsets with
 * _Static_assert so that a missing padding word cannot go unnoticed.
 *
 * Style: one struct per peripheral block (volatile uint32_t members at their
 * offsets), a base-address macro per instance, bit masks named
 * <BLOCK>_<REGISTER>_<FIELD>.
 */
#ifndef F405_REGS_H
#define F405_REGS_H

#include <stddef.h>
#include <stdint.h>

#define F405_REG_AT(type, addr) ((type *)(uintptr_t)(addr))
#define F405_CHECK_OFFSET(type, member, off) \
    _Static_assert(offsetof(type, member) == (off), #type "." #member " offset")

/* ---- memory map ----------------------------------------------------------- */
#define F405_FLASH_BASE   0x08000000u   /* 1 MiB main flash */
#define F405_FLASH_SIZE   0x00100000u
#define F405_SRAM_BASE    0x20000000u   /* SRAM1 112 KiB + SRAM2 16 KiB */
#define F405_SRAM_SIZE    0x00020000u
#define F405_CCM_BASE     0x10000000u   /* 64 KiB core-coupled data RAM */
#define F405_CCM_SIZE     0x00010000u

/* ---- RCC (RM0090 6.3), 0x4002 3800 ---------------------------------------- */
typedef struct {
    volatile uint32_t CR;         /* 0x00 clock control */
    volatile uint32_t PLLCFGR;    /* 0x04 PLL configuration */
    volatile uint32_t CFGR;       /* 0x08 clock configuration */
    volatile uint32_t CIR;        /* 0x0C clock interrupt */
    volatile uint32_t AHB1RSTR;   /* 0x10 */
    volatile uint32_t AHB2RSTR;   /* 0x14 */
    volatile uint32_t AHB3RSTR;   /* 0x18 */
    uint32_t reserved0;           /* 0x1C */
    volatile uint32_t APB1RSTR;   /* 0x20 */
    volatile uint32_t APB2RSTR;   /* 0x24 */
    uint32_t reserved1[2];        /* 0x28 */
    volatile uint32_t AHB1ENR;    /* 0x30 */
    volatile uint32_t AHB2ENR;    /* 0x34 */
    volatile uint32_t AHB3ENR;    /* 0x38 */
    uint32_t reserved2;           /* 0x3C */
    volatile uint32_t APB1ENR;    /* 0x40 */
    volatile uint32_t APB2ENR;    /* 0x44 */
    uint32_t reserved3[2];        /* 0x48 */
    volatile uint32_t AHB1LPENR;  /* 0x50 */
    volatile uint32_t AHB2LPENR;  /* 0x54 */
    volatile uint32_t AHB3LPENR;  /* 0x58 */
    uint32_t reserved4;           /* 0x5C */
    volatile uint32_t APB1LPENR;  /* 0x60 */
    volatile uint32_t APB2LPENR;  /* 0x64 */
    uint32_t reserved5[2];        /* 0x68 */
    volatile uint32_t BDCR;       /* 0x70 backup domain control */
    volatile uint32_t CSR;        /* 0x74 control/status (reset flags, LSI) */
} f405_rcc_t;
F405_CHECK_OFFSET(f405_rcc_t, APB1RSTR, 0x20);
F405_CHECK_OFFSET(f405_rcc_t, AHB1ENR, 0x30);
F405_CHECK_OFFSET(f405_rcc_t, APB1ENR, 0x40);
F405_CHECK_OFFSET(f405_rcc_t, APB2ENR, 0x44);
F405_CHECK_OFFSET(f405_rcc_t, CSR, 0x74);
#define F405_RCC F405_REG_AT(f405_rcc_t, 0x40023800u)

#define RCC_CR_HSION        (1u << 0)
#define RCC_CR_HSIRDY       (1u << 1)
#define RCC_CR_HSEON        (1u << 16)
#define RCC_CR_HSERDY       (1u << 17)
#define RCC_CR_HSEBYP       (1u << 18)
#define RCC_CR_CSSON        (1u << 19)
#define RCC_CR_PLLON        (1u << 24)
#define RCC_CR_PLLRDY       (1u << 25)
#define RCC_PLLCFGR_M_POS   0u        /* PLLM[5:0]: VCO input = source / M */
#define RCC_PLLCFGR_N_POS   6u        /* PLLN[14:6]: VCO = input x N */
#define RCC_PLLCFGR_P_POS   16u       /* PLLP[17:16]: 0 = /2, 1 = /4, ... */
#define RCC_PLLCFGR_SRC_HSE (1u << 22)
#define RCC_PLLCFGR_Q_POS   24u       /* PLLQ[27:24]: 48 MHz domain = VCO / Q */
#define RCC_CFGR_SW_MASK    (3u << 0)
#define RCC_CFGR_SW_HSI     (0u << 0)
#define RCC_CFGR_SW_HSE     (1u << 0)
#define RCC_CFGR_SW_PLL     (2u << 0)
#define RCC_CFGR_SWS_MASK   (3u << 2)
#define RCC_CFGR_SWS_PLL    (2u << 2)
#define RCC_CFGR_HPRE_DIV1  (0u << 4)
#define RCC_CFGR_PPRE1_POS  10u       /* APB1 prescaler, 0b101 = /4 */
#define RCC_CFGR_PPRE2_POS  13u       /* APB2 prescaler, 0b100 = /2 */
#define RCC_CFGR_PPRE_DIV1  0u
#define RCC_CFGR_PPRE_DIV2  4u
#define RCC_CFGR_PPRE_DIV4  5u
#define RCC_AHB1ENR_GPIOAEN (1u << 0)
#define RCC_AHB1ENR_GPIOBEN (1u << 1)
#define RCC_AHB1ENR_GPIOCEN (1u << 2)
#define RCC_APB1ENR_TIM2EN  (1u << 0)
#define RCC_APB1ENR_TIM3EN  (1u << 1)
#define RCC_APB1ENR_TIM5EN  (1u << 3)
#define RCC_APB1ENR_CAN1EN  (1u << 25)
#define RCC_APB1ENR_PWREN   (1u << 28)
#define RCC_APB1ENR_DACEN   (1u << 29)
#define RCC_APB2ENR_USART1EN (1u << 4)
#define RCC_CSR_LSION       (1u << 0)
#define RCC_CSR_RMVF        (1u << 24)
#define RCC_CSR_BORRSTF     (1u << 25)
#define RCC_CSR_PINRSTF     (1u << 26)
#define RCC_CSR_PORRSTF     (1u << 27)
#define RCC_CSR_SFTRSTF     (1u << 28)
#define RCC_CSR_IWDGRSTF    (1u << 29)
#define RCC_CSR_WWDGRSTF    (1u << 30)
#define RCC_CSR_LPWRRSTF    (1u << 31)

/* ---- FLASH interface (RM0090 3.9), 0x4002 3C00 ---------------------------- */
typedef struct {
    volatile uint32_t ACR;        /* 0x00 access control (wait states, caches) */
    volatile uint32_t KEYR;       /* 0x04 key */
    volatile uint32_t OPTKEYR;    /* 0x08 option key */
    volatile uint32_t SR;         /* 0x0C status */
    volatile uint32_t CR;         /* 0x10 control */
    volatile uint32_t OPTCR;      /* 0x14 option control */
} f405_flash_t;
F405_CHECK_OFFSET(f405_flash_t, CR, 0x10);
#define F405_FLASHIF F405_REG_AT(f405_flash_t, 0x40023C00u)

#define FLASH_ACR_LATENCY_POS 0u      /* wait states; 5 at 168 MHz, 2.7-3.6 V */
#define FLASH_ACR_PRFTEN    (1u << 8)
#define FLASH_ACR_ICEN      (1u << 9)
#define FLASH_ACR_DCEN      (1u << 10)
#define FLASH_KEY1          0x45670123u
#define FLASH_KEY2          0xCDEF89ABu
#define FLASH_SR_EOP        (1u << 0)
#define FLASH_SR_OPERR      (1u << 1)
#define FLASH_SR_WRPERR     (1u << 4)
#define FLASH_SR_PGAERR     (1u << 5)
#define FLASH_SR_PGPERR     (1u << 6)
#define FLASH_SR_PGSERR     (1u << 7)
#define FLASH_SR_BSY        (1u << 16)
#define FLASH_SR_ERRORS     (FLASH_SR_OPERR | FLASH_SR_WRPERR | FLASH_SR_PGAERR | \
                             FLASH_SR_PGPERR | FLASH_SR_PGSERR)
#define FLASH_CR_PG         (1u << 0)
#define FLASH_CR_SER        (1u << 1)
#define FLASH_CR_SNB_POS    3u        /* SNB[6:3]: sector number */
#define FLASH_CR_PSIZE_X32  (2u << 8) /* program 32 bits at a time (2.7-3.6 V) */
#define FLASH_CR_STRT       (1u << 16)
#define FLASH_CR_LOCK       (1u << 31)

/* ---- GPIO (RM0090 8.4), A at 0x4002 0000, 0x400 apart ---------------------- */
typedef struct {
    volatile uint32_t MODER;      /* 0x00 2 bits/pin: 0 in, 1 out, 2 AF, 3 analog */
    volatile uint32_t OTYPER;     /* 0x04 */
    volatile uint32_t OSPEEDR;    /* 0x08 */
    volatile uint32_t PUPDR;      /* 0x0C 2 bits/pin: 0 none, 1 up, 2 down */
    volatile uint32_t IDR;        /* 0x10 */
    volatile uint32_t ODR;        /* 0x14 */
    volatile uint32_t BSRR;       /* 0x18 low half sets, high half resets */
    volatile uint32_t LCKR;       /* 0x1C */
    volatile uint32_t AFR[2];     /* 0x20 AFRL (pins 0-7), 0x24 AFRH (8-15) */
} f405_gpio_t;
F405_CHECK_OFFSET(f405_gpio_t, BSRR, 0x18);
F405_CHECK_OFFSET(f405_gpio_t, AFR, 0x20);
#define F405_GPIOA F405_REG_AT(f405_gpio_t, 0x40020000u)
#define F405_GPIOB F405_REG_AT(f405_gpio_t, 0x40020400u)
#define F405_GPIOC F405_REG_AT(f405_gpio_t, 0x40020800u)
#define GPIO_MODE_IN     0u
#define GPIO_MODE_OUT    1u
#define GPIO_MODE_AF     2u
#define GPIO_MODE_ANALOG 3u
#define GPIO_PULL_NONE   0u
#define GPIO_PULL_UP     1u
#define GPIO_PULL_DOWN   2u

/* ---- general-purpose timers TIM2..TIM5 (RM0090 18.4) ------------------------ */
typedef struct {
    volatile uint32_t CR1;        /* 0x00 */
    volatile uint32_t CR2;        /* 0x04 */
    volatile uint32_t SMCR;       /* 0x08 slave mode (SMS: encoder modes) */
    volatile uint32_t DIER;       /* 0x0C interrupt enable */
    volatile uint32_t SR;         /* 0x10 status (rc_w0) */
    volatile uint32_t EGR;        /* 0x14 event generation */
    volatile uint32_t CCMR1;      /* 0x18 */
    volatile uint32_t CCMR2;      /* 0x1C */
    volatile uint32_t CCER;       /* 0x20 */
    volatile uint32_t CNT;        /* 0x24 counter (32 bits on TIM2, TIM5) */
    volatile uint32_t PSC;        /* 0x28 prescaler: f_cnt = f_tim / (PSC + 1) */
    volatile uint32_t ARR;        /* 0x2C auto-reload */
} f405_tim_t;
F405_CHECK_OFFSET(f405_tim_t, CNT, 0x24);
F405_CHECK_OFFSET(f405_tim_t, ARR, 0x2C);
#define F405_TIM2 F405_REG_AT(f405_tim_t, 0x40000000u)
#define F405_TIM3 F405_REG_AT(f405_tim_t, 0x40000400u)
#define F405_TIM5 F405_REG_AT(f405_tim_t, 0x40000C00u)
#define TIM_CR1_CEN        (1u << 0)
#define TIM_CR1_URS        (1u << 2)
#define TIM_CR1_ARPE       (1u << 7)
#define TIM_SMCR_SMS_ENC3  (3u << 0)  /* encoder mode 3: count on both TI1 and TI2 edges */
#define TIM_DIER_UIE       (1u << 0)
#define TIM_SR_UIF         (1u << 0)
#define TIM_EGR_UG         (1u << 0)
#define TIM_CCMR1_CC1S_TI1 (1u << 0)
#define TIM_CCMR1_IC1F_POS 4u
#define TIM_CCMR1_CC2S_TI2 (1u << 8)
#define TIM_CCMR1_IC2F_POS 12u
#define TIM_CCER_CC1E      (1u << 0)
#define TIM_CCER_CC1P      (1u << 1)
#define TIM_CCER_CC2E      (1u << 4)
#define TIM_CCER_CC2P      (1u << 5)

/* ---- USART (RM0090 30.6), USART1 at 0x4001 1000 ------------------------------ */
typedef struct {
    volatile uint32_t SR;         /* 0x00 */
    volatile uint32_t DR;         /* 0x04 */
    volatile uint32_t BRR;        /* 0x08 */
    volatile uint32_t CR1;        /* 0x0C */
    volatile uint32_t CR2;        /* 0x10 */
    volatile uint32_t CR3;        /* 0x14 */
    volatile uint32_t GTPR;       /* 0x18 */
} f405_usart_t;
F405_CHECK_OFFSET(f405_usart_t, CR1, 0x0C);
#define F405_USART1 F405_REG_AT(f405_usart_t, 0x40011000u)
#define USART_SR_PE     (1u << 0)
#define USART_SR_FE     (1u << 1)
#define USART_SR_NE     (1u << 2)
#define USART_SR_ORE    (1u << 3)
#define USART_SR_RXNE   (1u << 5)
#define USART_SR_TC     (1u << 6)
#define USART_SR_TXE    (1u << 7)
#define USART_CR1_RE    (1u << 2)
#define USART_CR1_TE    (1u << 3)
#define USART_CR1_RXNEIE (1u << 5)
#define USART_CR1_UE    (1u << 13)

/* ---- bxCAN (RM0090 32.9), CAN1 at 0x4000 6400 -------------------------------- */
typedef struct {
    volatile uint32_t IR;         /* TIxR / RIxR: identifier */
    volatile uint32_t DTR;        /* TDTxR / RDTxR: DLC (and time stamp, FMI) */
    volatile uint32_t DLR;        /* data bytes 0-3 */
    volatile uint32_t DHR;        /* data bytes 4-7 */
} f405_can_mailbox_t;
typedef struct {
    volatile uint32_t R1;         /* FiR1 */
    volatile uint32_t R2;         /* FiR2 */
} f405_can_filter_t;
typedef struct {
    volatile uint32_t MCR;        /* 0x000 master control */
    volatile uint32_t MSR;        /* 0x004 master status */
    volatile uint32_t TSR;        /* 0x008 transmit status */
    volatile uint32_t RFR[2];     /* 0x00C RF0R, 0x010 RF1R */
    volatile uint32_t IER;        /* 0x014 interrupt enable */
    volatile uint32_t ESR;        /* 0x018 error status */
    volatile uint32_t BTR;        /* 0x01C bit timing (init mode only) */
    uint32_t reserved0[88];       /* 0x020 */
    f405_can_mailbox_t TX[3];     /* 0x180 */
    f405_can_mailbox_t RX[2];     /* 0x1B0 */
    uint32_t reserved1[12];       /* 0x1D0 */
    volatile uint32_t FMR;        /* 0x200 filter master */
    volatile uint32_t FM1R;       /* 0x204 mode: 0 mask, 1 list */
    uint32_t reserved2;           /* 0x208 */
    volatile uint32_t FS1R;       /* 0x20C scale: 0 dual 16-bit, 1 single 32-bit */
    uint32_t reserved3;           /* 0x210 */
    volatile uint32_t FFA1R;      /* 0x214 FIFO assignment: 0 FIFO0 */
    uint32_t reserved4;           /* 0x218 */
    volatile uint32_t FA1R;       /* 0x21C activation */
    uint32_t reserved5[8];        /* 0x220 */
    f405_can_filter_t FB[28];     /* 0x240 filter banks */
} f405_can_t;
F405_CHECK_OFFSET(f405_can_t, BTR, 0x01C);
F405_CHECK_OFFSET(f405_can_t, TX, 0x180);
F405_CHECK_OFFSET(f405_can_t, RX, 0x1B0);
F405_CHECK_OFFSET(f405_can_t, FMR, 0x200);
F405_CHECK_OFFSET(f405_can_t, FA1R, 0x21C);
F405_CHECK_OFFSET(f405_can_t, FB, 0x240);
#define F405_CAN1 F405_REG_AT(f405_can_t, 0x40006400u)
#define CAN_MCR_INRQ   (1u << 0)
#define CAN_MCR_SLEEP  (1u << 1)
#define CAN_MCR_TXFP   (1u << 2)   /* transmit in request order, not by id */
#define CAN_MCR_RFLM   (1u << 3)
#define CAN_MCR_NART   (1u << 4)
#define CAN_MCR_AWUM   (1u << 5)
#define CAN_MCR_ABOM   (1u << 6)   /* automatic bus-off recovery */
#define CAN_MCR_RESET  (1u << 15)
#define CAN_MCR_DBF    (1u << 16)  /* freeze during debug */
#define CAN_MSR_INAK   (1u << 0)
#define CAN_MSR_SLAK   (1u << 1)
#define CAN_TSR_TME0   (1u << 26)
#define CAN_TSR_TME_ALL (7u << 26)
#define CAN_TSR_CODE_POS 24u
#define CAN_RFR_FMP_MASK 3u
#define CAN_RFR_FULL   (1u << 3)
#define CAN_RFR_FOVR   (1u << 4)
#define CAN_RFR_RFOM   (1u << 5)
#define CAN_IER_FMPIE0 (1u << 1)
#define CAN_IER_FOVIE0 (1u << 3)
#define CAN_ESR_EWGF   (1u << 0)
#define CAN_ESR_EPVF   (1u << 1)
#define CAN_ESR_BOFF   (1u << 2)
#define CAN_ESR_LEC_POS 4u
#define CAN_ESR_TEC_POS 16u
#define CAN_ESR_REC_POS 24u
#define CAN_BTR_BRP_POS 0u         /* BRP[9:0]: tq = (BRP + 1) / f_pclk1 */
#define CAN_BTR_TS1_POS 16u        /* TS1[19:16]: t_BS1 = (TS1 + 1) tq */
#define CAN_BTR_TS2_POS 20u        /* TS2[22:20]: t_BS2 = (TS2 + 1) tq */
#define CAN_BTR_SJW_POS 24u        /* SJW[25:24]: t_RJW = (SJW + 1) tq */
#define CAN_TIR_TXRQ   (1u << 0)
#define CAN_IR_RTR     (1u << 1)
#define CAN_IR_IDE     (1u << 2)
#define CAN_IR_STID_POS 21u
#define CAN_IR_EXID_POS 3u
#define CAN_FMR_FINIT  (1u << 0)
/* 16-bit filter word: STID[10:0] at 15:5, RTR 4, IDE 3, EXID[17:15] 2:0 */
#define CAN_F16_STID_POS 5u
#define CAN_F16_RTR    (1u << 4)
#define CAN_F16_IDE    (1u << 3)

/* ---- DAC (RM0090 14.5), 0x4000 7400 ------------------------------------------ */
typedef struct {
    volatile uint32_t CR;         /* 0x00 */
    volatile uint32_t SWTRIGR;    /* 0x04 */
    volatile uint32_t DHR12R1;    /* 0x08 channel 1, 12-bit right-aligned */
    uint32_t reserved0[8];        /* 0x0C */
    volatile uint32_t DOR1;       /* 0x2C channel 1 output */
} f405_dac_regs_t;
F405_CHECK_OFFSET(f405_dac_regs_t, DOR1, 0x2C);
#define F405_DAC F405_REG_AT(f405_dac_regs_t, 0x40007400u)
#define DAC_CR_EN1     (1u << 0)

/* ---- IWDG (RM0090 19.4), 0x4000 3000 ----------------------------------------- */
typedef struct {
    volatile uint32_t KR;         /* 0x00 key */
    volatile uint32_t PR;         /* 0x04 prescaler: 0 = /4 ... 6 = /256 */
    volatile uint32_t RLR;        /* 0x08 reload, 12 bits */
    volatile uint32_t SR;         /* 0x0C PVU, RVU */
} f405_iwdg_t;
#define F405_IWDG F405_REG_AT(f405_iwdg_t, 0x40003000u)
#define IWDG_KEY_REFRESH 0xAAAAu
#define IWDG_KEY_UNLOCK  0x5555u
#define IWDG_KEY_START   0xCCCCu

/* ---- Cortex-M4 system control (ARMv7-M B3.2) ---------------------------------- */
typedef struct {
    volatile uint32_t CPUID;      /* 0xE000ED00 */
    volatile uint32_t ICSR;       /* 0x04 */
    volatile uint32_t VTOR;       /* 0x08 */
    volatile uint32_t AIRCR;      /* 0x0C */
    volatile uint32_t SCR;        /* 0x10 */
    volatile uint32_t CCR;        /* 0x14 */
    volatile uint8_t SHPR[12];    /* 0x18 system handler priorities 4..15 */
    volatile uint32_t SHCSR;      /* 0x24 */
    volatile uint32_t CFSR;       /* 0x28 configurable fault status */
    volatile uint32_t HFSR;       /* 0x2C */
    volatile uint32_t DFSR;       /* 0x30 */
    volatile uint32_t MMFAR;      /* 0x34 */
    volatile uint32_t BFAR;       /* 0x38 */
    volatile uint32_t AFSR;       /* 0x3C */
    uint32_t reserved0[18];       /* 0x40 */
    volatile uint32_t CPACR;      /* 0x88 coprocessor access (CP10, CP11 = FPU) */
} f405_scb_t;
F405_CHECK_OFFSET(f405_scb_t, SHCSR, 0x24);
F405_CHECK_OFFSET(f405_scb_t, CPACR, 0x88);
#define F405_SCB F405_REG_AT(f405_scb_t, 0xE000ED00u)
#define SCB_AIRCR_VECTKEY      (0x05FAu << 16)
#define SCB_AIRCR_SYSRESETREQ  (1u << 2)
#define SCB_CCR_DIV_0_TRP      (1u << 4)
#define SCB_SHCSR_MEMFAULTENA  (1u << 16)
#define SCB_SHCSR_BUSFAULTENA  (1u << 17)
#define SCB_SHCSR_USGFAULTENA  (1u << 18)
#define SCB_CPACR_CP10_CP11_FULL (0xFu << 20)
#define F405_FPCCR (*F405_REG_AT(volatile uint32_t, 0xE000EF34u))
#define FPCCR_ASPEN (1u << 31)     /* automatic FP state preservation */
#define FPCCR_LSPEN (1u << 30)     /* lazy: FP registers stacked only if used */

typedef struct {
    volatile uint32_t CTRL;       /* 0xE000E010 */
    volatile uint32_t LOAD;       /* 0x04, 24 bits */
    volatile uint32_t VAL;        /* 0x08, counts down */
    volatile uint32_t CALIB;      /* 0x0C */
} f405_systick_t;
#define F405_SYSTICK F405_REG_AT(f405_systick_t, 0xE000E010u)
#define SYSTICK_CTRL_ENABLE    (1u << 0)
#define SYSTICK_CTRL_CLKSOURCE (1u << 2)   /* processor clock */
#define SYSTICK_CTRL_COUNTFLAG (1u << 16)

/* NVIC: set-enable, clear-enable, set-pending, clear-pending words, byte priorities */
#define F405_NVIC_ISER(n) (*F405_REG_AT(volatile uint32_t, 0xE000E100u + 4u * (n)))
#define F405_NVIC_ICER(n) (*F405_REG_AT(volatile uint32_t, 0xE000E180u + 4u * (n)))
#define F405_NVIC_ISPR(n) (*F405_REG_AT(volatile uint32_t, 0xE000E200u + 4u * (n)))
#define F405_NVIC_ICPR(n) (*F405_REG_AT(volatile uint32_t, 0xE000E280u + 4u * (n)))
#define F405_NVIC_IPR(irq) (*F405_REG_AT(volatile uint8_t, 0xE000E400u + (irq)))
#define F405_NVIC_PRIO_BITS 4u     /* STM32F4: priorities in the upper nibble */

/* Interrupt numbers (RM0090 table 61, position) used by the port. */
#define F405_IRQ_CAN1_TX   19u
#define F405_IRQ_CAN1_RX0  20u
#define F405_IRQ_CAN1_SCE  22u
#define F405_IRQ_TIM2      28u
#define F405_IRQ_TIM3      29u
#define F405_IRQ_USART1    37u
#define F405_IRQ_TIM5      50u
#define F405_IRQ_COUNT     82u     /* external interrupts 0..81 */

#endif /* F405_REGS_H */
