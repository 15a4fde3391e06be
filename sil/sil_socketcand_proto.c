/*
 * sil_socketcand_proto.c - the socketcand text protocol as pure functions
 * (see sil_socketcand_proto.h): framer, parser, formatters.
 */
#define _POSIX_C_SOURCE 200809L /* strnlen */
#include "sil_socketcand_proto.h"

#include <inttypes.h>
#include <stdio.h>
#include <string.h>

#include "sil_canlog.h"

/* Tokens kept of one command; "send" with 8 bytes has 11. */
#define MAX_TOKENS 16
/* Digits of an 11-bit and of a 29-bit id, as socketcand tells them apart. */
#define STD_ID_DIGITS 3u
#define EXT_ID_DIGITS 8u
/* Digits of a data byte (python-can sends "5" for 0x05) and of a dlc. */
#define BYTE_DIGITS_MAX 2u
#define DLC_DIGITS_MAX 2u
/* Digits of a statistics interval (SIL_SCD_IVAL_MAX_MS has 10). */
#define IVAL_DIGITS_MAX 10u
#define CAN_DLC_MAX 8u
#define US_PER_S 1000000u

/* One token of a command: a slice of the text. */
typedef struct {
    const char *s; /* first character */
    size_t n;      /* length, characters */
} token_t;

/* socketcand commands this server does not implement. */
static const char *const unsupported_verbs[] = {
    "add", "update", "delete", "filter", "muxfilter", "subscribe",
    "unsubscribe", "isotpmode", "isotpconf", "sendpdu", "fdsend",
};

static bool is_space(char ch)
{
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n';
}

static bool token_is(const token_t *t, const char *word)
{
    const size_t n = strlen(word);
    return t->n == n && memcmp(t->s, word, n) == 0;
}

/* Hex digit value, or -1. */
static int hex_value(char ch)
{
    if (ch >= '0' && ch <= '9') {
        return ch - '0';
    }
    if (ch >= 'a' && ch <= 'f') {
        return ch - 'a' + 10;
    }
    if (ch >= 'A' && ch <= 'F') {
        return ch - 'A' + 10;
    }
    return -1;
}

/* A token of 1..max_digits hex digits -> *v. */
static bool parse_hex(const token_t *t, size_t max_digits, uint32_t *v)
{
    if (t->n == 0u || t->n > max_digits) {
        return false;
    }
    uint32_t acc = 0;
    for (size_t i = 0; i < t->n; i++) {
        const int d = hex_value(t->s[i]);
        if (d < 0) {
            return false;
        }
        acc = (acc << 4) | (uint32_t)d;
    }
    *v = acc;
    return true;
}

/* A token of 1..max_digits decimal digits -> *v. */
static bool parse_dec(const token_t *t, size_t max_digits, uint64_t *v)
{
    if (t->n == 0u || t->n > max_digits) {
        return false;
    }
    uint64_t acc = 0;
    for (size_t i = 0; i < t->n; i++) {
        const char ch = t->s[i];
        if (ch < '0' || ch > '9') {
            return false;
        }
        acc = acc * 10u + (uint64_t)(ch - '0');
    }
    *v = acc;
    return true;
}

