/*
 * f405_flash.c - the parameter sector (sector 3, 16 KiB at 0x0800 C000):
 * records of epac_pstore.h appended one after the other; when the next one
 * does not fit, the sector is erased and the record goes first.
 *
 * The F405 has one flash bank: while it erases (16 KiB: typically 0.25 s)
 * or programs, every fetch from flash stalls, the vector table and the tick
 * included.  So the routine that talks to the flash interface runs from RAM
 * (.ramfunc, copied at reset with .data) with interrupts masked, refreshes
 * the IWDG while it waits, and the whole operation is refused while the
 * amplifier is enabled.  A power loss between erase and program loses the
 * stored parameters (the next boot finds none and uses the defaults).
 */
#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_le.h"
#include "epac/epac_pstore.h"
#include "f405_board.h"
#include "f405_regs.h"

/* Wait while the flash is busy, keeping the watchdog fed; RAM only. */
__attribute__((section(".ramfunc"), noinline))
static void ram_wait_idle(void)
{
    while ((F405_FLASHIF->SR & FLASH_SR_BSY) != 0u) {
        F405_IWDG->KR = IWDG_KEY_REFRESH;
    }
}

/* Erase (optionally) and program len bytes (a multiple of 4) at dst.
 * Returns the FLASH_SR error bits seen (0 = no error).  RAM only: it may
 * call nothing that lives in flash. */
__attribute__((section(".ramfunc"), noinline, long_call))
static uint32_t ram_program(bool erase, uint32_t dst, const uint8_t *src, uint32_t len)
{
    f405_flash_t *fl = F405_FLASHIF;
    uint32_t errors = 0u;
    if ((fl->CR & FLASH_CR_LOCK) != 0u) {
        fl->KEYR = FLASH_KEY1;
        fl->KEYR = FLASH_KEY2;
    }
    ram_wait_idle();
    fl->SR = FLASH_SR_ERRORS | FLASH_SR_EOP;             /* clear old flags (rc_w1) */
    if (erase) {
        fl->CR = FLASH_CR_SER | (F405_PARAM_SECTOR << FLASH_CR_SNB_POS) | FLASH_CR_PSIZE_X32;
        fl->CR |= FLASH_CR_STRT;
        ram_wait_idle();
        errors |= fl->SR & FLASH_SR_ERRORS;
    }
    fl->CR = FLASH_CR_PG | FLASH_CR_PSIZE_X32;
    for (uint32_t off = 0u; off < len && errors == 0u; off += 4u) {
        const uint32_t w = epac_le_get_u32(&src[off]);   /* the Cortex-M4 is little-endian */
        *(volatile uint32_t *)(uintptr_t)(dst + off) = w;
        __asm__ volatile("dsb" ::: "memory");
        ram_wait_idle();
        errors |= fl->SR & FLASH_SR_ERRORS;
    }
    fl->CR = FLASH_CR_LOCK;
    return errors;
}

static bool is_erased(const uint8_t *p, uint32_t len)
{
    for (uint32_t i = 0u; i < len; i++) {
        if (p[i] != 0xFFu) {
            return false;
        }
    }
    return true;
}

epac_status_t f405_flash_param_append(const uint8_t *rec, uint32_t len)
{
    if (f405_amp_enabled()) {
        return EPAC_ERR_STATE;
    }
    if (rec == NULL || len == 0u || (len % 4u) != 0u || len > F405_PARAM_SIZE) {
        return EPAC_ERR_RANGE;
    }
    const uint8_t *area = (const uint8_t *)(uintptr_t)F405_PARAM_BASE;
    size_t last_off = 0u;
    size_t last_len = 0u;
    /* after the last record; a damaged one (a torn write) means erase first */
    const epac_status_t last = epac_pstore_locate_last(area, F405_PARAM_SIZE, &last_off, &last_len);
    size_t free_off = (last == EPAC_OK) ? last_off + last_len
                                        : ((last == EPAC_ERR_EMPTY) ? 0u : F405_PARAM_SIZE);
    bool erase = free_off + len > F405_PARAM_SIZE || !is_erased(&area[free_off], len);
    if (erase) {
        free_off = 0u;
    }
    uint32_t primask;
    __asm__ volatile("mrs %0, primask\n\tcpsid i" : "=r"(primask) :: "memory");
    const uint32_t errors = ram_program(erase, F405_PARAM_BASE + (uint32_t)free_off, rec, len);
    __asm__ volatile("msr primask, %0" :: "r"(primask) : "memory");
    if (errors != 0u) {
        return EPAC_ERR_INPUT;
    }
    for (uint32_t i = 0u; i < len; i++) {
        if (area[free_off + i] != rec[i]) {
            return EPAC_ERR_INPUT;                       /* read-back differs */
        }
    }
    return EPAC_OK;
}
