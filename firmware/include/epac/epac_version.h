/*
 * epac_version.h - the firmware's and the protocol's versions, as the
 * Version frame reports them (CHANGELOG.md lists what each one changed).
 * The protocol version counts changes of firmware/protocol/epac.dbc.
 */
#ifndef EPAC_VERSION_H
#define EPAC_VERSION_H

#define EPAC_FW_VERSION_MAJOR 0u
#define EPAC_FW_VERSION_MINOR 9u
#define EPAC_FW_VERSION_PATCH 0u
#define EPAC_PROTOCOL_VERSION 7u
#define EPAC_DEVICE_TYPE 0x4550u    /* "EP" */

#endif /* EPAC_VERSION_H */