/* "ID DLC [bytes]" of send (rtr false) or "ID DLC" of sendrtr. */
static sil_scd_status_t parse_frame(const token_t *tok, size_t ntok, bool rtr, epac_can_frame_t *f)
{
    if (ntok < 3u) {
        return SIL_SCD_ERR_ARGS;
    }
    uint32_t id = 0;
    if ((tok[1].n != STD_ID_DIGITS && tok[1].n != EXT_ID_DIGITS) || !parse_hex(&tok[1], EXT_ID_DIGITS, &id)) {
        return SIL_SCD_ERR_ID;
    }
    const bool ext = tok[1].n == EXT_ID_DIGITS;
    if (id > (ext ? SIL_CAN_EFF_MAX : SIL_CAN_SFF_MAX)) {
        return SIL_SCD_ERR_ID;
    }
    uint64_t dlc = 0;
    if (!parse_dec(&tok[2], DLC_DIGITS_MAX, &dlc) || dlc > CAN_DLC_MAX) {
        return SIL_SCD_ERR_DLC;
    }
    memset(f, 0, sizeof *f);
    f->id = id;
    f->dlc = (uint8_t)dlc;
    f->flags = (uint8_t)((ext ? EPAC_CAN_FLAG_EXT : 0u) | (rtr ? EPAC_CAN_FLAG_RTR : 0u));
    if (ntok != (rtr ? 3u : 3u + (size_t)dlc)) {
        return SIL_SCD_ERR_ARGS;
    }
    for (size_t i = 0; !rtr && i < (size_t)dlc; i++) {
        uint32_t b = 0;
        if (!parse_hex(&tok[3u + i], BYTE_DIGITS_MAX, &b)) {
            return SIL_SCD_ERR_DATA;
        }
        f->data[i] = (uint8_t)b;
    }
    return SIL_SCD_OK;
}

static bool channel_char_ok(char ch)
{
    return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'z') || (ch >= 'A' && ch <= 'Z') || ch == '_' ||
           ch == '-' || ch == '.';
}

static bool channel_token_ok(const token_t *t)
{
    if (t->n == 0u || t->n > SIL_SCD_CHANNEL_MAX) {
        return false;
    }
    for (size_t i = 0; i < t->n; i++) {
        if (!channel_char_ok(t->s[i])) {
            return false;
        }
    }
    return true;
}

bool sil_scd_channel_is_valid(const char *s)
{
    if (s == NULL) {
        return false;
    }
    const token_t t = {s, strnlen(s, SIL_SCD_CHANNEL_MAX + 1u)};
    return s[t.n] == '\0' && channel_token_ok(&t);
}

/* The command with its tokens; *cmd is zeroed by the caller. */
static sil_scd_status_t parse_tokens(const token_t *tok, size_t ntok, sil_scd_cmd_t *cmd)
{
    const token_t *verb = &tok[0];
    static const struct {
        const char *word;
        sil_scd_kind_t kind;
    } bare[] = {
        {"rawmode", SIL_SCD_CMD_RAWMODE},
        {"bcmmode", SIL_SCD_CMD_BCMMODE},
        {"controlmode", SIL_SCD_CMD_CONTROLMODE},
        {"echo", SIL_SCD_CMD_ECHO},
    };
    for (size_t i = 0; i < sizeof bare / sizeof bare[0]; i++) {
        if (token_is(verb, bare[i].word)) {
            cmd->kind = bare[i].kind;
            return ntok == 1u ? SIL_SCD_OK : SIL_SCD_ERR_ARGS;
        }
    }
    if (token_is(verb, "open")) {
        cmd->kind = SIL_SCD_CMD_OPEN;
        if (ntok != 2u) {
            return SIL_SCD_ERR_ARGS;
        }
        if (!channel_token_ok(&tok[1])) {
            return SIL_SCD_ERR_CHANNEL;
        }
        memcpy(cmd->channel, tok[1].s, tok[1].n);
        cmd->channel[tok[1].n] = '\0';
        return SIL_SCD_OK;
    }
    if (token_is(verb, "send") || token_is(verb, "sendrtr")) {
        const bool rtr = verb->n == 7u;
        cmd->kind = rtr ? SIL_SCD_CMD_SENDRTR : SIL_SCD_CMD_SEND;
        return parse_frame(tok, ntok, rtr, &cmd->frame);
    }
    if (token_is(verb, "statistics")) {
        cmd->kind = SIL_SCD_CMD_STATISTICS;
        if (ntok != 2u) {
            return SIL_SCD_ERR_ARGS;
        }
        uint64_t ival = 0;
        if (!parse_dec(&tok[1], IVAL_DIGITS_MAX, &ival) || ival > SIL_SCD_IVAL_MAX_MS) {
            return SIL_SCD_ERR_IVAL;
        }
        cmd->ival_ms = (uint32_t)ival;
        return SIL_SCD_OK;
    }
    for (size_t i = 0; i < sizeof unsupported_verbs / sizeof unsupported_verbs[0]; i++) {
        if (token_is(verb, unsupported_verbs[i])) {
            cmd->kind = SIL_SCD_CMD_UNSUPPORTED;
            memcpy(cmd->verb, verb->s, verb->n); /* every entry is <= SIL_SCD_VERB_MAX */
            cmd->verb[verb->n] = '\0';
            return SIL_SCD_OK;
        }
    }
    return SIL_SCD_ERR_UNKNOWN;
}

