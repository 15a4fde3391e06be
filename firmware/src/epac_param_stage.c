/*
 * epac_param_stage.c - the staged set of an atomic parameter set (see
 * epac_param_stage.h).
 */
#include <stddef.h>
#include <string.h>
#include "epac/epac_config.h"
#include "epac/epac_param_stage.h"

void epac_param_stage_init(epac_param_stage_t *st)
{
    EPAC_ASSERT(st != NULL);
    memset(st, 0, sizeof(*st));
    st->open = false;
    st->last_end = EPAC_STAGE_END_NEVER;
}

epac_status_t epac_param_stage_begin(epac_param_stage_t *st, uint32_t now_us)
{
    EPAC_ASSERT(st != NULL);
    if (st->open) {
        return EPAC_ERR_STAGE_OPEN;
    }
    st->open = true;
    st->count = 0u;
    st->touched_us = now_us;
    st->counters.begins++;
    return EPAC_OK;
}

epac_status_t epac_param_stage_put(epac_param_stage_t *st, epac_param_id_t id, float value,
                                   uint32_t now_us)
{
    EPAC_ASSERT(st != NULL && st->count <= EPAC_PARAM_STAGE_MAX);
    if (!st->open) {
        return EPAC_ERR_NO_STAGE;
    }
    for (uint32_t i = 0u; i < st->count; i++) {
        if (st->entries[i].id == (uint16_t)id) {
            st->entries[i].value = value;   /* the last value staged wins */
            st->touched_us = now_us;
            st->counters.puts++;
            return EPAC_OK;
        }
    }
    if (st->count >= EPAC_PARAM_STAGE_MAX) {
        return EPAC_ERR_BUSY;
    }
    st->entries[st->count].id = (uint16_t)id;
    st->entries[st->count].value = value;
    st->count++;
    st->touched_us = now_us;
    st->counters.puts++;
    return EPAC_OK;
}

void epac_param_stage_touch(epac_param_stage_t *st, uint32_t now_us)
{
    EPAC_ASSERT(st != NULL);
    if (st->open) {
        st->touched_us = now_us;
    }
}

bool epac_param_stage_is_stale(const epac_param_stage_t *st, uint32_t now_us,
                               uint32_t timeout_us)
{
    EPAC_ASSERT(st != NULL);
    if (!st->open) {
        return false;
    }
    const uint32_t idle = now_us - st->touched_us;
    /* a stamp ahead of now (taken outside the tick, after its clock read)
     * is no idle time at all */
    return idle <= 0x7FFFFFFFu && idle >= timeout_us;
}

void epac_param_stage_close(epac_param_stage_t *st, epac_stage_end_t end)
{
    EPAC_ASSERT(st != NULL);
    if (!st->open) {
        return;
    }
    st->open = false;
    st->count = 0u;
    st->last_end = end;
    switch (end) {
    case EPAC_STAGE_END_ABORTED:  st->counters.aborts++; break;
    case EPAC_STAGE_END_EXPIRED:  st->counters.expiries++; break;
    case EPAC_STAGE_END_STATE:    st->counters.state_discards++; break;
    case EPAC_STAGE_END_COMMITTED:
    case EPAC_STAGE_END_NEVER:    break;
    }
}
