/*
 * sil_socketcand_proto.h - the socketcand text protocol (linux-can/socketcand,
 * doc/protocol.md) as pure functions, with no sockets and no I/O:
 *
 *   - a framer that cuts a client's byte stream into "< ... >" commands
 *     (sil_scd_framer_*: an instance the caller owns, init + feed);
 *   - a parser from one command to a typed sil_scd_cmd_t, or the reason it
 *     is refused (sil_scd_parse);
 *   - the formatters of what goes over the wire: a frame as the server sends
 *     it ("< frame ... >", "< rtr ... >", "< error ... >"), a frame as a
 *     client sends it ("< send ... >", "< sendrtr ... >"), the statistics
 *     line and the discovery beacon.
 *
 * The socketcand backend (sil_bus_socketcand.c) is built on them; the unit
 * tests (tests/test_bus.c) and the fuzz target (tests/fuzz/fuzz_socketcand.c)
 * call them directly.
 *
 * What the parser accepts (exactly as socketcand's protocol defines it, and
 * no wider):
 *   < open NAME >             NAME 1..16 of [A-Za-z0-9_.-]
 *   < rawmode > < bcmmode > < controlmode > < echo >
 *   < send ID DLC B0 .. >     ID exactly 3 hex digits (11-bit, <= 7FF) or
 *                             exactly 8 (29-bit, <= 1FFFFFFF); DLC one or two
 *                             decimal digits, 0..8; exactly DLC bytes of 1 or
 *                             2 hex digits (python-can sends them unpadded)
 *   < sendrtr ID DLC >        a remote frame, ID and DLC as above
 *   < statistics IVAL >       IVAL decimal milliseconds, 0 = off, <= 10^9
 * Tokens are separated by white space (space, tab, CR, LF), any amount.
 * Verbs are case-sensitive, as in socketcand.  The socketcand commands this
 * server does not implement (add, update, delete, filter, muxfilter,
 * subscribe, unsubscribe, isotpmode, isotpconf, sendpdu, fdsend) parse as
 * SIL_SCD_CMD_UNSUPPORTED with their verb, arguments unchecked, so that the
 * server can answer each with its own documented error.
 */
#ifndef SIL_SOCKETCAND_PROTO_H
#define SIL_SOCKETCAND_PROTO_H

#include <stdbool.h>
#include <stddef.h>
#include <stdint.h>
#include "epac/epac_hal.h"

/** Longest command accepted, bytes including '<' and '>'. */
#define SIL_SCD_CMD_MAX 256u
/** Longest channel name in "< open NAME >", characters (as socketcand). */
#define SIL_SCD_CHANNEL_MAX 16u
/** Longest verb kept for an unsupported command, characters. */
#define SIL_SCD_VERB_MAX 15u
/** Largest statistics interval accepted, ms (about 11.6 days). */
#define SIL_SCD_IVAL_MAX_MS 1000000000u
/** Longest message any sil_scd_format_* writes but the beacon, bytes
 *  including the NUL. */
#define SIL_SCD_MSG_MAX 96u
/** Longest beacon sil_scd_format_beacon writes, bytes including the NUL. */
#define SIL_SCD_BEACON_MAX 512u
/** UDP port of the socketcand discovery beacon. */
#define SIL_SCD_BEACON_PORT 42000u

/** What a command is. */
typedef enum {
    SIL_SCD_CMD_NONE = 0,    /**< not a command socketcand knows (a refused parse) */
    SIL_SCD_CMD_OPEN,        /**< < open NAME >: channel in cmd.channel */
    SIL_SCD_CMD_RAWMODE,     /**< < rawmode > */
    SIL_SCD_CMD_BCMMODE,     /**< < bcmmode > */
    SIL_SCD_CMD_CONTROLMODE, /**< < controlmode > */
    SIL_SCD_CMD_ECHO,        /**< < echo > */
    SIL_SCD_CMD_SEND,        /**< < send ... >: cmd.frame */
    SIL_SCD_CMD_SENDRTR,     /**< < sendrtr ... >: cmd.frame, with EPAC_CAN_FLAG_RTR */
    SIL_SCD_CMD_STATISTICS,  /**< < statistics IVAL >: cmd.ival_ms */
    SIL_SCD_CMD_UNSUPPORTED  /**< a socketcand command not implemented here: cmd.verb */
} sil_scd_kind_t;

/** Why a command was refused (SIL_SCD_OK: it was not). */
typedef enum {
    SIL_SCD_OK = 0,
    SIL_SCD_ERR_FORM,    /**< not "<" ... ">", a control or non-ASCII byte, too long, too many tokens */
    SIL_SCD_ERR_EMPTY,   /**< nothing between < and > */
    SIL_SCD_ERR_UNKNOWN, /**< not a socketcand command */
    SIL_SCD_ERR_ARGS,    /**< a known command with the wrong number of arguments */
    SIL_SCD_ERR_ID,      /**< id not 3 or 8 hex digits, or beyond 11/29 bits */
    SIL_SCD_ERR_DLC,     /**< dlc not 0..8 in decimal */
    SIL_SCD_ERR_DATA,    /**< a data byte not 1 or 2 hex digits */
    SIL_SCD_ERR_CHANNEL, /**< channel name empty, too long or with other characters */
    SIL_SCD_ERR_IVAL     /**< statistics interval not decimal ms in 0..SIL_SCD_IVAL_MAX_MS */
} sil_scd_status_t;