sil_scd_status_t sil_scd_parse(const char *text, size_t len, sil_scd_cmd_t *cmd)
{
    if (cmd == NULL) {
        return SIL_SCD_ERR_FORM;
    }
    memset(cmd, 0, sizeof *cmd);
    if (text == NULL || len < 2u || len > SIL_SCD_CMD_MAX || text[0] != '<' || text[len - 1u] != '>') {
        return SIL_SCD_ERR_FORM;
    }
    token_t tok[MAX_TOKENS];
    size_t ntok = 0;
    size_t more = 0; /* tokens past MAX_TOKENS */
    for (size_t i = 1; i + 1u < len;) {
        const char ch = text[i];
        const unsigned char u = (unsigned char)ch;
        if (ch == '<' || ch == '>' || u >= 0x7Fu || (u < 0x20u && !is_space(ch))) {
            memset(cmd, 0, sizeof *cmd);
            return SIL_SCD_ERR_FORM;
        }
        if (is_space(ch)) {
            i++;
            continue;
        }
        size_t j = i;
        while (j + 1u < len && !is_space(text[j]) && text[j] != '<' && text[j] != '>' &&
               (unsigned char)text[j] >= 0x20u && (unsigned char)text[j] < 0x7Fu) {
            j++;
        }
        if (ntok < (size_t)MAX_TOKENS) {
            tok[ntok].s = text + i;
            tok[ntok].n = j - i;
            ntok++;
        } else {
            more++;
        }
        i = j;
    }
    if (ntok == 0u) {
        return SIL_SCD_ERR_EMPTY;
    }
    sil_scd_status_t st = parse_tokens(tok, ntok, cmd);
    if (st == SIL_SCD_OK && more > 0u && cmd->kind != SIL_SCD_CMD_UNSUPPORTED) {
        st = SIL_SCD_ERR_ARGS; /* no implemented command has that many */
    }
    if (st != SIL_SCD_OK) {
        const sil_scd_kind_t kind = cmd->kind;
        memset(cmd, 0, sizeof *cmd);
        cmd->kind = kind; /* which command it was meant to be, for messages */
    }
    return st;
}

const char *sil_scd_status_str(sil_scd_status_t st)
{
    switch (st) {
    case SIL_SCD_OK:
        return "ok";
    case SIL_SCD_ERR_FORM:
        return "not a well-formed < ... > command";
    case SIL_SCD_ERR_EMPTY:
        return "empty command";
    case SIL_SCD_ERR_UNKNOWN:
        return "unknown command";
    case SIL_SCD_ERR_ARGS:
        return "wrong number of arguments";
    case SIL_SCD_ERR_ID:
        return "id not 3 (11-bit) or 8 (29-bit) hex digits";
    case SIL_SCD_ERR_DLC:
        return "dlc not 0..8";
    case SIL_SCD_ERR_DATA:
        return "data byte not 1 or 2 hex digits";
    case SIL_SCD_ERR_CHANNEL:
        return "bad channel name";
    case SIL_SCD_ERR_IVAL:
        return "statistics interval not 0..1000000000 ms";
    default:
        return "unknown status";
    }
}

