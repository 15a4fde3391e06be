/*
 * sil_util.h - small helpers shared by the SIL's modules.
 */
#ifndef SIL_UTIL_H
#define SIL_UTIL_H

#include <stddef.h>

/* A config validation failed on the field called name: tell the caller which
 * (when it asked, bad_field != NULL) and return -1, the SIL's "invalid". */
static inline int sil_reject(const char **bad_field, const char *name)
{
    if (bad_field != NULL) {
        *bad_field = name;
    }
    return -1;
}

#endif /* SIL_UTIL_H */
