/* epac_status.c - names of the status codes. */
#include "epac/epac_status.h"

const char *epac_status_str(epac_status_t status)
{
    switch (status) {
    case EPAC_OK:                return "ok";
    case EPAC_ERR_NOT_FINITE:    return "not-finite";
    case EPAC_ERR_NOT_POSITIVE:  return "not-positive";
    case EPAC_ERR_ORDER:         return "order";
    case EPAC_ERR_RANGE:         return "out-of-range";
    case EPAC_ERR_UNSTABLE:      return "unstable";
    case EPAC_ERR_UNKNOWN_PARAM: return "unknown-param";
    case EPAC_ERR_INPUT:         return "bad-input";
    case EPAC_ERR_DIVERGED:      return "diverged";
    case EPAC_ERR_SENSOR:        return "sensor";
    case EPAC_ERR_ACTUATOR:      return "actuator";
    case EPAC_ERR_BUSY:          return "busy";
    case EPAC_ERR_EMPTY:         return "empty";
    case EPAC_ERR_STATE:         return "state";
    case EPAC_ERR_READ_ONLY:     return "read-only";
    case EPAC_ERR_OVERSPEED:     return "overspeed";
    case EPAC_ERR_UNSUPPORTED:   return "unsupported";
    case EPAC_ERR_PORT:          return "port";
    case EPAC_ERR_NO_STAGE:      return "no-stage";
    case EPAC_ERR_STAGE_OPEN:    return "stage-open";
    case EPAC_ERR_COUNT:         return "count-mismatch";
    case EPAC_STATUS_COUNT:      break;
    }
    return "unknown-status";
}