bool sil_scd_status_is_syntax(sil_scd_status_t st)
{
    return st == SIL_SCD_ERR_ARGS || st == SIL_SCD_ERR_ID || st == SIL_SCD_ERR_DLC || st == SIL_SCD_ERR_DATA ||
           st == SIL_SCD_ERR_CHANNEL || st == SIL_SCD_ERR_IVAL;
}

/* ---- formatters --------------------------------------------------------------- */

static size_t finish(int n, char *buf, size_t len)
{
    if (n < 0 || (size_t)n >= len) {
        if (len > 0u) {
            buf[0] = '\0';
        }
        return 0u;
    }
    return (size_t)n;
}

/* The id as socketcand writes it: 3 hex digits or 8. */
static void format_id(char id[12], const epac_can_frame_t *f)
{
    if ((f->flags & EPAC_CAN_FLAG_EXT) != 0u) {
        (void)snprintf(id, 12, "%08" PRIX32, f->id);
    } else {
        (void)snprintf(id, 12, "%03" PRIX32, f->id);
    }
}

size_t sil_scd_format_frame(char *buf, size_t len, uint64_t t_us, const epac_can_frame_t *f)
{
    if (buf == NULL || len == 0u) {
        return 0u;
    }
    if (!sil_can_frame_is_valid(f)) {
        buf[0] = '\0';
        return 0u;
    }
    const unsigned long long sec = (unsigned long long)(t_us / US_PER_S);
    const unsigned long long usec = (unsigned long long)(t_us % US_PER_S);
    int n;
    if ((f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        n = snprintf(buf, len, "< error %03" PRIX32 " %llu.%06llu >", f->id, sec, usec);
        return finish(n, buf, len);
    }
    char id[12];
    format_id(id, f);
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
        n = snprintf(buf, len, "< rtr %s %llu.%06llu %u >", id, sec, usec, (unsigned)f->dlc);
        return finish(n, buf, len);
    }
    char data[2u * CAN_DLC_MAX + 1u];
    for (unsigned i = 0; i < f->dlc; i++) {
        (void)snprintf(data + 2u * i, 3, "%02X", f->data[i]);
    }
    data[2u * f->dlc] = '\0';
    n = snprintf(buf, len, "< frame %s %llu.%06llu %s >", id, sec, usec, data);
    return finish(n, buf, len);
}

size_t sil_scd_format_send(char *buf, size_t len, const epac_can_frame_t *f)
{
    if (buf == NULL || len == 0u) {
        return 0u;
    }
    if (!sil_can_frame_is_valid(f) || (f->flags & EPAC_CAN_FLAG_ERR) != 0u) {
        buf[0] = '\0';
        return 0u;
    }
    char id[12];
    format_id(id, f);
    if ((f->flags & EPAC_CAN_FLAG_RTR) != 0u) {
        return finish(snprintf(buf, len, "< sendrtr %s %u >", id, (unsigned)f->dlc), buf, len);
    }
    char data[3u * CAN_DLC_MAX + 1u];
    for (unsigned i = 0; i < f->dlc; i++) {
        (void)snprintf(data + 3u * i, 4, " %02X", f->data[i]);
    }
    data[3u * f->dlc] = '\0';
    return finish(snprintf(buf, len, "< send %s %u%s >", id, (unsigned)f->dlc, data), buf, len);
}

size_t sil_scd_format_stat(char *buf, size_t len, uint64_t rbytes, uint64_t rpackets, uint64_t tbytes,
                           uint64_t tpackets)
{
    if (buf == NULL || len == 0u) {
        return 0u;
    }
    const int n = snprintf(buf, len, "< stat %" PRIu32 " %" PRIu32 " %" PRIu32 " %" PRIu32 " >", (uint32_t)rbytes,
                           (uint32_t)rpackets, (uint32_t)tbytes, (uint32_t)tpackets);
    return finish(n, buf, len);
}

