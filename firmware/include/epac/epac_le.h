/*
 * epac_le.h - little-endian byte order for the firmware's records and
 * links (the parameter store's record, epac_pstore.c; the PIL link,
 * hal/pil/epac_pil_link.c): the same bytes on any host, whatever its own
 * order or alignment.  Floats go as their IEEE-754 bits.
 */
#ifndef EPAC_LE_H
#define EPAC_LE_H

#include <stdint.h>
#include <string.h>

static inline void epac_le_put_u16(uint8_t *p, uint16_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
}

static inline void epac_le_put_u32(uint8_t *p, uint32_t v)
{
    p[0] = (uint8_t)v;
    p[1] = (uint8_t)(v >> 8);
    p[2] = (uint8_t)(v >> 16);
    p[3] = (uint8_t)(v >> 24);
}

static inline void epac_le_put_f32(uint8_t *p, float f)
{
    uint32_t v;
    memcpy(&v, &f, sizeof(v));
    epac_le_put_u32(p, v);
}

static inline uint16_t epac_le_get_u16(const uint8_t *p)
{
    return (uint16_t)(p[0] | (uint16_t)(p[1] << 8));
}

static inline uint32_t epac_le_get_u32(const uint8_t *p)
{
    return (uint32_t)p[0] | ((uint32_t)p[1] << 8) | ((uint32_t)p[2] << 16) |
           ((uint32_t)p[3] << 24);
}

static inline float epac_le_get_f32(const uint8_t *p)
{
    const uint32_t v = epac_le_get_u32(p);
    float f;
    memcpy(&f, &v, sizeof(f));
    return f;
}

#endif /* EPAC_LE_H */
