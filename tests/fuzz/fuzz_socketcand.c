/*
 * fuzz_socketcand.c - libFuzzer target for the socketcand line parser
 * (sil/sil_socketcand_proto.h).  No sockets: the input is a
 * client's byte stream.
 *
 * Each input is cut into commands by the framer, in pieces whose sizes come
 * from the input's first byte (so every split of a stream is tried), and
 * every command is parsed; the whole input is also parsed as one command.
 * After every step the target checks, and aborts (a finding) if one fails:
 *   - the framer takes at most what it was given and makes progress; a
 *     command it reports starts with '<', ends with '>' and is at most
 *     SIL_SCD_CMD_MAX bytes; no event text is longer than that;
 *   - a parsed frame is valid: dlc <= 8, id within 11 bits (or 29 with the
 *     extended flag), only known flags, bytes past dlc (all bytes of a
 *     remote frame) 0; the id token had exactly 3 hex digits for an 11-bit
 *     id and exactly 8 for a 29-bit one;
 *   - a parsed frame formatted as a client command parses back to the same
 *     frame, and formats as a server message that fits SIL_SCD_MSG_MAX;
 *   - a refused command leaves nothing half-filled (frame, channel, ival,
 *     verb zero); an open's channel is valid; an interval is in range;
 *   - parsing is deterministic (the same text twice gives the same result).
 *
 * Build and run: make build/fuzz/fuzz_socketcand, make fuzz-socketcand-ci
 * (bounded, for CI), make fuzz-socketcand (long).  Seeds:
 * tests/fuzz/corpus/socketcand/.
 */
#include <stddef.h>
#include <stdint.h>
#include <stdlib.h>
#include <string.h>

#include "sil_canlog.h"
#include "sil_socketcand_proto.h"

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size);

#define CHECK(cond)                                                                                                  \
    do {                                                                                                             \
        if (!(cond)) {                                                                                               \
            abort();                                                                                                 \
        }                                                                                                            \
    } while (0)

static int hex_digit(char ch)
{
    return (ch >= '0' && ch <= '9') || (ch >= 'a' && ch <= 'f') || (ch >= 'A' && ch <= 'F');
}

static int is_space(char ch)
{
    return ch == ' ' || ch == '\t' || ch == '\r' || ch == '\n';
}

/* Length of the second white-space separated token of text[0..len) (the id
 * of a send), skipping the leading '<'. */
static size_t second_token_len(const char *text, size_t len, const char **start)
{
    size_t i = 1;
    for (int tok = 0; tok < 2; tok++) {
        while (i < len && is_space(text[i])) {
            i++;
        }
        const size_t s = i;
        while (i < len && !is_space(text[i]) && text[i] != '>') {
            i++;
        }
        if (tok == 1) {
            *start = text + s;
            return i - s;
        }
    }
    return 0u;
}

static void check_frame(const char *text, size_t len, const sil_scd_cmd_t *cmd)
{
    const epac_can_frame_t *f = &cmd->frame;
    CHECK(sil_can_frame_is_valid(f));
    CHECK(f->dlc <= 8u);
    CHECK((f->flags & EPAC_CAN_FLAG_ERR) == 0u);
    const int ext = (f->flags & EPAC_CAN_FLAG_EXT) != 0u;
    CHECK(f->id <= (ext ? SIL_CAN_EFF_MAX : SIL_CAN_SFF_MAX));
    const int rtr = (f->flags & EPAC_CAN_FLAG_RTR) != 0u;
    CHECK(rtr == (cmd->kind == SIL_SCD_CMD_SENDRTR));
    for (size_t i = rtr ? 0u : f->dlc; i < sizeof f->data; i++) {
        CHECK(f->data[i] == 0u);
    }
    /* the id's width decided its kind: exactly 3 or exactly 8 hex digits */
    const char *id = NULL;
    const size_t id_len = second_token_len(text, len, &id);
    CHECK(id_len == (ext ? 8u : 3u));
    for (size_t i = 0; i < id_len; i++) {
        CHECK(hex_digit(id[i]));
    }
    /* client form round trip */
    char buf[SIL_SCD_MSG_MAX];
    const size_t n = sil_scd_format_send(buf, sizeof buf, f);
    CHECK(n > 0u);
    sil_scd_cmd_t again;
    CHECK(sil_scd_parse(buf, n, &again) == SIL_SCD_OK);
    CHECK(again.kind == cmd->kind);
    CHECK(memcmp(&again.frame, f, sizeof *f) == 0);
    /* server form fits */
    CHECK(sil_scd_format_frame(buf, sizeof buf, UINT64_MAX, f) > 0u);
}

static void check_command(const char *text, size_t len)
{
    sil_scd_cmd_t cmd;
    const sil_scd_status_t st = sil_scd_parse(text, len, &cmd);
    sil_scd_cmd_t twice;
    CHECK(sil_scd_parse(text, len, &twice) == st);
    CHECK(memcmp(&cmd, &twice, sizeof cmd) == 0);
    if (st != SIL_SCD_OK) {
        static const sil_scd_cmd_t zero;
        sil_scd_cmd_t rest = cmd;
        rest.kind = zero.kind;
        CHECK(memcmp(&rest, &zero, sizeof rest) == 0);
        return;
    }
    CHECK(len >= 2u && len <= SIL_SCD_CMD_MAX && text[0] == '<' && text[len - 1u] == '>');
    switch (cmd.kind) {
    case SIL_SCD_CMD_SEND:
    case SIL_SCD_CMD_SENDRTR:
        check_frame(text, len, &cmd);
        break;
    case SIL_SCD_CMD_OPEN:
        CHECK(sil_scd_channel_is_valid(cmd.channel));
        break;
    case SIL_SCD_CMD_STATISTICS:
        CHECK(cmd.ival_ms <= SIL_SCD_IVAL_MAX_MS);
        break;
    case SIL_SCD_CMD_UNSUPPORTED:
        CHECK(cmd.verb[0] != '\0' && strlen(cmd.verb) <= SIL_SCD_VERB_MAX);
        break;
    case SIL_SCD_CMD_RAWMODE:
    case SIL_SCD_CMD_BCMMODE:
    case SIL_SCD_CMD_CONTROLMODE:
    case SIL_SCD_CMD_ECHO:
        break;
    case SIL_SCD_CMD_NONE:
    default:
        CHECK(0); /* an accepted command always has a kind */
        break;
    }
}

int LLVMFuzzerTestOneInput(const uint8_t *data, size_t size)
{
    const char *text = (const char *)data;
    check_command(text, size); /* the raw bytes as one command */
    if (size == 0u) {
        return 0;
    }
    const size_t step = (size_t)data[0] % 64u + 1u;
    sil_scd_framer_t fr;
    sil_scd_framer_init(&fr);
    for (size_t off = 1; off < size;) {
        const size_t piece = size - off < step ? size - off : step;
        size_t used = 0;
        const sil_scd_event_t ev = sil_scd_framer_feed(&fr, text + off, piece, &used);
        CHECK(used <= piece);
        CHECK(used > 0u);
        CHECK(fr.len <= SIL_SCD_CMD_MAX);
        off += used;
        if (ev == SIL_SCD_EV_COMMAND) {
            CHECK(fr.len >= 2u && fr.text[0] == '<' && fr.text[fr.len - 1u] == '>');
            CHECK(fr.text[fr.len] == '\0');
            check_command(fr.text, fr.len);
        } else if (ev != SIL_SCD_EV_NONE) {
            CHECK(strlen(fr.text) <= SIL_SCD_CMD_MAX);
        } else {
            CHECK(used == piece);
        }
    }
    return 0;
}