/* s with every character outside [A-Za-z0-9 _.:-] as '_', at most cap - 1. */
static void xml_safe(char *out, size_t cap, const char *s)
{
    size_t n = 0;
    for (; s[n] != '\0' && n + 1u < cap; n++) {
        const char ch = s[n];
        out[n] = (channel_char_ok(ch) || ch == ' ' || ch == ':') ? ch : '_';
    }
    out[n] = '\0';
}

size_t sil_scd_format_beacon(char *buf, size_t len, const char *name, const char *desc, const char *host,
                             unsigned port, const char *channel)
{
    if (buf == NULL || len == 0u) {
        return 0u;
    }
    buf[0] = '\0';
    if (name == NULL || desc == NULL || host == NULL || !sil_scd_channel_is_valid(channel) || port == 0u ||
        port > 65535u) {
        return 0u;
    }
    for (const char *p = host; *p != '\0'; p++) {
        if (!((*p >= '0' && *p <= '9') || *p == '.')) {
            return 0u;
        }
    }
    char safe_name[64];
    char safe_desc[128];
    xml_safe(safe_name, sizeof safe_name, name);
    xml_safe(safe_desc, sizeof safe_desc, desc);
    const int n = snprintf(buf, len,
                           "<CANBeacon name=\"%s\" type=\"SocketCAN\" description=\"%s\">\n"
                           "<URL>can://%s:%u</URL><Bus name=\"%s\"/></CANBeacon>",
                           safe_name, safe_desc, host, port, channel);
    return finish(n, buf, len);
}

/* ---- the framer ------------------------------------------------------------------ */

void sil_scd_framer_init(sil_scd_framer_t *fr)
{
    memset(fr, 0, sizeof *fr);
}

/* The event's text: a byte shown as itself if printable, else '?'. */
static void set_text_byte(sil_scd_framer_t *fr, char ch)
{
    const unsigned char u = (unsigned char)ch;
    fr->text[0] = (u >= 0x20u && u < 0x7Fu) ? ch : '?';
    fr->text[1] = '\0';
    fr->len = 1u;
}

sil_scd_event_t sil_scd_framer_feed(sil_scd_framer_t *fr, const char *data, size_t n, size_t *used)
{
    size_t i = 0;
    sil_scd_event_t ev = SIL_SCD_EV_NONE;
    if (fr->pending_lt) { /* the '<' that ended the last, unterminated command */
        fr->pending_lt = false;
        fr->in_cmd = true;
        fr->text[0] = '<';
        fr->len = 1u;
    }
    for (; i < n && ev == SIL_SCD_EV_NONE; i++) {
        const char ch = data[i];
        if (fr->skipping) {
            fr->skipping = ch != '>';
        } else if (fr->in_cmd) {
            if (ch == '<' || ch == '\0') {
                fr->text[fr->len] = '\0';
                fr->in_cmd = false;
                fr->pending_lt = ch == '<';
                ev = SIL_SCD_EV_UNTERMINATED;
            } else if (ch == '>') {
                fr->text[fr->len++] = ch; /* len < SIL_SCD_CMD_MAX here */
                fr->text[fr->len] = '\0';
                fr->in_cmd = false;
                ev = SIL_SCD_EV_COMMAND;
            } else if (fr->len + 1u >= SIL_SCD_CMD_MAX) { /* no room left for this byte and a '>' */
                fr->text[fr->len] = '\0';
                fr->in_cmd = false;
                fr->skipping = true;
                ev = SIL_SCD_EV_OVERLONG;
            } else {
                fr->text[fr->len++] = ch;
            }
        } else if (ch == '<') {
            fr->in_cmd = true;
            fr->in_garbage = false;
            fr->text[0] = '<';
            fr->len = 1u;
        } else if (is_space(ch)) {
            fr->in_garbage = false;
        } else if (!fr->in_garbage) {
            fr->in_garbage = true;
            set_text_byte(fr, ch);
            ev = SIL_SCD_EV_GARBAGE;
        }
    }
    *used = i;
    return ev;
}