/** One parsed command. */
typedef struct {
    sil_scd_kind_t kind;                     /**< what it is */
    epac_can_frame_t frame;                  /**< SEND, SENDRTR: the frame (valid, bytes past dlc 0) */
    char channel[SIL_SCD_CHANNEL_MAX + 1u];  /**< OPEN: the channel name, NUL-terminated */
    uint32_t ival_ms;                        /**< STATISTICS: interval, ms (0 = off) */
    char verb[SIL_SCD_VERB_MAX + 1u];        /**< UNSUPPORTED: the verb, NUL-terminated */
} sil_scd_cmd_t;

/** Parse one command text[0..len) (need not be NUL-terminated), which must
 *  start with '<' and end with '>'.  SIL_SCD_OK with *cmd filled, or the
 *  reason; *cmd is then zeroed but for cmd->kind, which names the command
 *  the text was meant to be (SIL_SCD_CMD_NONE for an unknown verb, an empty
 *  or a malformed command).  Never reads past text[len - 1]. */
sil_scd_status_t sil_scd_parse(const char *text, size_t len, sil_scd_cmd_t *cmd);

/** A short English name of a status ("id not 3 or 8 hex digits", ...). */
const char *sil_scd_status_str(sil_scd_status_t st);

/** Is the refusal a syntax error of a command socketcand knows (socketcand
 *  logs those and does not answer), rather than an unknown command (which
 *  socketcand answers with "< error unknown command >")? */
bool sil_scd_status_is_syntax(sil_scd_status_t st);

/** "< frame ID SECS.USECS DATA >" (data frame: DATA 2 upper-case hex digits
 *  per byte, no spaces, as socketcand and python-can have it),
 *  "< rtr ID SECS.USECS DLC >" (remote frame) or
 *  "< error CLASS SECS.USECS >" (error frame: CLASS the error class, at least
 *  3 upper-case hex digits, as socketcand prints it; the data bytes are not
 *  sent, as in socketcand).  ID: 3 hex digits (11-bit) or 8 (29-bit), upper
 *  case.  t_us: timestamp [us].  Returns the length without the NUL, 0 when
 *  it does not fit or f is not valid (sil_can_frame_is_valid). */
size_t sil_scd_format_frame(char *buf, size_t len, uint64_t t_us, const epac_can_frame_t *f);

/** "< send ID DLC B0 .. >" or "< sendrtr ID DLC >": what a client sends for
 *  f (bytes 2 upper-case hex digits).  0 when it does not fit, f is invalid
 *  or an error frame (a client cannot send one). */
size_t sil_scd_format_send(char *buf, size_t len, const epac_can_frame_t *f);

/** "< stat RBYTES RPACKETS TBYTES TPACKETS >": the statistics line; the
 *  values are printed modulo 2^32 as socketcand's unsigned fields are. */
size_t sil_scd_format_stat(char *buf, size_t len, uint64_t rbytes, uint64_t rpackets, uint64_t tbytes,
                           uint64_t tpackets);

/** The discovery beacon, socketcand's XML:
 *  <CANBeacon name="NAME" type="SocketCAN" description="DESC">
 *  <URL>can://HOST:PORT</URL><Bus name="CHANNEL"/></CANBeacon>
 *  Characters of name and description other than [A-Za-z0-9 _.:-] are
 *  written as '_' (no XML escaping needed); host is a dotted IPv4 address,
 *  channel a valid channel name.  0 when it does not fit or an argument is
 *  bad. */
size_t sil_scd_format_beacon(char *buf, size_t len, const char *name, const char *desc, const char *host,
                             unsigned port, const char *channel);

/** Is s a channel name "< open >" can carry (1..16 of [A-Za-z0-9_.-])? */
bool sil_scd_channel_is_valid(const char *s);

/* ---- the framer ------------------------------------------------------------ */

/** What the framer found. */
typedef enum {
    SIL_SCD_EV_NONE,         /**< the bytes given are used up; no event */
    SIL_SCD_EV_COMMAND,      /**< a complete "< ... >" in fr->text */
    SIL_SCD_EV_GARBAGE,      /**< a run of bytes outside < > began (its first byte in fr->text) */
    SIL_SCD_EV_OVERLONG,     /**< a command longer than SIL_SCD_CMD_MAX (its start in fr->text);
                                  the framer skips to its '>' */
    SIL_SCD_EV_UNTERMINATED  /**< a '<' or a NUL inside a command: the part so far (in fr->text)
                                  is refused; a '<' starts the next command */
} sil_scd_event_t;

/** The framer of one client's stream. */
typedef struct {
    char text[SIL_SCD_CMD_MAX + 1u]; /**< the command being received, then the event's text, NUL-terminated */
    size_t len;                      /**< bytes in text, bytes */
    bool in_cmd;                     /**< between < and > */
    bool skipping;                   /**< in an over-long command: dropping bytes up to '>' */
    bool in_garbage;                 /**< inside a run of bytes outside < > */
    bool pending_lt;                 /**< an UNTERMINATED event was reported for a '<': the new
                                          command starts with it on the next feed */
} sil_scd_framer_t;

/** Start a framer (no command in progress). */
void sil_scd_framer_init(sil_scd_framer_t *fr);

/** Feed data[0..n) until the first event.  *used = bytes taken (all n for
 *  SIL_SCD_EV_NONE, fewer after an event: feed the rest again).  For every
 *  event but NONE, fr->text holds its text (NUL-terminated) until the next
 *  call.  White space outside < > is ignored.  Work is O(*used). */
sil_scd_event_t sil_scd_framer_feed(sil_scd_framer_t *fr, const char *data, size_t n, size_t *used);

#endif /* SIL_SOCKETCAND_PROTO_H */
